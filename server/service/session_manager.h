// The server's sessions (docs/architecture.md §3, §10, §11): uploads become sessions in the
// catalog, queued and run a few at a time, each in its own worker process; the manager relays every
// worker's messages (MapRelay), keeps the catalog current, and turns a worker's end into the
// session's final state — done, failed with the reason, or interrupted by a server stop. On
// start, sessions left running by a previous server are marked interrupted and queued ones
// queued again. Thread-safe.
//
// Data directory: semap.db, uploads/ (bodies being received), sessions/<id>/ with job.json,
// the upload (a live session's recorded frames: live.avi and live.avi.txt), calib.json when
// given, worker.log, previews/ (keyframe images as they come) and
// map/ (the snapshot, renamed into place complete), and demo/ (the built-in demo sequence).
#pragma once

#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "service/map_relay.h"
#include "service/refusal.h"
#include "service/upload_request.h"
#include "service/worker_process.h"
#include "store/catalog.h"
#include "stream/job.h"

namespace semap::service {

struct ManagerOptions {
  std::filesystem::path data_dir;
  std::filesystem::path executable;  // for `semap worker`; not saved: the running binary
  int max_running = 1;               // sessions processed at once
  int max_queued = 32;               // waiting sessions; more uploads get 503
  // Live sessions at once, besides max_running (a camera cannot wait in the queue); more get 503.
  int max_live = 1;
  WorkerLimits worker;
  std::string device;           // Vulkan device for the workers
  bool demo = false;            // render and map a synthetic demo sequence when there is none yet
  int demo_frames = 200;        // its length
  double probe_timeout_s = 60;  // checking an upload with OpenCV (in a helper process)
  // The data directory's size at most, bytes (0 = no quota). An upload that would pass it
  // first removes failed sessions, oldest first, and is refused with 507 if that is not enough.
  uint64_t disk_quota_bytes = 0;

  template <class Self, class Visit>  // for JSON (core/json_fields.h)
  static void fields(Self& self, Visit&& visit) {
    visit("data_dir", self.data_dir);
    visit("max_running", self.max_running);
    visit("max_queued", self.max_queued);
    visit("max_live", self.max_live);
    visit("worker", self.worker);
    visit("device", self.device);
    visit("demo", self.demo);
    visit("demo_frames", self.demo_frames);
    visit("probe_timeout_s", self.probe_timeout_s);
    visit("disk_quota_bytes", self.disk_quota_bytes);
  }
  void validate() const;
};

// A live camera's session (GET /api/v1/live): the request's parameters and the frame size.
struct LiveRequest {
  UploadRequest session;  // max_frames applies as to a file
  int width = 0, height = 0;
  double fps = 0;  // nominal; 0: 15
};

// A started live session: its stream, and the way to its worker for the camera's frames.
struct LiveSession {
  std::string id;
  std::shared_ptr<MapRelay> relay;
  std::shared_ptr<WorkerInput> input;
};

class SessionManager {
 public:
  SessionManager(ManagerOptions options, std::string server_version);
  ~SessionManager();  // stops the workers; their sessions become interrupted
  SessionManager(const SessionManager&) = delete;
  SessionManager& operator=(const SessionManager&) = delete;

  // Where an upload's body is written while it arrives (a fresh name under uploads/).
  std::filesystem::path newUploadFile();
  // Makes room for `bytes` more under the disk quota (removing failed sessions, oldest
  // first); throws Refusal (OutOfSpace) when the quota cannot be kept. No-op without a quota.
  void makeRoom(uint64_t bytes);
  // Checks the received file against the request (the model is there, the video opens, the
  // calibration fits it) and queues a session; returns its status. Throws Refusal (BadInput,
  // Busy, OutOfSpace); the file is removed then.
  nlohmann::json createFromUpload(const std::filesystem::path& file, const UploadRequest& request);

  // Starts a live session at once: its worker records and maps the frames sent to
  // LiveSession::input, and the session finishes (its map so far) when the input ends.
  // Throws Refusal (BadInput for the model, calibration or size; Busy past max_live).
  LiveSession startLive(const LiveRequest& request);

  std::vector<nlohmann::json> list() const;
  // The segmentation models on the model search path: {"default": name, "models": [{"name",
  // "usable": true, "class_set", "format", "input": "480xauto"} or {"name", "usable": false,
  // "error"}]}.
  nlohmann::json models() const;
  std::optional<nlohmann::json> status(const std::string& id) const;
  // Stops the session's worker if it runs and deletes its files. False if unknown.
  bool remove(const std::string& id);
  // Queues an interrupted or failed session again from its upload. Throws Refusal (NotFound,
  // Conflict, Busy).
  nlohmann::json resume(const std::string& id);
  // A file of the session: "map.ply", "map.drc", "map.mcap", "trajectory.txt", "keyframes.txt",
  // "report.json", "eval.json", "keyframes/<k>/image", "keyframes/<k>/segmentation", and a live
  // session's "live.avi" (its frames as recorded) once it no longer runs.
  // nullopt when the name is not one of them or the file is not there (yet).
  std::optional<std::filesystem::path> file(const std::string& id, const std::string& name) const;
  std::shared_ptr<MapRelay> relay(const std::string& id) const;

  // For /metrics.
  std::map<std::string, int> countByState() const;
  size_t subscribers() const;
  // Sessions whose stream is held in memory: running ones and those being watched. A
  // finished map lives in its stream.bin and is read back for its next viewer.
  size_t relaysInMemory() const;

 private:
  struct Running;
  std::filesystem::path sessionDir(const std::string& id) const;
  void startDemo();
  // A new job from the request's parameters (the model checked); `kind` names it by default.
  stream::Job newJob(const UploadRequest& request, const std::string& kind) const;
  // Sets the job's calibration (a JSON one becomes the session's calib.json), checked against
  // the frame size; throws Refusal (BadInput).
  void setCalibration(stream::Job& job, const std::string& calibration, int width,
                      int height) const;
  // A live session resumes from the video its worker recorded; throws Refusal without one.
  void resumeFromRecording(store::SessionRecord& record);
  void removeLocked(const std::string& id);
  void queueLocked(const std::string& id);
  // Running sessions of live cameras (`live`) or of files: each kind has its own limit.
  int runningLocked(bool live) const;
  void scheduleLocked();
  void startLocked(const std::string& id);
  void onMessage(const std::string& id, const proto::ServerMessage& message);
  void onExit(const std::string& id, const WorkerExit& exit);
  void setState(store::SessionRecord& record, store::SessionState state, const std::string& error);
  void publishStatus(const store::SessionRecord& record);
  void publishStatus(const store::SessionRecord& record, const std::shared_ptr<MapRelay>& relay);
  nlohmann::json describe(const store::SessionRecord& record) const;
  std::shared_ptr<MapRelay> relayLocked(const std::string& id);
  // Drops the relays of sessions that do not run and have no subscriber, except `keep`.
  void evictIdleRelaysLocked(const std::string& keep);

  ManagerOptions options_;
  std::string server_version_;
  store::Catalog catalog_;
  mutable std::mutex mutex_;
  std::deque<std::string> queue_;
  std::map<std::string, std::unique_ptr<Running>> running_;
  std::map<std::string, std::shared_ptr<MapRelay>> relays_;
  std::vector<std::unique_ptr<WorkerProcess>> finished_;  // destroyed outside their threads
  bool stopping_ = false;
  std::condition_variable idle_;
};

}  // namespace semap::service
