// A real `semap serve` on loopback for integration tests, with plain Beast clients: HTTP
// requests and a WebSocket subscriber that reads the stream as a viewer does.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "semap.pb.h"

namespace semap::test {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

inline std::string readFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Reply {
  int status = 0;
  std::string body;
  std::map<std::string, std::string> headers;
  nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
};

class Server {
 public:
  // `environment`: variables set for the server (and so its workers) only.
  Server(const std::filesystem::path& data, std::vector<std::string> extra = {},
         const std::map<std::string, std::string>& environment = {}) {
    const std::filesystem::path out = data.string() + ".serve.out";
    std::filesystem::create_directories(data.parent_path());
    std::vector<std::string> args{SEMAP_BINARY, "serve",       "--port",   "0",
                                  "--data",     data.string(), "--no-demo"};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = ::fork();
    if (pid_ == 0) {
      for (const auto& [name, value] : environment) ::setenv(name.c_str(), value.c_str(), 1);
      const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 1);
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    for (int i = 0; i < 300 && port_ == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      const std::string text = readFile(out);
      const size_t at = text.find("listening on http://127.0.0.1:");
      if (at != std::string::npos) port_ = std::stoi(text.substr(at + 30));
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) throw std::runtime_error("server exited");
    }
    if (port_ == 0) throw std::runtime_error("server did not start");
  }
  ~Server() { stop(); }

  // SIGTERM, and the exit status (0 = clean).
  int stop() {
    if (pid_ <= 0) return exit_status_;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return exit_status_;
  }
  // SIGKILL, as the out-of-memory killer or a power cut would end it.
  void kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
    exit_status_ = 128 + SIGKILL;
  }
  int port() const { return port_; }

  Reply request(http::verb method, const std::string& target, const std::string& body = "",
                const std::map<std::string, std::string>& headers = {}) const {
    asio::io_context io;
    beast::tcp_stream stream(io);
    stream.connect(
        tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(port_)));
    stream.expires_after(std::chrono::seconds(120));
    http::request<http::string_body> req(method, target, 11);
    req.set(http::field::host, "127.0.0.1");
    for (const auto& [k, v] : headers) req.set(k, v);
    req.body() = body;
    req.prepare_payload();
    http::write(stream, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(1ull << 32);
    http::read(stream, buffer, parser);
    Reply reply;
    reply.status = static_cast<int>(parser.get().result_int());
    reply.body = parser.get().body();
    for (const auto& f : parser.get())
      reply.headers[std::string(f.name_string())] = std::string(f.value());
    beast::error_code ec;
    stream.socket().shutdown(tcp::socket::shutdown_both, ec);
    return reply;
  }
  Reply get(const std::string& target) const { return request(http::verb::get, target); }

  // Polls the session until `done(status)` or the time is up; returns the last status.
  nlohmann::json waitFor(const std::string& id,
                         const std::function<bool(const nlohmann::json&)>& done, double seconds,
                         std::vector<std::string>* states = nullptr) const {
    nlohmann::json status;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      status = get("/api/v1/sessions/" + id).json();
      if (states && status.contains("state") &&
          (states->empty() || states->back() != status["state"]))
        states->push_back(status["state"]);
      if (done(status)) return status;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return status;
  }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  int exit_status_ = -1;
};

// A viewer's view of a session's stream: the map as the messages build it.
struct StreamedMap {
  proto::Hello hello;
  proto::SessionStatus status;
  std::map<uint32_t, proto::KeyframeChunk> chunks;
  std::map<std::pair<uint32_t, int>, std::string> labels;  // (keyframe, layer) -> labels
  int hellos = 0, label_updates = 0, pose_updates = 0, previews = 0, messages = 0;

  void apply(const proto::ServerMessage& m) {
    ++messages;
    if (m.has_hello()) hello = m.hello(), ++hellos;
    if (m.has_status()) status = m.status();
    if (m.has_chunk()) chunks[m.chunk().keyframe_id()] = m.chunk();
    if (m.has_labels()) {
      labels[{m.labels().keyframe_id(), static_cast<int>(m.labels().layer())}] =
          m.labels().labels();
      ++label_updates;
    }
    if (m.has_poses()) {
      ++pose_updates;
      for (const auto& p : m.poses().keyframes())
        if (chunks.contains(p.keyframe_id()))
          *chunks[p.keyframe_id()].mutable_world_from_keyframe() = p.world_from_keyframe();
    }
    if (m.has_reset()) chunks.clear(), labels.clear();
    previews += m.has_preview();
  }
  bool finished() const {
    return status.state() == proto::SessionStatus::DONE ||
           status.state() == proto::SessionStatus::FAILED;
  }
};

class Subscriber {
 public:
  // `origin`: sent as a browser would (the page's origin); empty: none, as scripts do.
  Subscriber(int port, const std::string& target, const std::string& origin = "") : ws_(io_) {
    beast::get_lowest_layer(ws_).connect(
        tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(port)));
    if (!origin.empty())
      ws_.set_option(websocket::stream_base::decorator([origin](websocket::request_type& request) {
        request.set(http::field::origin, origin);
      }));
    ws_.handshake("127.0.0.1:" + std::to_string(port), target);
    ws_.read_message_max(64u << 20);
  }
  // Reads until the session has finished; false on timeout or a closed stream.
  bool readUntilFinished(StreamedMap& map, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!map.finished() && std::chrono::steady_clock::now() < end) {
      beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(60));
      beast::flat_buffer buffer;
      beast::error_code ec;
      ws_.read(buffer, ec);
      if (ec) return false;
      proto::ServerMessage m;
      if (!m.ParseFromString(beast::buffers_to_string(buffer.data()))) return false;
      map.apply(m);
    }
    return map.finished();
  }
  websocket::stream<beast::tcp_stream>& socket() { return ws_; }

 private:
  asio::io_context io_;
  websocket::stream<beast::tcp_stream> ws_;
};

}  // namespace semap::test
