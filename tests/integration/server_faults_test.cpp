// Faults during a session, with the real server and worker: a worker killed (SIGKILL, as the
// out-of-memory killer does) while decoding, after the CRF and with its snapshot written but
// not yet renamed fails its session with the reason and leaves no snapshot, whole or half; the
// session resumed after a server restart gives the same map, byte for byte, as a run that was
// never interrupted. The kills come from the worker's fault points (SEMAP_WORKER_FAULT). An
// upload cut off by its client, or by the server's own death, leaves nothing behind.
#include <thread>

#include "server_fixture.h"

namespace semap::test {
namespace {

// Long enough for keyframes, the CRF and a snapshot; short for the sanitizer build.
const std::string kFrames = "&max_frames=40";

// Sends an upload's header and the first half of its body, and returns the open socket.
std::unique_ptr<tcp::socket> startUpload(asio::io_context& io, const Server& server,
                                         const std::string& video, const std::string& query) {
  auto socket = std::make_unique<tcp::socket>(io);
  socket->connect(
      tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(server.port())));
  const std::string header = "POST /api/v1/sessions" + query +
                             " HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: video/mp4\r\n"
                             "Content-Length: " +
                             std::to_string(video.size()) + "\r\n\r\n";
  asio::write(*socket, asio::buffer(header));
  asio::write(*socket, asio::buffer(video.data(), video.size() / 2));
  return socket;
}

// Polls until the data directory's uploads/ folder holds a partial body (or time is up).
bool uploadArriving(const std::filesystem::path& data) {
  for (int i = 0; i < 100 * kSlowdown; ++i) {
    std::error_code ec;
    if (!std::filesystem::is_empty(data / "uploads", ec) && !ec) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

TEST_F(ServerTest, AnUploadCutOffByItsClientOrByTheServersDeathLeavesNothing) {
  TempDir data("server-cut-upload");
  const std::filesystem::path dir = data.path() / "data";
  {
    Server server(dir);
    asio::io_context io;
    std::unique_ptr<tcp::socket> socket = startUpload(io, server, video_, roomQuery());
    ASSERT_TRUE(uploadArriving(dir));
    socket.reset();  // the client goes away mid-body
    for (int i = 0; i < 100 * kSlowdown && !std::filesystem::is_empty(dir / "uploads"); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_TRUE(std::filesystem::is_empty(dir / "uploads"));
    EXPECT_TRUE(server.get("/api/v1/sessions").json()["sessions"].empty());
    EXPECT_EQ(server.get("/healthz").status, 200);

    socket = startUpload(io, server, video_, roomQuery());
    ASSERT_TRUE(uploadArriving(dir));
    server.kill();  // the server dies mid-body
  }
  EXPECT_FALSE(std::filesystem::is_empty(dir / "uploads"));  // what it left
  Server restarted(dir);
  EXPECT_TRUE(std::filesystem::is_empty(dir / "uploads"));
  EXPECT_TRUE(restarted.get("/api/v1/sessions").json()["sessions"].empty());
  const Reply created = upload(restarted, video_, roomQuery() + kFrames);
  EXPECT_EQ(created.status, 201) << created.body;
}

TEST_F(ServerTest, AWorkerKilledAnywhereLeavesNoSnapshotAndResumesToTheSameMap) {
  TempDir data("server-faults");
  std::string reference;
  {
    Server server(data.path() / "reference");
    const std::string id = upload(server, video_, roomQuery() + kFrames).json()["id"];
    ASSERT_EQ(server.waitFor(id, finished, 300 * kSlowdown)["state"], "done");
    reference = server.get("/api/v1/sessions/" + id + "/map.ply").body;
    ASSERT_GT(reference.size(), 1000u);
  }
  // Each point costs two runs; the sanitizer build (ten times slower) takes the last one only.
  const std::vector<std::string> points =
      kSanitized ? std::vector<std::string>{"snapshot"}
                 : std::vector<std::string>{"decoding", "crf", "snapshot"};
  for (const std::string& point : points) {
    SCOPED_TRACE(point);
    const std::filesystem::path dir = data.path() / point;
    std::string id;
    {
      Server server(dir, {}, {{"SEMAP_WORKER_FAULT", point}});
      id = upload(server, video_, roomQuery() + kFrames).json()["id"];
      ASSERT_FALSE(id.empty());
      const nlohmann::json failed = server.waitFor(id, finished, 300 * kSlowdown);
      ASSERT_EQ(failed["state"], "failed") << failed.dump();
      EXPECT_NE(failed["error"].get<std::string>().find("signal 9"), std::string::npos)
          << failed["error"];
      const std::filesystem::path session = dir / "sessions" / id;
      EXPECT_FALSE(std::filesystem::exists(session / "map.partial"));
      EXPECT_FALSE(std::filesystem::exists(session / "map"));
      EXPECT_EQ(server.get("/api/v1/sessions/" + id + "/map.ply").status, 404);
      EXPECT_EQ(server.get("/healthz").status, 200);
    }
    // A new server (without the fault) resumes the session from its upload.
    Server server(dir);
    EXPECT_EQ(server.get("/api/v1/sessions/" + id).json()["state"], "failed");
    const Reply resumed = server.request(http::verb::post, "/api/v1/sessions/" + id + "/resume");
    ASSERT_EQ(resumed.status, 202) << resumed.body;
    ASSERT_EQ(server.waitFor(id, finished, 300 * kSlowdown)["state"], "done");
    const Reply ply = server.get("/api/v1/sessions/" + id + "/map.ply");
    ASSERT_EQ(ply.status, 200);
    EXPECT_TRUE(ply.body == reference) << "the resumed map differs from the uninterrupted one";
  }
}

}  // namespace
}  // namespace semap::test
