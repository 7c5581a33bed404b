// Store over SQLite; see store.h for the contract.
#include "vortexd/session/store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <functional>
#include <stdexcept>

#include <spdlog/spdlog.h>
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

/// A prepared statement whose every SQLite call is checked: a failing call throws through
/// Store::fail() with a message naming the SQLite function and the statement, e.g.
/// "store: sqlite3_step (update session): database or disk is full (...)".
struct Store::Statement {
  Store& store;
  const char* name;  ///< what the statement does, for messages
  sqlite3_stmt* stmt = nullptr;

  Statement(Store& s, const char* what, const char* sql) : store(s), name(what) {
    const int rc = sqlite3_prepare_v3(store.db_, sql, -1, SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
    if (rc != SQLITE_OK) store.fail("sqlite3_prepare_v3", name, rc);
  }
  /// A failed sqlite3_finalize is logged (a destructor does not throw); it repeats the error of
  /// the statement's last step, which step() has already thrown.
  ~Statement() {
    if (const int rc = sqlite3_finalize(stmt); rc != SQLITE_OK)
      spdlog::warn("event=store_finalize_failed statement=\"{}\" error=\"sqlite3_finalize: {}\"", name,
                   sqlite3_errstr(rc));
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& text(int i, const std::string& s) {
    return checked("sqlite3_bind_text", sqlite3_bind_text(stmt, i, s.data(), static_cast<int>(s.size()), SQLITE_STATIC));
  }
  Statement& blob(int i, const std::string& s) {
    return checked("sqlite3_bind_blob64", sqlite3_bind_blob64(stmt, i, s.data(), s.size(), SQLITE_STATIC));
  }
  Statement& integer(int i, std::int64_t v) { return checked("sqlite3_bind_int64", sqlite3_bind_int64(stmt, i, v)); }
  Statement& null(int i) { return checked("sqlite3_bind_null", sqlite3_bind_null(stmt, i)); }

  /// sqlite3_step: true for a row, false when done. Any other code resets the statement (so no
  /// pointer into a caller's string survives) and throws.
  bool step() {
    const int rc = sqlite3_step(stmt);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sqlite3_reset(stmt);  // answers rc again
    sqlite3_clear_bindings(stmt);
    store.fail("sqlite3_step", name, rc);
  }
  /// The blob or text of column i of the current row ("" for NULL and empty values).
  std::string column(int i) const {
    const void* p = sqlite3_column_blob(stmt, i);
    const int n = sqlite3_column_bytes(stmt, i);
    if (!p && sqlite3_errcode(store.db_) == SQLITE_NOMEM) store.fail("sqlite3_column_blob", name, SQLITE_NOMEM);
    return p ? std::string(static_cast<const char*>(p), static_cast<std::size_t>(n)) : std::string();
  }
  std::int64_t column_integer(int i) const { return sqlite3_column_int64(stmt, i); }
  /// Resets the statement and its bindings after a completed use (checked).
  void reset() {
    checked("sqlite3_reset", sqlite3_reset(stmt));
    checked("sqlite3_clear_bindings", sqlite3_clear_bindings(stmt));
  }

 private:
  Statement& checked(const char* function, int rc) {
    if (rc != SQLITE_OK) store.fail(function, name, rc);
    return *this;
  }
};

void Store::fail(const char* function, const char* what, int rc) {
  const std::string message = std::string("store: ") + function + " (" + what + "): " + sqlite3_errstr(rc) +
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
    throw std::runtime_error("store " + path_ + ": sqlite3_exec (" + sql + "): " + message);
  }
}

void Store::lock(const std::string& directory) {
  const std::string lock = directory + "/LOCK";
  lock_fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  if (lock_fd_ < 0) throw std::runtime_error("data directory lock " + lock + ": open: " + std::strerror(errno));
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    close_lock();
    throw std::runtime_error("data directory " + directory + " is in use by another process (" +
                             lock + ": flock: " + std::strerror(e) + ")");
  }
}

void Store::open_database(Sync sync) {
  const int rc = sqlite3_open_v2(path_.c_str(), &db_,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK)
    throw std::runtime_error("store " + path_ + ": sqlite3_open_v2: " + (db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc)));
  if (const int e = sqlite3_extended_result_codes(db_, 1); e != SQLITE_OK)
    throw std::runtime_error("store " + path_ + ": sqlite3_extended_result_codes: " + sqlite3_errstr(e));
  exec("PRAGMA journal_mode = WAL");
  exec("PRAGMA journal_size_limit = 0");  // the WAL shrinks after each restart (wal_check.h)
  exec(sync == Sync::kFull ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
  exec("PRAGMA foreign_keys = OFF");
  exec(kSchema);
  // The schema version: written once, checked on every open.
  exec(("INSERT OR IGNORE INTO meta(key, value) VALUES('schema', '" + std::to_string(kSchemaVersion) + "')").c_str());
  Statement version(*this, "read the schema version", "SELECT value FROM meta WHERE key = 'schema'");
  const std::string found = version.step() ? version.column(0) : std::string("(none)");
  version.reset();
  if (found != std::to_string(kSchemaVersion))
    throw std::runtime_error("store " + path_ + ": schema version " + found + ", this daemon reads " +
                             std::to_string(kSchemaVersion));
}

void Store::check_wal_before_open() {
  const std::string wal = path_ + "-wal";
  WalCheck found = check_wal(wal);
  if (found.detail.empty()) return;
  if (!found.lost_acknowledged) {
    spdlog::warn("event=store_wal_damaged lost_acknowledged=false detail=\"{}\"", found.detail);
    return;
  }
  const std::string copy = wal + ".damaged-" + std::to_string(std::time(nullptr));
  std::error_code ec;
  std::filesystem::copy_file(wal, copy, std::filesystem::copy_options::overwrite_existing, ec);
  spdlog::error("event=store_wal_damaged lost_acknowledged=true copy={} detail=\"{}\"",
                ec ? std::string("(failed: ") + ec.message() + ")" : copy, found.detail);
  wal_damage_ = std::move(found);
}

Store::Store(const std::string& directory, Sync sync) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec) throw std::runtime_error("data directory " + directory + ": " + ec.message());
  lock(directory);
  path_ = directory + "/sessions.db";
  try {
    check_wal_before_open();
    open_database(sync);
    create_ = std::make_unique<Statement>(
        *this, "create session",
        "INSERT INTO sessions(id, owner, recipe, now, info, checkpoint_counter) VALUES(?, ?, ?, ?, ?, 0)");
    update_ = std::make_unique<Statement>(
        *this, "update session",
        "UPDATE sessions SET now = coalesce(?2, now), info = ?3, checkpoint_counter = ?4 WHERE id = ?1");
    add_cp_ = std::make_unique<Statement>(
        *this, "add checkpoint",
        "INSERT OR REPLACE INTO checkpoints(session_id, checkpoint_id, seq, snapshot) VALUES(?, ?, ?, ?)");
    drop_cp_ = std::make_unique<Statement>(*this, "drop checkpoint",
                                           "DELETE FROM checkpoints WHERE session_id = ? AND checkpoint_id = ?");
    remove_s_ = std::make_unique<Statement>(*this, "remove session", "DELETE FROM sessions WHERE id = ?");
    remove_c_ = std::make_unique<Statement>(*this, "remove checkpoints", "DELETE FROM checkpoints WHERE session_id = ?");
    index_ = std::make_unique<Statement>(*this, "read the index", "SELECT id, owner, info FROM sessions ORDER BY id");
    load_s_ = std::make_unique<Statement>(*this, "load session",
                                          "SELECT recipe, now, checkpoint_counter FROM sessions WHERE id = ?");
    load_c_ = std::make_unique<Statement>(
        *this, "load checkpoints", "SELECT checkpoint_id, snapshot FROM checkpoints WHERE session_id = ? ORDER BY seq");
  } catch (const SessionError& e) {
    close();
    throw std::runtime_error(e.what());
  } catch (...) {
    close();
    throw;
  }
}

Store::~Store() { close(); }

void Store::close() noexcept {
  create_.reset();
  update_.reset();
  add_cp_.reset();
  drop_cp_.reset();
  remove_s_.reset();
  remove_c_.reset();
  index_.reset();
  load_s_.reset();
  load_c_.reset();
  if (db_) {
    // A clean close checkpoints the WAL into the database; a failure leaves the WAL, which the
    // next open replays, so it is reported and not thrown (this runs in the destructor).
    if (const int rc = sqlite3_close_v2(db_); rc != SQLITE_OK)
      spdlog::warn("event=store_close_failed path={} error=\"sqlite3_close_v2: {}\"", path_, sqlite3_errstr(rc));
  }
  db_ = nullptr;
  close_lock();
}

void Store::close_lock() noexcept {
  if (lock_fd_ >= 0 && ::close(lock_fd_) != 0)
    spdlog::warn("event=store_close_failed path={} error=\"close(LOCK): {}\"", path_, std::strerror(errno));
  lock_fd_ = -1;
}

namespace {

/// BEGIN IMMEDIATE ... COMMIT, rolled back unless commit() was reached.
class Transaction {
 public:
  using Fail = std::function<void(const char*, const char*, int)>;
  Transaction(sqlite3* db, const char* what, const Fail& fail) : db_(db), what_(what) {
    const int rc = sqlite3_exec(db_, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) fail("sqlite3_exec(BEGIN IMMEDIATE)", what_, rc);
  }
  void commit(const Fail& fail) {
    const int rc = sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) fail("sqlite3_exec(COMMIT)", what_, rc);
    done_ = true;
  }
  /// A failed ROLLBACK is reported, not thrown (this runs while an exception may be in flight):
  /// SQLite then rolls the transaction back itself when the connection next writes or closes.
  /// SQLite may have rolled back already (after SQLITE_FULL, for one): then there is nothing to do.
  ~Transaction() {
    if (done_ || sqlite3_get_autocommit(db_) != 0) return;
    if (const int rc = sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr); rc != SQLITE_OK)
      spdlog::warn("event=store_rollback_failed what=\"{}\" error=\"sqlite3_exec(ROLLBACK): {}\"", what_,
                   sqlite3_errstr(rc));
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

 private:
  sqlite3* db_;
  const char* what_;
  bool done_ = false;
};

}  // namespace

void Store::create(const std::string& id, const std::string& owner, const std::string& recipe,
                   const std::string& now, const std::string& info) {
  const std::lock_guard lock(mutex_);
  auto f = [this](const char* function, const char* what, int rc) { fail(function, what, rc); };
  Transaction t(db_, "create session", f);
  create_->text(1, id).text(2, owner).blob(3, recipe).blob(4, now).blob(5, info);
  create_->step();
  create_->reset();
  t.commit(f);
}

bool Store::commit(const std::string& id, const Change& change) {
  const std::lock_guard lock(mutex_);
  auto f = [this](const char* function, const char* what, int rc) { fail(function, what, rc); };
  Transaction t(db_, "update session", f);
  update_->text(1, id);
  if (change.now)
    update_->blob(2, *change.now);
  else
    update_->null(2);
  update_->blob(3, change.info).integer(4, static_cast<std::int64_t>(change.checkpoint_counter));
  update_->step();
  update_->reset();
  if (sqlite3_changes(db_) == 0) return false;  // closed meanwhile: roll back (nothing written)
  if (change.add_checkpoint) {
    add_cp_->text(1, id)
        .text(2, change.add_checkpoint_id)
        .integer(3, static_cast<std::int64_t>(change.checkpoint_counter))
        .blob(4, *change.add_checkpoint);
    add_cp_->step();
    add_cp_->reset();
  }
  for (const auto& cp : change.drop_checkpoints) {
    drop_cp_->text(1, id).text(2, cp);
    drop_cp_->step();
    drop_cp_->reset();
  }
  t.commit(f);
  return true;
}

void Store::remove(const std::string& id) {
  const std::lock_guard lock(mutex_);
  auto f = [this](const char* function, const char* what, int rc) { fail(function, what, rc); };
  Transaction t(db_, "remove session", f);
  for (Statement* s : {remove_c_.get(), remove_s_.get()}) {
    s->text(1, id);
    s->step();
    s->reset();
  }
  t.commit(f);
}

std::vector<Store::IndexRow> Store::index() {
  const std::lock_guard lock(mutex_);
  std::vector<IndexRow> out;
  while (index_->step()) out.push_back({index_->column(0), index_->column(1), index_->column(2)});
  index_->reset();
  return out;
}

Store::Loaded Store::load(const std::string& id) {
  const std::lock_guard lock(mutex_);
  Loaded out;
  load_s_->text(1, id);
  const bool found = load_s_->step();
  if (found) {
    out.recipe = load_s_->column(0);
    out.now = load_s_->column(1);
    out.checkpoint_counter = static_cast<std::uint64_t>(load_s_->column_integer(2));
  }
  load_s_->reset();
  if (!found) throw SessionError(Code::kDataLoss, "store: session '" + id + "' is missing");
  load_c_->text(1, id);
  while (load_c_->step()) out.checkpoints.emplace_back(load_c_->column(0), load_c_->column(1));
  load_c_->reset();
  return out;
}

}  // namespace vortexd::session
