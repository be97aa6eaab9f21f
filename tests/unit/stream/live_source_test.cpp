// The live camera's two ends on one socket pair, as the server and a worker hold it: the
// server's WorkerInput sends the client's messages, the worker's LiveSource decodes, records
// and hands them on. Frames are checked pixel for pixel (raw RGBA) and by their order, drops
// and refusals are counted, and the recording holds every frame received.
#include "stream/live_source.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "core/paths.h"
#include "service/worker_input.h"
#include "stream/frame_channel.h"

namespace semap::stream {
namespace {

namespace fs = std::filesystem;

// A frame whose pixels say which one it is.
cv::Mat numbered(int n, cv::Size size = {64, 48}) {
  cv::Mat image(size, CV_8UC3);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      image.at<cv::Vec3b>(y, x) = {static_cast<uint8_t>(n), static_cast<uint8_t>(x),
                                   static_cast<uint8_t>(y)};
  return image;
}

proto::ClientMessage rgbaFrame(int n, double capture_s, cv::Size size = {64, 48}) {
  cv::Mat rgba;
  cv::cvtColor(numbered(n, size), rgba, cv::COLOR_BGR2RGBA);
  proto::ClientMessage m;
  m.mutable_live_frame()->set_sequence(static_cast<uint64_t>(n));
  m.mutable_live_frame()->set_capture_s(capture_s);
  m.mutable_live_frame()->set_rgba(rgba.data, rgba.total() * rgba.elemSize());
  return m;
}

proto::ClientMessage jpegFrame(int n, double capture_s) {
  std::vector<uchar> bytes;
  cv::imencode(".jpg", numbered(n), bytes);
  proto::ClientMessage m;
  m.mutable_live_frame()->set_sequence(static_cast<uint64_t>(n));
  m.mutable_live_frame()->set_capture_s(capture_s);
  m.mutable_live_frame()->set_jpeg(bytes.data(), bytes.size());
  return m;
}

proto::ClientMessage endMessage() {
  proto::ClientMessage m;
  m.mutable_live_end();
  return m;
}

struct SocketPair {
  int server = -1, worker = -1;
  SocketPair() {
    int fds[2];
    EXPECT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
    server = fds[0], worker = fds[1];
  }
  ~SocketPair() { ::close(server), ::close(worker); }
};

class LiveSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("semap-live-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  LiveSourceOptions options(size_t queue) const {
    return {.size = {64, 48}, .fps = 15, .recording = dir_ / "live.avi", .queue = queue};
  }
  fs::path dir_;
};

TEST_F(LiveSourceTest, FramesArriveInOrderWithTheirTimesAndPixels) {
  SocketPair sockets;
  LiveClock clock;
  LiveSource source(sockets.worker, options(64), clock);
  {
    service::WorkerInput input(sockets.server, 64);
    for (int i = 0; i < 10; ++i) EXPECT_TRUE(input.send(rgbaFrame(i, 1000.0 + i * 0.1)));
    input.send(endMessage());
  }
  for (int i = 0; i < 10; ++i) {
    std::optional<slam::InputFrame> f = source.next();
    ASSERT_TRUE(f);
    EXPECT_EQ(f->index, i);
    EXPECT_DOUBLE_EQ(f->timestamp, 1000.0 + i * 0.1);
    EXPECT_EQ(f->name, indexedFrameName(i));
    EXPECT_EQ(cv::norm(f->image, numbered(i), cv::NORM_INF), 0.0) << "frame " << i;
  }
  EXPECT_FALSE(source.next());
  const LiveSourceStats stats = source.stats();
  EXPECT_EQ(stats.received, 10u);
  EXPECT_EQ(stats.delivered, 10u);
  EXPECT_EQ(stats.dropped, 0u);
  EXPECT_TRUE(stats.ended);
  EXPECT_TRUE(source.warnings().empty());
}

TEST_F(LiveSourceTest, AFullQueuePushesOutTheOldestAndTheRecordingKeepsEveryFrame) {
  SocketPair sockets;
  LiveClock clock;
  int dropped_calls = 0;
  auto source = std::make_unique<LiveSource>(sockets.worker, options(2), clock,
                                             [&dropped_calls] { ++dropped_calls; });
  {
    service::WorkerInput input(sockets.server, 64);
    for (int i = 0; i < 12; ++i) input.send(jpegFrame(i, 50.0 + i));
    input.send(endMessage());
  }
  // Nothing is read until the input has ended: the two newest frames are what is left.
  while (!source->stats().ended) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<double> times;
  while (std::optional<slam::InputFrame> f = source->next()) times.push_back(f->timestamp);
  EXPECT_EQ(times, (std::vector<double>{60.0, 61.0}));
  EXPECT_EQ(source->stats().dropped, 10u);
  EXPECT_EQ(dropped_calls, 10);
  source.reset();  // closes the recording
  cv::VideoCapture video((dir_ / "live.avi").string());
  int frames = 0;
  for (cv::Mat image; video.read(image); ++frames) EXPECT_EQ(image.size(), cv::Size(64, 48));
  EXPECT_EQ(frames, 12);
  std::ifstream index(dir_ / "live.avi.txt");
  std::string header;
  std::getline(index, header);
  int recorded = 0;
  double capture = 0;
  uint64_t sequence = 0;
  for (int i; index >> i >> capture >> sequence; ++recorded) {
    EXPECT_EQ(i, recorded);
    EXPECT_DOUBLE_EQ(capture, 50.0 + recorded);
    EXPECT_EQ(sequence, static_cast<uint64_t>(recorded));
  }
  EXPECT_EQ(recorded, 12);
}

TEST_F(LiveSourceTest, RefusesFramesItCannotUseAndSaysSo) {
  SocketPair sockets;
  LiveClock clock;
  LiveSource source(sockets.worker, options(64), clock);
  {
    service::WorkerInput input(sockets.server);
    input.send(rgbaFrame(0, 1.0, {32, 24}));  // another size
    proto::ClientMessage garbage;
    garbage.mutable_live_frame()->set_jpeg("not a jpeg");
    input.send(garbage);
    input.send(rgbaFrame(1, 2.0));
    // No LiveEnd: the socket's end is a client that went away.
  }
  std::optional<slam::InputFrame> f = source.next();
  ASSERT_TRUE(f);
  EXPECT_DOUBLE_EQ(f->timestamp, 2.0);
  EXPECT_FALSE(source.next());
  const LiveSourceStats stats = source.stats();
  EXPECT_EQ(stats.rejected, 2u);
  EXPECT_TRUE(stats.disconnected);
  EXPECT_FALSE(stats.ended);
  const std::vector<std::string> warnings = source.warnings();
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(
      warnings[0].find(
          "2 live frames refused, the first for a raw frame of 3072 bytes, not 12288 (64x48 RGBA)"),
      std::string::npos)
      << warnings[0];
  EXPECT_NE(warnings[1].find("went away"), std::string::npos);
}

TEST_F(LiveSourceTest, AStopRequestEndsTheInput) {
  SocketPair sockets;
  LiveClock clock;
  std::atomic<bool> stop{false};
  LiveSourceOptions o = options(4);
  o.stop = &stop;
  LiveSource source(sockets.worker, o, clock);
  std::thread stopper([&stop] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop = true;
  });
  EXPECT_FALSE(source.next());  // returns once the stop is seen, with no frame ever sent
  stopper.join();
}

TEST(WorkerInput, KeepsTheNewestFramesWhileTheWorkerIsBehind) {
  SocketPair sockets;
  service::WorkerInput input(sockets.server, 3);
  // The socket buffer takes many small frames: make them large, so the writer blocks.
  const std::string big(1 << 20, 'x');
  std::vector<proto::ClientMessage> sent;
  for (int i = 0; i < 20; ++i) {
    proto::ClientMessage m;
    m.mutable_live_frame()->set_sequence(static_cast<uint64_t>(i));
    m.mutable_live_frame()->set_jpeg(big);
    EXPECT_TRUE(input.send(m));
  }
  EXPECT_TRUE(input.send(endMessage()));  // never pushed out
  input.end();
  EXPECT_FALSE(input.send(endMessage()));
  FrameReader reader;
  std::vector<uint64_t> sequences;
  bool ended = false;
  std::vector<char> buffer(1 << 16);
  for (ssize_t n; (n = ::read(sockets.worker, buffer.data(), buffer.size())) > 0;) {
    reader.feed({buffer.data(), static_cast<size_t>(n)});
    while (std::optional<std::string> payload = reader.next()) {
      proto::ClientMessage m;
      ASSERT_TRUE(m.ParseFromString(*payload));
      if (m.has_live_frame()) sequences.push_back(m.live_frame().sequence());
      ended = ended || m.has_live_end();
    }
  }
  EXPECT_TRUE(ended);
  ASSERT_GE(sequences.size(), 3u);
  EXPECT_EQ(sequences.size() + input.dropped(), 20u);
  EXPECT_GT(input.dropped(), 0u);
  EXPECT_TRUE(std::is_sorted(sequences.begin(), sequences.end()));
  EXPECT_EQ(sequences.back(), 19u);  // the newest always goes
}

TEST(LiveClock, AlignsAClientClockByTheFastestArrival) {
  LiveClock clock;
  EXPECT_EQ(clock.millisecondsSince(5.0, 6.0), 0.0);  // nothing known yet
  // The client's clock runs 100 s behind; transits of 30, 10 and 20 ms.
  clock.arrived(1.000, 101.030);
  clock.arrived(2.000, 102.010);
  clock.arrived(3.000, 103.020);
  // A frame captured at 3.0 (client) whose pose is ready at 103.25 (here): 240 ms after the
  // capture as estimated (the 10 ms of the fastest transit are not seen).
  EXPECT_NEAR(clock.millisecondsSince(3.0, 103.25), 240.0, 1e-6);
}

}  // namespace
}  // namespace semap::stream
