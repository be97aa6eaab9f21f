// The session catalog (docs/architecture.md §11): one SQLite table of sessions with their state,
// parameters, progress, error and statistics, in DATA/semap.db. Thread-safe.
#pragma once

#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "store/session_state.h"

struct sqlite3;

namespace semap::store {

struct SessionRecord {
  std::string id;
  std::string name;
  SessionState state = SessionState::Queued;
  double created_at = 0;  // Unix time, seconds
  double updated_at = 0;
  nlohmann::json job = nlohmann::json::object();       // the parameters (stream::Job)
  nlohmann::json progress = nlohmann::json::object();  // the latest status, as the API shows it
  std::string error;                                   // in words, when failed or interrupted
  nlohmann::json stats = nlohmann::json::object();     // report.json's summary, when done
};

class Catalog {
 public:
  // Opens or creates the database; throws std::runtime_error naming the file.
  explicit Catalog(const std::filesystem::path& file);
  ~Catalog();
  Catalog(const Catalog&) = delete;
  Catalog& operator=(const Catalog&) = delete;

  void insert(const SessionRecord& record);  // throws if the id exists
  void update(const SessionRecord& record);  // every field, by id
  std::optional<SessionRecord> get(const std::string& id) const;
  std::vector<SessionRecord> list() const;  // oldest first
  bool remove(const std::string& id);
  // After a restart: sessions left running become interrupted (returns their ids).
  std::vector<std::string> interruptRunning(const std::string& reason);

 private:
  void exec(const std::string& sql);
  sqlite3* db_ = nullptr;
  std::filesystem::path file_;
  mutable std::mutex mutex_;
};

double unixNow();

}  // namespace semap::store
