#include "service/session_manager.h"

#include <algorithm>
#include <array>
#include <fstream>
#include <random>
#include <set>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/log.h"
#include "core/paths.h"
#include "semantics/model_manifest.h"
#include "service/api_paths.h"
#include "service/refusal.h"

namespace semap::service {
namespace fs = std::filesystem;

struct SessionManager::Running {
  std::unique_ptr<WorkerProcess> worker;
  proto::SessionStatus last_status;
  bool reported_failure = false;
  bool deleted = false;
  bool live = false;  // a live camera's: outside max_running, under max_live
  double last_saved = 0;
};

namespace {

// The finished session's files in DIR/map that the API serves and a description lists.
constexpr std::array<std::string_view, 7> kSnapshotFiles{
    "map.ply",       "map.drc",     "map.mcap", "trajectory.txt",
    "keyframes.txt", "report.json", "eval.json"};

// A live session's frames as its worker recorded them (served with the snapshot's files).
constexpr std::string_view kLiveRecording = "live.avi";

// Progress reaches the catalog at most this often (status messages come 4 times a second).
constexpr double kSaveIntervalS = 1.0;

std::string newId() {
  static std::mutex mutex;
  static std::mt19937_64 random{std::random_device{}()};
  std::lock_guard lock(mutex);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id;
  uint64_t bits = random();
  for (int i = 0; i < 12; ++i, bits >>= 4) id += kHex[bits & 15];
  return id;
}

// The protocol numbers its states as store::SessionState does (a test holds them together).
proto::SessionStatus::State protoState(store::SessionState state) {
  return static_cast<proto::SessionStatus::State>(static_cast<int>(state));
}

nlohmann::json progressJson(const proto::SessionStatus& s) {
  nlohmann::json fps = nlohmann::json::object();
  for (const proto::StageRate& r : s.rates()) fps[r.stage()] = r.fps();
  nlohmann::json warnings = nlohmann::json::array();
  for (const std::string& w : s.warnings()) warnings.push_back(w);
  nlohmann::json out = {{"frames_read", s.frames_read()},
                        {"frames_total", s.frames_total()},
                        {"frames_tracked", s.frames_tracked()},
                        {"keyframes", s.keyframes()},
                        {"points", s.points()},
                        {"fps", fps},
                        {"warnings", warnings}};
  if (!s.tracking().empty()) out["tracking"] = s.tracking();
  if (!s.calibration().empty()) out["calibration"] = s.calibration();
  // A live session's.
  if (s.frames_dropped() > 0) out["frames_dropped"] = s.frames_dropped();
  if (s.latencies_size() > 0) {
    nlohmann::json& latency = out["latency_ms"];
    for (const proto::StageLatency& l : s.latencies())
      latency[l.stage()] = {
          {"median_ms", l.median_ms()}, {"p95_ms", l.p95_ms()}, {"samples", l.samples()}};
  }
  return out;
}

// The upload's extension from the name the user gave ("clip.mp4" -> ".mp4"), so that tools
// looking at the file see what it is; ".video" when there is none or it looks odd.
// Bytes in the regular files under `dir` (what a disk quota counts); unreadable entries count 0.
uint64_t directorySize(const fs::path& dir) {
  uint64_t total = 0;
  std::error_code ec;
  for (auto it =
           fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    std::error_code size_error;
    if (it->is_regular_file(size_error)) {
      const uint64_t size = it->file_size(size_error);
      if (!size_error) total += size;
    }
  }
  return total;
}

std::string uploadExtension(const std::string& name) {
  const std::string ext = fs::path(name).extension().string();
  if (ext.size() < 2 || ext.size() > 6) return ".video";
  for (size_t i = 1; i < ext.size(); ++i)
    if (!std::isalnum(static_cast<unsigned char>(ext[i]))) return ".video";
  return ext;
}

// Removes a file or folder when it goes out of scope, unless `path` was cleared: what a
// refused request had put on disk.
struct RemoveOnError {
  fs::path path;
  ~RemoveOnError() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};

// The catalog entry of a job that has just been queued.
store::SessionRecord queuedRecord(const stream::Job& job) {
  store::SessionRecord record;
  record.id = job.id;
  record.name = job.name;
  record.state = store::SessionState::Queued;
  record.created_at = record.updated_at = store::unixNow();
  record.job = job.toJson();
  return record;
}

}  // namespace

void ManagerOptions::validate() const {
  if (data_dir.empty()) throw std::invalid_argument("sessions: no data directory");
  if (max_running < 1 || max_running > 64)
    throw std::invalid_argument("sessions: max_running must be in [1, 64]");
  if (max_queued < 0) throw std::invalid_argument("sessions: max_queued must not be negative");
  if (max_live < 0 || max_live > 64)
    throw std::invalid_argument("sessions: max_live must be in [0, 64]");
  if (worker.max_seconds < 0) throw std::invalid_argument("sessions: negative worker time limit");
  if (demo_frames < 10) throw std::invalid_argument("sessions: demo_frames below 10");
}

SessionManager::SessionManager(ManagerOptions options, std::string server_version)
    : options_(std::move(options)),
      server_version_(std::move(server_version)),
      catalog_((options_.validate(), fs::create_directories(options_.data_dir / "sessions"),
                fs::create_directories(options_.data_dir / "uploads"),
                options_.data_dir / "semap.db")) {
  for (const std::string& id : catalog_.interruptRunning("the server stopped while it ran"))
    log::warn("sessions", "session " + id + " was interrupted by a server stop");
  // Bodies that were arriving when the server stopped are of no use.
  for (const fs::directory_entry& e : fs::directory_iterator(options_.data_dir / "uploads"))
    fs::remove_all(e.path());
  std::lock_guard lock(mutex_);
  for (const store::SessionRecord& r : catalog_.list())
    if (r.state == store::SessionState::Queued) queue_.push_back(r.id);
  if (options_.demo) startDemo();
  scheduleLocked();
}

SessionManager::~SessionManager() {
  std::unique_lock lock(mutex_);
  stopping_ = true;
  queue_.clear();
  for (auto& [id, running] : running_) running->worker->terminate();
  // A worker asked to stop writes what it mapped; give it a moment, then kill it.
  if (!idle_.wait_for(lock, std::chrono::seconds(10), [&] { return running_.empty(); })) {
    for (auto& [id, running] : running_) running->worker->kill();
    idle_.wait(lock, [&] { return running_.empty(); });
  }
  std::vector<std::unique_ptr<WorkerProcess>> finished = std::move(finished_);
  lock.unlock();
  finished.clear();  // joins the reading threads
}

fs::path SessionManager::sessionDir(const std::string& id) const {
  return options_.data_dir / "sessions" / id;
}

fs::path SessionManager::newUploadFile() {
  return options_.data_dir / "uploads" / (newId() + ".upload");
}

void SessionManager::startDemo() {
  for (store::SessionRecord& r : catalog_.list()) {
    if (!r.job.value("synthesize", false)) continue;
    // There is one already; one that a server stop interrupted runs again.
    if (r.state == store::SessionState::Interrupted) {
      r.state = store::SessionState::Queued;
      r.error.clear();
      r.updated_at = store::unixNow();
      catalog_.update(r);
      queue_.push_back(r.id);
    }
    return;
  }
  stream::Job job;
  job.id = "demo";
  job.name = "demo: a synthetic room";
  job.input = options_.data_dir / "demo";
  job.synthesize = true;
  job.synthesize_frames = options_.demo_frames;
  job.device = options_.device;
  fs::create_directories(sessionDir(job.id));
  writeFileAtomically(sessionDir(job.id) / "job.json", job.toJson().dump(2));
  catalog_.insert(queuedRecord(job));
  queue_.push_back(job.id);
}

nlohmann::json SessionManager::createFromUpload(const fs::path& file,
                                                const UploadRequest& request) {
  RemoveOnError upload{file};
  std::error_code ec;
  if (fs::file_size(file, ec) == 0 || ec)
    throw Refusal(RefusalKind::BadInput, "empty_body",
                  "the request body is empty: send the video as the body");
  makeRoom(0);  // the upload is in the data directory already (its size may not have been known)

  stream::Job job = newJob(request, "upload");
  nlohmann::json probe;
  try {
    probe = nlohmann::json::parse(runHelper(
        options_.executable, {"worker", "--probe", file.string()}, options_.probe_timeout_s));
  } catch (const std::exception& e) {
    throw Refusal(RefusalKind::BadInput, "not_a_video",
                  std::string("the upload is not a video semap can read: ") + e.what());
  }

  const fs::path dir = sessionDir(job.id);
  fs::create_directories(dir);
  RemoveOnError session_dir{dir};
  job.input = dir / ("upload" + uploadExtension(job.name));
  fs::rename(file, job.input);
  upload.path.clear();
  setCalibration(job, request.calibration, probe.at("width").get<int>(),
                 probe.at("height").get<int>());
  job.validate();
  writeFileAtomically(dir / "job.json", job.toJson().dump(2));

  store::SessionRecord record = queuedRecord(job);
  record.progress = {{"frames_read", 0}, {"frames_total", probe.value("frames", 0)}};
  std::lock_guard lock(mutex_);
  if (stopping_) throw Refusal(RefusalKind::Busy, "stopping", "the server is stopping");
  if (static_cast<int>(queue_.size()) >= options_.max_queued)
    throw Refusal(RefusalKind::Busy, "queue_full",
                  "too many sessions are waiting; try again later");
  catalog_.insert(record);
  session_dir.path.clear();
  log::info("sessions", "session " + job.id + " queued: " + job.name);
  queueLocked(job.id);
  return describe(record);
}

stream::Job SessionManager::newJob(const UploadRequest& request, const std::string& kind) const {
  stream::Job job;
  job.id = newId();
  job.name = request.name.empty() ? kind + " " + job.id : request.name;
  job.device = options_.device;
  if (!request.crf.empty()) job.crf = request.crf;
  if (request.crf_every > 0) job.crf_every = request.crf_every;
  job.max_frames = request.max_frames;
  job.classes = request.classes;
  job.model = request.model.empty() ? semantics::kDefaultModel : request.model;
  try {
    semantics::findModel(job.model);
  } catch (const std::exception& e) {
    throw Refusal(RefusalKind::BadInput, "unknown_model", e.what());
  }
  return job;
}

void SessionManager::setCalibration(stream::Job& job, const std::string& calibration, int width,
                                    int height) const {
  if (calibration.empty()) return;
  if (calibration.front() == '{') {
    const fs::path file = sessionDir(job.id) / "calib.json";
    writeFileAtomically(file, calibration);
    job.calibration = file.string();
  } else {
    job.calibration = calibration;  // a preset (net checked the name)
  }
  try {
    resolveCalibration(job.calibration, job.input, width, height);
  } catch (const std::exception& e) {
    throw Refusal(RefusalKind::BadInput, "bad_calibration", e.what());
  }
}

LiveSession SessionManager::startLive(const LiveRequest& request) {
  stream::Job job = newJob(request.session, "live");
  job.live = stream::Job::Live{request.width, request.height, request.fps > 0 ? request.fps : 15};
  const fs::path dir = sessionDir(job.id);
  fs::create_directories(dir);
  RemoveOnError session_dir{dir};
  job.input = dir / kLiveRecording;  // the worker records the frames here
  setCalibration(job, request.session.calibration, request.width, request.height);
  try {
    job.validate();
  } catch (const std::invalid_argument& e) {
    throw Refusal(RefusalKind::BadInput, "bad_live_start", e.what());
  }
  writeFileAtomically(dir / "job.json", job.toJson().dump(2));

  std::lock_guard lock(mutex_);
  if (stopping_) throw Refusal(RefusalKind::Busy, "stopping", "the server is stopping");
  const int live = runningLocked(true);
  if (live >= options_.max_live)
    throw Refusal(RefusalKind::Busy, "too_many_live",
                  "the server maps " + std::to_string(live) +
                      " live cameras already, its limit; try again when one has finished");
  finished_.clear();
  store::SessionRecord record = queuedRecord(job);
  catalog_.insert(record);
  session_dir.path.clear();
  log::info("sessions", "live session " + job.id + " started: " + job.name);
  startLocked(job.id);
  const auto it = running_.find(job.id);
  if (it == running_.end())
    throw Refusal(RefusalKind::Busy, "worker_failed", "the session's worker could not start");
  it->second->live = true;
  try {
    return {job.id, relayLocked(job.id), it->second->worker->input()};
  } catch (const std::exception& e) {
    throw Refusal(RefusalKind::Busy, "worker_failed", e.what());
  }
}

int SessionManager::runningLocked(bool live) const {
  return static_cast<int>(std::count_if(running_.begin(), running_.end(),
                                        [live](const auto& e) { return e.second->live == live; }));
}

void SessionManager::queueLocked(const std::string& id) {
  // Workers that ended are destroyed here, never on their own threads (onExit runs on one).
  finished_.clear();
  queue_.push_back(id);
  if (const auto record = catalog_.get(id)) publishStatus(*record);
  scheduleLocked();
}

void SessionManager::scheduleLocked() {
  while (!stopping_ && !queue_.empty() && runningLocked(false) < options_.max_running) {
    const std::string id = queue_.front();
    queue_.pop_front();
    startLocked(id);
  }
}

void SessionManager::startLocked(const std::string& id) {
  std::optional<store::SessionRecord> record = catalog_.get(id);
  if (!record) return;
  auto running = std::make_unique<Running>();
  Running* r = running.get();
  running_[id] = std::move(running);
  const fs::path dir = sessionDir(id);
  try {
    fs::create_directories(dir / "previews");
    r->worker = std::make_unique<WorkerProcess>(
        options_.executable,
        std::vector<std::string>{"worker", "--job", (dir / "job.json").string()},
        dir / "worker.log", options_.worker,
        [this, id](const proto::ServerMessage& m) { onMessage(id, m); },
        [this, id](const WorkerExit& e) { onExit(id, e); });
  } catch (const std::exception& e) {
    running_.erase(id);
    setState(*record, store::SessionState::Failed,
             std::string("the worker could not start: ") + e.what());
    return;
  }
  setState(*record, store::SessionState::Running, "");
  log::info("sessions",
            "session " + id + " running (worker pid " + std::to_string(r->worker->pid()) + ")");
}

void SessionManager::setState(store::SessionRecord& record, store::SessionState state,
                              const std::string& error) {
  record.state = state;
  record.error = error;
  record.updated_at = store::unixNow();
  catalog_.update(record);
  publishStatus(record);
}

void SessionManager::publishStatus(const store::SessionRecord& record) {
  publishStatus(record, relayLocked(record.id));
}

void SessionManager::publishStatus(const store::SessionRecord& record,
                                   const std::shared_ptr<MapRelay>& relay) {
  proto::ServerMessage m;
  proto::SessionStatus& s = *m.mutable_status();
  s.set_state(protoState(record.state));
  const nlohmann::json& p = record.progress;
  s.set_frames_read(p.value("frames_read", uint64_t{0}));
  s.set_frames_total(p.value("frames_total", uint64_t{0}));
  s.set_frames_tracked(p.value("frames_tracked", uint64_t{0}));
  s.set_keyframes(p.value("keyframes", 0u));
  s.set_points(p.value("points", uint64_t{0}));
  if (p.contains("fps"))
    for (const auto& [stage, fps] : p["fps"].items()) {
      proto::StageRate& rate = *s.add_rates();
      rate.set_stage(stage);
      rate.set_fps(fps.get<double>());
    }
  if (p.contains("warnings"))
    for (const auto& w : p["warnings"]) s.add_warnings(w.get<std::string>());
  s.set_tracking(p.value("tracking", ""));
  s.set_calibration(p.value("calibration", ""));
  s.set_frames_dropped(p.value("frames_dropped", uint64_t{0}));
  if (p.contains("latency_ms"))
    for (const auto& [stage, l] : p["latency_ms"].items()) {
      proto::StageLatency& latency = *s.add_latencies();
      latency.set_stage(stage);
      latency.set_median_ms(l.value("median_ms", 0.0));
      latency.set_p95_ms(l.value("p95_ms", 0.0));
      latency.set_samples(l.value("samples", 0u));
    }
  s.set_error(record.error);
  relay->publish(m);
}

void SessionManager::onMessage(const std::string& id, const proto::ServerMessage& message) {
  std::shared_ptr<MapRelay> relay;
  proto::ServerMessage status;  // a status, with the server's drops added
  const proto::ServerMessage& m = message.has_status() ? (status = message) : message;
  {
    std::lock_guard lock(mutex_);
    const auto it = running_.find(id);
    if (it == running_.end() || it->second->deleted) return;
    relay = relayLocked(id);
    if (m.has_status()) {
      Running& r = *it->second;
      // A live session's drops: the worker's, and those of the server's own queue to it.
      if (const uint64_t here = r.worker->inputDropped(); here > 0)
        status.mutable_status()->set_frames_dropped(m.status().frames_dropped() + here);
      r.last_status = m.status();
      if (m.status().state() == proto::SessionStatus::FAILED) r.reported_failure = true;
      const double now = store::unixNow();
      if (now - r.last_saved >= kSaveIntervalS) {
        if (std::optional<store::SessionRecord> record = catalog_.get(id)) {
          record->progress = progressJson(m.status());
          record->updated_at = now;
          catalog_.update(*record);
        }
        r.last_saved = now;
      }
    }
  }
  if (m.has_status() && m.status().state() != proto::SessionStatus::RUNNING) return;  // see onExit
  relay->publish(m);
}

void SessionManager::onExit(const std::string& id, const WorkerExit& exit) {
  std::lock_guard lock(mutex_);
  const auto it = running_.find(id);
  if (it == running_.end()) return;
  std::unique_ptr<Running> running = std::move(it->second);
  running_.erase(it);
  std::error_code ec;
  if (running->deleted) {
    fs::remove_all(sessionDir(id), ec);
  } else if (std::optional<store::SessionRecord> record = catalog_.get(id)) {
    const proto::SessionStatus& last = running->last_status;
    record->progress = progressJson(last);
    const bool done = exit.exit_code == 0 && last.state() == proto::SessionStatus::DONE;
    // A snapshot the worker did not finish (killed, out of disk) is never shown.
    fs::remove_all(sessionDir(id) / "map.partial", ec);
    if (done) {
      const fs::path report = sessionDir(id) / "map" / "report.json";
      if (fs::is_regular_file(report, ec)) {
        std::ifstream in(report);
        record->stats = nlohmann::json::parse(in, nullptr, false);
        if (record->stats.is_discarded()) record->stats = nlohmann::json::object();
      }
      setState(*record, store::SessionState::Done, "");
      // The live map, for viewers of this session after a server restart.
      try {
        writeFileAtomically(sessionDir(id) / "stream.bin", relayLocked(id)->snapshot());
      } catch (const std::exception& e) {
        log::warn("sessions", "session " + id + ": the map stream was not saved: " + e.what());
      }
    } else if (stopping_ || last.state() == proto::SessionStatus::INTERRUPTED) {
      setState(*record, store::SessionState::Interrupted, "the server stopped while it ran");
    } else {
      std::string reason = running->reported_failure && !last.error().empty()
                               ? last.error()
                               : "the worker " + exit.describe() + " after " +
                                     std::to_string(last.frames_read()) + " frames";
      setState(*record, store::SessionState::Failed, reason);
    }
    log::info("sessions", "session " + id + ": " + store::stateName(record->state) +
                              (record->error.empty() ? "" : " (" + record->error + ")"));
  }
  finished_.push_back(std::move(running->worker));
  evictIdleRelaysLocked("");
  scheduleLocked();
  idle_.notify_all();
}

std::shared_ptr<MapRelay> SessionManager::relayLocked(const std::string& id) {
  auto& relay = relays_[id];
  if (relay) return relay;
  relay = std::make_shared<MapRelay>(id, server_version_);
  // A session from before this server: its saved map, then its state from the catalog.
  const fs::path saved = sessionDir(id) / "stream.bin";
  std::error_code ec;
  if (fs::is_regular_file(saved, ec)) {
    try {
      std::ifstream in(saved, std::ios::binary);
      relay->restore(std::string(std::istreambuf_iterator<char>(in), {}));
    } catch (const std::exception& e) {
      log::warn("sessions", "session " + id + ": saved map stream unreadable: " + e.what());
    }
  }
  if (const std::optional<store::SessionRecord> record = catalog_.get(id))
    publishStatus(*record, relay);
  return relay;
}

std::shared_ptr<MapRelay> SessionManager::relay(const std::string& id) const {
  std::lock_guard lock(mutex_);
  if (!catalog_.get(id)) return nullptr;
  auto* self = const_cast<SessionManager*>(this);
  self->evictIdleRelaysLocked(id);
  return self->relayLocked(id);
}

void SessionManager::evictIdleRelaysLocked(const std::string& keep) {
  std::erase_if(relays_, [&](const auto& entry) {
    const auto& [id, relay] = entry;
    return id != keep && !running_.contains(id) && relay->subscribers() == 0;
  });
}

size_t SessionManager::relaysInMemory() const {
  std::lock_guard lock(mutex_);
  return relays_.size();
}

nlohmann::json SessionManager::describe(const store::SessionRecord& r) const {
  nlohmann::json out = {{"id", r.id},
                        {"name", r.name},
                        {"state", store::stateName(r.state)},
                        {"created_at", r.created_at},
                        {"updated_at", r.updated_at},
                        {"error", r.error}};
  nlohmann::json progress = r.progress;
  for (const char* key : {"frames_read", "frames_total", "frames_tracked", "keyframes", "points"})
    out[key] = progress.value(key, 0);
  out["fps"] = progress.value("fps", nlohmann::json::object());
  out["warnings"] = progress.value("warnings", nlohmann::json::array());
  for (const char* key : {"tracking", "calibration", "frames_dropped", "latency_ms"})
    if (progress.contains(key)) out[key] = progress[key];
  out["live"] = r.job.contains("live");
  nlohmann::json parameters = r.job;
  parameters.erase("input");
  parameters.erase("id");
  parameters.erase("device");
  // A calibration given as JSON is a file in the session's directory: no server paths out.
  if (parameters.value("calibration", "").ends_with("calib.json"))
    parameters["calibration"] = "json";
  out["parameters"] = parameters;
  nlohmann::json files = nlohmann::json::object();
  for (const std::string_view name : kSnapshotFiles) {
    std::error_code ec;
    if (fs::is_regular_file(sessionDir(r.id) / "map" / name, ec))
      files[std::string(name)] = sessionFilePath(r.id, name);
  }
  std::error_code ec;
  // While the worker records it, the video is not whole yet.
  if (r.state != store::SessionState::Running &&
      fs::is_regular_file(sessionDir(r.id) / kLiveRecording, ec))
    files[std::string(kLiveRecording)] = sessionFilePath(r.id, kLiveRecording);
  out["files"] = files;
  if (r.state == store::SessionState::Done && r.stats.contains("mapping"))
    out["points"] = r.stats["mapping"].value("map_points", out["points"].get<uint64_t>());
  return out;
}

std::vector<nlohmann::json> SessionManager::list() const {
  std::vector<nlohmann::json> out;
  for (const store::SessionRecord& r : catalog_.list()) out.push_back(describe(r));
  return out;
}

nlohmann::json SessionManager::models() const {
  nlohmann::json list = nlohmann::json::array();
  for (const semantics::ModelListing& m : semantics::listModels()) {
    if (!m.manifest) {
      list.push_back({{"name", m.name}, {"usable", false}, {"error", m.error}});
      continue;
    }
    const semantics::ModelManifest& manifest = *m.manifest;
    const std::string height =
        manifest.keep_aspect ? "auto" : std::to_string(manifest.input_height);
    list.push_back({{"name", m.name},
                    {"usable", true},
                    {"class_set", manifest.class_set.name},
                    {"format", manifest.format},
                    {"input", std::to_string(manifest.input_width) + "x" + height}});
  }
  return {{"default", semantics::kDefaultModel}, {"models", list}};
}

std::optional<nlohmann::json> SessionManager::status(const std::string& id) const {
  const std::optional<store::SessionRecord> r = catalog_.get(id);
  if (!r) return std::nullopt;
  nlohmann::json out = describe(*r);
  std::lock_guard lock(mutex_);
  const auto it = running_.find(id);
  if (it != running_.end() &&
      it->second->last_status.state() != proto::SessionStatus::STATE_UNSPECIFIED) {
    // Fresher than the catalog, which is written once a second.
    const nlohmann::json live = progressJson(it->second->last_status);
    for (const auto& [key, value] : live.items()) out[key] = value;
  }
  return out;
}

bool SessionManager::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  if (!catalog_.get(id)) return false;
  removeLocked(id);
  return true;
}

void SessionManager::removeLocked(const std::string& id) {
  std::erase(queue_, id);
  relays_.erase(id);
  catalog_.remove(id);
  const auto it = running_.find(id);
  if (it != running_.end()) {
    it->second->deleted = true;  // the files go when the worker has gone
    it->second->worker->kill();
  } else {
    std::error_code ec;
    fs::remove_all(sessionDir(id), ec);
  }
  log::info("sessions", "session " + id + " deleted");
}

void SessionManager::makeRoom(uint64_t bytes) {
  if (options_.disk_quota_bytes == 0) return;
  std::lock_guard lock(mutex_);
  const uint64_t quota = options_.disk_quota_bytes;
  uint64_t used = directorySize(options_.data_dir);
  if (used + bytes <= quota) return;
  // Failed sessions, oldest first, are what may go; nothing goes unless that makes room.
  std::vector<std::pair<std::string, uint64_t>> failed;
  uint64_t freeable = 0;
  for (const store::SessionRecord& record : catalog_.list())
    if (record.state == store::SessionState::Failed) {
      failed.emplace_back(record.id, directorySize(sessionDir(record.id)));
      freeable += failed.back().second;
    }
  if (used - std::min(used, freeable) + bytes > quota)
    throw Refusal(RefusalKind::OutOfSpace, "insufficient_storage",
                  "the data directory holds " + std::to_string(used) + " bytes of its " +
                      std::to_string(quota) + "-byte quota, too little for " +
                      std::to_string(bytes) + " more; delete sessions to make room");
  for (const auto& [id, size] : failed) {
    if (used + bytes <= quota) break;
    log::info("sessions", "disk quota: removing failed session " + id + " (" +
                              std::to_string(size) + " bytes)");
    removeLocked(id);
    used -= std::min(used, size);
  }
}

nlohmann::json SessionManager::resume(const std::string& id) {
  std::lock_guard lock(mutex_);
  std::optional<store::SessionRecord> record = catalog_.get(id);
  if (!record) throw Refusal(RefusalKind::NotFound, "not_found", "no session " + id);
  if (record->state != store::SessionState::Interrupted &&
      record->state != store::SessionState::Failed)
    throw Refusal(RefusalKind::Conflict, "not_resumable",
                  "only an interrupted or failed session can resume; this one is " +
                      std::string(store::stateName(record->state)));
  resumeFromRecording(*record);
  record->progress = {{"frames_read", 0},
                      {"frames_total", record->progress.value("frames_total", 0)}};
  record->error.clear();
  record->state = store::SessionState::Queued;
  record->updated_at = store::unixNow();
  catalog_.update(*record);
  std::error_code ec;
  fs::remove_all(sessionDir(id) / "map", ec);
  fs::remove(sessionDir(id) / "stream.bin", ec);
  // Its viewers start from an empty map again.
  proto::ServerMessage reset;
  reset.mutable_reset()->set_reason("the session runs again");
  relayLocked(id)->publish(reset);
  queueLocked(id);
  return describe(*record);
}

void SessionManager::resumeFromRecording(store::SessionRecord& record) {
  stream::Job job = stream::Job::fromJson(record.job);
  if (!job.live) return;
  std::error_code ec;
  if (!fs::is_regular_file(job.input, ec) || fs::file_size(job.input, ec) == 0)
    throw Refusal(RefusalKind::Conflict, "not_resumable",
                  "the live session recorded no frames to map again");
  job.live.reset();  // its frames are a file now
  writeFileAtomically(sessionDir(job.id) / "job.json", job.toJson().dump(2));
  record.job = job.toJson();
}

std::optional<fs::path> SessionManager::file(const std::string& id, const std::string& name) const {
  if (!isPlainName(id)) return std::nullopt;
  fs::path path;
  if (std::find(kSnapshotFiles.begin(), kSnapshotFiles.end(), name) != kSnapshotFiles.end()) {
    path = sessionDir(id) / "map" / name;
  } else if (name == kLiveRecording) {
    path = sessionDir(id) / kLiveRecording;
  } else if (name.starts_with("keyframes/")) {
    const std::string rest = name.substr(10);
    const size_t slash = rest.find('/');
    if (slash == std::string::npos || slash == 0 || slash > 9) return std::nullopt;
    const std::string k = rest.substr(0, slash), what = rest.substr(slash + 1);
    if (!std::all_of(k.begin(), k.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return std::nullopt;
    if (what == "image")
      path = sessionDir(id) / "previews" / (k + ".jpg");
    else if (what == "segmentation")
      path = sessionDir(id) / "previews" / (k + "_segmentation.png");
    else
      return std::nullopt;
  } else {
    return std::nullopt;
  }
  const std::optional<store::SessionRecord> record = catalog_.get(id);
  if (!record) return std::nullopt;
  if (name == kLiveRecording && record->state == store::SessionState::Running) return std::nullopt;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  return path;
}

std::map<std::string, int> SessionManager::countByState() const {
  std::map<std::string, int> counts;
  for (const auto& [state, name] : store::kSessionStateNames) counts[name] = 0;
  for (const store::SessionRecord& r : catalog_.list()) ++counts[store::stateName(r.state)];
  return counts;
}

size_t SessionManager::subscribers() const {
  std::lock_guard lock(mutex_);
  size_t n = 0;
  for (const auto& [id, relay] : relays_) n += relay->subscribers();
  return n;
}

}  // namespace semap::service
