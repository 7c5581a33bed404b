// Store over SQLite; see store.h for the contract.
#include "vortexd/session/store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <functional>
#include <stdexcept>

#include <sqlite3.h>

#include "vortexd/session/session.h"

namespace vortexd::session {

namespace {

constexpr int kSchemaVersion = 1;

const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sessions(
  id TEXT PRIMARY KEY,
  owner TEXT NOT NULL,
  recipe BLOB NOT NULL,
  now BLOB NOT NULL,
  info BLOB NOT NULL,
  checkpoint_counter INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS checkpoints(
  session_id TEXT NOT NULL,
  checkpoint_id TEXT NOT NULL,
  seq INTEGER NOT NULL,
  snapshot BLOB NOT NULL,
  PRIMARY KEY(session_id, checkpoint_id));
)sql";

}  // namespace

struct Store::Statement {
  sqlite3_stmt* stmt = nullptr;
  Statement(Store& store, const char* sql) {
    const int rc = sqlite3_prepare_v3(store.db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
    if (rc != SQLITE_OK) store.fail("prepare", rc);
  }
  ~Statement() { sqlite3_finalize(stmt); }
  Statement& text(int i, const std::string& s) {
    sqlite3_bind_text(stmt, i, s.data(), static_cast<int>(s.size()), SQLITE_STATIC);
    return *this;
  }
  Statement& blob(int i, const std::string& s) {
    sqlite3_bind_blob64(stmt, i, s.data(), s.size(), SQLITE_STATIC);
    return *this;
  }
  Statement& integer(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt, i, v);
    return *this;
  }
  std::string column(int i) const {
    const void* p = sqlite3_column_blob(stmt, i);
    const int n = sqlite3_column_bytes(stmt, i);
    return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string();
  }
  /// Resets the statement and its bindings (so no pointer into a caller's string survives).
  void reset() {
    sqlite3_reset(stmt);
    sqlite3_clear_bindings(stmt);
  }
};

void Store::fail(const char* what, int rc) {
  const std::string message = std::string("store: ") + what + ": " + sqlite3_errstr(rc) +
                              (db_ ? std::string(" (") + sqlite3_errmsg(db_) + ")" : std::string());
  const int primary = rc & 0xff;
  if (primary == SQLITE_FULL) throw SessionError(Code::kResourceExhausted, message);
  if (primary == SQLITE_CORRUPT || primary == SQLITE_NOTADB)
    throw SessionError(Code::kDataLoss, message);
  throw SessionError(Code::kInternal, message);
}

void Store::exec(const char* sql) {
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &error);
  if (rc != SQLITE_OK) {
    const std::string message = error ? error : sqlite3_errstr(rc);
    sqlite3_free(error);
    throw std::runtime_error("store " + path_ + ": " + message);
  }
}

Store::Store(const std::string& directory, Sync sync) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) throw std::runtime_error("data directory " + directory + ": " + ec.message());
  const std::string lock = directory + "/LOCK";
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (lock_fd_ < 0) throw std::runtime_error("data directory lock " + lock + ": " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(lock_fd_);
    throw std::runtime_error("data directory " + directory + " is in use by another process (" +
                             lock + ": " + std::strerror(e) + ")");
  }
  path_ = directory + "/sessions.db";
  try {
    const int rc = sqlite3_open_v2(path_.c_str(), &db_,
                                   SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                                   nullptr);
    if (rc != SQLITE_OK)
      throw std::runtime_error("store " + path_ + ": " + (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc)));
    sqlite3_extended_result_codes(db_, 1);
    exec("PRAGMA journal_mode = WAL");
    exec(sync == Sync::kFull ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
    exec("PRAGMA foreign_keys = OFF");
    exec(kSchema);
    // The schema version: written once, checked on every open.
    exec(("INSERT OR IGNORE INTO meta(key, value) VALUES('schema', '" + std::to_string(kSchemaVersion) + "')")
             .c_str());
    {
      Statement version(*this, "SELECT value FROM meta WHERE key = 'schema'");
      if (sqlite3_step(version.stmt) != SQLITE_ROW || version.column(0) != std::to_string(kSchemaVersion))
        throw std::runtime_error("store " + path_ + ": schema version " + version.column(0) +
                                 ", this daemon reads " + std::to_string(kSchemaVersion));
    }
    create_ = std::make_unique<Statement>(
        *this, "INSERT INTO sessions(id, owner, recipe, now, info, checkpoint_counter) VALUES(?, ?, ?, ?, ?, 0)");
    update_ = std::make_unique<Statement>(
        *this, "UPDATE sessions SET now = coalesce(?2, now), info = ?3, checkpoint_counter = ?4 WHERE id = ?1");
    add_cp_ = std::make_unique<Statement>(
        *this, "INSERT OR REPLACE INTO checkpoints(session_id, checkpoint_id, seq, snapshot) VALUES(?, ?, ?, ?)");
    drop_cp_ = std::make_unique<Statement>(*this, "DELETE FROM checkpoints WHERE session_id = ? AND checkpoint_id = ?");
    remove_s_ = std::make_unique<Statement>(*this, "DELETE FROM sessions WHERE id = ?");
    remove_c_ = std::make_unique<Statement>(*this, "DELETE FROM checkpoints WHERE session_id = ?");
    index_ = std::make_unique<Statement>(*this, "SELECT id, owner, info FROM sessions ORDER BY id");
    load_s_ = std::make_unique<Statement>(*this, "SELECT recipe, now, checkpoint_counter FROM sessions WHERE id = ?");
    load_c_ = std::make_unique<Statement>(
        *this, "SELECT checkpoint_id, snapshot FROM checkpoints WHERE session_id = ? ORDER BY seq");
  } catch (const SessionError& e) {
    close();
    throw std::runtime_error(e.what());
  } catch (...) {
    close();
    throw;
  }
}

Store::~Store() { close(); }

void Store::close() {
  create_.reset();
  update_.reset();
  add_cp_.reset();
  drop_cp_.reset();
  remove_s_.reset();
  remove_c_.reset();
  index_.reset();
  load_s_.reset();
  load_c_.reset();
  if (db_) sqlite3_close_v2(db_);  // a clean close checkpoints the WAL into the database
  db_ = nullptr;
  if (lock_fd_ >= 0) ::close(lock_fd_);
  lock_fd_ = -1;
}

namespace {

/// BEGIN IMMEDIATE ... COMMIT, rolled back unless commit() was reached.
class Transaction {
 public:
  Transaction(sqlite3* db, const std::function<void(const char*, int)>& fail) : db_(db) {
    const int rc = sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) fail("begin", rc);
  }
  void commit(const std::function<void(const char*, int)>& fail) {
    const int rc = sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) fail("commit", rc);
    done_ = true;
  }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }

 private:
  sqlite3* db_;
  bool done_ = false;
};

}  // namespace

void Store::create(const std::string& id, const std::string& owner, const std::string& recipe,
                   const std::string& now, const std::string& info) {
  const std::lock_guard lock(mutex_);
  auto f = [this](const char* what, int rc) { fail(what, rc); };
  Transaction t(db_, f);
  create_->text(1, id).text(2, owner).blob(3, recipe).blob(4, now).blob(5, info);
  const int rc = sqlite3_step(create_->stmt);
  create_->reset();
  if (rc != SQLITE_DONE) fail("create session", rc);
  t.commit(f);
}

bool Store::commit(const std::string& id, const Change& change) {
  const std::lock_guard lock(mutex_);
  auto f = [this](const char* what, int rc) { fail(what, rc); };
  Transaction t(db_, f);
  update_->text(1, id);
  if (change.now)
    update_->blob(2, *change.now);
  else
    sqlite3_bind_null(update_->stmt, 2);
  update_->blob(3, change.info).integer(4, static_cast<std::int64_t>(change.checkpoint_counter));
  int rc = sqlite3_step(update_->stmt);
  update_->reset();
  if (rc != SQLITE_DONE) fail("update session", rc);
  if (sqlite3_changes(db_) == 0) return false;  // closed meanwhile: roll back (nothing written)
  if (change.add_checkpoint) {
    add_cp_->text(1, id).text(2, change.add_checkpoint_id)
        .integer(3, static_cast<std::int64_t>(change.checkpoint_counter))
        .blob(4, *change.add_checkpoint);
    rc = sqlite3_step(add_cp_->stmt);
    add_cp_->reset();
    if (rc != SQLITE_DONE) fail("add checkpoint", rc);
  }
  for (const auto& cp : change.drop_checkpoints) {
    drop_cp_->text(1, id).text(2, cp);
    rc = sqlite3_step(drop_cp_->stmt);
    drop_cp_->reset();
    if (rc != SQLITE_DONE) fail("drop checkpoint", rc);
  }
  t.commit(f);
  return true;
}

void Store::remove(const std::string& id) {
  const std::lock_guard lock(mutex_);
  auto f = [this](const char* what, int rc) { fail(what, rc); };
  Transaction t(db_, f);
  for (Statement* s : {remove_c_.get(), remove_s_.get()}) {
    s->text(1, id);
    const int rc = sqlite3_step(s->stmt);
    s->reset();
    if (rc != SQLITE_DONE) fail("remove session", rc);
  }
  t.commit(f);
}

std::vector<Store::IndexRow> Store::index() {
  const std::lock_guard lock(mutex_);
  std::vector<IndexRow> out;
  int rc;
  while ((rc = sqlite3_step(index_->stmt)) == SQLITE_ROW)
    out.push_back({index_->column(0), index_->column(1), index_->column(2)});
  index_->reset();
  if (rc != SQLITE_DONE) fail("read the index", rc);
  return out;
}

Store::Loaded Store::load(const std::string& id) {
  const std::lock_guard lock(mutex_);
  Loaded out;
  load_s_->text(1, id);
  int rc = sqlite3_step(load_s_->stmt);
  if (rc == SQLITE_ROW) {
    out.recipe = load_s_->column(0);
    out.now = load_s_->column(1);
    out.checkpoint_counter = static_cast<std::uint64_t>(sqlite3_column_int64(load_s_->stmt, 2));
  }
  load_s_->reset();
  if (rc == SQLITE_DONE) throw SessionError(Code::kDataLoss, "store: session '" + id + "' is missing");
  if (rc != SQLITE_ROW) fail("load session", rc);
  load_c_->text(1, id);
  while ((rc = sqlite3_step(load_c_->stmt)) == SQLITE_ROW)
    out.checkpoints.emplace_back(load_c_->column(0), load_c_->column(1));
  load_c_->reset();
  if (rc != SQLITE_DONE) fail("load checkpoints", rc);
  return out;
}

}  // namespace vortexd::session
