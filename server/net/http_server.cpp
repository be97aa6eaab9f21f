#include "net/http_server.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/version.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/log.h"
#include "core/version.h"
#include "net/beast_request.h"
#include "net/forwarded.h"
#include "net/foxglove_session.h"
#include "net/live_session.h"
#include "net/router.h"
#include "net/websocket_session.h"

namespace semap::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

void ServerOptions::validate() const {
  boost::system::error_code ec;
  asio::ip::make_address(host, ec);
  if (ec) throw std::invalid_argument("server: host '" + host + "' is not an IP address");
  if (max_connections < 1) throw std::invalid_argument("server: max_connections must be positive");
  if (io_threads < 1 || io_threads > 256)
    throw std::invalid_argument("server: io_threads must be in [1, 256]");
  if (max_header_bytes < 1024) throw std::invalid_argument("server: max_header_bytes below 1024");
  if (!(idle_timeout_s > 0) || !std::isfinite(idle_timeout_s))
    throw std::invalid_argument("server: idle_timeout_s must be positive");
  client_limits.validate();
  TrustedProxies{trusted_proxies};  // throws naming an entry that is not a network
}

namespace {

const std::string kServerName = std::string("semap/") + kVersion;

// A reply that refuses a connection over a limit, with when to try again.
HttpReply connectionRefusal(int status, const std::string& code, const std::string& message) {
  HttpReply reply = HttpReply::error(status, code, message);
  // Connections are short-lived (a request, a page load): a few seconds frees slots.
  reply.headers.emplace_back("Retry-After", "5");
  return reply;
}

// Connection slots held together: the server-wide one and the client's.
using SlotPair = std::pair<std::shared_ptr<void>, std::shared_ptr<void>>;

// One HTTP/1.1 connection: read a request, answer it, repeat while keep-alive.
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  // `slot` is held for as long as the connection (or the WebSocket it becomes) is open.
  // `proxy`: the trusted proxies when the peer is one (else null); such a connection has no
  // client slot of its own, each request takes one for the client it forwards.
  Connection(tcp::socket socket, const Router& router, const ServerOptions& options,
             std::shared_ptr<ClientLimits> limits, const TrustedProxies* proxy, std::string peer,
             std::shared_ptr<void> slot)
      : stream_(std::move(socket)),
        router_(router),
        options_(options),
        limits_(std::move(limits)),
        proxy_(proxy),
        peer_(peer),
        client_(std::move(peer)),
        slot_(std::move(slot)) {}

  // Over a connection limit: answer and close.
  void refuse(HttpReply reply) {
    asio::dispatch(stream_.get_executor(), [self = shared_from_this(), reply]() mutable {
      self->answerAndClose(std::move(reply));
    });
  }

  void start() {
    asio::dispatch(stream_.get_executor(),
                   beast::bind_front_handler(&Connection::read, shared_from_this()));
  }

 private:
  void read() {
    header_parser_.emplace();
    header_parser_->header_limit(options_.max_header_bytes);
    // The header parser already compares Content-Length with its body limit (1 MiB unless
    // set): allow the largest body any route takes; each route checks its own below.
    header_parser_->body_limit(std::max(options_.max_upload_bytes, options_.max_body_bytes));
    expire();
    http::async_read_header(stream_, buffer_, *header_parser_,
                            beast::bind_front_handler(&Connection::onHeader, shared_from_this()));
  }

  // Behind a trusted proxy: the forwarded client for this request, holding one of its
  // connection slots while the request (or its WebSocket) lasts. False when it has none
  // left (answered 429).
  bool takeForwardedClientSlot() {
    client_ =
        proxy_->clientOf(peer_, request_.header("Forwarded"), request_.header("X-Forwarded-For"));
    request_slot_.reset();
    if (client_ == peer_) return true;  // the proxy's own request: its connection slot
    request_slot_ = limits_->openConnection(client_);
    if (request_slot_) return true;
    answerAndClose(connectionRefusal(
        429, "too_many_connections_from_client",
        client_ + " has " + std::to_string(options_.client_limits.max_connections_per_client) +
            " connections open, the most one client may"));
    return false;
  }

  void expire() {
    stream_.expires_after(
        std::chrono::milliseconds(static_cast<int64_t>(options_.idle_timeout_s * 1000)));
  }

  // Returns true when the connection is finished with (an error answered or dropped).
  bool readFailed(beast::error_code ec) {
    if (!ec) return false;
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == asio::error::connection_reset || ec == asio::error::operation_aborted ||
        ec == asio::error::eof)
      close();
    else if (ec == http::error::header_limit)
      answerAndClose(HttpReply::error(431, "header_too_large", "request header too large"));
    else if (ec == http::error::body_limit)
      answerAndClose(HttpReply::error(413, "body_too_large", "request body too large"));
    else
      answerAndClose(HttpReply::error(400, "bad_request", ec.message()));
    return true;
  }

  void onHeader(beast::error_code ec, size_t /*bytes*/) {
    if (readFailed(ec)) return;
    const auto& message = header_parser_->get();
    request_ = toHttpRequest(message);
    if (proxy_ != nullptr && !takeForwardedClientSlot()) return;
    if (request_.target.starts_with("/api/"))
      if (const double wait = limits_->admitRequest(client_); wait > 0) return refuseRate(wait);

    if (websocket::is_upgrade(message)) {
      HttpReply refusal;
      Router::StreamTarget target = router_.streamTarget(request_, &refusal);
      if (!target.accepted()) return answerAndClose(std::move(refusal));
      stream_.expires_never();
      auto slots = std::make_shared<SlotPair>(slot_, request_slot_);
      if (target.protocol == Router::StreamProtocol::kLive)
        return startLiveWebSocket(stream_.release_socket(), header_parser_->release(), *target.live,
                                  {}, std::move(slots));
      if (target.protocol == Router::StreamProtocol::kFoxglove)
        return startFoxgloveWebSocket(stream_.release_socket(), header_parser_->release(),
                                      std::move(target.relay), {}, std::move(slots));
      return startWebSocket(stream_.release_socket(), header_parser_->release(),
                            std::move(target.relay), {}, std::move(slots));
    }
    if (router_.isUpload(request_)) return startUpload();

    // A body limit set after the header is not compared with its Content-Length again.
    if (const auto length = header_parser_->content_length();
        length && *length > options_.max_body_bytes)
      return answerAndClose(HttpReply::error(413, "body_too_large", "request body too large"));
    body_parser_.emplace(std::move(*header_parser_));
    body_parser_->body_limit(options_.max_body_bytes);
    http::async_read(stream_, buffer_, *body_parser_,
                     beast::bind_front_handler(&Connection::onRead, shared_from_this()));
  }

  void onRead(beast::error_code ec, size_t /*bytes*/) {
    if (readFailed(ec)) return;
    const auto& message = body_parser_->get();
    HttpReply reply;
    try {
      reply = router_.handle(request_);
    } catch (const std::exception& e) {
      log::error("http", std::string("route ") + request_.target + " failed: " + e.what());
      reply = HttpReply::error(500, "internal", e.what());
    }
    send(std::move(reply), message.keep_alive(), message.method() == http::verb::head,
         message.version());
  }

  // An upload: the body streams into a file, read piece by piece so that the idle timeout
  // applies to each piece rather than to the whole (a 4 GiB upload takes a while).
  void startUpload() {
    if (std::optional<HttpReply> refusal = router_.checkUpload(request_, options_.max_upload_bytes))
      return answerAndClose(std::move(*refusal));
    upload_file_ = router_.uploadFile();
    upload_parser_.emplace(std::move(*header_parser_));
    upload_parser_->body_limit(options_.max_upload_bytes);
    beast::error_code ec;
    upload_parser_->get().body().open(upload_file_.c_str(), beast::file_mode::write, ec);
    if (ec)
      return answerAndClose(HttpReply::error(507, "insufficient_storage",
                                             "cannot store the upload: " + ec.message()));
    const auto expect = request_.header("Expect");
    if (expect &&
        beast::iequals(beast::string_view(expect->data(), expect->size()), "100-continue")) {
      auto go_on = std::make_shared<http::response<http::empty_body>>(http::status::continue_, 11);
      return http::async_write(stream_, *go_on,
                               [self = shared_from_this(), go_on](beast::error_code error, size_t) {
                                 if (error) return self->abandonUpload(), self->close();
                                 self->readUpload();
                               });
    }
    readUpload();
  }

  void readUpload() {
    if (upload_parser_->is_done()) return onUpload();  // an empty body: nothing to read
    expire();
    http::async_read_some(
        stream_, buffer_, *upload_parser_,
        [self = shared_from_this()](beast::error_code ec, size_t) {
          if (ec) {
            self->abandonUpload();
            log::warn("http", "upload from " + self->client_ + " ended: " + ec.message() + " (" +
                                  ec.category().name() + " " + std::to_string(ec.value()) + ")");
            if (ec == beast::errc::no_space_on_device)
              return self->answerAndClose(
                  HttpReply::error(507, "insufficient_storage",
                                   "the server's disk is full; the upload was dropped"));
            self->readFailed(ec == http::error::end_of_stream ? http::error::partial_message : ec);
            return;
          }
          if (!self->upload_parser_->is_done()) return self->readUpload();
          self->onUpload();
        });
  }

  void abandonUpload() {
    if (upload_parser_) upload_parser_->get().body().close();
    std::error_code ec;
    if (!upload_file_.empty()) std::filesystem::remove(upload_file_, ec);
    upload_file_.clear();
  }

  void onUpload() {
    auto& message = upload_parser_->get();
    message.body().close();
    HttpReply reply;
    try {
      reply = router_.finishUpload(request_, upload_file_);
    } catch (const std::exception& e) {
      log::error("http", std::string("upload failed: ") + e.what());
      reply = HttpReply::error(500, "internal", e.what());
    }
    upload_file_.clear();  // the session owns it now, or it is gone
    send(std::move(reply), message.keep_alive(), false, message.version());
  }

  void answerAndClose(HttpReply reply) { send(std::move(reply), false, false, 11); }

  void refuseRate(double wait_s) {
    char rate[32];
    std::snprintf(rate, sizeof rate, "%g", options_.client_limits.requests_per_second);
    HttpReply reply =
        HttpReply::error(429, "rate_limited",
                         std::string("more than ") + rate + " API requests per second from " +
                             client_ + "; retry later");
    reply.headers.emplace_back("Retry-After", std::to_string(static_cast<int>(std::ceil(wait_s))));
    answerAndClose(std::move(reply));
  }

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
  std::optional<http::request_parser<http::empty_body>> header_parser_;
  std::optional<http::request_parser<http::string_body>> body_parser_;
  std::optional<http::request_parser<http::file_body>> upload_parser_;
  std::filesystem::path upload_file_;
  HttpRequest request_;
  const Router& router_;
  const ServerOptions& options_;
  std::shared_ptr<ClientLimits> limits_;
  const TrustedProxies* proxy_;  // set when the peer is a trusted proxy
  const std::string peer_;       // the socket's remote address
  std::string client_;  // the peer, or the client a trusted proxy forwards: for limits, logs
  std::shared_ptr<void> slot_;
  std::shared_ptr<void> request_slot_;  // the forwarded client's, behind a trusted proxy
};

}  // namespace

struct HttpServer::Impl {
  Impl(ServerOptions o, const Router& r) : options(std::move(o)), router(r) {}

  void accept() {
    acceptor.async_accept(asio::make_strand(io), [this](beast::error_code ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (!ec) {
        beast::error_code peer_error;
        const std::string client = socket.remote_endpoint(peer_error).address().to_string();
        // Slots count the connection until the last object using its socket is gone.
        const bool full = connections->load() >= options.max_connections;
        connections->fetch_add(1);
        std::shared_ptr<void> server_slot(nullptr, [c = connections](void*) { c->fetch_sub(1); });
        // A trusted proxy's connections carry many clients: each request counts for its own.
        const bool proxy = proxies.contains(client);
        std::shared_ptr<void> client_slot = proxy ? nullptr : limits->openConnection(client);
        const bool client_full = !proxy && client_slot == nullptr;
        auto slot = std::make_shared<SlotPair>(std::move(server_slot), std::move(client_slot));
        auto connection = std::make_shared<Connection>(std::move(socket), router, options, limits,
                                                       proxy ? &proxies : nullptr, client, slot);
        if (full)
          connection->refuse(connectionRefusal(503, "too_many_connections",
                                               "the server is at its connection limit"));
        else if (client_full)
          connection->refuse(connectionRefusal(
              429, "too_many_connections_from_client",
              client + " has " + std::to_string(options.client_limits.max_connections_per_client) +
                  " connections open, the most one client may"));
        else
          connection->start();
      } else
        log::warn("http", "accept failed: " + ec.message());
      accept();
    });
  }

  ServerOptions options;
  const Router& router;
  std::shared_ptr<std::atomic<int>> connections = std::make_shared<std::atomic<int>>(0);
  std::shared_ptr<ClientLimits> limits = ClientLimits::create(options.client_limits);
  const TrustedProxies proxies{options.trusted_proxies};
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
