// `semap serve` end to end on loopback, as users and viewers meet it: a synthetic video
// uploaded over HTTP runs queued -> running -> done in a worker process; the snapshots
// download and other tools read them; WebSocket subscribers (from the start and late) build
// the same map from the stream; the catalog survives a restart; a killed worker fails only
// its own session; bad requests get 4xx JSON errors and leave the server healthy.
#include <gtest/gtest.h>

#include <random>

#include "map/draco_chunk.h"
#include "server_fixture.h"

namespace semap::test {
namespace {

size_t plyVertices(const std::string& ply) {
  const size_t at = ply.find("element vertex ");
  return at == std::string::npos ? 0 : std::stoul(ply.substr(at + 15));
}

uint64_t decodedPoints(const StreamedMap& map) {
  uint64_t n = 0;
  for (const auto& [id, chunk] : map.chunks) {
    const map::ChunkPoints points = map::decodeChunk(chunk.draco());
    EXPECT_EQ(points.size(), chunk.point_count());
    for (int layer = 1; layer <= 2; ++layer) {
      const auto it = map.labels.find({id, layer});
      if (it != map.labels.end()) {
        EXPECT_EQ(it->second.size(), points.size());
      }
    }
    n += points.size();
  }
  return n;
}

TEST_F(ServerTest, UploadRunsToDoneAndTheStreamBuildsTheSameMap) {
  TempDir data("server-data");
  Server server(data.path() / "data");
  const Reply created = upload(server, video_, roomQuery());
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = created.json()["id"];
  EXPECT_EQ(created.json()["state"], "queued");
  EXPECT_EQ(created.json()["frames_total"], 120);
  EXPECT_EQ(created.headers.at("Location"), "/api/v1/sessions/" + id);

  Subscriber early(server.port(), "/api/v1/sessions/" + id + "/stream");
  StreamedMap from_start;
  std::vector<std::string> states;
  const nlohmann::json midway = server.waitFor(
      id, [](const nlohmann::json& s) { return s.value("keyframes", 0) >= 2 || finished(s); },
      120 * kSlowdown, &states);
  // A subscriber that comes in the middle of the run.
  Subscriber middle(server.port(), "/api/v1/sessions/" + id + "/stream");
  ASSERT_TRUE(early.readUntilFinished(from_start, 300 * kSlowdown));
  StreamedMap from_middle;
  ASSERT_TRUE(middle.readUntilFinished(from_middle, 60 * kSlowdown));
  const nlohmann::json done = server.waitFor(id, finished, 60 * kSlowdown, &states);
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(states.back(), "done");
  EXPECT_TRUE(std::find(states.begin(), states.end(), "running") != states.end() ||
              states.front() == "done");
  EXPECT_EQ(done["frames_read"], 120);
  EXPECT_GE(done["keyframes"].get<int>(), 2);
  EXPECT_TRUE(done["fps"].contains("tracking"));

  // The stream: Hello with the classes, chunks whose points add up to the session's count,
  // label updates of both layers, and the same map whenever one subscribed.
  EXPECT_GE(from_start.hellos, 1);
  EXPECT_EQ(from_start.hello.session_id(), id);
  EXPECT_EQ(from_start.hello.classes_size(), 11);  // the default model's CamVid classes
  EXPECT_GT(from_start.label_updates, 0);
  EXPECT_GT(from_start.previews, 0);
  const uint64_t points = done["points"];
  ASSERT_GT(points, 1000u);
  EXPECT_EQ(decodedPoints(from_start), points);
  EXPECT_EQ(from_start.status.points(), points);
  ASSERT_EQ(from_middle.chunks.size(), from_start.chunks.size());
  for (const auto& [kf, chunk] : from_start.chunks) {
    const proto::KeyframeChunk& other = from_middle.chunks.at(kf);
    EXPECT_EQ(other.draco(), chunk.draco()) << kf;
    EXPECT_EQ(other.world_from_keyframe().SerializeAsString(),
              chunk.world_from_keyframe().SerializeAsString())
        << kf;
  }
  EXPECT_TRUE(from_middle.labels == from_start.labels);

  // The snapshots: PLY, Draco (read by Debian's draco_decoder), TUM trajectory.
  const Reply ply = server.get("/api/v1/sessions/" + id + "/map.ply");
  ASSERT_EQ(ply.status, 200);
  EXPECT_EQ(plyVertices(ply.body), points);
  const Reply drc = server.get("/api/v1/sessions/" + id + "/map.drc");
  ASSERT_EQ(drc.status, 200);
  {
    std::ofstream(data.path() / "map.drc", std::ios::binary) << drc.body;
    const std::string command = "draco_decoder -i " + (data.path() / "map.drc").string() + " -o " +
                                (data.path() / "decoded.ply").string() + " > /dev/null";
    ASSERT_EQ(std::system(command.c_str()), 0);
    EXPECT_EQ(plyVertices(readFile(data.path() / "decoded.ply")), points);
  }
  const Reply trajectory = server.get("/api/v1/sessions/" + id + "/trajectory.txt");
  ASSERT_EQ(trajectory.status, 200);
  EXPECT_GT(std::count(trajectory.body.begin(), trajectory.body.end(), '\n'), 100);
  EXPECT_EQ(server.get("/api/v1/sessions/" + id + "/keyframes/0/image").status, 200);
  const nlohmann::json list = server.get("/api/v1/sessions").json();
  ASSERT_EQ(list["sessions"].size(), 1u);
  EXPECT_EQ(list["sessions"][0]["id"], id);

  // A restart: the finished session and its files are still there.
  EXPECT_EQ(server.stop(), 0);
  Server again(data.path() / "data");
  const nlohmann::json after = again.get("/api/v1/sessions/" + id).json();
  EXPECT_EQ(after["state"], "done");
  EXPECT_EQ(after["points"], points);
  EXPECT_EQ(again.get("/api/v1/sessions/" + id + "/map.ply").body, ply.body);
  {
    // Viewers of the finished session still get its whole map from the stream.
    Subscriber after_restart(again.port(), "/api/v1/sessions/" + id + "/stream");
    StreamedMap restored;
    ASSERT_TRUE(after_restart.readUntilFinished(restored, 30));
    EXPECT_EQ(decodedPoints(restored), points);
    EXPECT_TRUE(restored.labels == from_start.labels);
    EXPECT_EQ(restored.hello.classes_size(), 11);
  }

  // Deleting it removes it and its files.
  EXPECT_EQ(again.request(http::verb::delete_, "/api/v1/sessions/" + id).status, 200);
  EXPECT_EQ(again.get("/api/v1/sessions/" + id).status, 404);
  EXPECT_FALSE(std::filesystem::exists(data.path() / "data" / "sessions" / id));
}

TEST_F(ServerTest, AKilledWorkerFailsOnlyItsOwnSession) {
  TempDir data("server-kill");
  Server server(data.path() / "data", {"--max-running", "2"});
  const std::string a = upload(server, video_, roomQuery()).json()["id"];
  const std::string b = upload(server, video_, roomQuery()).json()["id"];
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  Subscriber watcher(server.port(), "/api/v1/sessions/" + a + "/stream");
  server.waitFor(
      a, [](const nlohmann::json& s) { return s.value("frames_read", 0) >= 10 || finished(s); },
      120 * kSlowdown);
  const pid_t pid = workerOf(a);
  ASSERT_GT(pid, 0) << "no worker process for session " << a;
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  const nlohmann::json failed = server.waitFor(a, finished, 60 * kSlowdown);
  ASSERT_EQ(failed["state"], "failed");
  EXPECT_NE(failed["error"].get<std::string>().find("signal 9"), std::string::npos)
      << failed["error"];
  StreamedMap seen;
  watcher.readUntilFinished(seen, 30 * kSlowdown);
  EXPECT_EQ(seen.status.state(), proto::SessionStatus::FAILED);  // subscribers hear of it

  EXPECT_EQ(server.get("/healthz").status, 200);
  const nlohmann::json other = server.waitFor(b, finished, 300 * kSlowdown);
  ASSERT_EQ(other["state"], "done") << other.dump();
  const Reply ply = server.get("/api/v1/sessions/" + b + "/map.ply");
  EXPECT_EQ(plyVertices(ply.body), other["points"].get<uint64_t>());
  EXPECT_GT(other["points"].get<uint64_t>(), 1000u);
  EXPECT_EQ(server.get("/api/v1/sessions/" + a + "/map.ply").status, 404);  // no half snapshot

  // An interrupted or failed session can run again from its upload, and then gives the map of
  // an uninterrupted run of the same file (b), byte for byte: the pipeline is deterministic.
  const Reply resumed = server.request(http::verb::post, "/api/v1/sessions/" + a + "/resume");
  EXPECT_EQ(resumed.status, 202) << resumed.body;
  EXPECT_EQ(server.waitFor(a, finished, 300 * kSlowdown)["state"], "done");
  const Reply resumed_ply = server.get("/api/v1/sessions/" + a + "/map.ply");
  ASSERT_EQ(resumed_ply.status, 200);
  EXPECT_TRUE(resumed_ply.body == ply.body) << "the resumed session's map differs";
}

TEST_F(ServerTest, BadRequestsGetJsonErrorsAndTheServerStaysHealthy) {
  TempDir data("server-bad");
  Server server(data.path() / "data", {"--max-upload", "2000000"});
  expectError(upload(server, ""), 400, "empty body");
  std::mt19937 random(3);
  std::string noise(100000, '\0');
  for (char& c : noise) c = static_cast<char>(random());
  expectError(upload(server, noise), 400, "random bytes");
  expectError(upload(server, video_.substr(0, video_.size() / 3)), 400, "truncated mp4");
  expectError(upload(server, std::string(3000000, 'x')), 413, "body over the limit");
  expectError(upload(server, video_, "?calibration=" + encoded("{\"fx\": ")), 400,
              "malformed calibration");
  expectError(upload(server, video_, "?calibration=" + encoded(R"({"width": 10})")), 400,
              "inconsistent calibration");
  expectError(upload(server, video_, "?model=..%2F..%2Fetc"), 400, "a model path");
  expectError(upload(server, video_, "?colour=red"), 400, "unknown parameter");
  expectError(upload(server, video_, "", {{"Content-Type", "text/html"}}), 415, "not a video type");
  expectError(server.get("/api/v1/sessions/nope"), 404, "unknown session");
  expectError(server.get("/api/v1/sessions/nope/map.ply"), 404, "unknown session's file");
  expectError(server.get("/api/v1/sessions/..%2F..%2Fsemap.db/map.ply"), 404, "encoded slash id");
  expectError(server.get("/api/v1/sessions/x/..%2F..%2Fsemap.db"), 404, "encoded slash file");
  expectError(server.get("/../semap.db"), 400, "dot-dot path");
  expectError(server.request(http::verb::put, "/api/v1/sessions"), 405, "wrong method");
  // The models an upload may name, with the shipped default among them.
  const nlohmann::json models = server.get("/api/v1/models").json();
  const std::string default_model = models["default"];
  EXPECT_EQ(default_model, "semap-deeplab-camvid");
  const auto shipped = std::find_if(models["models"].begin(), models["models"].end(),
                                    [&](const auto& m) { return m["name"] == default_model; });
  ASSERT_NE(shipped, models["models"].end()) << models.dump();
  EXPECT_TRUE((*shipped)["usable"].get<bool>());
  EXPECT_EQ((*shipped)["class_set"], "camvid11");
  expectError(server.request(http::verb::post, "/api/v1/models"), 405, "models are read-only");
  // The stream of a session that does not exist is refused at the handshake.
  EXPECT_THROW(Subscriber(server.port(), "/api/v1/sessions/none/stream"),
               boost::system::system_error);
  EXPECT_EQ(server.get("/healthz").status, 200);
  EXPECT_TRUE(std::filesystem::is_empty(data.path() / "data" / "uploads"));  // nothing left over
  EXPECT_TRUE(std::filesystem::is_empty(data.path() / "data" / "sessions"));
}

TEST_F(ServerTest, AStreamOfGarbageIsClosed) {
  TempDir data("server-ws");
  Server server(data.path() / "data");
  const std::string id = upload(server, video_, roomQuery()).json()["id"];
  Subscriber subscriber(server.port(), "/api/v1/sessions/" + id + "/stream");
  auto& ws = subscriber.socket();
  ws.binary(true);
  ws.write(asio::buffer(std::string("\xff\xfe garbage that is no ClientMessage", 34)));
  // The server answers with a close frame; reading on sees the close.
  beast::error_code ec;
  for (int i = 0; i < 10000 && !ec; ++i) {
    beast::flat_buffer buffer;
    ws.read(buffer, ec);
  }
  EXPECT_EQ(ec, websocket::error::closed);
  EXPECT_EQ(ws.reason().code, websocket::close_code::policy_error);
  EXPECT_EQ(server.get("/healthz").status, 200);
  EXPECT_EQ(server.waitFor(id, finished, 300 * kSlowdown)["state"], "done");
}

TEST_F(ServerTest, ATokenGuardsTheApiAndTheStream) {
  TempDir data("server-token");
  Server server(data.path() / "data", {"--token", "s3cret"});
  expectError(server.get("/api/v1/sessions"), 401, "no token");
  expectError(
      server.request(http::verb::get, "/api/v1/sessions", "", {{"Authorization", "Bearer wrong"}}),
      401, "wrong token");
  EXPECT_EQ(
      server.request(http::verb::get, "/api/v1/sessions", "", {{"Authorization", "Bearer s3cret"}})
          .status,
      200);
  EXPECT_EQ(server.get("/api/v1/sessions?token=s3cret").status, 200);
  expectError(upload(server, video_), 401, "upload without a token");
  EXPECT_THROW(Subscriber(server.port(), "/api/v1/sessions/x/stream"), boost::system::system_error);
  EXPECT_EQ(server.get("/healthz").status, 200);  // health stays open for load balancers
}

TEST_F(ServerTest, AnswersExpectContinueBeforeTheBody) {
  TempDir data("server-continue");
  Server server(data.path() / "data");
  asio::io_context io;
  tcp::socket socket(io);
  socket.connect(
      tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(server.port())));
  const std::string header = "POST /api/v1/sessions" + roomQuery() +
                             " HTTP/1.1\r\nHost: x\r\nContent-Type: video/mp4\r\n"
                             "Expect: 100-continue\r\nContent-Length: " +
                             std::to_string(video_.size()) + "\r\n\r\n";
  asio::write(socket, asio::buffer(header));
  // The interim answer comes before any byte of the body is sent.
  asio::streambuf interim;
  asio::read_until(socket, interim, "\r\n\r\n");
  const std::string first(asio::buffers_begin(interim.data()), asio::buffers_end(interim.data()));
  EXPECT_EQ(first.rfind("HTTP/1.1 100 Continue", 0), 0u) << first;
  asio::write(socket, asio::buffer(video_));
  beast::flat_buffer buffer;
  http::response<http::string_body> response;
  http::read(socket, buffer, response);
  EXPECT_EQ(response.result_int(), 201u) << response.body();
}

TEST_F(ServerTest, MetricsCountSessionsByState) {
  TempDir data("server-metrics");
  Server server(data.path() / "data");
  const std::string id = upload(server, video_, roomQuery()).json()["id"];
  server.waitFor(id, finished, 300 * kSlowdown);
  const Reply metrics = server.get("/metrics");
  EXPECT_EQ(metrics.status, 200);
  EXPECT_NE(metrics.headers.at("Content-Type").find("text/plain"), std::string::npos);
  EXPECT_NE(metrics.body.find("semap_sessions{state=\"done\"} 1"), std::string::npos)
      << metrics.body;
  EXPECT_NE(metrics.body.find("semap_subscribers 0"), std::string::npos) << metrics.body;
  // A finished map nobody watches is not kept in memory; its next viewer gets it from disk.
  EXPECT_NE(metrics.body.find("semap_streams_in_memory 0"), std::string::npos) << metrics.body;
  Subscriber late(server.port(), "/api/v1/sessions/" + id + "/stream");
  StreamedMap seen;
  ASSERT_TRUE(late.readUntilFinished(seen, 30 * kSlowdown));
  EXPECT_EQ(decodedPoints(seen), server.get("/api/v1/sessions/" + id).json()["points"]);
  EXPECT_NE(server.get("/metrics").body.find("semap_streams_in_memory 1"), std::string::npos);
}

TEST_F(ServerTest, ConnectionAndSubscriberLimitsAnswer503) {
  TempDir data("server-limits");
  Server server(data.path() / "data", {"--max-connections", "3", "--max-subscribers", "1"});
  const std::string id = upload(server, video_, roomQuery()).json()["id"];
  Subscriber first(server.port(), "/api/v1/sessions/" + id + "/stream");
  {
    // Its first message (Hello) comes once the server has counted it.
    beast::flat_buffer hello;
    first.socket().read(hello);
  }
  try {
    Subscriber second(server.port(), "/api/v1/sessions/" + id + "/stream");
    ADD_FAILURE() << "a second subscriber was let in";
  } catch (const boost::system::system_error&) {
  }
  {
    asio::io_context io;
    std::vector<tcp::socket> idle;
    for (int i = 0; i < 2; ++i) {  // with the subscriber: three open connections
      idle.emplace_back(io);
      idle.back().connect(
          tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<uint16_t>(server.port())));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    expectError(server.get("/api/v1/sessions"), 503, "over the connection limit");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(server.get("/healthz").status, 200);  // the idle ones closed: room again
}

// The README's run command: a new user with no video sees a map within a minute.
TEST_F(ServerTest, TheDemoSessionMapsARoomOnFirstStart) {
  TempDir data("server-demo");
  const auto start = std::chrono::steady_clock::now();
  // Under the sanitizers the renderer is some thirty times slower: a shorter demo there.
  const std::string frames = kSanitized ? "40" : "200";
  Server server(data.path() / "data", {"--demo", "--demo-frames", frames});
  const nlohmann::json demo = server.waitFor("demo", finished, 120 * kSlowdown);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(demo["state"], "done") << demo.dump();
  EXPECT_GT(demo["points"].get<uint64_t>(), 1000u);
  // The first map a new user sees loses no frame (it lost its last 51 while tracking stopped
  // at 160 x 120 pixels, where the room's tiled walls alias).
  EXPECT_EQ(demo["frames_tracked"], demo["frames_read"]) << demo.dump();
  EXPECT_TRUE(demo["warnings"].empty()) << demo.dump();
  std::cout << "demo mapped in " << seconds << " s: " << demo["points"] << " points\n";
  const Reply eval = server.get("/api/v1/sessions/demo/eval.json");  // it has ground truth
  EXPECT_EQ(eval.status, 200);
  // A second start does not make another.
  server.stop();
  Server again(data.path() / "data", {"--demo", "--demo-frames", frames});
  EXPECT_EQ(again.get("/api/v1/sessions").json()["sessions"].size(), 1u);
}

}  // namespace
}  // namespace semap::test
