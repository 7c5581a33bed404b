// The vortexd daemon as a library: DaemonOptions (what the flags of the vortexd binary set) and
// Daemon (start, drain, wait). server/daemon/main.cpp parses the flags into DaemonOptions, starts
// a Daemon, drains it on SIGTERM / SIGINT and waits; tests start one in-process.
//
// Contract
// - DaemonOptions has one field per flag of vortexd (field = the long flag without "--", with
//   '_' for '-': --max-panels is max_panels), with the flag's default. validate() checks every
//   field and the rules between fields, and throws InvalidOption naming the field, the value
//   and the rule: "max_sessions = 0: must be in [1, 1048576]". kBounds below are the ranges;
//   the flags check the same ones.
// - Daemon(options) validates (InvalidOption) and starts nothing. start() does, in this order:
//   loads the token file (auth_tokens; event=auth), opens the store and recovers its sessions
//   (data_dir), starts the metrics endpoint (metrics_listen; its port to metrics_port_file),
//   binds the gRPC port (vortexd.v1.Aerodynamics on call threads (call_pool.h), grpc.health.v1
//   SERVING (NOT_SERVING while the call threads are saturated), server reflection behind the
//   tokens (reflection_service.h), 32 HTTP/2 streams per connection;
//   TLS with tls_cert/tls_key, mutual TLS with tls_client_ca; no SO_REUSEPORT, so a port in use
//   fails), starts the MemoryTrimmer (memory_trimmer.h: freed memory back to the system every
//   2 s once glibc holds more than 32 MiB of it), writes port_file, logs event=listening,
//   tells systemd READY=1 and, when systemd asks for it, starts the watchdog thread (WATCHDOG=1
//   every WATCHDOG_USEC / 2). It returns once the daemon is serving. Failures: StartError for the
//   port, the port files, the TLS files and the metrics address (event() and details() are the log
//   line main prints: "event=listen_failed address=127.0.0.1:50051 error=\"cannot bind\"");
//   std::runtime_error for the token file and the store; whatever is started is stopped again.
//   start() once only (std::logic_error otherwise).
// - drain(): STOPPING=1 to systemd, health NOT_SERVING, stop accepting calls, let the calls in
//   flight finish for at most drain_timeout s (then they are cancelled); returns when no call is
//   left. Idempotent and thread-safe (a second caller waits for the first); a no-op before
//   start().
// - wait(): blocks until the daemon has drained (returns at once if it never started), then
//   stops the watchdog. main calls it on its main thread while a signal thread calls drain().
// - The destructor drains with no grace (calls in flight are cancelled) and waits.
// - Process-wide effect of start(): grpc::EnableDefaultHealthCheckService(true) (for every
//   later server of the process). The Daemon does not touch
//   signals and does not configure logging (main does both); it logs through spdlog's default
//   logger.
// - Thread-safety: port(), address(), session_count() may be called from any thread once
//   start() has returned.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "vortexd/daemon/step_hook.h"
#include "vortexd/session/session.h"

namespace vortexd::daemon {

/// An inclusive range of a numeric option.
template <class T>
struct Range {
  T min, max;
};

/// The accepted range of every numeric option (the flags of vortexd check the same).
struct Bounds {
  // NOLINTNEXTLINE(readability-identifier-naming): named as the field it bounds
  static constexpr Range<int> threads{0, 100000};
  static constexpr Range<int> solver_threads{0, 1024};
  // NOLINTNEXTLINE(readability-identifier-naming): named as the field it bounds, as above
  static constexpr Range<int> max_solver_threads{0, 1024};
  static constexpr Range<int> max_sessions{1, 1 << 20};
  static constexpr Range<int> max_panels{1, 1 << 24};
  static constexpr Range<int> max_wake_panels{1, 1 << 28};
  static constexpr Range<int> max_saved_states{1, 1 << 16};
  static constexpr Range<int> max_message_bytes{1024, 2147483647};
  static constexpr Range<int> drain_timeout{0, 86400};
  static constexpr Range<double> idle_evict_seconds{0.0, 1e9};
  static constexpr Range<int> max_memory_mb{0, 1 << 24};
  // NOLINTNEXTLINE(readability-identifier-naming): named as the field it bounds, as above
  static constexpr Range<int> max_session_memory_mb{0, 1 << 24};
  static constexpr Range<int> max_sessions_per_owner{0, 1 << 20};
};

/// A DaemonOptions field that is out of range or breaks a rule between fields.
class InvalidOption : public std::invalid_argument {
 public:
  InvalidOption(std::string field, std::string reason, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)), reason_(std::move(reason)) {}
  /// The field, as in DaemonOptions ("max_sessions"), whatever the names of the message.
  const std::string& field() const noexcept { return field_; }
  /// The rule broken, without the "<field> = <value>: " of what().
  const std::string& reason() const noexcept { return reason_; }

 private:
  std::string field_, reason_;
};

/// start() could not bind, write a port file, read the TLS files or start the metrics endpoint.
class StartError : public std::runtime_error {
 public:
  StartError(std::string event, std::string details, const std::string& message)
      : std::runtime_error(message), event_(std::move(event)), details_(std::move(details)) {}
  /// The event of the log line: listen_failed, port_file_failed, tls_failed,
  /// metrics_listen_failed.
  const std::string& event() const noexcept { return event_; }
  /// The rest of the log line, key=value pairs ("address=... error=\"cannot bind\"").
  const std::string& details() const noexcept { return details_; }

 private:
  std::string event_, details_;
};

struct DaemonOptions {
  // Network
  std::string listen = "127.0.0.1:50051";  ///< host:port ([::1]:port); port 0 picks a free one
  std::string port_file;                   ///< the bound port is written here; "" = none
  /// Call threads (server/daemon/call_pool.h): the threads that run calls, started when
  /// needed. One more call may run on the gRPC thread that received it. Calls on one session
  /// run one at a time and wait without a thread; beyond the threads, as many calls may wait
  /// for one, and calls beyond those are RESOURCE_EXHAUSTED ("the daemon is busy"). 0 = 2 x
  /// max_sessions + kThreadHeadroom: every session can have a call running with room for
  /// listing and creating calls (64 clients each stepping at once: no error in
  /// Load.Kite64ClientsAtTheDefaults). Waiting calls, idle streams and unread answers hold no
  /// thread.
  int threads = 0;
  static constexpr int kThreadHeadroom = 16;
  /// threads with 0 resolved (at most Bounds::threads.max).
  int effective_threads() const;
  int drain_timeout = 30;  ///< s that calls in flight may take to finish in drain()
  std::string replica_id;  ///< session ids become <replica_id>.<id>; "" = no prefix
  // Limits (session::Limits)
  int solver_threads = 1;  ///< default solver threads of a session whose options say 0; 0 = all cores
  /// The most solver threads one session may ask for (solver.threads); 0 = the machine's cores.
  /// More threads than cores only slow a solve down, and thousands make libgomp's thread
  /// creation fail, which ends the process: CreateSession refuses them (INVALID_ARGUMENT).
  int max_solver_threads = 0;
  /// max_solver_threads with 0 resolved to the machine's cores (at least 1).
  int effective_max_solver_threads() const;
  int max_sessions = session::Limits{}.max_sessions;
  int max_panels = session::Limits{}.max_panels_per_session;
  int max_wake_panels = session::Limits{}.max_wake_panels;
  int max_saved_states = session::Limits{}.max_saved_states;
  int max_message_bytes = session::Limits{}.max_message_bytes;  ///< received and sent, bytes
  int max_sessions_per_owner = session::Limits{}.max_sessions_per_owner;  ///< 0 = max_sessions only
  // Metrics
  /// host:port of the Prometheus endpoint; "" = off. Not loopback: needs allow_insecure_remote
  /// (the endpoint has no TLS and no tokens).
  std::string metrics_listen;
  std::string metrics_port_file;  ///< its bound port is written here; "" = none
  // Store
  std::string data_dir;          ///< SQLite store directory; "" = sessions in memory only
  std::string sync = "normal";   ///< "normal" or "full" (an fsync per call)
  double idle_evict_seconds = 0; ///< with data_dir: evict sessions idle this long; 0 = never
  /// Memory budget of the sessions, MiB; 0 = none. With data_dir: eviction above it. Without:
  /// admission (session::ManagerOptions::max_memory_bytes).
  int max_memory_mb = 0;
  /// Most memory one session may need (panel::Solver::estimated_peak_bytes), MiB; CreateSession
  /// refuses a bigger one (RESOURCE_EXHAUSTED). 0 = three quarters of the machine's memory (the
  /// cgroup's limit if it has one, else MemTotal).
  int max_session_memory_mb = 0;
  /// max_session_memory_mb in bytes with 0 resolved (0 if the machine's memory is unknown).
  std::size_t effective_max_session_bytes() const;
  // Security
  std::string auth_tokens;  ///< token file ("owner token" lines); "" = no authentication
  std::string tls_cert, tls_key, tls_client_ca;  ///< PEM files; cert and key together
  /// allow a non-loopback listen without TLS and tokens, and a non-loopback metrics_listen
  bool allow_insecure_remote = false;
  // Logging: validated and reported here; the process applies it (main configures spdlog).
  std::string log_level = "info";  ///< trace, debug, info, warn, error

  /// For tests only (no flag): see step_hook.h. Empty in the vortexd binary.
  StepHook step_hook;

  /// How validate() names fields in its messages: as here ("max_sessions") or as the flags of
  /// vortexd ("--max-sessions"; what main prints).
  enum class Names { kFields, kFlags };
  /// See the header comment. The rules between fields: tls_cert and tls_key together;
  /// tls_client_ca needs both; idle_evict_seconds needs data_dir; a listen
  /// address that is not loopback (auth.h is_loopback()) needs TLS and auth_tokens, or
  /// allow_insecure_remote (field() = "listen"); a metrics_listen that is not loopback needs
  /// allow_insecure_remote (field() = "metrics_listen").
  void validate(Names names = Names::kFields) const;

  /// The session limits these options set.
  session::Limits limits() const;
};

class Daemon {
 public:
  /// Validates (InvalidOption); starts nothing.
  explicit Daemon(DaemonOptions options);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// See the header comment.
  void start();
  void drain();
  void wait();

  const DaemonOptions& options() const;
  /// The bound gRPC port (0 before start()).
  int port() const;
  /// options().listen with the bound port ("127.0.0.1:41234"); "" before start().
  const std::string& address() const;
  /// Sessions open (in memory and in the store); 0 before start().
  int session_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vortexd::daemon
