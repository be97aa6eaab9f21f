#include "stream/stream_publisher.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/media.h"

namespace semap::stream {
namespace {

uint8_t confidenceByte(float c) {
  return static_cast<uint8_t>(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f));
}

std::string encodeImage(const std::string& extension, const cv::Mat& image) {
  std::vector<uchar> bytes;
  if (!media::encodeImage(extension, image, bytes))
    throw std::runtime_error("preview: cannot encode a " + extension + " image");
  return std::string(bytes.begin(), bytes.end());
}

cv::Mat colourLabels(const cv::Mat& labels, const ClassSet& classes) {
  cv::Mat out(labels.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < labels.rows; ++y)
    for (int x = 0; x < labels.cols; ++x) {
      const uint8_t l = labels.at<uint8_t>(y, x);
      if (l >= classes.size()) continue;
      const auto& rgb = classes.classes[l].rgb;
      out.at<cv::Vec3b>(y, x) = {rgb[2], rgb[1], rgb[0]};
    }
  return out;
}

// A chunk's points without labels: positions, colours and dynamic flags.
map::ChunkPoints geometryOf(std::span<const map::MapPoint> points) {
  map::ChunkPoints out;
  out.position.reserve(points.size()), out.rgb.reserve(points.size());
  out.dynamic.reserve(points.size());
  for (const map::MapPoint& p : points) {
    out.position.push_back(p.position);
    out.rgb.push_back(p.rgb);
    out.dynamic.push_back(p.dynamic ? 1 : 0);
  }
  return out;
}

}  // namespace

proto::Sim3 toProto(const Sim3& pose) {
  proto::Sim3 out;
  const Eigen::Quaterniond q(pose.rotation());
  out.set_qx(q.x()), out.set_qy(q.y()), out.set_qz(q.z()), out.set_qw(q.w());
  const Eigen::Vector3d t = pose.translation();
  out.set_tx(t.x()), out.set_ty(t.y()), out.set_tz(t.z());
  out.set_scale(pose.scale());
  return out;
}

proto::ServerMessage StreamPublisher::chunkMessage(int keyframe, uint32_t revision,
                                                   const Sim3& world_from_keyframe,
                                                   std::string draco, size_t points,
                                                   double timestamp) {
  proto::ServerMessage message;
  proto::KeyframeChunk& out = *message.mutable_chunk();
  out.set_keyframe_id(static_cast<uint32_t>(keyframe));
  out.set_revision(revision);
  *out.mutable_world_from_keyframe() = toProto(world_from_keyframe);
  out.set_draco(std::move(draco));
  out.set_point_count(static_cast<uint32_t>(points));
  out.set_t_s(timestamp);
  return message;
}

void StreamPublisher::send(const proto::ServerMessage& message) {
  std::lock_guard lock(sink_mutex_);
  sink_(message);
}

StreamPublisher::StreamPublisher(Sink sink, StreamPublisherOptions options)
    : sink_(std::move(sink)), options_(std::move(options)) {}

void StreamPublisher::sendHello(const PinholeCamera& c) {
  if (hello_sent_) return;
  // What a viewer needs to read the stream: the classes, and the camera (known once SLAM
  // has its first keyframe). The server adds its version and the session id.
  proto::ServerMessage message;
  proto::Hello& hello = *message.mutable_hello();
  hello.set_class_set(classes_.name);
  for (const ClassInfo& cls : classes_.classes) {
    proto::ClassInfo& info = *hello.add_classes();
    info.set_name(cls.name);
    info.set_rgb((uint32_t{cls.rgb[0]} << 16) | (uint32_t{cls.rgb[1]} << 8) | cls.rgb[2]);
  }
  proto::Camera& camera = *hello.mutable_camera();
  camera.set_width(static_cast<uint32_t>(c.width));
  camera.set_height(static_cast<uint32_t>(c.height));
  camera.set_fx(c.fx), camera.set_fy(c.fy);
  camera.set_cx(c.cx), camera.set_cy(c.cy);
  send(message);
  hello_sent_ = true;
}

void StreamPublisher::keyframeShown(int keyframe, double timestamp, bool fused) {
  if (options_.live_clock == nullptr) return;
  const double ms = options_.live_clock->millisecondsSince(timestamp);
  std::lock_guard lock(mutex_);
  if (shown_.insert(keyframe).second) keyframe_latency_.add(ms);
  if (fused) fused_latency_.add(ms);
}

void StreamPublisher::keyframePreviewed(const pipeline::KeyframePreviewData& p) {
  sendHello(p.camera);
  map::ChunkPoints points = geometryOf(p.points);
  points.label.assign(p.labels.begin(), p.labels.end());
  points.confidence.reserve(p.confidences.size());
  for (const float c : p.confidences) points.confidence.push_back(confidenceByte(c));
  map::ChunkCodecOptions codec = options_.codec;
  codec.decoded_order = false;  // no label update refers to a provisional chunk
  proto::ServerMessage message =
      chunkMessage(p.keyframe, ++revisions_[p.keyframe], p.world_from_keyframe,
                   map::encodeChunk(points, codec).bytes, p.points.size(), p.timestamp);
  message.mutable_chunk()->set_provisional(true);
  send(message);
  keyframeShown(p.keyframe, p.timestamp, false);
}

void StreamPublisher::keyframeAdded(const pipeline::KeyframeChunkData& c) {
  sendHello(c.camera);
  // The chunk goes out with its fused labels, from the labelsUpdated(Fused) that follows.
  Chunk chunk;
  chunk.first = c.first;
  chunk.size = c.points.size();
  chunk.world_from_keyframe = c.world_from_keyframe;
  chunk.timestamp = c.timestamp;
  chunk.points = geometryOf(c.points);
  chunk.revision = ++revisions_[c.keyframe];
  chunks_[c.keyframe] = std::move(chunk);
  {
    std::lock_guard lock(mutex_);
    points_ += c.points.size();
    ++keyframes_;
  }
  sendPreview(c);
}

void StreamPublisher::frameTracked(const slam::FrameRecord& record) {
  proto::ServerMessage message;
  proto::TrackedFrame& out = *message.mutable_tracked();
  out.set_frame_index(static_cast<uint64_t>(record.index));
  out.set_t_s(record.timestamp);
  out.set_tracking(slam::stateName(record.state));
  if (record.hasPose()) {
    out.set_has_pose(true);
    *out.mutable_world_from_camera() = toProto(Sim3(record.raw_world_from_frame));
    out.set_keyframe_id(static_cast<uint32_t>(record.keyframe));
  }
  {
    std::lock_guard lock(mutex_);
    // The initialiser tracks its buffered frames again once it has a map: count each once.
    const auto index = static_cast<size_t>(std::max(record.index, 0));
    if (posed_.size() <= index) posed_.resize(index + 1, false);
    if (record.hasPose() && !posed_[index]) {
      posed_[index] = true;
      ++frames_tracked_;
      if (options_.live_clock != nullptr)
        pose_latency_.add(options_.live_clock->millisecondsSince(record.timestamp));
    }
    tracking_ = out.tracking();
  }
  send(message);
}

void StreamPublisher::frameDropped() {
  std::lock_guard lock(mutex_);
  ++frames_dropped_;
}

uint64_t StreamPublisher::framesDropped() const {
  std::lock_guard lock(mutex_);
  return frames_dropped_;
}

void StreamPublisher::sendChunk(int keyframe, Chunk& chunk, std::span<const uint32_t> labels,
                                std::span<const float> confidences) {
  map::ChunkPoints& points = chunk.points;
  points.label.resize(chunk.size);
  points.confidence.resize(chunk.size);
  for (size_t i = 0; i < chunk.size; ++i) {
    points.label[i] = static_cast<uint8_t>(labels[chunk.first + i]);
    points.confidence[i] = confidenceByte(confidences[chunk.first + i]);
  }
  map::EncodedChunk encoded = map::encodeChunk(points, options_.codec);
  chunk.decoded_order = std::move(encoded.decoded_order);
  auto& sent_labels = chunk.sent_labels[0];
  auto& sent_confidences = chunk.sent_confidences[0];
  sent_labels.resize(chunk.size), sent_confidences.resize(chunk.size);
  for (size_t d = 0; d < chunk.size; ++d) {
    sent_labels[d] = static_cast<char>(points.label[chunk.decoded_order[d]]);
    sent_confidences[d] = static_cast<char>(points.confidence[chunk.decoded_order[d]]);
  }
  chunk.points = {};
  send(chunkMessage(keyframe, chunk.revision, chunk.world_from_keyframe, std::move(encoded.bytes),
                    chunk.size, chunk.timestamp));
  keyframeShown(keyframe, chunk.timestamp, true);
}

void StreamPublisher::labelsUpdated(pipeline::LabelLayer layer, std::span<const uint32_t> labels,
                                    std::span<const float> confidences) {
  const int index = layer == pipeline::LabelLayer::Crf ? 1 : 0;
  std::string new_labels, new_confidences;
  for (auto& [keyframe, chunk] : chunks_) {
    if (chunk.first + chunk.size > labels.size()) continue;  // not in this map (cannot happen)
    if (chunk.decoded_order.empty() && chunk.size > 0) {
      sendChunk(keyframe, chunk, labels, confidences);
      if (index == 0) continue;  // the chunk carries them
    }
    new_labels.resize(chunk.size), new_confidences.resize(chunk.size);
    for (size_t d = 0; d < chunk.size; ++d) {
      const uint64_t i = chunk.first + chunk.decoded_order[d];
      new_labels[d] = static_cast<char>(labels[i]);
      new_confidences[d] = static_cast<char>(confidenceByte(confidences[i]));
    }
    if (new_labels == chunk.sent_labels[index] && new_confidences == chunk.sent_confidences[index])
      continue;
    chunk.sent_labels[index] = new_labels;
    chunk.sent_confidences[index] = new_confidences;
    proto::ServerMessage message;
    proto::LabelUpdate& out = *message.mutable_labels();
    out.set_keyframe_id(static_cast<uint32_t>(keyframe));
    out.set_revision(chunk.revision);
    out.set_layer(index == 1 ? proto::LabelUpdate::CRF : proto::LabelUpdate::FUSED);
    out.set_labels(new_labels);
    out.set_confidences(new_confidences);
    send(message);
  }
}

void StreamPublisher::posesUpdated(const std::vector<slam::KeyframePose>& poses) {
  proto::ServerMessage message;
  proto::PoseUpdate& out = *message.mutable_poses();
  for (const slam::KeyframePose& pose : poses) {
    if (!chunks_.contains(pose.id)) continue;  // a keyframe not (yet) in the map
    proto::KeyframePose& p = *out.add_keyframes();
    p.set_keyframe_id(static_cast<uint32_t>(pose.id));
    *p.mutable_world_from_keyframe() = toProto(pose.world_from_keyframe);
  }
  if (out.keyframes_size() > 0) send(message);
}

void StreamPublisher::mapReset() {
  chunks_.clear();
  revisions_.clear();
  {
    std::lock_guard lock(mutex_);
    shown_.clear();
    points_ = 0;
    keyframes_ = 0;
  }
  proto::ServerMessage message;
  message.mutable_reset()->set_reason("tracking was lost; mapping starts again");
  send(message);
}

void StreamPublisher::sendPreview(const pipeline::KeyframeChunkData& c) {
  if (c.image.empty() || c.labels.empty()) return;
  const cv::Mat segmentation = colourLabels(c.labels, classes_);
  if (!options_.preview_dir.empty()) {
    const std::string stem = (options_.preview_dir / std::to_string(c.keyframe)).string();
    writeFileAtomically(stem + ".jpg", encodeImage(".jpg", c.image));
    writeFileAtomically(stem + "_segmentation.png", encodeImage(".png", segmentation));
  }
  const double scale = std::min(
      1.0, options_.preview_size / static_cast<double>(std::max(c.image.cols, c.image.rows)));
  cv::Mat image = c.image, labels = segmentation;
  if (scale < 1.0) {
    cv::resize(c.image, image, {}, scale, scale, cv::INTER_AREA);
    cv::resize(segmentation, labels, image.size(), 0, 0, cv::INTER_NEAREST);
  }
  proto::ServerMessage message;
  proto::FramePreview& out = *message.mutable_preview();
  out.set_keyframe_id(static_cast<uint32_t>(c.keyframe));
  // JPEG for both: one mime type per message, and the colour-coded labels survive it well
  // enough for a thumbnail (the full-size PNG is in the session's files).
  out.set_mime_type("image/jpeg");
  out.set_image(encodeImage(".jpg", image));
  out.set_segmentation(encodeImage(".jpg", labels));
  send(message);
}

void StreamPublisher::progress(int frames_read, int frames_total) {
  const auto now = std::chrono::steady_clock::now();
  {
    std::lock_guard lock(mutex_);
    frames_read_ = frames_read;
    frames_total_ = frames_total;
    if (std::chrono::duration<double>(now - last_status_).count() < options_.status_interval_s)
      return;
    last_status_ = now;
  }
  sendStatus(proto::SessionStatus::RUNNING, "", {});
}

void StreamPublisher::calibrated(const Calibration& calibration) {
  {
    std::lock_guard lock(mutex_);
    calibration_ = calibration.source;
  }
  sendStatus(proto::SessionStatus::RUNNING, "", {});  // a self-calibration took a while
}

void StreamPublisher::finalStatus(proto::SessionStatus::State state, const std::string& error,
                                  const std::vector<std::string>& warnings) {
  sendStatus(state, error, warnings);
}

proto::ServerMessage StreamPublisher::statusMessage(
    proto::SessionStatus::State state, const std::string& error,
    const std::vector<std::string>& warnings) const {
  proto::ServerMessage message;
  proto::SessionStatus& s = *message.mutable_status();
  {
    std::lock_guard lock(mutex_);
    s.set_state(state);
    s.set_frames_read(static_cast<uint64_t>(frames_read_));
    s.set_frames_tracked(static_cast<uint64_t>(frames_tracked_));
    s.set_tracking(tracking_);
    s.set_calibration(calibration_);
    s.set_frames_dropped(frames_dropped_);
    for (const auto& [stage, samples] :
         {std::pair{"pose", &pose_latency_}, std::pair{"keyframe", &keyframe_latency_},
          std::pair{"fused", &fused_latency_}}) {
      if (samples->count() == 0) continue;
      proto::StageLatency& latency = *s.add_latencies();
      latency.set_stage(stage);
      latency.set_median_ms(samples->percentile(50));
      latency.set_p95_ms(samples->percentile(95));
      latency.set_samples(static_cast<uint32_t>(samples->count()));
    }
    s.set_frames_total(frames_total_ > 0 ? static_cast<uint64_t>(frames_total_) : 0);
    s.set_keyframes(static_cast<uint32_t>(keyframes_));
    s.set_points(points_);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (seconds > 0) {
      proto::StageRate& tracking = *s.add_rates();
      tracking.set_stage("tracking");
      tracking.set_fps(frames_read_ / seconds);
      proto::StageRate& segmentation = *s.add_rates();
      segmentation.set_stage("segmentation");
      segmentation.set_fps(static_cast<double>(keyframes_) / seconds);
    }
  }
  s.set_error(error);
  for (const std::string& w : warnings) s.add_warnings(w);
  return message;
}

void StreamPublisher::sendStatus(proto::SessionStatus::State state, const std::string& error,
                                 const std::vector<std::string>& warnings) {
  const proto::ServerMessage message = statusMessage(state, error, warnings);
  send(message);
}

}  // namespace semap::stream
