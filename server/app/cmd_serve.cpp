// `semap serve`: the mapping server (docs/architecture.md §9-§11): the viewer at `/`, the session
// API (uploads become sessions, each run by a `semap worker` process), the live map stream over
// WebSocket, snapshots, GET /healthz and /metrics. With --demo (the default) a synthetic
// room is rendered and mapped on first start, so a new user sees a map without a video.
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "app/command.h"
#include "app/serve_options.h"
#include "core/log.h"
#include "core/version.h"
#include "gpu/context.h"
#include "net/http_server.h"
#include "net/router.h"
#include "service/session_manager.h"

namespace semap::app {
namespace fs = std::filesystem;
namespace {

struct ServeArgs {
  ServeOptions options;
  bool print_options = false;
};

// The viewer build: $SEMAP_WEB_DIR, else an installed share/semap/web beside the binary,
// else web/dist in the source tree this binary was built from.
fs::path defaultWebDir() {
  if (const char* env = std::getenv("SEMAP_WEB_DIR"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "semap" / "web";
    if (fs::is_directory(installed, ec)) return installed;
  }
  return SEMAP_SOURCE_WEB_DIST;
}

void prepareDataDir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw std::runtime_error("cannot create data directory " + dir.string() + ": " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw std::runtime_error("data directory " + dir.string() + " is not writable");
}

// Probes the Vulkan device once at start-up, so /healthz can say what the server computes on.
nlohmann::json probeDevice(const std::string& selector) {
  try {
    gpu::Context context(gpu::ContextOptions{.device = selector});
    const gpu::DeviceInfo& d = context.info();
    log::info("serve", "Vulkan device: " + d.name + " (" + d.type + ", " + d.driver_info + ")");
    return {{"name", d.name}, {"type", d.type}, {"driver", d.driver_name}};
  } catch (const std::exception& e) {
    log::error("serve", std::string("no usable Vulkan device: ") + e.what());
    return {{"error", e.what()}};
  }
}

int runServe(ServeArgs args) {
  ServeOptions& options = args.options;
  if (args.print_options) {
    std::cout << options.toJson().dump(2) << std::endl;
    return kExitOk;
  }
  options.server.handle_signals = true;
  options.validate();
  service::ManagerOptions& m = options.sessions;
  const fs::path data_dir = fs::absolute(m.data_dir);
  prepareDataDir(data_dir);
  const fs::path web_dir = options.web_dir.empty() ? defaultWebDir() : fs::path(options.web_dir);
  if (!fs::is_regular_file(web_dir / "index.html"))
    log::warn("serve", "no viewer build at " + web_dir.string() +
                           " (run scripts/build.sh); '/' shows a placeholder");

  const nlohmann::json device = probeDevice(m.device);
  const bool device_ok = !device.contains("error");
  if (options.token.empty())
    if (const char* env = std::getenv("SEMAP_TOKEN"); env != nullptr) options.token = env;

  m.data_dir = data_dir;
  std::error_code ec;
  m.executable = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the semap executable: " + ec.message());
  service::SessionManager sessions(m, kVersion);
  net::Router router({.web_root = web_dir,
                      .sessions = &sessions,
                      .token = options.token,
                      .max_subscribers = options.max_subscribers,
                      .allowed_origins = options.allowed_origins},
                     [device, device_ok] {
                       return nlohmann::json{
                           {"status", device_ok ? "ok" : "degraded"},
                           {"version", kVersion},
                           {"vulkan_device", device_ok ? device["name"] : nlohmann::json(nullptr)},
                           {"vulkan", device}};
                     });
  net::HttpServer server(options.server, router);
  server.start();
  // The address line is read by scripts and tests (with --port 0 it names the real port).
  std::cout << "semap " << kVersion << " listening on http://" << options.server.host << ":"
            << server.port() << "/ (data " << data_dir.string() << ")" << std::endl;
  server.wait();
  log::info("serve", "stopped");
  return kExitOk;
}

}  // namespace

Command addServeCommand(CLI::App& root) {
  auto args = std::make_shared<ServeArgs>();
  ServeOptions* options = &args->options;
  CLI::App* app = root.add_subcommand("serve", "Run the mapping server and its browser viewer");
  addVersionFlag(*app);
  addOptionsFileFlags(*app, args->options, args->print_options);
  app->add_option("--host", options->server.host, "Address to listen on")->capture_default_str();
  app->add_option("--port", options->server.port, "TCP port (0 = any free port)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  app->add_option("--data", options->sessions.data_dir, "Data directory (catalog, uploads, maps)")
      ->capture_default_str();
  app->add_option("--web", options->web_dir,
                  "Directory of the built viewer (default: $SEMAP_WEB_DIR or web/dist)");
  app->add_option("--device", options->sessions.device,
                  "Vulkan device: an index or part of its name (default: $SEMAP_VK_DEVICE, "
                  "else the best GPU, else lavapipe)");
  app->add_option("--io-threads", options->server.io_threads, "Threads serving connections")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app->add_option("--token", options->token,
                  "Bearer token required on the API and the stream (default: $SEMAP_TOKEN; "
                  "none: open to anyone who can reach the port)");
  app->add_option("--max-upload", options->server.max_upload_bytes, "Largest upload, bytes")
      ->capture_default_str();
  app->add_option("--max-connections", options->server.max_connections,
                  "Open connections at most (WebSockets included); more get 503")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--max-client-connections",
                  options->server.client_limits.max_connections_per_client,
                  "Open connections per client address at most (0 = no limit); more get 429")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app->add_option("--max-request-rate", options->server.client_limits.requests_per_second,
                  "API requests per second per client address (0 = no limit); more get 429 "
                  "with Retry-After")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app->add_option("--request-burst", options->server.client_limits.request_burst,
                  "API requests a client may make at once above the rate")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e9));
  app->add_option("--trusted-proxy", options->server.trusted_proxies,
                  "A reverse proxy's address or network (CIDR), repeatable: its Forwarded / "
                  "X-Forwarded-For headers name the client for the per-client limits and logs");
  app->add_option("--idle-timeout", options->server.idle_timeout_s,
                  "Seconds a silent HTTP connection stays open")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 86400.0));
  app->add_option("--allow-origin", options->allowed_origins,
                  "Without --token, web pages of this origin may open the stream too "
                  "(repeatable; '*' for any); pages of this server always may")
      ->take_all();
  app->add_option("--disk-quota", options->sessions.disk_quota_bytes,
                  "Size of the data directory at most, bytes (0 = none); failed sessions are "
                  "removed oldest first to make room, then uploads get 507")
      ->capture_default_str();
  app->add_option("--max-subscribers", options->max_subscribers,
                  "WebSocket subscribers per session at most")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app->add_option("--max-running", options->sessions.max_running, "Sessions processed at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  app->add_option("--max-queued", options->sessions.max_queued,
                  "Sessions waiting at most; more uploads are refused with 503")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app->add_option("--max-live", options->sessions.max_live,
                  "Live camera sessions at once, besides --max-running (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  service::WorkerLimits& worker = options->sessions.worker;
  app->add_option_function<double>(
         "--worker-memory",
         [&worker](double gib) { worker.memory_bytes = static_cast<uint64_t>(gib * (1ull << 30)); },
         "Address-space limit of a worker, GiB (0 = none)")
      ->default_str(CLI::detail::to_string(worker.memory_bytes >> 30))
      ->check(CLI::NonNegativeNumber);
  app->add_option_function<double>(
         "--worker-hours", [&worker](double hours) { worker.max_seconds = hours * 3600; },
         "Wall-time limit of a worker, hours (0 = none)")
      ->default_str(CLI::detail::to_string(worker.max_seconds / 3600))
      ->check(CLI::NonNegativeNumber);
  app->add_flag("--demo,!--no-demo", options->sessions.demo,
                "Render and map a synthetic demo room on first start")
      ->capture_default_str();
  app->add_option("--demo-frames", options->sessions.demo_frames,
                  "Frames of the demo sequence (320 x 240)")
      ->capture_default_str()
      ->check(CLI::Range(10, 100000));
  return {"serve", app, [args] { return runServe(*args); }};
}

}  // namespace semap::app
