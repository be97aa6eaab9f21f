// Faults during a session, with the real server and worker: a worker killed (SIGKILL, as the
// out-of-memory killer does) while decoding, after the CRF and with its snapshot written but
// not yet renamed fails its session with the reason and leaves no snapshot, whole or half; the
// session resumed after a server restart gives the same map, byte for byte, as a run that was
// never interrupted. The kills come from the worker's fault points (SEMAP_WORKER_FAULT).
#include "server_fixture.h"

namespace semap::test {
namespace {

// Long enough for keyframes, the CRF and a snapshot; short for the sanitizer build.
const std::string kFrames = "&max_frames=40";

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
