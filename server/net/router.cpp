#include "net/router.h"

#include <system_error>

#include "net/url.h"

namespace semap::net {
namespace {

// Shown at "/" when the viewer has not been built (web/dist missing).
constexpr std::string_view kNoViewerPage = R"(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>semap</title></head>
<body><h1>semap</h1>
<p>The server is running, but the viewer's files were not found. Build them with
<code>scripts/build.sh</code> (or <code>npm run build</code> in <code>web/</code>) or pass
<code>--web DIR</code>.</p>
<p>Health: <a href="/healthz">/healthz</a></p></body></html>
)";

// Headers for every page of the viewer: no sniffing, no framing by other sites, and scripts
// only from this server (the viewer loads nothing from a CDN).
void addSecurityHeaders(HttpReply& reply) {
  reply.headers.emplace_back("X-Content-Type-Options", "nosniff");
  reply.headers.emplace_back("X-Frame-Options", "DENY");
  reply.headers.emplace_back("Referrer-Policy", "no-referrer");
  reply.headers.emplace_back("Content-Security-Policy",
                             "default-src 'self'; img-src 'self' data: blob:; "
                             "worker-src 'self' blob:; script-src 'self' 'wasm-unsafe-eval'; "
                             "connect-src 'self' ws: wss:; style-src 'self' 'unsafe-inline'");
}

bool isWithin(const std::filesystem::path& root, const std::filesystem::path& candidate) {
  auto r = root.begin();
  auto c = candidate.begin();
  for (; r != root.end(); ++r, ++c)
    if (c == candidate.end() || *r != *c) return false;
  return true;
}

}  // namespace

std::string_view mimeType(const std::filesystem::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  if (ext == ".proto") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

Router::Router(RouterOptions options, HealthFn health)
    : options_(std::move(options)), health_(std::move(health)) {
  std::error_code ec;
  if (!options_.web_root.empty() && std::filesystem::is_directory(options_.web_root, ec))
    canonical_root_ = std::filesystem::canonical(options_.web_root, ec);
  if (ec) canonical_root_.clear();
}

HttpReply Router::handle(const HttpRequest& request) const {
  const SplitTarget target = splitTarget(request.target);
  const bool get_or_head = request.method == "GET" || request.method == "HEAD";

  if (target.path == "/healthz") {
    if (!get_or_head) {
      HttpReply reply = HttpReply::error(405, "method_not_allowed", "use GET for /healthz");
      reply.headers.emplace_back("Allow", "GET, HEAD");
      return reply;
    }
    const nlohmann::json health = health_();
    return HttpReply::json(health.value("status", "") == "ok" ? 200 : 503, health);
  }
  if (target.path == "/metrics") {
    if (!get_or_head) return HttpReply::error(405, "method_not_allowed", "use GET for /metrics");
    return metrics();
  }
  if (target.path.starts_with("/api/")) return handleApi(request, target.path, target.query);
  if (!get_or_head) {
    HttpReply reply = HttpReply::error(405, "method_not_allowed", "static files are read-only");
    reply.headers.emplace_back("Allow", "GET, HEAD");
    return reply;
  }
  return serveStatic(request, target.path);
}

HttpReply Router::serveStatic(const HttpRequest& /*request*/, std::string_view path) const {
  const std::optional<std::string> relative = safeRelativePath(path);
  if (!relative) return HttpReply::error(400, "bad_path", "the request path is not allowed");

  HttpReply reply;
  addSecurityHeaders(reply);
  if (canonical_root_.empty()) {
    if (*relative != "index.html") return HttpReply::error(404, "not_found", "no viewer build");
    reply.content_type = "text/html; charset=utf-8";
    reply.body = kNoViewerPage;
    return reply;
  }
  std::error_code ec;
  const std::filesystem::path file =
      std::filesystem::weakly_canonical(canonical_root_ / *relative, ec);
  // Symbolic links inside the build must not lead out of it.
  if (ec || !isWithin(canonical_root_, file) || !std::filesystem::is_regular_file(file, ec))
    return HttpReply::error(404, "not_found", "no such file: " + std::string(path));
  reply.content_type = mimeType(file);
  reply.file = file;
  // Vite puts content hashes in asset names, so they may be cached for long; the page not.
  if (relative->starts_with("assets/"))
    reply.headers.emplace_back("Cache-Control", "public, max-age=31536000, immutable");
  else
    reply.headers.emplace_back("Cache-Control", "no-cache");
  return reply;
}

}  // namespace semap::net
