#include "net/http_server.h"

#include <array>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/version.hpp>
#include <chrono>
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/log.h"
#include "core/version.h"
#include "net/router.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

void ServerOptions::validate() const {
  boost::system::error_code ec;
  asio::ip::make_address(host, ec);
  if (ec) throw std::invalid_argument("server: host '" + host + "' is not an IP address");
  if (io_threads < 1 || io_threads > 256)
    throw std::invalid_argument("server: io_threads must be in [1, 256]");
  if (max_header_bytes < 1024) throw std::invalid_argument("server: max_header_bytes below 1024");
  if (!(idle_timeout_s > 0) || !std::isfinite(idle_timeout_s))
    throw std::invalid_argument("server: idle_timeout_s must be positive");
}

namespace {

const std::string kServerName = std::string("semap/") + kVersion;

// One HTTP/1.1 connection: read a request, answer it, repeat while keep-alive.
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(tcp::socket socket, const Router& router, const ServerOptions& options)
      : stream_(std::move(socket)), router_(router), options_(options) {}

  void start() {
    asio::dispatch(stream_.get_executor(),
                   beast::bind_front_handler(&Connection::read, shared_from_this()));
  }

 private:
  void read() {
    parser_.emplace();
    parser_->header_limit(options_.max_header_bytes);
    parser_->body_limit(options_.max_body_bytes);
    stream_.expires_after(
        std::chrono::milliseconds(static_cast<int64_t>(options_.idle_timeout_s * 1000)));
    http::async_read(stream_, buffer_, *parser_,
                     beast::bind_front_handler(&Connection::onRead, shared_from_this()));
  }

  void onRead(beast::error_code ec, size_t /*bytes*/) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == asio::error::connection_reset || ec == asio::error::operation_aborted)
      return close();
    if (ec == http::error::header_limit)
      return answerAndClose(HttpReply::error(431, "header_too_large", "request header too large"));
    if (ec == http::error::body_limit)
      return answerAndClose(HttpReply::error(413, "body_too_large", "request body too large"));
    if (ec) return answerAndClose(HttpReply::error(400, "bad_request", ec.message()));

    const auto& message = parser_->get();
    HttpRequest request;
    request.method = std::string(message.method_string());
    request.target = std::string(message.target());
    for (const auto& field : message)
      request.headers.emplace(std::string(field.name_string()), std::string(field.value()));
    HttpReply reply;
    try {
      reply = router_.handle(request);
    } catch (const std::exception& e) {
      log::error("http", std::string("route ") + request.target + " failed: " + e.what());
      reply = HttpReply::error(500, "internal", e.what());
    }
    send(std::move(reply), message.keep_alive(), message.method() == http::verb::head,
         message.version());
  }

  void answerAndClose(HttpReply reply) { send(std::move(reply), false, false, 11); }

  template <typename Body>
  void fill(http::response<Body>& response, const HttpReply& reply, bool keep_alive) {
    response.set(http::field::server, kServerName);
    response.set(http::field::content_type, reply.content_type);
    for (const auto& [name, value] : reply.headers) response.set(name, value);
    response.keep_alive(keep_alive);
  }

  void send(HttpReply reply, bool keep_alive, bool head, unsigned version) {
    const auto status = static_cast<http::status>(reply.status);
    if (!reply.file.empty()) {
      beast::error_code ec;
      http::file_body::value_type body;
      body.open(reply.file.c_str(), beast::file_mode::scan, ec);
      if (ec) {
        reply = HttpReply::error(404, "not_found", "cannot open file");
      } else {
        auto response = std::make_shared<http::response<http::file_body>>(
            std::piecewise_construct, std::make_tuple(std::move(body)),
            std::make_tuple(status, version));
        fill(*response, reply, keep_alive);
        response->prepare_payload();
        if (head) {
          // HEAD: the headers of the GET, no body. Answer with an empty string body that
          // carries the file's length.
          auto empty = std::make_shared<http::response<http::empty_body>>(status, version);
          fill(*empty, reply, keep_alive);
          empty->content_length(response->body().size());
          return write(empty);
        }
        return write(response);
      }
    }
    auto response = std::make_shared<http::response<http::string_body>>(status, version);
    fill(*response, reply, keep_alive);
    response->body() = std::move(reply.body);
    response->prepare_payload();
    if (head) response->body().clear();  // keeps Content-Length of the GET
    write(response);
  }

  template <typename Response>
  void write(std::shared_ptr<Response> response) {
    const bool keep_alive = response->keep_alive();
    http::async_write(
        stream_, *response,
        [self = shared_from_this(), response, keep_alive](beast::error_code ec, size_t) {
          if (ec || !keep_alive) return self->close();
          self->read();
        });
  }

  // Ends the connection: no more sending, then the client's unread bytes are read and
  // dropped for a moment (a "lingering close", as nginx does). Closing with unread input makes
  // the kernel answer with a reset, which can destroy the error reply still in flight to a
  // client that is sending a too-large request.
  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return;
    stream_.expires_after(kLingerTime);
    drain();
  }

  void drain() {
    stream_.async_read_some(asio::buffer(discard_),
                            [self = shared_from_this()](beast::error_code ec, size_t bytes) {
                              self->drained_ += bytes;
                              if (!ec && self->drained_ < kLingerBytes) self->drain();
                            });
  }

  // A lingering close reads at most this much, for at most this long.
  static constexpr size_t kLingerBytes = 1 << 20;
  static constexpr std::chrono::seconds kLingerTime{2};

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::array<char, 4096> discard_{};
  size_t drained_ = 0;
  std::optional<http::request_parser<http::string_body>> parser_;
  const Router& router_;
  const ServerOptions& options_;
};

}  // namespace

struct HttpServer::Impl {
  Impl(ServerOptions o, const Router& r) : options(std::move(o)), router(r) {}

  void accept() {
    acceptor.async_accept(asio::make_strand(io), [this](beast::error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (!ec)
        std::make_shared<Connection>(std::move(socket), router, options)->start();
      else
        log::warn("http", "accept failed: " + ec.message());
      accept();
    });
  }

  ServerOptions options;
  const Router& router;
  asio::io_context io;
  tcp::acceptor acceptor{io};
  asio::signal_set signals{io};
  std::vector<std::thread> threads;
  std::mutex stop_mutex;
  bool stopped = false;
};

HttpServer::HttpServer(ServerOptions options, const Router& router)
    : impl_(std::make_unique<Impl>(std::move(options), router)) {
  impl_->options.validate();
}

HttpServer::~HttpServer() {
  stop();
  wait();
}

void HttpServer::start() {
  Impl& s = *impl_;
  const tcp::endpoint endpoint(asio::ip::make_address(s.options.host), s.options.port);
  const std::string where = s.options.host + ":" + std::to_string(s.options.port);
  beast::error_code ec;
  s.acceptor.open(endpoint.protocol(), ec);
  if (!ec) s.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor.bind(endpoint, ec);
  if (!ec) s.acceptor.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("cannot listen on " + where + ": " + ec.message());
  if (s.options.handle_signals) {
    s.signals.add(SIGINT);
    s.signals.add(SIGTERM);
    s.signals.async_wait([this](beast::error_code error, int signal) {
      if (error) return;
      log::info("http", "signal " + std::to_string(signal) + ": stopping");
      stop();
    });
  }
  s.accept();
  for (int i = 0; i < s.options.io_threads; ++i) s.threads.emplace_back([&s] { s.io.run(); });
}

uint16_t HttpServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void HttpServer::wait() {
  for (std::thread& t : impl_->threads)
    if (t.joinable()) t.join();
}

void HttpServer::stop() {
  std::lock_guard lock(impl_->stop_mutex);
  if (impl_->stopped) return;
  impl_->stopped = true;
  impl_->io.stop();
}

}  // namespace semap::net
