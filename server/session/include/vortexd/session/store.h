// Store: the durable home of sessions, one SQLite database in WAL mode under a data directory.
//
// Contract
// - Store(dir) creates dir if needed, takes an exclusive lock on dir/LOCK (flock: a second
//   daemon on the same directory fails to start, the kernel releases it when the process dies,
//   also on SIGKILL) and opens dir/sessions.db with journal_mode = WAL and synchronous = NORMAL
//   (Sync::kNormal) or FULL (Sync::kFull). Throws std::runtime_error saying why.
// - What is stored (tables sessions, checkpoints; schema version in table meta): per session its
//   id, owner, recipe record, snapshot record ("now"), info record and checkpoint counter; per
//   checkpoint its id, order and snapshot record. Records are record.h's checksummed blobs.
// - Every write is one SQLite transaction, committed before the call returns. With kNormal a
//   committed transaction survives the death of the process (SIGKILL, crash: the WAL is in the
//   kernel's page cache); with kFull it also survives an OS crash or power loss (fsync of the
//   WAL per commit).
// - commit() on a session that is no longer stored (closed while a call was in flight) writes
//   nothing and returns false.
// - Every SQLite call's return code is checked. Errors of a write throw SessionError:
//   kResourceExhausted when the disk or database is full, kDataLoss for a corrupt database,
//   kInternal otherwise, with a message naming the SQLite function and the statement
//   ("store: sqlite3_step (update session): <sqlite message>"); the transaction is rolled back,
//   so the store is as before. Failures of the constructor are std::runtime_error. A failing
//   close or rollback in a destructor is logged (spdlog warn), not thrown. load() of a session
//   whose rows are missing or unreadable throws kDataLoss. Thread-safe (one connection behind a
//   mutex).
// - A damaged WAL (wal_check.h): before SQLite opens the database, the constructor checks
//   sessions.db-wal. When committed transactions would be dropped (SQLite reads a WAL only up to
//   its first bad checksum) it copies the WAL to sessions.db-wal.damaged-<unix time> (for
//   forensics; SQLite rewrites the WAL at the next checkpoint), logs event=store_wal_damaged
//   (error) and keeps the finding in wal_damage(): the SessionManager answers kDataLoss for the
//   sessions that the lost transactions touched. Damage that may be a torn last write is logged
//   (warn) only. The WAL is truncated after each restart of the log (journal_size_limit 0),
//   which is what lets the check tell a torn write from lost acknowledged data.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

#include "vortexd/session/wal_check.h"

namespace vortexd::session {

class Store {
 public:
  enum class Sync { kNormal, kFull };

  explicit Store(const std::string& directory, Sync sync = Sync::kNormal);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  const std::string& path() const { return path_; }

  /// One mutation of a stored session.
  struct Change {
    const std::string* now = nullptr;  ///< the new snapshot record; null = unchanged
    std::string info;                  ///< the new info record
    std::uint64_t checkpoint_counter = 0;
    std::string add_checkpoint_id;     ///< with add_checkpoint: a new checkpoint
    const std::string* add_checkpoint = nullptr;
    std::vector<std::string> drop_checkpoints;
  };

  /// A new session. kInternal if the id exists.
  void create(const std::string& id, const std::string& owner, const std::string& recipe,
              const std::string& now, const std::string& info);
  bool commit(const std::string& id, const Change& change);
  /// Deletes the session and its checkpoints (no-op for an unknown id).
  void remove(const std::string& id);

  struct IndexRow {
    std::string id, owner, info;  ///< info: the info record (not yet checked)
  };
  /// Every stored session, by id.
  std::vector<IndexRow> index();

  struct Loaded {
    std::string recipe, now;
    std::uint64_t checkpoint_counter = 0;
    std::vector<std::pair<std::string, std::string>> checkpoints;  ///< oldest first
  };
  Loaded load(const std::string& id);

  /// Set when the WAL found at open had lost acknowledged transactions (see the header).
  const std::optional<WalCheck>& wal_damage() const { return wal_damage_; }

 private:
  struct Statement;
  void lock(const std::string& directory);
  void open_database(Sync sync);
  void exec(const char* sql);
  void close() noexcept;
  void close_lock() noexcept;
  /// Throws the SessionError of SQLite code rc: "store: <function> (<what>): <sqlite message>".
  [[noreturn]] void fail(const char* function, const char* what, int rc);
  /// The WAL check before SQLite opens the database (see the header).
  void check_wal_before_open();
  std::string path_;
  std::optional<WalCheck> wal_damage_;
  int lock_fd_ = -1;
  sqlite3* db_ = nullptr;
  std::mutex mutex_;
  std::unique_ptr<Statement> create_, update_, add_cp_, drop_cp_, remove_s_, remove_c_, index_,
      load_s_, load_c_;
};

}  // namespace vortexd::session
