// `semap bench serve`: the server under subscribers (docs/architecture.md §9, issue budgets). A
// real server on loopback maps the same synthetic video three times: with no subscriber, with N
// WebSocket subscribers reading the stream, and with none again; it reports the session's
// processing time with subscribers against the mean of the two reference runs, the server's
// peak memory, and what each subscriber received (every one must hold the whole map).
//
// The subscribers run in a process of their own (this command again, with --subscribe-to),
// so that the memory measured is the server's alone, and they do what a viewer's network
// side does: parse every message and keep the latest chunk per keyframe. One of them decodes
// every chunk's Draco bytes; the others compare digests with it.
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "app/command.h"
#include "app/loopback_server.h"
#include "core/version.h"
#include "map/draco_chunk.h"
#include "net/http_server.h"
#include "net/router.h"
#include "net/websocket_session.h"
#include "semap.pb.h"
#include "service/api_paths.h"
#include "service/session_manager.h"
#include "synth/sequence_writer.h"

namespace semap::app {
namespace {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

struct ServeBenchOptions {
  int subscribers = 50;
  int frames = 200;
  double soak_minutes = 0;  // > 0: sessions one after another for this long (see benchSoak)
  std::string data_dir;     // empty: a temporary one
  // Internal: be the subscriber process of session `subscribe_to` on `port`.
  std::string subscribe_to;
  int port = 0;
};

// A line of /proc/self/status in MiB: "VmHWM" (peak resident memory) or "VmRSS" (now).
double memoryMib(const std::string& field) {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.starts_with(field + ":")) return std::stod(line.substr(field.size() + 1)) / 1024.0;
  return 0;
}

std::string upload(uint16_t port, const std::string& video, const std::string& calibration) {
  asio::io_context io;
  beast::tcp_stream stream(io);
  stream.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  std::string query = std::string(service::kSessionsPath) + "?calibration=";
  for (unsigned char c : calibration) {
    char hex[4];
    std::snprintf(hex, sizeof hex, "%%%02X", c);
    query += hex;
  }
  http::request<http::string_body> request(http::verb::post, query, 11);
  request.set(http::field::host, "127.0.0.1");
  request.set(http::field::content_type, "video/mp4");
  request.body() = video;
  request.prepare_payload();
  http::write(stream, request);
  beast::flat_buffer buffer;
  http::response<http::string_body> response;
  http::read(stream, buffer, response);
  if (response.result_int() != 201) throw std::runtime_error("upload refused: " + response.body());
  return nlohmann::json::parse(response.body())["id"];
}

struct Received {
  uint64_t messages = 0, bytes = 0, points = 0;
  size_t digest = 0;      // of the latest chunk per keyframe, in keyframe order
  bool finished = false;  // saw the session end
  bool decoded = true;    // every chunk decoded to its point count (the decoding subscriber)
};

// A subscriber that reads as fast as it can; `decode`: also decodes every chunk.
Received subscribe(uint16_t port, const std::string& id, bool decode) {
  Received r;
  asio::io_context io;
  websocket::stream<beast::tcp_stream> ws(io);
  beast::get_lowest_layer(ws).connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  ws.handshake("127.0.0.1", service::sessionFilePath(id, "stream"));
  ws.read_message_max(64u << 20);
  std::map<uint32_t, proto::KeyframeChunk> chunks;
  while (!r.finished) {
    beast::flat_buffer buffer;
    beast::error_code ec;
    ws.read(buffer, ec);
    if (ec) break;
    ++r.messages;
    r.bytes += buffer.size();
    proto::ServerMessage m;
    if (!m.ParseFromString(beast::buffers_to_string(buffer.data()))) break;
    if (m.has_chunk()) {
      if (decode && map::decodeChunk(m.chunk().draco()).size() != m.chunk().point_count())
        r.decoded = false;
      chunks[m.chunk().keyframe_id()] = m.chunk();
    }
    if (m.has_reset()) chunks.clear();
    if (m.has_status() && (m.status().state() == proto::SessionStatus::DONE ||
                           m.status().state() == proto::SessionStatus::FAILED))
      r.finished = true;
  }
  for (const auto& [k, chunk] : chunks) {
    r.points += chunk.point_count();
    r.digest = r.digest * 31 + std::hash<std::string>{}(chunk.draco());
  }
  return r;
}

// The subscriber process: `count` subscribers of session `id`, the first decoding; prints
// one JSON array of what each received.
int subscriberProcess(uint16_t port, const std::string& id, int count) {
  std::vector<Received> received(static_cast<size_t>(count));
  std::vector<std::thread> threads;
  for (int i = 0; i < count; ++i)
    threads.emplace_back(
        [&, i] { received[static_cast<size_t>(i)] = subscribe(port, id, i == 0); });
  for (std::thread& t : threads) t.join();
  nlohmann::json out = nlohmann::json::array();
  for (const Received& r : received)
    out.push_back({{"messages", r.messages},
                   {"bytes", r.bytes},
                   {"points", r.points},
                   {"digest", r.digest},
                   {"finished", r.finished},
                   {"decoded", r.decoded}});
  std::cout << out.dump() << std::endl;
  return kExitOk;
}

// Starts the subscriber process for session `id`; collect() waits for it and reads its report.
class SubscriberProcess {
 public:
  SubscriberProcess(uint16_t port, const std::string& id, int count) {
    const std::string command = fs::read_symlink("/proc/self/exe").string() +
                                " bench serve --subscribe-to " + id + " --port " +
                                std::to_string(port) + " --subscribers " + std::to_string(count);
    pipe_ = ::popen(command.c_str(), "r");
    if (!pipe_) throw std::runtime_error("cannot start the subscriber process");
  }
  ~SubscriberProcess() {
    if (pipe_) ::pclose(pipe_);
  }
  SubscriberProcess(const SubscriberProcess&) = delete;
  SubscriberProcess& operator=(const SubscriberProcess&) = delete;

  std::vector<Received> collect() {
    std::string text;
    char buffer[4096];
    while (const size_t n = std::fread(buffer, 1, sizeof buffer, pipe_)) text.append(buffer, n);
    const int status = ::pclose(pipe_);
    pipe_ = nullptr;
    if (status != 0) throw std::runtime_error("the subscriber process failed");
    std::vector<Received> received;
    for (const nlohmann::json& j : nlohmann::json::parse(text))
      received.push_back(
          {j["messages"], j["bytes"], j["points"], j["digest"], j["finished"], j["decoded"]});
    return received;
  }

 private:
  FILE* pipe_ = nullptr;
};

// Subscribers that hold the session's whole map: finished, with its point count, and the
// same chunks as the decoding subscriber, whose every chunk decoded.
uint64_t wholeMaps(const std::vector<Received>& received, uint64_t points) {
  if (received.empty() || !received[0].decoded) return 0;
  uint64_t n = 0;
  for (const Received& r : received)
    n += r.finished && r.points == points && r.digest == received[0].digest;
  return n;
}

double runSession(service::SessionManager& sessions, uint16_t port, const std::string& video,
                  const std::string& calibration, int subscribers, std::vector<Received>* received,
                  uint64_t* points) {
  const Clock::time_point start = Clock::now();
  const std::string id = upload(port, video, calibration);
  std::optional<SubscriberProcess> process;
  if (subscribers > 0) process.emplace(port, id, subscribers);
  nlohmann::json status;
  while (true) {
    status = sessions.status(id).value_or(nlohmann::json::object());
    const std::string state = status.value("state", "");
    if (state == "done" || state == "failed") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  received->clear();
  if (process) *received = process->collect();
  if (status["state"] != "done") throw std::runtime_error("session failed: " + status.dump());
  *points = status.value("points", uint64_t{0});
  return seconds;
}

// The soak: one session without subscribers (the reference speed), then sessions with
// `subscribers` each, one after another, for `soak_minutes`, then the reference again. The
// server's resident memory after each session (this process; subscribers and workers are
// processes of their own) shows whether it grows; the stream counters show what
// the send queues coalesced and whom they dropped.
int benchSoak(const ServeBenchOptions& o, service::SessionManager& sessions, uint16_t port,
              const std::string& video, const std::string& calibration) {
  std::vector<Received> none, loaded;
  uint64_t points = 0;
  const Clock::time_point start = Clock::now();
  const auto minutes = [&] {
    return std::chrono::duration<double>(Clock::now() - start).count() / 60;
  };
  const double reference_a = runSession(sessions, port, video, calibration, 0, &none, &points);
  const double rss_first = memoryMib("VmRSS");
  nlohmann::json samples = nlohmann::json::array();
  std::vector<double> loaded_s;
  uint64_t complete = 0, expected = 0;
  while (minutes() < o.soak_minutes) {
    loaded_s.push_back(
        runSession(sessions, port, video, calibration, o.subscribers, &loaded, &points));
    complete += wholeMaps(loaded, points);
    expected += loaded.size();
    samples.push_back({{"minute", minutes()}, {"rss_mib", memoryMib("VmRSS")}});
  }
  const double reference_b = runSession(sessions, port, video, calibration, 0, &none, &points);
  const double rss_last = memoryMib("VmRSS");
  double loaded_mean = 0;
  for (double t : loaded_s) loaded_mean += t / static_cast<double>(loaded_s.size());
  const double reference = (reference_a + reference_b) / 2;
  const net::StreamCounters& c = net::streamCounters();
  std::cout << nlohmann::json{{"benchmark", "serve soak"},
                              {"frames", o.frames},
                              {"subscribers", o.subscribers},
                              {"minutes", minutes()},
                              {"sessions_with_subscribers", loaded_s.size()},
                              {"reference_s", {reference_a, reference_b}},
                              {"with_subscribers_mean_s", loaded_mean},
                              {"slowdown", reference > 0 ? loaded_mean / reference : 0.0},
                              {"budget_slowdown", 1.2},
                              {"rss_after_first_session_mib", rss_first},
                              {"rss_at_end_mib", rss_last},
                              {"rss_growth", rss_first > 0 ? rss_last / rss_first : 0.0},
                              {"budget_rss_growth", 1.1},
                              {"rss_over_time", samples},
                              {"streams_in_memory_at_end", sessions.relaysInMemory()},
                              {"subscribers_with_the_whole_map", complete},
                              {"subscriptions", expected},
                              {"messages_sent", c.messages.load()},
                              {"messages_coalesced", c.coalesced.load()},
                              {"subscribers_dropped_for_slowness", c.dropped_slow.load()}}
                   .dump(2)
            << std::endl;
  return complete == expected ? kExitOk : kExitFailure;
}

int benchServe(const ServeBenchOptions& o) {
  if (!o.subscribe_to.empty())
    return subscriberProcess(static_cast<uint16_t>(o.port), o.subscribe_to, o.subscribers);
  const fs::path data = o.data_dir.empty() ? fs::temp_directory_path() /
                                                 ("semap-bench-serve-" + std::to_string(::getpid()))
                                           : fs::path(o.data_dir);
  fs::remove_all(data);
  synth::SequenceOptions sequence;
  sequence.frames = o.frames;
  sequence.camera = PinholeCamera::fromFieldOfView(320, 240, 62.7);
  synth::writeSequence(sequence, data / "input");
  std::ifstream video_in(data / "input" / "video.mp4", std::ios::binary),
      calib_in(data / "input" / "calib.json");
  const std::string video((std::istreambuf_iterator<char>(video_in)), {});
  const std::string calibration((std::istreambuf_iterator<char>(calib_in)), {});

  auto server = std::make_unique<LoopbackServer>(data / "server");
  service::SessionManager& sessions = server->sessions();
  const uint16_t port = server->port();
  if (o.soak_minutes > 0) {
    const int rc = benchSoak(o, sessions, port, video, calibration);
    server.reset();
    if (o.data_dir.empty()) fs::remove_all(data);
    return rc;
  }

  std::vector<Received> none, loaded;
  uint64_t points_a = 0, points_b = 0, points_c = 0;
  const double reference_a = runSession(sessions, port, video, calibration, 0, &none, &points_a);
  const double with =
      runSession(sessions, port, video, calibration, o.subscribers, &loaded, &points_b);
  const double reference_b = runSession(sessions, port, video, calibration, 0, &none, &points_c);
  const double reference = (reference_a + reference_b) / 2;
  const uint64_t complete = wholeMaps(loaded, points_b);
  uint64_t bytes = 0, messages = 0;
  for (const Received& r : loaded) {
    bytes += r.bytes;
    messages += r.messages;
  }
  server.reset();
  std::cout << nlohmann::json{
                   {"benchmark", "serve"},
                   {"frames", o.frames},
                   {"subscribers", o.subscribers},
                   {"reference_s", {reference_a, reference_b}},
                   {"with_subscribers_s", with},
                   {"slowdown", reference > 0 ? with / reference : 0.0},
                   {"budget_slowdown", 1.2},
                   {"map_points", points_b},
                   {"subscribers_with_the_whole_map", complete},
                   {"messages_per_subscriber", loaded.empty() ? 0 : messages / loaded.size()},
                   {"mib_per_subscriber",
                    loaded.empty() ? 0.0 : static_cast<double>(bytes) / loaded.size() / (1 << 20)},
                   {"server_peak_rss_mib", memoryMib("VmHWM")},
               }
                   .dump(2)
            << std::endl;
  if (o.data_dir.empty()) fs::remove_all(data);
  return complete == loaded.size() ? kExitOk : kExitFailure;
}

}  // namespace

Command addServeBench(CLI::App& bench) {
  auto o = std::make_shared<ServeBenchOptions>();
  CLI::App* app = bench.add_subcommand(
      "serve", "A running session with N WebSocket subscribers against none (loopback)");
  addVersionFlag(*app);
  app->add_option("--subscribers", o->subscribers, "WebSocket subscribers")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app->add_option("--frames", o->frames, "Frames of the synthetic video (320x240)")
      ->capture_default_str()
      ->check(CLI::Range(30, 100000));
  app->add_option("--soak-minutes", o->soak_minutes,
                  "Run sessions with subscribers one after another for this long and report "
                  "memory over time (0: the single comparison)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 24 * 60.0));
  app->add_option("--data", o->data_dir, "Data directory to use (default: a temporary one)");
  // The subscriber process (see SubscriberProcess): not for users.
  app->add_option("--subscribe-to", o->subscribe_to)->group("");
  app->add_option("--port", o->port)->group("")->check(CLI::Range(1, 65535));
  return {"bench serve", app, [o] { return benchServe(*o); }};
}

}  // namespace semap::app
