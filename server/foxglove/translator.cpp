#include "foxglove/translator.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "foxglove/CompressedImage.pb.h"
#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/PointCloud.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "foxglove/clock.h"

namespace semap::foxglove {
namespace {

// How far a frustum reaches, in map units: a drawing, not a measurement.
constexpr double kFrustumDepth = 0.2;

Sim3 sim3Of(const proto::Sim3& p) {
  return Sim3(Eigen::Quaterniond(p.qw(), p.qx(), p.qy(), p.qz()), {p.tx(), p.ty(), p.tz()},
              p.scale());
}

void setTransform(::foxglove::FrameTransform* t, std::string_view child, const Sim3& pose,
                  uint64_t time_ns) {
  setTimestamp(t->mutable_timestamp(), time_ns);
  t->set_parent_frame_id(std::string(kWorldFrame));
  t->set_child_frame_id(std::string(child));
  t->mutable_translation()->set_x(pose.translation().x());
  t->mutable_translation()->set_y(pose.translation().y());
  t->mutable_translation()->set_z(pose.translation().z());
  t->mutable_rotation()->set_x(pose.rotation().x());
  t->mutable_rotation()->set_y(pose.rotation().y());
  t->mutable_rotation()->set_z(pose.rotation().z());
  t->mutable_rotation()->set_w(pose.rotation().w());
}

void addField(::foxglove::PointCloud& cloud, const char* name, uint32_t offset,
              ::foxglove::PackedElementField::NumericType type) {
  ::foxglove::PackedElementField& f = *cloud.add_fields();
  f.set_name(name);
  f.set_offset(offset);
  f.set_type(type);
}

void setPoint(::foxglove::Point3* p, const Eigen::Vector3d& v) {
  p->set_x(v.x());
  p->set_y(v.y());
  p->set_z(v.z());
}

void setColor(::foxglove::Color* c, double r, double g, double b) {
  c->set_r(r);
  c->set_g(g);
  c->set_b(b);
  c->set_a(1);
}

// "running" for RUNNING: the wire enum's own names, lower case (a status not yet set is queued).
std::string stateName(proto::SessionStatus::State state) {
  if (state == proto::SessionStatus::STATE_UNSPECIFIED) return "queued";
  std::string name = proto::SessionStatus::State_Name(state);
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return name;
}

// The image format CompressedImage names ("jpeg", "png") from a MIME type.
std::string formatOf(const std::string& mime_type) {
  const size_t slash = mime_type.find('/');
  return slash == std::string::npos ? mime_type : mime_type.substr(slash + 1);
}

}  // namespace

std::vector<Message> Translator::translate(const proto::ServerMessage& m, uint64_t time_ns) {
  std::vector<Message> out;
  switch (m.body_case()) {
    case proto::ServerMessage::kHello:
      hello_ = m.hello();
      status_message_ = status(time_ns);
      out.push_back(*status_message_);
      break;
    case proto::ServerMessage::kStatus:
      status_ = m.status();
      status_message_ = status(time_ns);
      out.push_back(*status_message_);
      break;
    case proto::ServerMessage::kChunk:
      onChunk(m.chunk(), time_ns, out);
      break;
    case proto::ServerMessage::kLabels:
      onLabels(m.labels(), time_ns, out);
      break;
    case proto::ServerMessage::kPoses:
      onPoses(m.poses(), time_ns, out);
      break;
    case proto::ServerMessage::kPreview:
      onPreview(m.preview(), time_ns, out);
      break;
    case proto::ServerMessage::kTracked:
      onTracked(m.tracked(), time_ns, out);
      break;
    case proto::ServerMessage::kReset:
      // The chunks' frames stay in the tree; the scene drawn from them goes.
      chunks_.clear();
      scene_ = scene(time_ns);
      out.push_back(*scene_);
      break;
    default:
      break;
  }
  return out;
}

std::vector<Message> Translator::current() const {
  std::vector<Message> out;
  if (status_message_) out.push_back(*status_message_);
  if (transforms_) out.push_back(*transforms_);
  for (const auto& [id, chunk] : chunks_) out.push_back(chunk.cloud);
  for (const auto* m : {&scene_, &image_, &segmentation_})
    if (*m) out.push_back(**m);
  return out;
}

void Translator::onChunk(const proto::KeyframeChunk& c, uint64_t time_ns,
                         std::vector<Message>& out) {
  Chunk& chunk = chunks_[c.keyframe_id()];
  chunk.revision = c.revision();
  chunk.points = map::decodeChunk(c.draco());
  chunk.crf_label.assign(chunk.points.size(), kNoLabel);
  chunk.world_from_keyframe = sim3Of(c.world_from_keyframe());
  transforms_ = transforms(time_ns);
  out.push_back(*transforms_);
  chunk.cloud = cloudOf(c.keyframe_id(), chunk, time_ns);
  out.push_back(chunk.cloud);
  scene_ = scene(time_ns);
  out.push_back(*scene_);
}

void Translator::onLabels(const proto::LabelUpdate& l, uint64_t time_ns,
                          std::vector<Message>& out) {
  const auto it = chunks_.find(l.keyframe_id());
  // Labels of a chunk since replaced (or gone with a reset) were superseded on the way.
  if (it == chunks_.end() || it->second.revision != l.revision()) return;
  Chunk& chunk = it->second;
  if (l.labels().size() != chunk.points.size() ||
      (!l.confidences().empty() && l.confidences().size() != chunk.points.size()))
    throw std::runtime_error("labels for keyframe " + std::to_string(l.keyframe_id()) +
                             " do not fit its " + std::to_string(chunk.points.size()) + " points");
  const auto* labels = reinterpret_cast<const uint8_t*>(l.labels().data());
  if (l.layer() == proto::LabelUpdate::CRF) {
    chunk.crf_label.assign(labels, labels + l.labels().size());
  } else {
    chunk.points.label.assign(labels, labels + l.labels().size());
    const auto* confidences = reinterpret_cast<const uint8_t*>(l.confidences().data());
    if (!l.confidences().empty())
      chunk.points.confidence.assign(confidences, confidences + l.confidences().size());
  }
  chunk.cloud = cloudOf(l.keyframe_id(), chunk, time_ns);
  out.push_back(chunk.cloud);
}

void Translator::onPoses(const proto::PoseUpdate& p, uint64_t time_ns, std::vector<Message>& out) {
  for (const proto::KeyframePose& k : p.keyframes()) {
    const auto it = chunks_.find(k.keyframe_id());
    if (it != chunks_.end()) it->second.world_from_keyframe = sim3Of(k.world_from_keyframe());
  }
  if (!p.trajectory().empty())
    world_from_camera_ = sim3Of(p.trajectory().rbegin()->world_from_camera());
  transforms_ = transforms(time_ns);
  out.push_back(*transforms_);
  // A frame transform has no scale: the cloud carries its keyframe's, so a new one redraws it.
  for (auto& [id, chunk] : chunks_) {
    const double scale = chunk.world_from_keyframe.scale();
    if (std::abs(scale - chunk.sent_scale) > 1e-9 * std::abs(scale)) {
      chunk.cloud = cloudOf(id, chunk, time_ns);
      out.push_back(chunk.cloud);
    }
  }
  scene_ = scene(time_ns);
  out.push_back(*scene_);
}

// The camera as each frame is tracked: one transform, world -> camera (the tracking-chained
// pose); a late subscriber gets it with the rest of the tree.
void Translator::onTracked(const proto::TrackedFrame& t, uint64_t time_ns,
                           std::vector<Message>& out) {
  if (!t.has_pose()) return;
  world_from_camera_ = sim3Of(t.world_from_camera());
  transforms_ = transforms(time_ns);
  ::foxglove::FrameTransforms m;
  setTransform(m.add_transforms(), kCameraFrame, *world_from_camera_, time_ns);
  out.push_back({Channel::kTransforms, time_ns, m.SerializeAsString()});
}

void Translator::onPreview(const proto::FramePreview& p, uint64_t time_ns,
                           std::vector<Message>& out) {
  const auto image = [&](const std::string& bytes, Channel channel) {
    ::foxglove::CompressedImage m;
    setTimestamp(m.mutable_timestamp(), time_ns);
    m.set_frame_id(keyframeFrame(p.keyframe_id()));
    m.set_data(bytes);
    m.set_format(formatOf(p.mime_type()));
    return Message{channel, time_ns, m.SerializeAsString()};
  };
  image_ = image(p.image(), Channel::kImage);
  out.push_back(*image_);
  if (!p.segmentation().empty()) {
    segmentation_ = image(p.segmentation(), Channel::kSegmentation);
    out.push_back(*segmentation_);
  }
}

Message Translator::cloudOf(uint32_t id, Chunk& chunk, uint64_t time_ns) const {
  using Type = ::foxglove::PackedElementField;
  using L = PointLayout;
  ::foxglove::PointCloud cloud;
  setTimestamp(cloud.mutable_timestamp(), time_ns);
  cloud.set_frame_id(keyframeFrame(id));
  cloud.mutable_pose()->mutable_orientation()->set_w(1);
  cloud.set_point_stride(L::kStride);
  addField(cloud, "x", L::kX, Type::FLOAT32);
  addField(cloud, "y", L::kY, Type::FLOAT32);
  addField(cloud, "z", L::kZ, Type::FLOAT32);
  addField(cloud, "confidence", L::kConfidence, Type::FLOAT32);
  addField(cloud, "red", L::kRed, Type::UINT8);
  addField(cloud, "green", L::kGreen, Type::UINT8);
  addField(cloud, "blue", L::kBlue, Type::UINT8);
  addField(cloud, "label", L::kLabel, Type::UINT8);
  addField(cloud, "crf_label", L::kCrfLabel, Type::UINT8);
  addField(cloud, "dynamic", L::kDynamic, Type::UINT8);
  const map::ChunkPoints& p = chunk.points;
  const auto scale = static_cast<float>(chunk.world_from_keyframe.scale());
  std::string data(p.size() * L::kStride, '\0');
  for (size_t i = 0; i < p.size(); ++i) {
    char* point = data.data() + i * L::kStride;
    const float values[4] = {scale * p.position[i].x(), scale * p.position[i].y(),
                             scale * p.position[i].z(), p.confidence[i] / 255.0f};
    std::memcpy(point, values, sizeof(values));
    const uint8_t bytes[6] = {p.rgb[i][0], p.rgb[i][1],        p.rgb[i][2],
                              p.label[i],  chunk.crf_label[i], p.dynamic[i]};
    std::memcpy(point + L::kRed, bytes, sizeof(bytes));
  }
  cloud.set_data(std::move(data));
  chunk.sent_scale = chunk.world_from_keyframe.scale();
  return {Channel::kMap, time_ns, cloud.SerializeAsString(), id};
}

// The stream's newest camera pose, else the newest keyframe's: where the camera was last seen.
std::optional<Sim3> Translator::cameraPose() const {
  if (world_from_camera_) return world_from_camera_;
  if (chunks_.empty()) return std::nullopt;
  return chunks_.rbegin()->second.world_from_keyframe;
}

Message Translator::transforms(uint64_t time_ns) const {
  ::foxglove::FrameTransforms m;
  for (const auto& [id, chunk] : chunks_)
    setTransform(m.add_transforms(), keyframeFrame(id), chunk.world_from_keyframe, time_ns);
  if (const auto camera = cameraPose())
    setTransform(m.add_transforms(), kCameraFrame, *camera, time_ns);
  return {Channel::kTransforms, time_ns, m.SerializeAsString()};
}

// The keyframes' path through the map (in id order, the order SLAM made them) and the
// camera's frustum, each an entity that replaces its previous version.
Message Translator::scene(uint64_t time_ns) const {
  ::foxglove::SceneUpdate update;
  ::foxglove::SceneEntity& path = *update.add_entities();
  setTimestamp(path.mutable_timestamp(), time_ns);
  path.set_frame_id(std::string(kWorldFrame));
  path.set_id("keyframe_path");
  ::foxglove::LinePrimitive& line = *path.add_lines();
  line.set_type(::foxglove::LinePrimitive::LINE_STRIP);
  line.set_thickness(2);
  line.set_scale_invariant(true);
  line.mutable_pose()->mutable_orientation()->set_w(1);
  setColor(line.mutable_color(), 1.0, 0.6, 0.1);
  for (const auto& [id, chunk] : chunks_)
    setPoint(line.add_points(), chunk.world_from_keyframe.translation());

  const proto::Camera& camera = hello_.camera();
  if (cameraPose() && camera.fx() > 0 && camera.fy() > 0) {
    ::foxglove::SceneEntity& frustum = *update.add_entities();
    setTimestamp(frustum.mutable_timestamp(), time_ns);
    frustum.set_frame_id(std::string(kCameraFrame));
    frustum.set_id("camera_frustum");
    frustum.set_frame_locked(true);
    ::foxglove::LinePrimitive& lines = *frustum.add_lines();
    lines.set_type(::foxglove::LinePrimitive::LINE_LIST);
    lines.set_thickness(2);
    lines.set_scale_invariant(true);
    lines.mutable_pose()->mutable_orientation()->set_w(1);
    setColor(lines.mutable_color(), 1.0, 1.0, 1.0);
    // The image's corners at kFrustumDepth, joined to the centre and to each other.
    const double w = camera.width(), h = camera.height();
    const std::array<Eigen::Vector3d, 4> corners{{{0, 0, 1}, {w, 0, 1}, {w, h, 1}, {0, h, 1}}};
    std::array<Eigen::Vector3d, 4> at{};
    for (size_t i = 0; i < 4; ++i)
      at[i] = kFrustumDepth * Eigen::Vector3d((corners[i].x() - camera.cx()) / camera.fx(),
                                              (corners[i].y() - camera.cy()) / camera.fy(), 1);
    for (size_t i = 0; i < 4; ++i) {
      setPoint(lines.add_points(), Eigen::Vector3d::Zero());
      setPoint(lines.add_points(), at[i]);
      setPoint(lines.add_points(), at[i]);
      setPoint(lines.add_points(), at[(i + 1) % 4]);
    }
  }
  return {Channel::kScene, time_ns, update.SerializeAsString()};
}

Message Translator::status(uint64_t time_ns) const {
  nlohmann::json classes = nlohmann::json::array();
  for (const proto::ClassInfo& c : hello_.classes()) {
    char color[8];
    std::snprintf(color, sizeof(color), "#%06x", c.rgb() & 0xffffffu);
    classes.push_back({{"name", c.name()}, {"color", color}});
  }
  nlohmann::json warnings = nlohmann::json::array();
  for (const std::string& w : status_.warnings()) warnings.push_back(w);
  const nlohmann::json j{{"session_id", hello_.session_id()},
                         {"state", stateName(status_.state())},
                         {"frames_read", status_.frames_read()},
                         {"frames_total", status_.frames_total()},
                         {"frames_tracked", status_.frames_tracked()},
                         {"keyframes", status_.keyframes()},
                         {"points", status_.points()},
                         {"tracking", status_.tracking()},
                         {"calibration", status_.calibration()},
                         {"error", status_.error()},
                         {"warnings", warnings},
                         {"class_set", hello_.class_set()},
                         {"classes", classes}};
  return {Channel::kStatus, time_ns, j.dump()};
}

}  // namespace semap::foxglove
