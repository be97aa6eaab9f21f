// `semap serve` under pressure from one client or a full disk, on loopback with the real
// binary: the per-client request rate (429 with Retry-After), connections per client, the
// stream's Origin check, the disk quota (failed sessions go first, then 507), and a data
// directory on a full file system (a small tmpfs).
#include <sys/mount.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>

#include "server_fixture.h"

namespace semap::test {
namespace {

// A WebSocket upgrade request as a browser on `origin` sends it, answered by plain HTTP.
Reply upgrade(const Server& server, const std::string& target, const std::string& origin,
              const std::string& subprotocol = "") {
  std::map<std::string, std::string> headers{{"Connection", "Upgrade"},
                                             {"Upgrade", "websocket"},
                                             {"Sec-WebSocket-Version", "13"},
                                             {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="}};
  if (!origin.empty()) headers["Origin"] = origin;
  if (!subprotocol.empty()) headers["Sec-WebSocket-Protocol"] = subprotocol;
  return server.request(http::verb::get, target, "", headers);
}

// An upload announced by its header alone (Expect: 100-continue): the server's first answer.
Reply announceUpload(const Server& server, const std::string& query, uint64_t bytes) {
  asio::io_context io;
  tcp::socket socket(io);
  socket.connect(
      tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(server.port())));
  const std::string header = "POST /api/v1/sessions" + query +
                             " HTTP/1.1\r\nHost: x\r\nContent-Type: video/mp4\r\n"
                             "Expect: 100-continue\r\nContent-Length: " +
                             std::to_string(bytes) + "\r\n\r\n";
  asio::write(socket, asio::buffer(header));
  beast::flat_buffer buffer;
  http::response<http::string_body> response;
  http::read(socket, buffer, response);
  return {static_cast<int>(response.result_int()), response.body(), {}};
}

uint64_t bytesUnder(const std::filesystem::path& dir) {
  uint64_t total = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file()) total += e.file_size();
  return total;
}

TEST_F(ServerTest, TooManyApiRequestsFromOneClientGet429WithRetryAfter) {
  TempDir data("server-rate");
  Server server(data.path() / "data", {"--max-request-rate", "2", "--request-burst", "5"});
  int ok = 0, limited = 0;
  Reply refusal;
  for (int i = 0; i < 12; ++i) {
    const Reply r = server.get("/api/v1/sessions");
    if (r.status == 200) ++ok;
    if (r.status == 429) ++limited, refusal = r;
  }
  // The burst of five, perhaps one more refilled meanwhile; the rest refused.
  EXPECT_GE(ok, 5);
  EXPECT_LE(ok, 7);
  EXPECT_EQ(ok + limited, 12);
  expectError(refusal, 429, "over the rate");
  EXPECT_EQ(refusal.json()["error"]["code"], "rate_limited");
  ASSERT_TRUE(refusal.headers.contains("Retry-After"));
  EXPECT_GE(std::stoi(refusal.headers["Retry-After"]), 1);
  EXPECT_EQ(server.get("/healthz").status, 200);  // probes are not API requests
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_EQ(server.get("/api/v1/sessions").status, 200);  // tokens came back
}

// Beast's header parser compares Content-Length with a 1 MiB default: uploads over it were
// once refused with 413 before the server's own limit applied.
TEST_F(ServerTest, UploadsOverOneMebibyteReachTheServersOwnChecks) {
  TempDir data("server-big-upload");
  Server server(data.path() / "data");
  std::mt19937 random(5);
  std::string noise(3u << 19, '\0');
  for (char& c : noise) c = static_cast<char>(random());
  const Reply r = upload(server, noise);
  expectError(r, 400, "1.5 MiB of noise");
  EXPECT_EQ(r.json()["error"]["code"], "not_a_video");
  // Other routes keep their 1 MiB limit.
  expectError(server.request(http::verb::post, "/api/v1/sessions/x/resume", noise), 413,
              "a large body on a small route");
}

TEST_F(ServerTest, OneClientCannotHoldEveryConnection) {
  TempDir data("server-per-client");
  Server server(data.path() / "data", {"--max-client-connections", "3"});
  {
    asio::io_context io;
    std::vector<tcp::socket> idle;
    for (int i = 0; i < 3; ++i) {
      idle.emplace_back(io);
      idle.back().connect(
          tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(server.port())));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const Reply refused = server.get("/api/v1/sessions");
    expectError(refused, 429, "a fourth connection");
    EXPECT_EQ(refused.json()["error"]["code"], "too_many_connections_from_client");
    EXPECT_TRUE(refused.headers.contains("Retry-After"));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(server.get("/api/v1/sessions").status, 200);  // closed: room again
}

TEST_F(ServerTest, WithoutATokenOnlyThisServersPagesOpenTheStream) {
  TempDir data("server-origin");
  Server server(data.path() / "data", {"--allow-origin", "https://viewer.example"});
  const std::string id = upload(server, video_, roomQuery() + "&max_frames=5").json()["id"];
  ASSERT_FALSE(id.empty());
  const std::string stream = "/api/v1/sessions/" + id + "/stream";
  const Reply foreign = upgrade(server, stream, "http://evil.example");
  expectError(foreign, 403, "a page of another site");
  EXPECT_EQ(foreign.json()["error"]["code"], "forbidden_origin");
  // The Host the test client sends is 127.0.0.1 (no port): a page of this server.
  EXPECT_EQ(upgrade(server, stream, "http://127.0.0.1").status, 101);
  EXPECT_EQ(upgrade(server, stream, "https://viewer.example").status, 101);  // allowed
  EXPECT_EQ(upgrade(server, stream, "").status, 101);  // not a browser: no Origin
  const std::string port = std::to_string(server.port());
  EXPECT_NO_THROW(Subscriber(server.port(), stream, "http://127.0.0.1:" + port));
  // Foxglove's endpoint follows the same rules, and needs its subprotocol.
  const std::string foxglove = "/api/v1/sessions/" + id + "/foxglove";
  const std::string v1 = "foxglove.websocket.v1";
  expectError(upgrade(server, foxglove, "http://evil.example", v1), 403, "Foxglove, another site");
  EXPECT_EQ(upgrade(server, foxglove, "https://viewer.example", v1).status, 101);
  EXPECT_EQ(upgrade(server, foxglove, "", "other, " + v1).status, 101);
  expectError(upgrade(server, foxglove, "", "other"), 400, "Foxglove without its subprotocol");

  // With a token, the token is what counts.
  TempDir guarded("server-origin-token");
  Server with_token(guarded.path() / "data", {"--token", "s3cret"});
  const std::string other =
      upload(with_token, video_, roomQuery() + "&max_frames=5&token=s3cret").json()["id"];
  EXPECT_EQ(upgrade(with_token, "/api/v1/sessions/" + other + "/stream?token=s3cret",
                    "http://evil.example")
                .status,
            101);
  const std::string other_foxglove = "/api/v1/sessions/" + other + "/foxglove";
  expectError(upgrade(with_token, other_foxglove, "", "foxglove.websocket.v1"), 401,
              "Foxglove without the token");
  EXPECT_EQ(upgrade(with_token, other_foxglove + "?token=s3cret", "http://evil.example",
                    "foxglove.websocket.v1")
                .status,
            101);
}

TEST_F(ServerTest, TheDiskQuotaRemovesFailedSessionsOldestFirstThenRefuses) {
  TempDir data("server-quota");
  std::string first, second;
  {
    Server server(data.path() / "data");
    for (std::string* id : {&first, &second}) {
      *id = upload(server, video_, roomQuery()).json()["id"];
      ASSERT_FALSE(id->empty());
      server.waitFor(
          *id, [](const nlohmann::json& s) { return s.value("state", "") == "running"; },
          60 * kSlowdown);
      pid_t pid = -1;
      for (int i = 0; i < 100 && pid <= 0;
           ++i, std::this_thread::sleep_for(std::chrono::milliseconds(50)))
        pid = workerOf(*id);
      ASSERT_GT(pid, 0);
      ::kill(pid, SIGKILL);
      ASSERT_EQ(server.waitFor(*id, finished, 60 * kSlowdown)["state"], "failed");
    }
  }
  // Room for less than one more video: the oldest failed session has to go.
  const uint64_t used = bytesUnder(data.path() / "data");
  const std::string quota = std::to_string(used + video_.size() / 2);
  Server server(data.path() / "data", {"--disk-quota", quota});
  const Reply third = upload(server, video_, roomQuery() + "&max_frames=5");
  ASSERT_EQ(third.status, 201) << third.body;
  EXPECT_EQ(server.get("/api/v1/sessions/" + first).status, 404);
  EXPECT_EQ(server.get("/api/v1/sessions/" + second).status, 200);
  EXPECT_FALSE(std::filesystem::exists(data.path() / "data" / "sessions" / first));

  // More than the whole quota: refused before the body, and nothing removed in vain.
  expectError(announceUpload(server, roomQuery(), used * 2), 507, "an upload over the quota");
  EXPECT_EQ(server.get("/api/v1/sessions/" + second).status, 200);
  EXPECT_TRUE(std::filesystem::is_empty(data.path() / "data" / "uploads"));
}

// Runs this test again as root of a new user namespace with mounts of its own, where it may
// mount a tmpfs without privileges: exits true when that ran and passed.
bool passesInAUserNamespace(const std::string& test) {
  // unshare(1) from util-linux; kernels may forbid unprivileged user namespaces.
  if (std::system("unshare --user --map-root-user --mount true 2>/dev/null") != 0) return false;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const int rc = std::system(
      ("unshare --user --map-root-user --mount " + self + " --gtest_filter=ServerTest." + test)
          .c_str());
  EXPECT_EQ(rc, 0) << test << " failed in a user namespace";
  return true;
}

// A data directory on a file system that fills up: the upload that does not fit is refused
// with 507 and leaves nothing behind; a session whose outputs do not fit fails with the
// reason and leaves no partial snapshot.
TEST_F(ServerTest, AFullDiskFailsUploadsAndSessionsCleanly) {
  if (::geteuid() != 0) {
    if (!passesInAUserNamespace("AFullDiskFailsUploadsAndSessionsCleanly"))
      GTEST_SKIP() << "mounting a small tmpfs needs root or unprivileged user namespaces";
    return;
  }
  TempDir data("server-full");
  const std::filesystem::path mount_point = data.path() / "small";
  std::filesystem::create_directories(mount_point);
  // The video and the catalog fit; the map's files (several MB) do not.
  const std::string size = "size=" + std::to_string(video_.size() + (1u << 20));
  ASSERT_EQ(::mount("tmpfs", mount_point.c_str(), "tmpfs", 0, size.c_str()), 0)
      << std::strerror(errno);
  struct Unmount {
    std::filesystem::path dir;
    ~Unmount() { ::umount2(dir.c_str(), MNT_DETACH); }
  } unmount{mount_point};
  {
    Server server(mount_point / "data");
    // Half a MiB more than the file system holds: the refusal comes while the client is still
    // sending, and the server's lingering close reads the rest (up to 1 MiB).
    expectError(upload(server, std::string(video_.size() + (3u << 19), 'x')), 507,
                "an upload the disk cannot hold");
    EXPECT_TRUE(std::filesystem::is_empty(mount_point / "data" / "uploads"));
    EXPECT_EQ(server.get("/healthz").status, 200);

    const Reply created = upload(server, video_, roomQuery());
    ASSERT_EQ(created.status, 201) << created.body;
    const std::string id = created.json()["id"];
    const nlohmann::json end = server.waitFor(id, finished, 300 * kSlowdown);
    ASSERT_EQ(end["state"], "failed") << end.dump();
    EXPECT_NE(end["error"].get<std::string>().find("space"), std::string::npos) << end["error"];
    const std::filesystem::path dir = mount_point / "data" / "sessions" / id;
    EXPECT_FALSE(std::filesystem::exists(dir / "map.partial"));
    EXPECT_FALSE(std::filesystem::exists(dir / "map"));
    EXPECT_EQ(server.get("/healthz").status, 200);
  }
}

}  // namespace
}  // namespace semap::test
