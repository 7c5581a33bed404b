// vortexd: the gRPC daemon serving vortexd.v1.Aerodynamics (plus grpc.health.v1 and server
// reflection) over persistent panel-method sessions. The daemon itself is a library
// (vortexd/daemon/daemon.h); this file is its command line and its signal handling.
//
// Lifecycle: block SIGTERM / SIGINT, parse the flags (command line and optional --config file)
// into DaemonOptions, check them, configure logging, start the Daemon (recovers the store, binds
// the port: port 0 picks a free one, printed and written to --port-file; metrics endpoint;
// systemd READY=1 and watchdog: daemon.h), print "vortexd listening on ADDR (port N)" and wait.
// On SIGTERM or SIGINT: log event=shutdown, drain the daemon (STOPPING=1, health NOT_SERVING,
// stop accepting calls, let calls in flight finish for up to --drain-timeout s, then they are
// cancelled), exit 0. Exit 1 when the flags break a rule between them, the port cannot be bound,
// a port file cannot be written, the metrics address cannot be bound, or the token file or the
// store cannot be opened; bad flags exit with CLI11's non-zero codes (--help and --version exit 0).
//
// Durability: with --data-dir the sessions live in a SQLite store (store.h) and are recovered
// from it before the port is bound (so before READY=1); without it they live in memory only.
// Security: --auth-tokens turns on bearer-token authentication (auth.h, service.h); --tls-cert
// and --tls-key serve TLS (--tls-client-ca: mutual TLS). A listening address that is not
// loopback is refused (exit 1) unless the daemon has both TLS and tokens, or
// --allow-insecure-remote is given.
#include <pthread.h>
#include <signal.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "service.h"
#include "vortexd/daemon/daemon.h"

namespace {

using vortexd::daemon::Bounds;
using vortexd::daemon::DaemonOptions;

template <class T>
CLI::Range range(vortexd::daemon::Range<T> r) {
  return CLI::Range(r.min, r.max);
}

void add_network_flags(CLI::App& app, DaemonOptions& o) {
  app.add_option("--listen", o.listen,
                 "Address to listen on, host:port (IPv6 as [::1]:port); port 0 picks a free port, "
                 "which is printed and written to --port-file")
      ->capture_default_str()
      ->type_name("ADDR");
  app.add_option("--port-file", o.port_file,
                 "Write the bound TCP port (decimal, one line) to this file once listening")
      ->type_name("PATH");
  app.add_option("--threads", o.threads,
                 "Call threads (threads): calls running at once (one more may run on gRPC's own "
                 "thread); as many more may wait, calls beyond are RESOURCE_EXHAUSTED; "
                 "0 = 2 x max-sessions + 16")
      ->capture_default_str()
      ->check(range(Bounds::threads))
      ->type_name("N");
}

void add_limit_flags(CLI::App& app, DaemonOptions& o) {
  app.add_option("--solver-threads", o.solver_threads,
                 "Default worker threads per session solve (when a session's solver.threads is 0); "
                 "1 keeps concurrent sessions from oversubscribing the cores, 0 = all cores")
      ->check(range(Bounds::solver_threads))
      ->type_name("N")
      ->default_val(1);
  app.add_option("--max-solver-threads", o.max_solver_threads,
                 "Most solver threads a session may ask for (solver.threads); 0 = the machine's "
                 "cores")
      ->capture_default_str()
      ->check(range(Bounds::max_solver_threads))
      ->type_name("N");
  app.add_option("--max-session-memory-mb", o.max_session_memory_mb,
                 "Most memory one session may need at its largest, MiB (CreateSession refuses a "
                 "bigger one); 0 = three quarters of the machine's memory or cgroup limit")
      ->capture_default_str()
      ->check(range(Bounds::max_session_memory_mb))
      ->type_name("MB");
  app.add_option("--max-sessions", o.max_sessions, "Maximum open sessions (sessions)")
      ->capture_default_str()
      ->check(range(Bounds::max_sessions))
      ->type_name("N");
  app.add_option("--max-panels", o.max_panels, "Maximum body panels per session (panels)")
      ->capture_default_str()
      ->check(range(Bounds::max_panels))
      ->type_name("N");
  app.add_option("--max-wake-panels", o.max_wake_panels,
                 "Maximum wake panels per session: wake.max_rows x trailing-edge segments (panels)")
      ->capture_default_str()
      ->check(range(Bounds::max_wake_panels))
      ->type_name("N");
  app.add_option("--max-saved-states", o.max_saved_states,
                 "Checkpoints kept per session; saving more evicts the oldest (checkpoints)")
      ->capture_default_str()
      ->check(range(Bounds::max_saved_states))
      ->type_name("N");
  app.add_option("--max-message-bytes", o.max_message_bytes,
                 "Maximum gRPC message size, received and sent (bytes)")
      ->capture_default_str()
      ->check(range(Bounds::max_message_bytes))
      ->type_name("BYTES");
}

void add_lifecycle_flags(CLI::App& app, DaemonOptions& o) {
  app.add_option("--drain-timeout", o.drain_timeout,
                 "On SIGTERM / SIGINT, seconds the calls in flight may take to finish before they "
                 "are cancelled (keep systemd's TimeoutStopSec and Kubernetes' "
                 "terminationGracePeriodSeconds above it)")
      ->capture_default_str()
      ->check(range(Bounds::drain_timeout))
      ->type_name("SECONDS");
  app.add_option("--replica-id", o.replica_id,
                 "Replica id behind a router: session ids become <replica-id>.<id> and the router "
                 "sends every call of a session to the replica its id names (deploy/README.md); "
                 "1..63 of [a-z0-9-]; empty = no prefix")
      ->check([](const std::string& v) {
        return v.empty() || vortexd::daemon::valid_replica_id(v)
                   ? std::string()
                   : std::string("must be 1..63 characters of [a-z0-9-], starting and ending with [a-z0-9]");
      })
      ->type_name("ID");
  app.add_option("--metrics-listen", o.metrics_listen,
                 "Serve Prometheus metrics over HTTP at http://ADDR/metrics (e.g. 127.0.0.1:9464; "
                 "port 0 picks a free one; not loopback: needs --allow-insecure-remote, the "
                 "endpoint has no TLS and no tokens); empty = off")
      ->type_name("ADDR");
  app.add_option("--metrics-port-file", o.metrics_port_file,
                 "Write the bound metrics TCP port (decimal, one line) to this file")
      ->type_name("PATH");
}

void add_store_flags(CLI::App& app, DaemonOptions& o) {
  app.add_option("--data-dir", o.data_dir,
                 "Keep sessions in a SQLite store (WAL) in this directory: every acknowledged "
                 "CreateSession/SetState/Step/SaveState/RestoreState/CloseSession survives kill -9, "
                 "and the sessions are recovered on start; empty = in memory only")
      ->type_name("DIR");
  app.add_option("--sync", o.sync,
                 "Store durability: normal survives the death of the process (kill -9, crash); "
                 "full also an OS crash or power loss (an fsync per call)")
      ->capture_default_str()
      ->check(CLI::IsMember({"normal", "full"}))
      ->type_name("MODE");
  app.add_option("--idle-evict-seconds", o.idle_evict_seconds,
                 "With --data-dir: drop sessions idle this long from memory (they stay in the store "
                 "and are rebuilt on their next call); 0 = never")
      ->capture_default_str()
      ->check(range(Bounds::idle_evict_seconds))
      ->type_name("SECONDS");
  app.add_option("--max-memory-mb", o.max_memory_mb,
                 "Memory budget of the sessions. With --data-dir: evict the least recently used "
                 "while their estimated memory (state, checkpoints, influence cache) exceeds "
                 "it. Without: refuse a CreateSession (RESOURCE_EXHAUSTED) whose estimated peak "
                 "does not fit beside the open sessions' peaks. 0 = no budget")
      ->capture_default_str()
      ->check(range(Bounds::max_memory_mb))
      ->type_name("MB");
  app.add_option("--max-sessions-per-owner", o.max_sessions_per_owner,
                 "Maximum sessions per owner (authenticated caller); 0 = only --max-sessions")
      ->capture_default_str()
      ->check(range(Bounds::max_sessions_per_owner))
      ->type_name("N");
}

void add_security_flags(CLI::App& app, DaemonOptions& o) {
  app.add_option("--auth-tokens", o.auth_tokens,
                 "Authenticate callers: a file of \"owner token\" lines; calls carry the metadata "
                 "\"authorization: Bearer <token>\"; each session belongs to the owner that created it")
      ->type_name("FILE");
  app.add_option("--tls-cert", o.tls_cert, "Serve TLS with this PEM certificate chain (with --tls-key)")
      ->type_name("PEM");
  app.add_option("--tls-key", o.tls_key, "The PEM private key of --tls-cert")->type_name("PEM");
  app.add_option("--tls-client-ca", o.tls_client_ca,
                 "Mutual TLS: require client certificates signed by this PEM CA bundle")
      ->type_name("PEM");
  app.add_flag("--allow-insecure-remote", o.allow_insecure_remote,
               "Allow a non-loopback --listen address without TLS and tokens (e.g. behind a router "
               "or service mesh that provides both), and a non-loopback --metrics-listen");
  app.add_option("--log-level", o.log_level, "Log level on stderr (key=value lines); debug logs every call")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->type_name("LEVEL");
}

/// Every flag, in the order of --help.
void add_flags(CLI::App& app, DaemonOptions& o) {
  app.set_version_flag("--version", std::string(vortexd::daemon::version()));
  app.set_config("--config", "",
                 "Read flags from a TOML or INI file (one `name = value` per line, name = the long "
                 "flag without --, e.g. max-sessions = 8); command-line flags take precedence")
      ->type_name("FILE");
  add_network_flags(app, o);
  add_limit_flags(app, o);
  add_lifecycle_flags(app, o);
  add_store_flags(app, o);
  add_security_flags(app, o);
}

void configure_logging(const std::string& level) {
  auto logger = spdlog::stderr_color_mt("vortexd");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%eZ level=%l %v", spdlog::pattern_time_type::utc);
  spdlog::set_level(spdlog::level::from_str(level));
  spdlog::flush_on(spdlog::level::trace);
}

/// Blocks SIGTERM and SIGINT in this thread, before any other starts, so that every thread
/// inherits the mask and only the sigwait() of drain_on_signal() receives them. Ignores SIGPIPE.
sigset_t block_stop_signals() {
  sigset_t stop;
  if (sigemptyset(&stop) != 0 || sigaddset(&stop, SIGTERM) != 0 || sigaddset(&stop, SIGINT) != 0)
    throw std::runtime_error(std::string("sigemptyset/sigaddset: ") + std::strerror(errno));
  if (const int rc = pthread_sigmask(SIG_BLOCK, &stop, nullptr); rc != 0)
    throw std::runtime_error(std::string("pthread_sigmask: ") + std::strerror(rc));
  if (signal(SIGPIPE, SIG_IGN) == SIG_ERR) throw std::runtime_error(std::string("signal(SIGPIPE): ") + std::strerror(errno));
  return stop;
}

/// Waits for SIGTERM or SIGINT, then drains the daemon (in the thread main starts).
void drain_on_signal(const sigset_t& stop, vortexd::daemon::Daemon& daemon) {
  int sig = 0;
  while (sigwait(&stop, &sig) != 0) {
  }
  spdlog::info("event=shutdown signal={} grace_s={} sessions={}", sig == SIGTERM ? "SIGTERM" : "SIGINT",
               daemon.options().drain_timeout, daemon.session_count());
  daemon.drain();
}

}  // namespace

int main(int argc, char** argv) {
  const sigset_t stop = block_stop_signals();
  DaemonOptions options;
  CLI::App app{"vortexd " + std::string(vortexd::daemon::version()) +
                   ": persistent unsteady panel-method sessions over gRPC (vortexd.v1.Aerodynamics, "
                   "grpc.health.v1, server reflection). Stops gracefully on SIGTERM / SIGINT.",
               "vortexd"};
  add_flags(app, options);
  CLI11_PARSE(app, argc, argv);
  configure_logging(options.log_level);
  try {
    options.validate(DaemonOptions::Names::kFlags);
  } catch (const vortexd::daemon::InvalidOption& e) {
    if (e.field() == "listen")
      spdlog::error("event=insecure_listen address={} error=\"{}\"", options.listen, e.reason());
    else
      spdlog::error("event=bad_flags error=\"{}\"", e.reason());
    return 1;
  }
  try {
    vortexd::daemon::Daemon daemon(options);
    daemon.start();
    std::cout << "vortexd listening on " << daemon.address() << " (port " << daemon.port() << ")" << std::endl;
    std::thread stopper([&] { drain_on_signal(stop, daemon); });
    daemon.wait();
    stopper.join();
    spdlog::info("event=stopped");
    return 0;
  } catch (const vortexd::daemon::StartError& e) {
    spdlog::error("event={} {}", e.event(), e.details());
    return 1;
  } catch (const std::exception& e) {
    spdlog::critical("event=fatal error=\"{}\"", e.what());
    return 1;
  }
}
