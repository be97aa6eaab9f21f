#include "service/map_relay.h"

#include <algorithm>

#include "stream/frame_channel.h"

namespace semap::service {
namespace {

Bytes serialise(const proto::ServerMessage& message) {
  return std::make_shared<const std::string>(message.SerializeAsString());
}

}  // namespace

MapRelay::MapRelay(std::string session_id, std::string server_version)
    : session_id_(std::move(session_id)), server_version_(std::move(server_version)) {
  status_.set_state(proto::SessionStatus::QUEUED);
}

std::string MapRelay::keyOf(const proto::ServerMessage& m) {
  switch (m.body_case()) {
    case proto::ServerMessage::kHello:
      return "hello";
    case proto::ServerMessage::kStatus:
      return "status";
    case proto::ServerMessage::kPoses:
      return "poses";
    case proto::ServerMessage::kPreview:
      return "preview";
    case proto::ServerMessage::kTracked:
      return "tracked";
    case proto::ServerMessage::kChunk:
      return "chunk/" + std::to_string(m.chunk().keyframe_id());
    case proto::ServerMessage::kLabels:
      return "labels/" + std::to_string(m.labels().keyframe_id()) + "/" +
             std::to_string(static_cast<int>(m.labels().layer()));
    default:
      return "";  // errors and resets are never superseded
  }
}

proto::ServerMessage MapRelay::helloLocked() const {
  proto::ServerMessage m;
  *m.mutable_hello() = hello_;
  m.mutable_hello()->set_server_version(server_version_);
  m.mutable_hello()->set_session_id(session_id_);
  return m;
}

// Every chunk's current pose: a pose update that supersedes all earlier ones.
proto::ServerMessage MapRelay::posesLocked() const {
  proto::ServerMessage m;
  for (const auto& [id, chunk] : chunks_) {
    proto::KeyframePose& p = *m.mutable_poses()->add_keyframes();
    p.set_keyframe_id(id);
    *p.mutable_world_from_keyframe() = chunk.world_from_keyframe();
  }
  return m;
}

void MapRelay::sendAllLocked(const proto::ServerMessage& message) {
  const Bytes bytes = serialise(message);
  const std::string key = keyOf(message);
  std::erase_if(subscribers_, [&](const std::weak_ptr<Subscriber>& weak) {
    const std::shared_ptr<Subscriber> s = weak.lock();
    if (!s) return true;
    s->send(bytes, key);
    return false;
  });
}

void MapRelay::publish(const proto::ServerMessage& m) {
  std::lock_guard lock(mutex_);
  switch (m.body_case()) {
    case proto::ServerMessage::kHello:
      hello_ = m.hello();
      return sendAllLocked(helloLocked());
    case proto::ServerMessage::kStatus:
      status_ = m.status();
      break;
    case proto::ServerMessage::kChunk:
      chunks_[m.chunk().keyframe_id()] = m.chunk();
      // A new revision carries its own labels: those of the one it replaces are gone.
      std::erase_if(labels_,
                    [&](const auto& l) { return l.first.first == m.chunk().keyframe_id(); });
      break;
    case proto::ServerMessage::kLabels:
      labels_[{m.labels().keyframe_id(), static_cast<int>(m.labels().layer())}] = m.labels();
      break;
    case proto::ServerMessage::kPoses: {
      bool moved = false;
      for (const proto::KeyframePose& p : m.poses().keyframes()) {
        const auto it = chunks_.find(p.keyframe_id());
        if (it == chunks_.end()) continue;
        *it->second.mutable_world_from_keyframe() = p.world_from_keyframe();
        moved = true;
      }
      if (moved) sendAllLocked(posesLocked());
      return;
    }
    case proto::ServerMessage::kPreview:
      preview_ = m.preview();
      has_preview_ = true;
      break;
    case proto::ServerMessage::kReset:
      chunks_.clear();
      labels_.clear();
      break;
    default:
      break;
  }
  sendAllLocked(m);
}

std::vector<proto::ServerMessage> MapRelay::stateLocked() const {
  std::vector<proto::ServerMessage> out{helloLocked()};
  for (const auto& [id, chunk] : chunks_) *out.emplace_back().mutable_chunk() = chunk;
  for (const auto& [key, labels] : labels_) *out.emplace_back().mutable_labels() = labels;
  if (has_preview_) *out.emplace_back().mutable_preview() = preview_;
  // The status last: a subscriber that reads "done" has the whole map.
  *out.emplace_back().mutable_status() = status_;
  return out;
}

void MapRelay::subscribe(const std::shared_ptr<Subscriber>& subscriber) {
  std::lock_guard lock(mutex_);
  for (const proto::ServerMessage& m : stateLocked()) subscriber->send(serialise(m), keyOf(m));
  subscribers_.push_back(subscriber);
}

std::string MapRelay::snapshot() const {
  std::lock_guard lock(mutex_);
  std::string out;
  for (const proto::ServerMessage& m : stateLocked()) out += stream::frame(m.SerializeAsString());
  return out;
}

void MapRelay::restore(std::string_view bytes) {
  stream::FrameReader reader;
  reader.feed(bytes);
  std::vector<proto::ServerMessage> messages;
  while (std::optional<std::string> payload = reader.next()) {
    if (!messages.emplace_back().ParseFromString(*payload))
      throw std::runtime_error("map snapshot: a message that does not parse");
  }
  if (reader.buffered() != 0) throw std::runtime_error("map snapshot: truncated");
  for (const proto::ServerMessage& m : messages) publish(m);
}

void MapRelay::unsubscribe(const Subscriber* subscriber) {
  std::lock_guard lock(mutex_);
  std::erase_if(subscribers_, [&](const std::weak_ptr<Subscriber>& weak) {
    const std::shared_ptr<Subscriber> s = weak.lock();
    return !s || s.get() == subscriber;
  });
}

size_t MapRelay::subscribers() const {
  std::lock_guard lock(mutex_);
  return static_cast<size_t>(std::count_if(subscribers_.begin(), subscribers_.end(),
                                           [](const auto& weak) { return !weak.expired(); }));
}

uint64_t MapRelay::points() const {
  std::lock_guard lock(mutex_);
  uint64_t n = 0;
  for (const auto& [id, chunk] : chunks_) n += chunk.point_count();
  return n;
}

proto::SessionStatus MapRelay::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

}  // namespace semap::service
