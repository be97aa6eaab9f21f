#include "stream/frame_channel.h"

#include <sys/socket.h>

#include <cerrno>
#include <stdexcept>

namespace semap::stream {

std::string frame(std::string_view payload) {
  const auto n = static_cast<uint32_t>(payload.size());
  std::string out(4, '\0');
  for (int k = 0; k < 4; ++k) out[k] = static_cast<char>((n >> (8 * k)) & 0xff);
  out.append(payload);
  return out;
}

bool FrameWriter::write(const proto::ServerMessage& message) {
  const std::string bytes = frame(message.SerializeAsString());
  std::lock_guard lock(mutex_);
  if (broken_) return false;
  size_t done = 0;
  while (done < bytes.size()) {
    // MSG_NOSIGNAL: a peer that has gone is a failed write, not a SIGPIPE.
    const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      broken_ = true;
      return false;
    }
    done += static_cast<size_t>(n);
  }
  return true;
}

void FrameReader::feed(std::string_view bytes) {
  if (offset_ > 0 && offset_ == buffer_.size()) buffer_.clear(), offset_ = 0;
  buffer_.append(bytes);
}

std::optional<std::string> FrameReader::next() {
  if (buffered() < 4) return std::nullopt;
  uint32_t n = 0;
  for (int k = 0; k < 4; ++k)
    n |= static_cast<uint32_t>(static_cast<unsigned char>(buffer_[offset_ + k])) << (8 * k);
  if (n > kMaxFrameBytes)
    throw std::runtime_error("frame of " + std::to_string(n) + " bytes exceeds the limit");
  if (buffered() < 4 + size_t{n}) return std::nullopt;
  std::string payload = buffer_.substr(offset_ + 4, n);
  offset_ += 4 + size_t{n};
  // Compact now and then, so the buffer does not grow with everything ever received.
  if (offset_ > (1u << 20)) buffer_.erase(0, offset_), offset_ = 0;
  return payload;
}

}  // namespace semap::stream
