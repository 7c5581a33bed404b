// DaemonOptions::validate() and limits(); see vortexd/daemon/daemon.h.
#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

#include "auth.h"
#include "service.h"
#include "vortexd/daemon/daemon.h"

namespace vortexd::daemon {

namespace {

using Names = DaemonOptions::Names;

/// A field as the message names it: as is, or as the flag of vortexd.
std::string name(const char* field, Names names) {
  if (names == Names::kFields) return field;
  std::string flag = std::string("--") + field;
  for (char& c : flag)
    if (c == '_') c = '-';
  return flag;
}

std::string value(int v) { return std::to_string(v); }
std::string value(const std::string& v) { return '"' + v + '"'; }
std::string value(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back as v
  return std::string(buf, r.ptr);
}

/// Checks one field at a time and throws the first rule broken.
class Checker {
 public:
  explicit Checker(Names names) : names_(names) {}

  template <class T>
  void fail(const char* field, const T& v, const std::string& reason) const {
    throw InvalidOption(field, reason, name(field, names_) + " = " + value(v) + ": " + reason);
  }
  template <class T>
  void range(const char* field, T v, Range<T> r) const {
    if (!(v >= r.min && v <= r.max))
      fail(field, v, "must be in [" + value(r.min) + ", " + value(r.max) + "]");
  }
  void member(const char* field, const std::string& v, std::initializer_list<const char*> allowed) const {
    std::string list;
    for (const char* a : allowed) {
      if (v == a) return;
      list += list.empty() ? a : std::string(", ") + a;
    }
    fail(field, v, "must be one of " + list);
  }
  std::string operator()(const char* field) const { return name(field, names_); }

 private:
  Names names_;
};

void check_fields(const DaemonOptions& o, const Checker& c) {
  c.range("threads", o.threads, Bounds::threads);
  c.range("drain_timeout", o.drain_timeout, Bounds::drain_timeout);
  if (!o.replica_id.empty() && !valid_replica_id(o.replica_id))
    c.fail("replica_id", o.replica_id, "must be 1..63 characters of [a-z0-9-], starting and ending with [a-z0-9]");
  c.range("solver_threads", o.solver_threads, Bounds::solver_threads);
  c.range("max_solver_threads", o.max_solver_threads, Bounds::max_solver_threads);
  c.range("max_session_memory_mb", o.max_session_memory_mb, Bounds::max_session_memory_mb);
  c.range("max_sessions", o.max_sessions, Bounds::max_sessions);
  c.range("max_panels", o.max_panels, Bounds::max_panels);
  c.range("max_wake_panels", o.max_wake_panels, Bounds::max_wake_panels);
  c.range("max_saved_states", o.max_saved_states, Bounds::max_saved_states);
  c.range("max_message_bytes", o.max_message_bytes, Bounds::max_message_bytes);
  c.range("max_sessions_per_owner", o.max_sessions_per_owner, Bounds::max_sessions_per_owner);
  c.member("sync", o.sync, {"normal", "full"});
  c.range("idle_evict_seconds", o.idle_evict_seconds, Bounds::idle_evict_seconds);
  c.range("max_memory_mb", o.max_memory_mb, Bounds::max_memory_mb);
  c.member("log_level", o.log_level, {"trace", "debug", "info", "warn", "error"});
}

/// The rules between fields, in the order (and, with Names::kFlags, the words) of the checks
/// the vortexd binary has always made.
void check_rules(const DaemonOptions& o, const Checker& c) {
  const bool tls = !o.tls_cert.empty() || !o.tls_key.empty();
  if (tls && o.tls_key.empty()) c.fail("tls_key", o.tls_key, c("tls_cert") + " and " + c("tls_key") + " go together");
  if (tls && o.tls_cert.empty()) c.fail("tls_cert", o.tls_cert, c("tls_cert") + " and " + c("tls_key") + " go together");
  if (!o.tls_client_ca.empty() && !tls)
    c.fail("tls_client_ca", o.tls_client_ca, c("tls_client_ca") + " needs " + c("tls_cert") + " and " + c("tls_key"));
  // (max_memory_mb without data_dir is an admission budget instead: session_manager.)
  const std::string evict = c("idle_evict_seconds") + " needs " + c("data_dir") +
                            " (eviction without a store would lose sessions)";
  if (o.idle_evict_seconds > 0 && o.data_dir.empty()) c.fail("idle_evict_seconds", o.idle_evict_seconds, evict);
  if (o.solver_threads > o.effective_max_solver_threads())
    c.fail("solver_threads", o.solver_threads,
           "must be <= " + c("max_solver_threads") + " (" +
               std::to_string(o.effective_max_solver_threads()) +
               (o.max_solver_threads == 0 ? ", the machine's cores)" : ")"));
  if (!is_loopback(o.listen) && !(tls && !o.auth_tokens.empty()) && !o.allow_insecure_remote)
    c.fail("listen", o.listen,
           "refusing a non-loopback address without TLS (" + c("tls_cert") + "/" + c("tls_key") + ") and tokens (" +
               c("auth_tokens") + "); pass " + c("allow_insecure_remote") + " to accept it");
  // The metrics endpoint has neither TLS nor tokens: a non-loopback address must be asked for.
  // (An address that is not host:port at all fails at start, metrics_listen_failed.)
  const bool metrics_host =
      !o.metrics_listen.empty() && o.metrics_listen.find(':') != std::string::npos;
  if (metrics_host && !is_loopback(o.metrics_listen) && !o.allow_insecure_remote)
    c.fail(
        "metrics_listen", o.metrics_listen,
        "refusing a non-loopback metrics address (the endpoint has no TLS and no tokens); pass " +
            c("allow_insecure_remote") + " to accept it");
}

}  // namespace

void DaemonOptions::validate(Names names) const {
  const Checker c(names);
  check_fields(*this, c);
  check_rules(*this, c);
}

namespace {

// The memory this process may use, bytes: the cgroup (v2) limit if it has one, else MemTotal;
// 0 if neither can be read.
std::size_t machine_memory_bytes() {
  std::size_t total = 0;
  if (std::ifstream meminfo("/proc/meminfo"); meminfo) {
    std::string key, unit;
    std::size_t kb = 0;
    while (meminfo >> key >> kb >> unit)
      if (key == "MemTotal:") {
        total = kb * 1024;
        break;
      }
  }
  if (std::ifstream cg("/sys/fs/cgroup/memory.max"); cg) {
    std::string v;
    cg >> v;
    if (!v.empty() && v != "max") {
      const std::size_t limit = std::strtoull(v.c_str(), nullptr, 10);
      if (limit > 0 && (total == 0 || limit < total)) total = limit;
    }
  }
  return total;
}

}  // namespace

std::size_t DaemonOptions::effective_max_session_bytes() const {
  if (max_session_memory_mb > 0) return static_cast<std::size_t>(max_session_memory_mb) << 20;
  return machine_memory_bytes() / 4 * 3;
}

int DaemonOptions::effective_threads() const {
  if (threads > 0) return threads;
  return static_cast<int>(
      std::min<long long>(2LL * max_sessions + kThreadHeadroom, Bounds::threads.max));
}

int DaemonOptions::effective_max_solver_threads() const {
  if (max_solver_threads > 0) return max_solver_threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

session::Limits DaemonOptions::limits() const {
  session::Limits l;
  l.max_sessions = max_sessions;
  l.max_panels_per_session = max_panels;
  l.max_wake_panels = max_wake_panels;
  l.max_saved_states = max_saved_states;
  l.max_message_bytes = max_message_bytes;
  l.solver_threads = solver_threads;
  l.max_solver_threads = effective_max_solver_threads();
  l.max_session_bytes = effective_max_session_bytes();
  l.max_sessions_per_owner = max_sessions_per_owner;
  return l;
}

}  // namespace vortexd::daemon
