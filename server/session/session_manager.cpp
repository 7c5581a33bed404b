// SessionManager: the table of open sessions. Session ids are "s-<counter>-<16 random hex
// digits>": unique (the counter) and not guessable (std::random_device), so that one client
// cannot address another client's session by trying ids.
#include <algorithm>
#include <cstdio>
#include <random>

#include "vortexd/session/session.h"

namespace vortexd::session {

namespace {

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

}  // namespace

SessionManager::SessionManager(Limits limits) : limits_(limits) {}

std::shared_ptr<Session> SessionManager::create(SessionSetup setup) {
  std::string id;
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (static_cast<int>(sessions_.size()) >= limits_.max_sessions) full(limits_.max_sessions);
    id = "s-" + std::to_string(++counter_) + "-" + random_hex64();
  }
  // Building the model can take a while: not under the lock.
  auto session = std::make_shared<Session>(id, std::move(setup), limits_);
  const std::lock_guard<std::mutex> lock(mutex_);
  if (static_cast<int>(sessions_.size()) >= limits_.max_sessions) full(limits_.max_sessions);
  sessions_.emplace(id, session);
  return session;
}

std::shared_ptr<Session> SessionManager::get(const std::string& id) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) throw SessionError(Code::kNotFound, "unknown session '" + id + "'");
  return it->second;
}

void SessionManager::close(const std::string& id) {
  std::shared_ptr<Session> closed;  // released after the lock, outside the table's critical section
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    const auto it = sessions_.find(id);
    if (it == sessions_.end()) throw SessionError(Code::kNotFound, "unknown session '" + id + "'");
    closed = std::move(it->second);
    sessions_.erase(it);
  }
}

std::vector<std::shared_ptr<Session>> SessionManager::list() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::shared_ptr<Session>> out;
  out.reserve(sessions_.size());
  for (const auto& [id, session] : sessions_) out.push_back(session);  // std::map: sorted by id
  return out;
}

int SessionManager::size() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(sessions_.size());
}

}  // namespace vortexd::session
