#include "store/catalog.h"

#include <sqlite3.h>

#include <chrono>
#include <stdexcept>

namespace semap::store {
namespace {

// A prepared statement that finalises itself.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &statement_, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("catalog: ") + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, const std::string& text) {
    check(sqlite3_bind_text(statement_, index, text.c_str(), static_cast<int>(text.size()),
                            SQLITE_TRANSIENT));
    return *this;
  }
  Statement& bind(int index, double value) {
    check(sqlite3_bind_double(statement_, index, value));
    return *this;
  }
  // True while rows come; false when done.
  bool step() {
    const int rc = sqlite3_step(statement_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw std::runtime_error(std::string("catalog: ") + sqlite3_errmsg(db_));
  }
  std::string text(int column) const {
    const unsigned char* t = sqlite3_column_text(statement_, column);
    return t == nullptr ? std::string() : reinterpret_cast<const char*>(t);
  }
  double real(int column) const { return sqlite3_column_double(statement_, column); }

 private:
  void check(int rc) {
    if (rc != SQLITE_OK) throw std::runtime_error(std::string("catalog: ") + sqlite3_errmsg(db_));
  }
  sqlite3* db_;
  sqlite3_stmt* statement_ = nullptr;
};

nlohmann::json parseJson(const std::string& text) {
  if (text.empty()) return nlohmann::json::object();
  // A catalog edited by hand must not stop the server: an unreadable field reads as empty.
  nlohmann::json value = nlohmann::json::parse(text, nullptr, false);
  return value.is_discarded() ? nlohmann::json::object() : value;
}

constexpr const char* kColumns =
    "id, name, state, created_at, updated_at, job, progress, error, stats";

SessionRecord readRow(const Statement& s) {
  SessionRecord r;
  r.id = s.text(0);
  r.name = s.text(1);
  r.state = sessionStateFromName(s.text(2));
  r.created_at = s.real(3);
  r.updated_at = s.real(4);
  r.job = parseJson(s.text(5));
  r.progress = parseJson(s.text(6));
  r.error = s.text(7);
  r.stats = parseJson(s.text(8));
  return r;
}

}  // namespace

double unixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Catalog::Catalog(const std::filesystem::path& file) : file_(file) {
  if (sqlite3_open_v2(file.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) !=
      SQLITE_OK) {
    const std::string reason = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw std::runtime_error("cannot open the catalog " + file.string() + ": " + reason);
  }
  // Another process holding a lock (a second server on the same directory) waits this long.
  sqlite3_busy_timeout(db_, 5000);
  try {
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
    exec(
        "CREATE TABLE IF NOT EXISTS sessions (id TEXT PRIMARY KEY, name TEXT NOT NULL, "
        "state TEXT NOT NULL, created_at REAL NOT NULL, updated_at REAL NOT NULL, job TEXT, "
        "progress TEXT, error TEXT, stats TEXT)");
  } catch (...) {
    sqlite3_close(db_);
    throw;
  }
}

Catalog::~Catalog() { sqlite3_close(db_); }

void Catalog::exec(const std::string& sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string reason = message ? message : "unknown error";
    sqlite3_free(message);
    throw std::runtime_error("catalog " + file_.string() + ": " + reason);
  }
}

void Catalog::insert(const SessionRecord& r) {
  std::lock_guard lock(mutex_);
  Statement s(db_, (std::string("INSERT INTO sessions (") + kColumns +
                    ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)")
                       .c_str());
  s.bind(1, r.id)
      .bind(2, r.name)
      .bind(3, stateName(r.state))
      .bind(4, r.created_at)
      .bind(5, r.updated_at);
  s.bind(6, r.job.dump()).bind(7, r.progress.dump()).bind(8, r.error).bind(9, r.stats.dump());
  s.step();
}

void Catalog::update(const SessionRecord& r) {
  std::lock_guard lock(mutex_);
  Statement s(db_,
              "UPDATE sessions SET name = ?, state = ?, created_at = ?, updated_at = ?, job = ?, "
              "progress = ?, error = ?, stats = ? WHERE id = ?");
  s.bind(1, r.name).bind(2, stateName(r.state)).bind(3, r.created_at).bind(4, r.updated_at);
  s.bind(5, r.job.dump()).bind(6, r.progress.dump()).bind(7, r.error).bind(8, r.stats.dump());
  s.bind(9, r.id);
  s.step();
}

std::optional<SessionRecord> Catalog::get(const std::string& id) const {
  std::lock_guard lock(mutex_);
  Statement s(db_, (std::string("SELECT ") + kColumns + " FROM sessions WHERE id = ?").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return readRow(s);
}

std::vector<SessionRecord> Catalog::list() const {
  std::lock_guard lock(mutex_);
  Statement s(
      db_, (std::string("SELECT ") + kColumns + " FROM sessions ORDER BY created_at, id").c_str());
  std::vector<SessionRecord> out;
  while (s.step()) out.push_back(readRow(s));
  return out;
}

bool Catalog::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM sessions WHERE id = ?");
  s.bind(1, id);
  s.step();
  return sqlite3_changes(db_) > 0;
}

std::vector<std::string> Catalog::interruptRunning(const std::string& reason) {
  std::vector<std::string> ids;
  for (SessionRecord& r : list()) {
    if (r.state != SessionState::Running) continue;
    r.state = SessionState::Interrupted;
    r.error = reason;
    r.updated_at = unixNow();
    update(r);
    ids.push_back(r.id);
  }
  return ids;
}

}  // namespace semap::store
