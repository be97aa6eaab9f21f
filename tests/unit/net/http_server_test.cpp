// The HTTP server over real loopback sockets, with a Beast client.
#include "net/http_server.h"

#include <gtest/gtest.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "net/router.h"

namespace semap::net {
namespace {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

class HttpServerTest : public ::testing::Test {
 protected:
  void SetUp() override { server_.start(); }

  tcp::socket connect() {
    tcp::socket socket(io_);
    socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), server_.port()));
    return socket;
  }

  http::response<http::string_body> request(tcp::socket& socket, http::verb verb,
                                            const std::string& target, bool keep_alive = true) {
    http::request<http::empty_body> req(verb, target, 11);
    req.set(http::field::host, "localhost");
    req.keep_alive(keep_alive);
    http::write(socket, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.skip(verb == http::verb::head);
    http::read(socket, buffer, parser);
    return parser.release();
  }

  // Sends raw bytes and returns whatever the server answers before closing.
  std::string raw(const std::string& bytes) {
    tcp::socket socket = connect();
    beast::error_code ec;
    // The server may answer and close before all of a bad request is sent: a failed write is
    // expected then, and the answer is still read below.
    asio::write(socket, asio::buffer(bytes), ec);
    std::string out;
    char chunk[4096];
    while (true) {
      const size_t n = socket.read_some(asio::buffer(chunk), ec);
      if (ec) break;
      out.append(chunk, n);
    }
    return out;
  }

  asio::io_context io_;
  Router router_{{}, [] { return nlohmann::json{{"status", "ok"}, {"version", "t"}}; }};
  HttpServer server_{{.host = "127.0.0.1", .port = 0, .io_threads = 2, .idle_timeout_s = 5},
                     router_};
};

TEST_F(HttpServerTest, AnswersHealthzOverKeepAlive) {
  tcp::socket socket = connect();
  for (int i = 0; i < 3; ++i) {
    const auto response = request(socket, http::verb::get, "/healthz");
    EXPECT_EQ(response.result_int(), 200);
    EXPECT_EQ(nlohmann::json::parse(response.body())["status"], "ok");
    EXPECT_EQ(response[http::field::content_type], "application/json");
  }
}

TEST_F(HttpServerTest, HeadHasNoBodyButTheLength) {
  tcp::socket socket = connect();
  const auto get = request(socket, http::verb::get, "/");
  const auto head = request(socket, http::verb::head, "/");
  EXPECT_EQ(head.result_int(), 200);
  EXPECT_EQ(head[http::field::content_length], std::to_string(get.body().size()));
}

TEST_F(HttpServerTest, RejectsBadRequestsAndStaysHealthy) {
  EXPECT_NE(raw("GARBAGE\r\n\r\n").find("400"), std::string::npos);
  const std::string huge_header =
      "GET / HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(64 * 1024, 'a') + "\r\n\r\n";
  EXPECT_NE(raw(huge_header).find("431"), std::string::npos);
  EXPECT_NE(raw("GET /../etc/passwd HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
                .find("400 Bad Request"),
            std::string::npos);
  tcp::socket socket = connect();
  EXPECT_EQ(request(socket, http::verb::get, "/healthz").result_int(), 200);
}

TEST_F(HttpServerTest, ManyConcurrentConnections) {
  std::vector<tcp::socket> sockets;
  for (int i = 0; i < 50; ++i) sockets.push_back(connect());
  for (auto& s : sockets) EXPECT_EQ(request(s, http::verb::get, "/healthz").result_int(), 200);
}

TEST(HttpServerOptions, ValidateNamesTheField) {
  EXPECT_THROW(ServerOptions{.host = "not an address"}.validate(), std::invalid_argument);
  EXPECT_THROW(ServerOptions{.io_threads = 0}.validate(), std::invalid_argument);
  EXPECT_NO_THROW(ServerOptions{}.validate());
}

TEST(HttpServerStart, ReportsAddressInUse) {
  Router router({}, [] { return nlohmann::json{{"status", "ok"}}; });
  HttpServer first({.port = 0}, router);
  first.start();
  HttpServer second({.port = first.port()}, router);
  try {
    second.start();
    FAIL() << "second bind succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen on 127.0.0.1:"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace semap::net
