// vortexd: the gRPC daemon serving vortexd.v1.Aerodynamics (plus grpc.health.v1 and server
// reflection) over persistent panel-method sessions.
//
// Lifecycle: parse flags (command line and optional --config file), block SIGTERM / SIGINT, bind
// the listening port (port 0 picks a free one; it is printed and written to --port-file), start
// the metrics endpoint (--metrics-listen), serve, and tell systemd READY=1 (systemd_notify.h; a
// no-op without NOTIFY_SOCKET; WATCHDOG=1 every WATCHDOG_USEC / 2 while running). On SIGTERM or
// SIGINT: STOPPING=1, health NOT_SERVING, stop accepting calls, let calls in flight finish for up
// to --drain-timeout s (then they are cancelled), exit 0. Exit 1 when the port cannot be bound or
// the port file written or the metrics address bound; bad flags exit with CLI11's non-zero codes
// (--help and --version exit 0).
//
// Durability: with --data-dir the sessions live in a SQLite store (store.h) and are recovered
// from it before the port is bound (so before READY=1); without it they live in memory only.
// Security: --auth-tokens turns on bearer-token authentication (auth.h, service.h); --tls-cert
// and --tls-key serve TLS (--tls-client-ca: mutual TLS). A listening address that is not
// loopback is refused (exit 1) unless the daemon has both TLS and tokens, or
// --allow-insecure-remote is given.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "auth.h"
#include "metrics.h"
#include "service.h"
#include "systemd_notify.h"
#include "vortexd/session/session.h"
#include "vortexd/session/store.h"

namespace {

struct Config {
  std::string listen = "127.0.0.1:50051";
  std::string port_file;
  // Calls in flight plus gRPC's own pollers count against this: keep room for many sessions
  // stepping at once (each call's solve uses --solver-threads cores).
  int threads = 64;
  vortexd::session::Limits limits;
  std::string log_level = "info";
  int drain_timeout = 30;  ///< s
  std::string replica_id;
  std::string metrics_listen;
  std::string metrics_port_file;
  std::string data_dir;
  std::string sync = "normal";
  double idle_evict_seconds = 0;
  int max_memory_mb = 0;
  std::string auth_tokens;
  std::string tls_cert, tls_key, tls_client_ca;
  bool allow_insecure_remote = false;
};

bool read_file(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return static_cast<bool>(in) || in.eof();
}

/// The listening address with its port replaced by the one actually bound (for port 0).
std::string bound_address(const std::string& address, int port) {
  const auto colon = address.rfind(':');
  const auto bracket = address.rfind(']');
  if (colon == std::string::npos || (bracket != std::string::npos && bracket > colon)) return address;
  return address.substr(0, colon + 1) + std::to_string(port);
}

/// Writes the port atomically (temporary file, then rename), so a reader never sees half of it.
bool write_port_file(const std::string& path, int port) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return false;
    out << port << '\n';
    out.close();
    if (!out) return false;
  }
  return std::rename(tmp.c_str(), path.c_str()) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Block the shutdown signals before any thread starts, so every thread inherits the mask and
  // only the sigwait() thread below receives them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  signal(SIGPIPE, SIG_IGN);

  Config c;
  CLI::App app{"vortexd " + std::string(vortexd::daemon::version()) +
               ": persistent unsteady panel-method sessions over gRPC (vortexd.v1.Aerodynamics, "
               "grpc.health.v1, server reflection). Stops gracefully on SIGTERM / SIGINT.",
               "vortexd"};
  app.set_version_flag("--version", std::string(vortexd::daemon::version()));
  app.set_config("--config", "",
                 "Read flags from a TOML or INI file (one `name = value` per line, name = the long "
                 "flag without --, e.g. max-sessions = 8); command-line flags take precedence")
      ->type_name("FILE");
  app.add_option("--listen", c.listen,
                 "Address to listen on, host:port (IPv6 as [::1]:port); port 0 picks a free port, "
                 "which is printed and written to --port-file")
      ->capture_default_str()
      ->type_name("ADDR");
  app.add_option("--port-file", c.port_file,
                 "Write the bound TCP port (decimal, one line) to this file once listening")
      ->type_name("PATH");
  app.add_option("--threads", c.threads,
                 "Maximum gRPC server threads (threads) for calls in flight plus the pollers; "
                 "calls beyond it are RESOURCE_EXHAUSTED; >= 2")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000))
      ->type_name("N");
  app.add_option("--solver-threads", c.limits.solver_threads,
                 "Default worker threads per session solve (when a session's solver.threads is 0); "
                 "1 keeps concurrent sessions from oversubscribing the cores, 0 = all cores")
      ->check(CLI::Range(0, 1024))
      ->type_name("N")
      ->default_val(1);
  app.add_option("--max-sessions", c.limits.max_sessions, "Maximum open sessions (sessions)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20))
      ->type_name("N");
  app.add_option("--max-panels", c.limits.max_panels_per_session,
                 "Maximum body panels per session (panels)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 24))
      ->type_name("N");
  app.add_option("--max-wake-panels", c.limits.max_wake_panels,
                 "Maximum wake panels per session: wake.max_rows x trailing-edge segments (panels)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 28))
      ->type_name("N");
  app.add_option("--max-saved-states", c.limits.max_saved_states,
                 "Checkpoints kept per session; saving more evicts the oldest (checkpoints)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 16))
      ->type_name("N");
  app.add_option("--max-message-bytes", c.limits.max_message_bytes,
                 "Maximum gRPC message size, received and sent (bytes)")
      ->capture_default_str()
      ->check(CLI::Range(1024, 2147483647))
      ->type_name("BYTES");
  app.add_option("--drain-timeout", c.drain_timeout,
                 "On SIGTERM / SIGINT, seconds the calls in flight may take to finish before they "
                 "are cancelled (keep systemd's TimeoutStopSec and Kubernetes' "
                 "terminationGracePeriodSeconds above it)")
      ->capture_default_str()
      ->check(CLI::Range(0, 86400))
      ->type_name("SECONDS");
  app.add_option("--replica-id", c.replica_id,
                 "Replica id behind a router: session ids become <replica-id>.<id> and the router "
                 "sends every call of a session to the replica its id names (deploy/README.md); "
                 "1..63 of [a-z0-9-]; empty = no prefix")
      ->check([](const std::string& v) {
        return v.empty() || vortexd::daemon::valid_replica_id(v)
                   ? std::string()
                   : std::string("must be 1..63 characters of [a-z0-9-], starting and ending with [a-z0-9]");
      })
      ->type_name("ID");
  app.add_option("--metrics-listen", c.metrics_listen,
                 "Serve Prometheus metrics over HTTP at http://ADDR/metrics (e.g. 127.0.0.1:9464; "
                 "port 0 picks a free one); empty = off")
      ->type_name("ADDR");
  app.add_option("--metrics-port-file", c.metrics_port_file,
                 "Write the bound metrics TCP port (decimal, one line) to this file")
      ->type_name("PATH");
  app.add_option("--data-dir", c.data_dir,
                 "Keep sessions in a SQLite store (WAL) in this directory: every acknowledged "
                 "CreateSession/SetState/Step/SaveState/RestoreState/CloseSession survives kill -9, "
                 "and the sessions are recovered on start; empty = in memory only")
      ->type_name("DIR");
  app.add_option("--sync", c.sync,
                 "Store durability: normal survives the death of the process (kill -9, crash); "
                 "full also an OS crash or power loss (an fsync per call)")
      ->capture_default_str()
      ->check(CLI::IsMember({"normal", "full"}))
      ->type_name("MODE");
  app.add_option("--idle-evict-seconds", c.idle_evict_seconds,
                 "With --data-dir: drop sessions idle this long from memory (they stay in the store "
                 "and are rebuilt on their next call); 0 = never")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9))
      ->type_name("SECONDS");
  app.add_option("--max-memory-mb", c.max_memory_mb,
                 "With --data-dir: evict the least recently used sessions while their estimated "
                 "memory (state, checkpoints, influence cache) exceeds this; 0 = no budget")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 24))
      ->type_name("MB");
  app.add_option("--max-sessions-per-owner", c.limits.max_sessions_per_owner,
                 "Maximum sessions per owner (authenticated caller); 0 = only --max-sessions")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 20))
      ->type_name("N");
  app.add_option("--auth-tokens", c.auth_tokens,
                 "Authenticate callers: a file of \"owner token\" lines; calls carry the metadata "
                 "\"authorization: Bearer <token>\"; each session belongs to the owner that created it")
      ->type_name("FILE");
  app.add_option("--tls-cert", c.tls_cert, "Serve TLS with this PEM certificate chain (with --tls-key)")
      ->type_name("PEM");
  app.add_option("--tls-key", c.tls_key, "The PEM private key of --tls-cert")->type_name("PEM");
  app.add_option("--tls-client-ca", c.tls_client_ca,
                 "Mutual TLS: require client certificates signed by this PEM CA bundle")
      ->type_name("PEM");
  app.add_flag("--allow-insecure-remote", c.allow_insecure_remote,
               "Allow a non-loopback --listen address without TLS and tokens (e.g. behind a router "
               "or service mesh that provides both)");
  app.add_option("--log-level", c.log_level, "Log level on stderr (key=value lines); debug logs every call")
      ->capture_default_str()
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->type_name("LEVEL");
  CLI11_PARSE(app, argc, argv);

  auto logger = spdlog::stderr_color_mt("vortexd");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%eZ level=%l %v", spdlog::pattern_time_type::utc);
  spdlog::set_level(spdlog::level::from_str(c.log_level));
  spdlog::flush_on(spdlog::level::trace);

  const bool tls = !c.tls_cert.empty() || !c.tls_key.empty();
  if (tls && (c.tls_cert.empty() || c.tls_key.empty())) {
    spdlog::error("event=bad_flags error=\"--tls-cert and --tls-key go together\"");
    return 1;
  }
  if (!c.tls_client_ca.empty() && !tls) {
    spdlog::error("event=bad_flags error=\"--tls-client-ca needs --tls-cert and --tls-key\"");
    return 1;
  }
  if ((c.idle_evict_seconds > 0 || c.max_memory_mb > 0) && c.data_dir.empty()) {
    spdlog::error("event=bad_flags error=\"--idle-evict-seconds and --max-memory-mb need --data-dir (eviction "
                  "without a store would lose sessions)\"");
    return 1;
  }
  if (!vortexd::daemon::is_loopback(c.listen) && !(tls && !c.auth_tokens.empty()) && !c.allow_insecure_remote) {
    spdlog::error("event=insecure_listen address={} error=\"refusing a non-loopback address without TLS "
                  "(--tls-cert/--tls-key) and tokens (--auth-tokens); pass --allow-insecure-remote to "
                  "accept it\"",
                  c.listen);
    return 1;
  }

  try {
    std::unique_ptr<vortexd::daemon::TokenTable> tokens;
    if (!c.auth_tokens.empty()) {
      tokens = std::make_unique<vortexd::daemon::TokenTable>(vortexd::daemon::TokenTable::load(c.auth_tokens));
      spdlog::info("event=auth tokens={} owners={}", tokens->size(), tokens->owners().size());
    }
    std::unique_ptr<vortexd::session::Store> store;
    vortexd::session::ManagerOptions manager_options;
    if (!c.data_dir.empty()) {
      store = std::make_unique<vortexd::session::Store>(
          c.data_dir, c.sync == "full" ? vortexd::session::Store::Sync::kFull : vortexd::session::Store::Sync::kNormal);
      manager_options.store = store.get();
      manager_options.rebuild = vortexd::daemon::rebuild_from_request(c.limits);
      manager_options.idle_evict_seconds = c.idle_evict_seconds;
      manager_options.max_memory_bytes = static_cast<std::size_t>(c.max_memory_mb) << 20;
    }
    vortexd::session::SessionManager sessions(c.limits, manager_options);
    const vortexd::daemon::SystemdNotifier systemd;
    vortexd::daemon::Metrics metrics(vortexd::daemon::version(), c.replica_id,
                                     [&sessions] { return static_cast<double>(sessions.size()); });
    vortexd::daemon::AerodynamicsService service(sessions, {c.replica_id, &metrics, tokens.get()});
    std::unique_ptr<vortexd::daemon::MetricsServer> metrics_server;
    if (!c.metrics_listen.empty()) {
      try {
        metrics_server = std::make_unique<vortexd::daemon::MetricsServer>(c.metrics_listen, metrics);
      } catch (const std::exception& e) {
        spdlog::error("event=metrics_listen_failed address={} error=\"{}\"", c.metrics_listen, e.what());
        return 1;
      }
      if (!c.metrics_port_file.empty() && !write_port_file(c.metrics_port_file, metrics_server->port())) {
        spdlog::error("event=port_file_failed path={} error=\"{}\"", c.metrics_port_file, std::strerror(errno));
        return 1;
      }
      spdlog::info("event=metrics_listening address={} port={}", bound_address(c.metrics_listen, metrics_server->port()),
                   metrics_server->port());
    }

    grpc::EnableDefaultHealthCheckService(true);
    grpc::reflection::InitProtoReflectionServerBuilderPlugin();

    grpc::ServerBuilder builder;
    grpc::ResourceQuota quota("vortexd");
    quota.SetMaxThreads(c.threads);
    builder.SetResourceQuota(quota);
    int port = 0;
    // No SO_REUSEPORT: a second daemon on a port in use must fail, not share the port.
    builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
    std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
    if (tls) {
      grpc::SslServerCredentialsOptions ssl(c.tls_client_ca.empty()
                                                ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                                : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
      grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
      if (!read_file(c.tls_key, &pair.private_key) || !read_file(c.tls_cert, &pair.cert_chain) ||
          (!c.tls_client_ca.empty() && !read_file(c.tls_client_ca, &ssl.pem_root_certs))) {
        spdlog::error("event=tls_failed error=\"cannot read --tls-cert, --tls-key or --tls-client-ca\"");
        return 1;
      }
      ssl.pem_key_cert_pairs.push_back(std::move(pair));
      credentials = grpc::SslServerCredentials(ssl);
    }
    builder.AddListeningPort(c.listen, credentials, &port);
    builder.SetMaxReceiveMessageSize(c.limits.max_message_bytes);
    builder.SetMaxSendMessageSize(c.limits.max_message_bytes);
    // Keepalive: ping idle clients every 30 s, drop them after 10 s without an answer; clients
    // may ping us (also without calls in flight) as often as every 10 s.
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 30000);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
    builder.RegisterService(&service);

    std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
    if (!server || port == 0) {
      spdlog::error("event=listen_failed address={} error=\"cannot bind\"", c.listen);
      return 1;
    }
    grpc::HealthCheckServiceInterface* health = server->GetHealthCheckService();
    if (health) {
      health->SetServingStatus("", true);
      health->SetServingStatus("vortexd.v1.Aerodynamics", true);
    }

    const std::string address = bound_address(c.listen, port);
    if (!c.port_file.empty() && !write_port_file(c.port_file, port)) {
      spdlog::error("event=port_file_failed path={} error=\"{}\"", c.port_file, std::strerror(errno));
      server->Shutdown(std::chrono::system_clock::now());
      server->Wait();
      return 1;
    }
    std::cout << "vortexd listening on " << address << " (port " << port << ")" << std::endl;
    spdlog::info(
        "event=listening version={} address={} port={} threads={} solver_threads={} max_sessions={} "
        "max_panels={} max_wake_panels={} max_saved_states={} max_message_bytes={} log_level={} "
        "drain_timeout_s={} replica={} data_dir={} sync={} tls={} mtls={} auth={}",
        vortexd::daemon::version(), address, port, c.threads, c.limits.solver_threads,
        c.limits.max_sessions, c.limits.max_panels_per_session, c.limits.max_wake_panels,
        c.limits.max_saved_states, c.limits.max_message_bytes, c.log_level, c.drain_timeout,
        c.replica_id.empty() ? std::string("-") : c.replica_id, c.data_dir.empty() ? std::string("-") : c.data_dir,
        c.sync, tls, !c.tls_client_ca.empty(), tokens != nullptr);

    // Serving: tell systemd (no-op without NOTIFY_SOCKET), then keep its watchdog fed.
    if (systemd.enabled()) {
      const bool sent = systemd.notify("READY=1\nSTATUS=serving on " + address);
      spdlog::info("event=systemd_notify state=READY socket={} sent={}", systemd.socket_name(), sent);
    }
    std::mutex watchdog_mutex;
    std::condition_variable watchdog_wake;
    bool watchdog_stop = false;
    std::thread watchdog;
    if (systemd.enabled() && systemd.watchdog_interval().count() > 0) {
      const auto period = systemd.watchdog_interval() / 2;
      spdlog::info("event=watchdog interval_us={}", systemd.watchdog_interval().count());
      watchdog = std::thread([&, period] {
        std::unique_lock lock(watchdog_mutex);
        do {
          systemd.notify("WATCHDOG=1");
        } while (!watchdog_wake.wait_for(lock, period, [&] { return watchdog_stop; }));
      });
    }

    std::thread stopper([&] {
      int sig = 0;
      while (sigwait(&stop_signals, &sig) != 0) {
      }
      spdlog::info("event=shutdown signal={} grace_s={} sessions={}", sig == SIGTERM ? "SIGTERM" : "SIGINT",
                   c.drain_timeout, sessions.size());
      systemd.notify("STOPPING=1\nSTATUS=draining");
      if (health) health->SetServingStatus(false);
      server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(c.drain_timeout));
    });
    server->Wait();
    stopper.join();
    {
      const std::lock_guard lock(watchdog_mutex);
      watchdog_stop = true;
    }
    watchdog_wake.notify_all();
    if (watchdog.joinable()) watchdog.join();
    spdlog::info("event=stopped");
    return 0;
  } catch (const std::exception& e) {
    spdlog::critical("event=fatal error=\"{}\"", e.what());
    return 1;
  }
}
