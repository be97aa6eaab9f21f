// The server's sessions (docs/architecture.md §3, §10, §11): uploads become sessions in the
// catalog, queued and run a few at a time, each in its own worker process; the manager relays every
// worker's messages (MapRelay), keeps the catalog current, and turns a worker's end into the
// session's final state — done, failed with the reason, or interrupted by a server stop. On
// start, sessions left running by a previous server are marked interrupted and queued ones
// queued again. Thread-safe.
//
// Data directory: semap.db, uploads/ (bodies being received), sessions/<id>/ with job.json,
// the upload, calib.json when given, worker.log, previews/ (keyframe images as they come) and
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
    visit("worker", self.worker);
    visit("device", self.device);
    visit("demo", self.demo);
    visit("demo_frames", self.demo_frames);
    visit("probe_timeout_s", self.probe_timeout_s);
    visit("disk_quota_bytes", self.disk_quota_bytes);
  }
  void validate() const;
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
  // "report.json", "eval.json", "keyframes/<k>/image", "keyframes/<k>/segmentation".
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
  void removeLocked(const std::string& id);
  void queueLocked(const std::string& id);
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
