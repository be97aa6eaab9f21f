// Raw request bytes through Beast's parser (the server's limits) and the router, in the
// server's order: stream upgrade, upload, any other route. The data directory holds a
// finished and a failed session with files, and the viewer root a page and an asset.
// Every reply has a real status, JSON replies are JSON, and a file served lies under the
// viewer root or the data directory: no request reaches another file.
#include <boost/asio/buffer.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket/rfc6455.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "fuzz_check.h"
#include "net/beast_request.h"
#include "net/http_server.h"
#include "net/router.h"
#include "service/session_manager.h"
#include "store/catalog.h"

using namespace semap;
namespace fs = std::filesystem;
namespace http = boost::beast::http;

namespace {

struct World {
  fs::path root, data_dir, web_root;
  std::unique_ptr<service::SessionManager> sessions;
  std::unique_ptr<net::Router> router;
  net::ServerOptions server;  // only its limits
};
World* world = nullptr;

void writeFile(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << bytes;
}

void addSession(const fs::path& data_dir, const std::string& id, store::SessionState state) {
  store::Catalog catalog(data_dir / "semap.db");
  store::SessionRecord record;
  record.id = id;
  record.name = "clip " + id + ".mp4";
  record.state = state;
  record.created_at = record.updated_at = 1.7e9;
  if (state == store::SessionState::Failed)
    record.error = "the upload is not a video semap can read";
  catalog.insert(record);
  const fs::path dir = data_dir / "sessions" / id;
  for (const char* name : {"map.ply", "map.drc", "trajectory.txt", "keyframes.txt"})
    writeFile(dir / "map" / name, std::string("contents of ") + name);
  writeFile(dir / "map" / "report.json", R"({"frames": 3})");
  writeFile(dir / "previews" / "0.jpg", "jpeg");
  writeFile(dir / "previews" / "0_segmentation.png", "png");
}

bool under(const fs::path& file, const fs::path& folder) {
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(file, ec);
  if (ec) return false;
  const std::string a = canonical.string(), b = fs::canonical(folder).string() + "/";
  return a.starts_with(b);
}

void checkReply(const net::HttpReply& reply) {
  fuzz::check(reply.status >= 100 && reply.status <= 599, "status out of range");
  if (!reply.file.empty())
    fuzz::check(
        under(reply.file, world->web_root) || under(reply.file, world->data_dir),
        "served a file outside the viewer root and the data directory: " + reply.file.string());
  if (reply.file.empty() && reply.content_type == "application/json" && !reply.body.empty())
    fuzz::check(nlohmann::json::accept(reply.body), "a JSON reply that is not JSON");
}

}  // namespace

// The world lives in a fresh folder under TMPDIR (the fuzz runner gives each run its own).
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  world = new World;
  const std::string pattern = (fs::temp_directory_path() / "semap-router-fuzz-XXXXXX").string();
  std::string folder = pattern;
  if (!mkdtemp(folder.data())) std::abort();
  world->root = folder;
  world->data_dir = world->root / "data";
  world->web_root = world->root / "web";
  writeFile(world->web_root / "index.html", "<!doctype html><title>semap</title>");
  writeFile(world->web_root / "assets" / "app.js", "console.log('semap')");
  writeFile(world->root / "secret.txt", "not to be served");
  fs::create_directories(world->data_dir);
  addSession(world->data_dir, "0123456789ab", store::SessionState::Done);
  addSession(world->data_dir, "ba9876543210", store::SessionState::Failed);

  service::ManagerOptions options;
  options.data_dir = world->data_dir;
  options.executable = "/bin/false";  // a resumed session's worker fails at once
  world->sessions = std::make_unique<service::SessionManager>(options, "fuzz");
  world->router = std::make_unique<net::Router>(
      net::RouterOptions{.web_root = world->web_root, .sessions = world->sessions.get()}, [] {
        return nlohmann::json{{"status", "ok"}};
      });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  http::request_parser<http::string_body> parser;
  parser.header_limit(world->server.max_header_bytes);
  parser.body_limit(world->server.max_body_bytes);
  parser.eager(true);
  boost::beast::error_code ec;
  size_t offset = 0;
  while (offset < size && !parser.is_done()) {
    const size_t used = parser.put(boost::asio::buffer(data + offset, size - offset), ec);
    if (ec == http::error::need_more) break;
    if (ec) return 0;  // answered 400/413/431 by the server
    if (used == 0) break;
    offset += used;
  }
  if (!parser.is_header_done()) return 0;

  const net::HttpRequest request = net::toHttpRequest(parser.get());
  const net::Router& router = *world->router;
  if (boost::beast::websocket::is_upgrade(parser.get())) {
    net::HttpReply refusal;
    if (!router.streamTarget(request, &refusal).relay) checkReply(refusal);
    return 0;
  }
  if (router.isUpload(request)) {
    if (const auto refusal = router.checkUpload(request, world->server.max_upload_bytes))
      checkReply(*refusal);
    return 0;
  }
  try {
    checkReply(router.handle(request));
  } catch (const std::exception&) {  // the connection answers 500 and logs it
  }
  return 0;
}
