// The router without sockets: health, static files, refusals.
#include "net/router.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace semap::net {
namespace {
namespace fs = std::filesystem;

class RouterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(root_ / "web" / "assets");
    write(root_ / "web" / "index.html", "<html>viewer</html>");
    write(root_ / "web" / "assets" / "app.js", "console.log(1)");
    write(root_ / "secret.txt", "top secret");
    fs::create_symlink(root_ / "secret.txt", root_ / "web" / "leak.txt");
  }

  static void write(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

  static HttpRequest get(std::string target, std::string method = "GET") {
    HttpRequest r;
    r.method = std::move(method);
    r.target = std::move(target);
    return r;
  }

  Router router(bool healthy = true) const {
    return Router({.web_root = root_ / "web"}, [healthy] {
      return nlohmann::json{{"status", healthy ? "ok" : "degraded"}, {"version", "test"}};
    });
  }

  static std::string errorCode(const HttpReply& reply) {
    return nlohmann::json::parse(reply.body)["error"]["code"];
  }

  test::TempDir root_{"router"};
};

TEST_F(RouterTest, HealthzReportsStatus) {
  const HttpReply ok = router(true).handle(get("/healthz"));
  EXPECT_EQ(ok.status, 200);
  EXPECT_EQ(nlohmann::json::parse(ok.body)["version"], "test");
  EXPECT_EQ(router(false).handle(get("/healthz")).status, 503);
  EXPECT_EQ(router().handle(get("/healthz", "POST")).status, 405);
}

TEST_F(RouterTest, ServesTheViewerFiles) {
  const HttpReply index = router().handle(get("/"));
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.file, fs::canonical(root_ / "web" / "index.html"));
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  const HttpReply script = router().handle(get("/assets/app.js?v=2"));
  EXPECT_EQ(script.status, 200);
  EXPECT_EQ(script.content_type, "text/javascript; charset=utf-8");
  bool has_nosniff = false;
  for (const auto& [name, value] : script.headers) has_nosniff |= name == "X-Content-Type-Options";
  EXPECT_TRUE(has_nosniff);
}

TEST_F(RouterTest, RefusesEscapesAndUnknownPaths) {
  EXPECT_EQ(router().handle(get("/../secret.txt")).status, 400);
  EXPECT_EQ(router().handle(get("/%2e%2e/secret.txt")).status, 400);
  EXPECT_EQ(router().handle(get("/assets%2F..%2F..%2Fsecret.txt")).status, 400);
  EXPECT_EQ(errorCode(router().handle(get("/..%5Csecret.txt"))), "bad_path");
  EXPECT_EQ(router().handle(get("/leak.txt")).status, 404);  // a symlink out of the root
  EXPECT_EQ(router().handle(get("/missing.js")).status, 404);
  EXPECT_EQ(router().handle(get("/assets")).status, 404);  // a directory
  EXPECT_EQ(router().handle(get("/api/v1/nothing")).status, 404);
  EXPECT_EQ(router().handle(get("/", "DELETE")).status, 405);
}

TEST_F(RouterTest, PlaceholderWithoutViewerBuild) {
  Router bare({.web_root = root_ / "does-not-exist"}, [] {
    return nlohmann::json{{"status", "ok"}};
  });
  const HttpReply index = bare.handle(get("/"));
  EXPECT_EQ(index.status, 200);
  EXPECT_NE(index.body.find("viewer"), std::string::npos);
  EXPECT_EQ(bare.handle(get("/app.js")).status, 404);
}

TEST(HttpReply, BytesThatAreNotUtf8BecomeReplacementCharacters) {
  // Fuzzing (fuzz/regressions/router/): an error echoing a Content-Type with bytes 0xFF threw
  // while writing the reply, out of the connection's handler.
  const HttpReply reply = HttpReply::error(415, "bad_type", "not a video: application/\xFF\xFF");
  EXPECT_EQ(nlohmann::json::parse(reply.body)["error"]["message"],
            "not a video: application/\xEF\xBF\xBD\xEF\xBF\xBD");
}

TEST(MimeType, KnownAndUnknownExtensions) {
  EXPECT_EQ(mimeType("a/b.wasm"), "application/wasm");
  EXPECT_EQ(mimeType("x.css"), "text/css; charset=utf-8");
  EXPECT_EQ(mimeType("x.unknown"), "application/octet-stream");
}

}  // namespace
}  // namespace semap::net
