// SessionManager: the table of sessions, in memory and (optionally) in the store. Session ids are
// "s-<counter>-<16 random hex digits>": unique (the counter, continued after a restart) and not
// guessable (std::random_device), so that one client cannot address another client's session by
// trying ids. See session.h for the contract.
#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <random>

#include <spdlog/spdlog.h>

#include "vortexd/session/record.h"
#include "vortexd/session/session.h"
#include "vortexd/session/store.h"

namespace vortexd::session {

namespace {

using Clock = std::chrono::steady_clock;

std::string random_hex64() {
  std::random_device device;
  const std::uint64_t hi = device(), lo = device();
  const std::uint64_t v = (hi << 32) ^ lo;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

[[noreturn]] void full(int max_sessions) {
  throw SessionError(Code::kResourceExhausted,
                     "max_sessions = " + std::to_string(max_sessions) + " sessions are open");
}

[[noreturn]] void owner_full(int max) {
  throw SessionError(Code::kResourceExhausted, "max_sessions_per_owner = " + std::to_string(max) +
                                                   " sessions of this owner are open: close one first");
}

[[noreturn]] void unknown(const std::string& id) {
  throw SessionError(Code::kNotFound, "unknown session '" + id + "'");
}

/// The counter of an id "s-<counter>-<hex>", 0 if it has another form.
std::uint64_t counter_of(const std::string& id) {
  if (id.rfind("s-", 0) != 0) return 0;
  std::uint64_t v = 0;
  const auto r = std::from_chars(id.data() + 2, id.data() + id.size(), v);
  return r.ec == std::errc() ? v : 0;
}

}  // namespace

struct SessionManager::Entry {
  std::string id, owner;
  std::mutex call;                   ///< held for the duration of each call (Lease)
  // Guarded by the manager's mutex_:
  std::shared_ptr<Session> session;  ///< null: in the store only
  std::string lost;                  ///< non-empty: the kDataLoss message
  Info info;                         ///< as of the eviction (or recovery)
  bool closed = false;
  Clock::time_point last_used = Clock::now();
};

SessionManager::SessionManager(Limits limits, ManagerOptions options)
    : limits_(limits), options_(std::move(options)) {
  if (!options_.store) return;
  if (!options_.rebuild) throw std::invalid_argument("SessionManager: a store needs a rebuild function");
  // Recovery: the index first (so every session is listed), then every session rebuilt.
  for (auto& row : options_.store->index()) {
    auto e = std::make_shared<Entry>();
    e->id = row.id;
    e->owner = row.owner;
    e->info.id = row.id;
    try {
      record::StoredInfo stored = record::decode_info(row.info);
      if (stored.owner != row.owner || stored.info.id != row.id)
        throw SessionError(Code::kDataLoss, "stored record: the info names another session or owner");
      e->info = std::move(stored.info);
    } catch (const SessionError& err) {
      e->lost = "session '" + row.id + "': the info: " + err.what();
    }
    counter_ = std::max(counter_, counter_of(row.id));
    sessions_.emplace(row.id, std::move(e));
  }
  if (const auto& damage = options_.store->wal_damage()) {
    // The lost transactions' pages name the sessions they changed (a page may also hold a
    // neighbouring session's row: that one is refused too, which is the safe side). When they
    // name none (the damage hit the names themselves), every session is suspect.
    bool named = false;
    for (const auto& [id, e] : sessions_)
      named = named || damage->damaged_pages.find(id) != std::string::npos;
    for (auto& [id, e] : sessions_) {
      if (!e->lost.empty() || (named && damage->damaged_pages.find(id) == std::string::npos))
        continue;
      e->lost = "session '" + id +
                "': the store's write-ahead log was damaged while the daemon was down, and "
                "changes to this session that had been acknowledged are lost (" +
                damage->detail + "); close it and create it again";
    }
  }
  int recovered = 0, lost = 0;
  for (auto& [id, e] : sessions_) {
    const std::lock_guard call(e->call);
    if (e->lost.empty()) {
      try {
        e->session = load(*e);
      } catch (const SessionError&) {
      }
    }
    if (e->lost.empty()) {
      ++recovered;
    } else {
      ++lost;
      spdlog::error("event=session_data_loss session={} error=\"{}\"", id, e->lost);
    }
    enforce_budget(e.get());
  }
  if (!sessions_.empty())
    spdlog::info("event=recovered sessions={} data_loss={} resident={} store={}", recovered, lost, resident(),
                 options_.store->path());
  if (options_.idle_evict_seconds > 0 || options_.max_memory_bytes > 0)
    sweep_thread_ = std::thread([this] { sweeper(); });
}

SessionManager::~SessionManager() {
  {
    const std::lock_guard lock(sweep_mutex_);
    stop_ = true;
  }
  sweep_wake_.notify_all();
  if (sweep_thread_.joinable()) sweep_thread_.join();
}

std::shared_ptr<Session> SessionManager::load(Entry& e) {
  try {
    Store::Loaded rows = options_.store->load(e.id);
    // Each record decoded with its name in the message.
    auto named = [](const std::string& what, auto&& decode) {
      try {
        return decode();
      } catch (const SessionError& err) {
        throw SessionError(err.code(), what + ": " + err.what());
      }
    };
    const record::Recipe recipe = named("the recipe", [&] { return record::decode_recipe(rows.recipe); });
    if (recipe.owner != e.owner)
      throw SessionError(Code::kDataLoss, "stored record: the recipe names another owner");
    SessionSnapshot now = named("the state", [&] { return record::decode_snapshot(rows.now); });
    std::deque<std::pair<std::string, SessionSnapshot>> checkpoints;
    for (const auto& row : rows.checkpoints)
      checkpoints.emplace_back(row.first,
                               named("checkpoint '" + row.first + "'", [&] { return record::decode_snapshot(row.second); }));
    SessionSetup setup;
    try {
      setup = options_.rebuild(recipe.bytes);
    } catch (const SessionError& err) {
      throw SessionError(Code::kDataLoss, std::string("the stored CreateSession request no longer builds: ") + err.what());
    }
    auto session = std::make_shared<Session>(e.id, std::move(setup), limits_);
    session->recover(std::move(now), std::move(checkpoints), rows.checkpoint_counter);
    session->attach(options_.store, e.owner);
    const std::lock_guard lock(mutex_);
    e.info = session->published();
    return session;
  } catch (const SessionError& err) {
    if (err.code() == Code::kDataLoss || err.code() == Code::kInvalidArgument ||
        err.code() == Code::kResourceExhausted) {
      const std::lock_guard lock(mutex_);
      e.lost = "session '" + e.id + "': " + err.what();
      throw SessionError(Code::kDataLoss, e.lost);
    }
    throw;  // a store error (kInternal): not the record's fault, try again next call
  } catch (const std::exception& err) {
    const std::lock_guard lock(mutex_);
    e.lost = "session '" + e.id + "': rebuilding from the store failed: " + err.what();
    throw SessionError(Code::kDataLoss, e.lost);
  }
}

std::shared_ptr<Session> SessionManager::create(SessionSetup setup, const std::string& owner,
                                                const std::string& recipe) {
  std::string id;
  std::shared_ptr<Session> session;  // null at the first check
  auto check_limits = [&] {
    if (static_cast<int>(sessions_.size()) >= limits_.max_sessions) full(limits_.max_sessions);
    if (session && !options_.store && options_.max_memory_bytes > 0) check_budget(*session);
    if (limits_.max_sessions_per_owner > 0) {
      int mine = 0;
      for (const auto& [sid, e] : sessions_) mine += e->owner == owner ? 1 : 0;
      if (mine >= limits_.max_sessions_per_owner) owner_full(limits_.max_sessions_per_owner);
    }
  };
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    check_limits();
    id = "s-" + std::to_string(++counter_) + "-" + random_hex64();
  }
  // Building the model can take a while: not under the lock.
  session = std::make_shared<Session>(id, std::move(setup), limits_);
  auto e = std::make_shared<Entry>();
  e->id = id;
  e->owner = owner;
  e->session = session;
  e->info = session->published();
  // Written before the session is reachable (so a close() cannot race with the write).
  if (options_.store) {
    options_.store->create(id, owner, record::encode_recipe(owner, recipe),
                           record::encode_snapshot(session->snapshot()),
                           record::encode_info(owner, session->info()));
    session->attach(options_.store, owner);
  }
  try {
    const std::lock_guard<std::mutex> lock(mutex_);
    check_limits();
    sessions_.emplace(id, e);
  } catch (...) {
    if (options_.store) options_.store->remove(id);
    throw;
  }
  if (options_.store) {
    const std::lock_guard call(e->call);
    enforce_budget(e.get());
  }
  return session;
}

std::shared_ptr<SessionManager::Entry> SessionManager::entry(const std::string& id) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) unknown(id);
  return it->second;
}

SessionManager::Lease SessionManager::acquire(const std::string& id, const std::string& owner) {
  const std::shared_ptr<Entry> e = entry(id);
  if (e->owner != owner)
    throw SessionError(Code::kPermissionDenied, "session '" + id + "' belongs to another owner");
  std::unique_lock call(e->call);
  std::shared_ptr<Session> session;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (e->closed) unknown(id);
    if (!e->lost.empty()) throw SessionError(Code::kDataLoss, e->lost);
    session = e->session;
    e->last_used = Clock::now();
  }
  if (!session) {
    session = load(*e);
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      e->session = session;
    }
    enforce_budget(e.get());
  }
  return Lease{session, std::unique_lock<std::mutex>(session->mutex())};
  // (the entry's call lock is released here; the session's own mutex now serialises calls, and
  // eviction takes both, so a leased session is never evicted)
}

std::shared_ptr<Session> SessionManager::get(const std::string& id) {
  const std::shared_ptr<Entry> e = entry(id);
  std::unique_lock call(e->call);
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (e->closed) unknown(id);
    if (!e->lost.empty()) throw SessionError(Code::kDataLoss, e->lost);
    e->last_used = Clock::now();
    if (e->session) return e->session;
  }
  auto session = load(*e);
  const std::lock_guard<std::mutex> lock(mutex_);
  e->session = session;
  return session;
}

void SessionManager::close(const std::string& id, const std::string& owner) {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) unknown(id);
    if (it->second->owner != owner)
      throw SessionError(Code::kPermissionDenied, "session '" + id + "' belongs to another owner");
  }
  // The store first: when its write fails (a full disk: kResourceExhausted), the session stays
  // in memory and on disk, and the failed call has changed nothing. A call in flight that
  // commits after the removal finds no row and writes nothing.
  if (options_.store) options_.store->remove(id);
  std::shared_ptr<Entry> closed;  // released after the lock, outside the table's critical section
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) unknown(id);  // a concurrent CloseSession was first
    closed = std::move(it->second);
    closed->closed = true;
    sessions_.erase(it);
  }
}

std::vector<std::shared_ptr<Session>> SessionManager::list() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<Session>> out;
  out.reserve(sessions_.size());
  for (const auto& [id, e] : sessions_)  // std::map: sorted by id
    if (e->session) out.push_back(e->session);
  return out;
}

std::vector<Info> SessionManager::infos(const std::string& owner) const {
  std::vector<Info> out;
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [id, e] : sessions_) {
    if (e->owner != owner) continue;
    out.push_back(e->session ? e->session->published() : e->info);
  }
  return out;
}

int SessionManager::size() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(sessions_.size());
}

int SessionManager::resident() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  int n = 0;
  for (const auto& [id, e] : sessions_) n += e->session ? 1 : 0;
  return n;
}

std::size_t SessionManager::memory_bytes() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::size_t n = 0;
  for (const auto& [id, e] : sessions_)
    if (e->session) n += e->session->memory_bytes();
  return n;
}

void SessionManager::check_budget(const Session& candidate) const {
  std::size_t held = 0;
  for (const auto& [id, e] : sessions_)
    if (e->session) held += e->session->reserved_bytes();
  const std::size_t want = candidate.reserved_bytes(), budget = options_.max_memory_bytes;
  if (want <= budget && held <= budget - want) return;
  const auto mib = [](std::size_t b) { return std::to_string((b + (1u << 20) - 1) >> 20); };
  throw SessionError(Code::kResourceExhausted,
                     "the session would need about " + mib(want) + " MiB at its largest, and the " +
                         std::to_string(sessions_.size()) + " open sessions hold about " +
                         mib(held) + " MiB of the daemon's budget of " + mib(budget) +
                         " MiB (--max-memory-mb): close a session or use fewer panels");
}

// Evicts least recently used resident sessions (not `keep`, whose call lock the caller holds,
// nor any session in a call) until the estimate is within max_memory_bytes.
void SessionManager::enforce_budget(const Entry* keep) {
  if (!options_.store || options_.max_memory_bytes == 0) return;
  for (;;) {
    std::vector<std::shared_ptr<Entry>> candidates;
    std::size_t total = 0;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, e] : sessions_) {
        if (!e->session) continue;
        total += e->session->memory_bytes();
        if (e.get() != keep) candidates.push_back(e);
      }
    }
    if (total <= options_.max_memory_bytes || candidates.empty()) return;
    std::sort(candidates.begin(), candidates.end(),
              [](const auto& a, const auto& b) { return a->last_used < b->last_used; });
    bool evicted = false;
    for (const auto& e : candidates) {
      std::unique_lock call(e->call, std::try_to_lock);
      if (!call.owns_lock()) continue;
      std::shared_ptr<Session> s;
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        s = e->session;
      }
      if (!s) continue;
      std::unique_lock busy(s->mutex(), std::try_to_lock);
      if (!busy.owns_lock()) continue;
      const std::lock_guard<std::mutex> lock(mutex_);
      e->info = s->published();
      e->session.reset();
      spdlog::debug("event=evicted session={} reason=memory", e->id);
      evicted = true;
      break;
    }
    if (!evicted) return;
  }
}

void SessionManager::evict_now() {
  if (!options_.store) return;
  if (options_.idle_evict_seconds > 0) {
    const auto limit = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(options_.idle_evict_seconds));
    std::vector<std::shared_ptr<Entry>> idle;
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      const auto now = Clock::now();
      for (const auto& [id, e] : sessions_)
        if (e->session && now - e->last_used >= limit) idle.push_back(e);
    }
    for (const auto& e : idle) {
      std::unique_lock call(e->call, std::try_to_lock);
      if (!call.owns_lock()) continue;
      std::shared_ptr<Session> s;
      {
        const std::lock_guard<std::mutex> lock(mutex_);
        s = e->session;
      }
      if (!s) continue;
      std::unique_lock busy(s->mutex(), std::try_to_lock);
      if (!busy.owns_lock()) continue;
      const std::lock_guard<std::mutex> lock(mutex_);
      if (Clock::now() - e->last_used < limit) continue;
      e->info = s->published();
      e->session.reset();
      spdlog::debug("event=evicted session={} reason=idle", e->id);
    }
  }
  enforce_budget(nullptr);
}

void SessionManager::sweeper() {
  std::unique_lock lock(sweep_mutex_);
  while (!sweep_wake_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stop_; })) {
    lock.unlock();
    try {
      evict_now();
    } catch (const std::exception& e) {
      spdlog::warn("event=evict_failed error=\"{}\"", e.what());
    }
    lock.lock();
  }
}

}  // namespace vortexd::session
