// One session's live map on the server side (docs/architecture.md §9): it keeps the latest state
// the worker streamed — Hello, every keyframe chunk (moved by the latest poses), every chunk's
// latest fused and CRF labels, the newest preview, the status — so that a late subscriber starts
// from the current map, and forwards each new message to the subscribers. Thread-safe.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "semap.pb.h"
#include "service/send_queue.h"

namespace semap::service {

// A receiver of stream messages (a WebSocket connection). send() must not block: it queues.
class Subscriber {
 public:
  virtual ~Subscriber() = default;
  // `key` names what the message supersedes (see SendQueue); empty: nothing.
  virtual void send(Bytes message, const std::string& key) = 0;
};

class MapRelay {
 public:
  MapRelay(std::string session_id, std::string server_version);

  // A message from the worker (or the server's own status for the session).
  void publish(const proto::ServerMessage& message);
  // Sends the current map to `subscriber`, then every later message, until unsubscribe().
  void subscribe(const std::shared_ptr<Subscriber>& subscriber);
  void unsubscribe(const Subscriber* subscriber);

  // The current map (chunks, labels, preview, status, Hello) as framed messages
  // (stream/frame_channel.h), to be restored with restore() by a later server.
  std::string snapshot() const;
  // Takes the state of a snapshot(); throws std::runtime_error for bytes that are not one.
  void restore(std::string_view bytes);

  const std::string& sessionId() const { return session_id_; }
  size_t subscribers() const;
  uint64_t points() const;  // in the chunks held
  proto::SessionStatus status() const;

 private:
  static std::string keyOf(const proto::ServerMessage& message);
  proto::ServerMessage helloLocked() const;
  proto::ServerMessage posesLocked() const;
  std::vector<proto::ServerMessage> stateLocked() const;  // what a new subscriber gets
  void sendAllLocked(const proto::ServerMessage& message);

  std::string session_id_, server_version_;
  mutable std::mutex mutex_;
  proto::Hello hello_;  // the worker's (class set, camera)
  proto::SessionStatus status_;
  std::map<uint32_t, proto::KeyframeChunk> chunks_;
  std::map<std::pair<uint32_t, int>, proto::LabelUpdate> labels_;  // by keyframe, layer
  proto::FramePreview preview_;
  bool has_preview_ = false;
  std::vector<std::weak_ptr<Subscriber>> subscribers_;
};

}  // namespace semap::service
