// `semap serve`: the mapping server. For now: the viewer's files at `/` and GET /healthz
// with the version and the Vulkan device; the session API and the live stream come with the
// server work (DESIGN.md §9-§11).
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/command.h"
#include "core/log.h"
#include "core/version.h"
#include "gpu/context.h"
#include "net/http_server.h"
#include "net/router.h"

namespace semap::app {
namespace fs = std::filesystem;
namespace {

struct ServeOptions {
  net::ServerOptions server;
  std::string data_dir = "data";
  std::string web_dir;  // empty: see defaultWebDir()
  std::string device;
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

int runServe(ServeOptions options) {
  options.server.handle_signals = true;
  options.server.validate();
  const fs::path data_dir = fs::absolute(options.data_dir);
  prepareDataDir(data_dir);
  const fs::path web_dir = options.web_dir.empty() ? defaultWebDir() : fs::path(options.web_dir);
  if (!fs::is_regular_file(web_dir / "index.html"))
    log::warn("serve", "no viewer build at " + web_dir.string() +
                           " (run scripts/build.sh); '/' shows a placeholder");

  const nlohmann::json device = probeDevice(options.device);
  const bool device_ok = !device.contains("error");
  net::Router router({.web_root = web_dir}, [device, device_ok] {
    return nlohmann::json{{"status", device_ok ? "ok" : "degraded"},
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
  auto options = std::make_shared<ServeOptions>();
  CLI::App* app = root.add_subcommand("serve", "Run the mapping server and its browser viewer");
  addVersionFlag(*app);
  app->add_option("--host", options->server.host, "Address to listen on")->capture_default_str();
  app->add_option("--port", options->server.port, "TCP port (0 = any free port)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  app->add_option("--data", options->data_dir, "Data directory (catalog, uploads, maps)")
      ->capture_default_str();
  app->add_option("--web", options->web_dir,
                  "Directory of the built viewer (default: $SEMAP_WEB_DIR or web/dist)");
  app->add_option("--device", options->device,
                  "Vulkan device: an index or part of its name (default: $SEMAP_VK_DEVICE, "
                  "else the best GPU, else lavapipe)");
  app->add_option("--io-threads", options->server.io_threads, "Threads serving connections")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  return {"serve", app, [options] { return runServe(*options); }};
}

}  // namespace semap::app
