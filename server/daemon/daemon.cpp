// Daemon: start, drain, wait; see vortexd/daemon/daemon.h for the contract.
#include "vortexd/daemon/daemon.h"

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/resource_quota.h>
#include <spdlog/spdlog.h>

#include "auth.h"
#include "memory_trimmer.h"
#include "metrics.h"
#include "reflection_service.h"
#include "service.h"
#include "systemd_notify.h"
#include "vortexd/session/store.h"

namespace vortexd::daemon {

namespace {

/// HTTP/2 streams one connection may have open at once (SETTINGS_MAX_CONCURRENT_STREAMS): a
/// client's further calls wait in its own channel. It bounds what one connection can make the
/// daemon hold (requests of up to --max-message-bytes, unread answers, idle streams).
constexpr int kMaxStreamsPerConnection = 32;

bool read_file(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return static_cast<bool>(in) || in.eof();
}

/// The listening address with its port replaced by the one actually bound (for port 0).
std::string bound_address(const std::string& address, int port) {
  if (address.rfind("unix:", 0) == 0 || address.rfind("unix-abstract:", 0) == 0) return address;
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

/// Writes a port file or throws the StartError of event=port_file_failed.
void write_port_file_or_throw(const std::string& path, int port, const char* what) {
  if (write_port_file(path, port)) return;
  const std::string error = std::strerror(errno);
  throw StartError("port_file_failed", "path=" + path + " error=\"" + error + "\"",
                   std::string("cannot write the ") + what + " port file " + path + ": " + error);
}

/// The server credentials of the options: insecure, TLS or mutual TLS.
std::shared_ptr<grpc::ServerCredentials> credentials(const DaemonOptions& o) {
  if (o.tls_cert.empty() && o.tls_key.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions ssl(o.tls_client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                                                : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  if (!read_file(o.tls_key, &pair.private_key) || !read_file(o.tls_cert, &pair.cert_chain) ||
      (!o.tls_client_ca.empty() && !read_file(o.tls_client_ca, &ssl.pem_root_certs)))
    throw StartError("tls_failed", "error=\"cannot read --tls-cert, --tls-key or --tls-client-ca\"",
                     "cannot read the TLS files (tls_cert " + o.tls_cert + ", tls_key " + o.tls_key +
                         (o.tls_client_ca.empty() ? std::string() : ", tls_client_ca " + o.tls_client_ca) + ")");
  ssl.pem_key_cert_pairs.push_back(std::move(pair));
  return grpc::SslServerCredentials(ssl);
}

}  // namespace

struct Daemon::Impl {
  explicit Impl(DaemonOptions o) : options(std::move(o)) {}
  ~Impl();

  void open_sessions();
  void start_metrics();
  void start_server();
  void announce();
  void start_watchdog();
  void stop_watchdog();

  const DaemonOptions options;
  // Destroyed in reverse order: the server first, the sessions and their store last.
  std::unique_ptr<TokenTable> tokens;
  std::unique_ptr<session::Store> store;
  std::unique_ptr<session::SessionManager> sessions;
  const SystemdNotifier systemd;
  std::unique_ptr<Metrics> metrics;
  std::unique_ptr<AerodynamicsService> service;
  std::unique_ptr<ReflectionService> reflection;
  std::unique_ptr<MetricsServer> metrics_server;
  std::unique_ptr<MemoryTrimmer> trimmer;
  std::unique_ptr<grpc::Server> server;
  grpc::HealthCheckServiceInterface* health = nullptr;
  std::mutex health_mutex;  ///< orders the pool's saturation changes against drain()
  bool draining = false;    ///< under health_mutex: health stays NOT_SERVING
  int port = 0;
  std::string address;

  bool started = false;
  std::once_flag drained;

  std::mutex watchdog_mutex;
  std::condition_variable watchdog_wake;
  bool watchdog_stop = false;
  std::thread watchdog;
};

Daemon::Impl::~Impl() {
  // The pool outlives the server and health_mutex (members go in reverse order): its
  // saturation notices must stop first.
  if (service) service->calls().on_saturation(nullptr);
  if (server) {
    // Not drained: no grace (Shutdown() after a drain returns at once).
    server->Shutdown(std::chrono::system_clock::now());
    server->Wait();
  }
  stop_watchdog();
}

void Daemon::Impl::open_sessions() {
  if (!options.auth_tokens.empty()) {
    tokens = std::make_unique<TokenTable>(TokenTable::load(options.auth_tokens));
    spdlog::info("event=auth tokens={} owners={}", tokens->size(), tokens->owners().size());
  }
  const session::Limits limits = options.limits();
  session::ManagerOptions manager;
  if (!options.data_dir.empty()) {
    store = std::make_unique<session::Store>(
        options.data_dir, options.sync == "full" ? session::Store::Sync::kFull : session::Store::Sync::kNormal);
    manager.store = store.get();
    manager.rebuild = rebuild_from_request(limits);
    manager.idle_evict_seconds = options.idle_evict_seconds;
  }
  // With a store: eviction above it; without: admission by each session's a-priori peak.
  manager.max_memory_bytes = static_cast<std::size_t>(options.max_memory_mb) << 20;
  sessions = std::make_unique<session::SessionManager>(limits, manager);
  session::SessionManager* s = sessions.get();
  metrics = std::make_unique<Metrics>(version(), options.replica_id, [s] { return static_cast<double>(s->size()); });
  service = std::make_unique<AerodynamicsService>(
      *sessions,
      ServiceOptions{options.replica_id,
                     CallPool::Options{options.effective_threads(), options.effective_threads()},
                     metrics.get(), tokens.get(), options.step_hook});
  reflection = std::make_unique<ReflectionService>(
      std::vector<std::string>{v1::Aerodynamics::service_full_name(), "grpc.health.v1.Health",
                               grpc::reflection::v1alpha::ServerReflection::service_full_name()},
      tokens.get());
}

void Daemon::Impl::start_metrics() {
  if (options.metrics_listen.empty()) return;
  try {
    metrics_server = std::make_unique<MetricsServer>(options.metrics_listen, *metrics);
  } catch (const std::exception& e) {
    throw StartError("metrics_listen_failed", "address=" + options.metrics_listen + " error=\"" + e.what() + "\"",
                     e.what());
  }
  if (!options.metrics_port_file.empty())
    write_port_file_or_throw(options.metrics_port_file, metrics_server->port(), "metrics");
  spdlog::info("event=metrics_listening address={} port={}",
               bound_address(options.metrics_listen, metrics_server->port()), metrics_server->port());
}

void Daemon::Impl::start_server() {
  grpc::EnableDefaultHealthCheckService(true);

  grpc::ServerBuilder builder;
  grpc::ResourceQuota quota("vortexd");
  quota.SetMaxThreads(options.effective_threads());
  if (options.effective_threads() < options.max_sessions + 2)
    spdlog::warn(
        "event=threads_below_sessions threads={} max_sessions={} detail=\"with a call in "
        "flight on every session, calls wait for the threads, and beyond twice the threads are "
        "RESOURCE_EXHAUSTED\"",
        options.effective_threads(), options.max_sessions);
  builder.SetResourceQuota(quota);
  // No SO_REUSEPORT: a second daemon on a port in use must fail, not share the port.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(options.listen, credentials(options), &port);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  // Keepalive: ping idle clients every 30 s, drop them after 10 s without an answer; clients
  // may ping us (also without calls in flight) as often as every 10 s.
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 30000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 10000);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, kMaxStreamsPerConnection);
  builder.RegisterService(service.get());
  builder.RegisterService(reflection.get());

  server = builder.BuildAndStart();
  if (!server || port == 0) {
    server.reset();
    port = 0;
    throw StartError("listen_failed", "address=" + options.listen + " error=\"cannot bind\"",
                     "cannot bind " + options.listen + " (the port is in use, or the address is not local)");
  }
  health = server->GetHealthCheckService();
  if (health) {
    health->SetServingStatus("", true);
    health->SetServingStatus("vortexd.v1.Aerodynamics", true);
    // NOT_SERVING while the call threads are all busy and calls pile up for them (call_pool.h),
    // so that a balancer sends new sessions elsewhere; SERVING again once the queue has drained.
    service->calls().on_saturation([this](bool saturated) {
      const std::lock_guard lock(health_mutex);
      if (draining) return;
      health->SetServingStatus("", !saturated);
      health->SetServingStatus("vortexd.v1.Aerodynamics", !saturated);
      spdlog::warn("event={} detail=\"{}\"", saturated ? "saturated" : "unsaturated",
                   saturated ? "every call thread is busy and calls wait: health NOT_SERVING"
                             : "the calls waiting for a thread have drained: health SERVING");
    });
  }
  address = bound_address(options.listen, port);
  if (!options.port_file.empty()) write_port_file_or_throw(options.port_file, port, "gRPC");
}

void Daemon::Impl::announce() {
  const DaemonOptions& o = options;
  spdlog::info(
      "event=listening version={} address={} port={} threads={} solver_threads={} max_sessions={} "
      "max_panels={} max_wake_panels={} max_saved_states={} max_message_bytes={} log_level={} "
      "drain_timeout_s={} replica={} data_dir={} sync={} tls={} mtls={} auth={}",
      version(), address, port, o.effective_threads(), o.solver_threads, o.max_sessions,
      o.max_panels, o.max_wake_panels, o.max_saved_states, o.max_message_bytes, o.log_level,
      o.drain_timeout, o.replica_id.empty() ? std::string("-") : o.replica_id,
      o.data_dir.empty() ? std::string("-") : o.data_dir, o.sync, !o.tls_cert.empty(),
      !o.tls_client_ca.empty(), tokens != nullptr);
  // Serving: tell systemd (no-op without NOTIFY_SOCKET).
  if (systemd.enabled()) {
    const bool sent = systemd.notify("READY=1\nSTATUS=serving on " + address);
    spdlog::info("event=systemd_notify state=READY socket={} sent={}", systemd.socket_name(), sent);
  }
}

void Daemon::Impl::start_watchdog() {
  if (!systemd.enabled() || systemd.watchdog_interval().count() <= 0) return;
  const auto period = systemd.watchdog_interval() / 2;
  spdlog::info("event=watchdog interval_us={}", systemd.watchdog_interval().count());
  watchdog = std::thread([this, period] {
    std::unique_lock lock(watchdog_mutex);
    do {
      systemd.notify("WATCHDOG=1");
    } while (!watchdog_wake.wait_for(lock, period, [this] { return watchdog_stop; }));
  });
}

void Daemon::Impl::stop_watchdog() {
  {
    const std::lock_guard lock(watchdog_mutex);
    watchdog_stop = true;
  }
  watchdog_wake.notify_all();
  if (watchdog.joinable()) watchdog.join();
}

Daemon::Daemon(DaemonOptions options) {
  options.validate();
  impl_ = std::make_unique<Impl>(std::move(options));
}

Daemon::~Daemon() = default;

void Daemon::start() {
  if (impl_->started) throw std::logic_error("Daemon::start() called twice");
  impl_->started = true;
  impl_->open_sessions();
  impl_->start_metrics();
  impl_->start_server();
  // Freed memory back to the system within 2 s once the arenas hold more than 32 MiB of it.
  impl_->trimmer = std::make_unique<MemoryTrimmer>(std::chrono::seconds(2), std::size_t{32} << 20);
  impl_->announce();
  impl_->start_watchdog();
}

void Daemon::drain() {
  if (!impl_->server) return;
  std::call_once(impl_->drained, [this] {
    impl_->systemd.notify("STOPPING=1\nSTATUS=draining");
    if (impl_->health) {
      const std::lock_guard lock(impl_->health_mutex);
      impl_->draining = true;
      impl_->health->SetServingStatus(false);
    }
    impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(impl_->options.drain_timeout));
  });
}

void Daemon::wait() {
  if (impl_->server) impl_->server->Wait();
  impl_->stop_watchdog();
}

const DaemonOptions& Daemon::options() const { return impl_->options; }
int Daemon::port() const { return impl_->port; }
const std::string& Daemon::address() const { return impl_->address; }
int Daemon::session_count() const { return impl_->sessions ? impl_->sessions->size() : 0; }

}  // namespace vortexd::daemon
