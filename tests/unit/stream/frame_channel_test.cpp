#include "stream/frame_channel.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <random>
#include <thread>

namespace semap::stream {
namespace {

proto::ServerMessage chunkOf(uint32_t id, size_t bytes) {
  proto::ServerMessage m;
  m.mutable_chunk()->set_keyframe_id(id);
  m.mutable_chunk()->set_draco(std::string(bytes, static_cast<char>('a' + id % 26)));
  return m;
}

TEST(FrameChannel, ReaderReassemblesFramesCutAnywhere) {
  std::string wire;
  std::vector<std::string> payloads;
  for (uint32_t i = 0; i < 50; ++i) {
    payloads.push_back(chunkOf(i, i * 37).SerializeAsString());
    wire += frame(payloads.back());
  }
  std::mt19937 random(7);
  FrameReader reader;
  std::vector<std::string> got;
  for (size_t at = 0; at < wire.size();) {
    const size_t n = std::min(wire.size() - at, size_t{1} + random() % 97);
    reader.feed(std::string_view(wire).substr(at, n));
    at += n;
    while (auto p = reader.next()) got.push_back(*p);
  }
  EXPECT_EQ(got, payloads);
  EXPECT_EQ(reader.buffered(), 0u);
}

TEST(FrameChannel, RefusesAnImpossibleLength) {
  FrameReader reader;
  reader.feed(std::string("\xff\xff\xff\xff", 4));
  EXPECT_THROW(reader.next(), std::runtime_error);
}

TEST(FrameChannel, WriterAndReaderOverASocket) {
  int fds[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  std::thread sender([fd = fds[0]] {
    FrameWriter writer(fd);
    // Large messages from two threads at once must not interleave.
    std::thread other([&] {
      for (uint32_t i = 0; i < 20; ++i) writer.write(chunkOf(100 + i, 200000));
    });
    for (uint32_t i = 0; i < 20; ++i) writer.write(chunkOf(i, 150000));
    other.join();
    ::close(fd);
  });
  FrameReader reader;
  std::vector<char> buffer(1 << 16);
  int messages = 0;
  while (true) {
    const ssize_t n = ::read(fds[1], buffer.data(), buffer.size());
    if (n <= 0) break;
    reader.feed({buffer.data(), static_cast<size_t>(n)});
    while (auto p = reader.next()) {
      proto::ServerMessage m;
      ASSERT_TRUE(m.ParseFromString(*p));
      const uint32_t id = m.chunk().keyframe_id();
      ASSERT_EQ(m.chunk().draco(), chunkOf(id, id >= 100 ? 200000 : 150000).chunk().draco());
      ++messages;
    }
  }
  sender.join();
  ::close(fds[1]);
  EXPECT_EQ(messages, 40);
}

TEST(FrameChannel, WriterReportsAClosedPeer) {
  int fds[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  ::close(fds[1]);
  FrameWriter writer(fds[0]);
  EXPECT_FALSE(writer.write(chunkOf(1, 10)));  // and no SIGPIPE
  EXPECT_FALSE(writer.write(chunkOf(2, 10)));
  ::close(fds[0]);
}

}  // namespace
}  // namespace semap::stream
