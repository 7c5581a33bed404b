// The daemon as a library (vortexd/daemon/daemon.h): DaemonOptions mirrors the flags of the
// vortexd binary (defaults and ranges, read from its --help) and validate() names the field of
// every rule broken; Daemon starts in process, refuses what it cannot do with a StartError
// naming it, drains (the call in flight finishes, later calls are refused) and waits.
//
// The lifecycle tests synchronise with the daemon through the Step hook (step_hook.h) and what
// a client can observe (a refused connection), never through sleeps.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "daemon_fixture.h"
#include "in_process_daemon.h"
#include "vortexd/client/health.h"
#include "vortexd/daemon/daemon.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

#ifndef VORTEXD_DAEMON
#error "VORTEXD_DAEMON must be defined (tests/service/CMakeLists.txt)"
#endif

namespace {

namespace v1 = vortexd::v1;
using vortexd::daemon::Bounds;
using vortexd::daemon::Daemon;
using vortexd::daemon::DaemonOptions;
using vortexd::daemon::InvalidOption;
using vortexd::daemon::StartError;
using vortexd::daemon::StepPoint;
using vortexd::testing::context;
using vortexd::testing::InProcessDaemon;

std::string text(const grpc::Status& s) {
  return "status " + std::to_string(static_cast<int>(s.error_code())) + ": " + s.error_message();
}

/// The InvalidOption of validate(names), or nullopt when the options are valid.
std::optional<InvalidOption> invalid(const DaemonOptions& o, DaemonOptions::Names names = DaemonOptions::Names::kFields) {
  try {
    o.validate(names);
  } catch (const InvalidOption& e) {
    return e;
  }
  return std::nullopt;
}

void expect_invalid(const DaemonOptions& o, const std::string& field, const std::string& message) {
  const auto e = invalid(o);
  ASSERT_TRUE(e) << "accepted; expected a refusal of " << field;
  EXPECT_EQ(e->field(), field) << e->what();
  EXPECT_EQ(std::string(e->what()), message);
  EXPECT_EQ(std::string(e->what()).find(field), 0u) << "the message starts with the field: " << e->what();
}

// ---------------------------------------------------------------------------------------------
// DaemonOptions

/// One option: the flag of vortexd, its DaemonOptions default as --help prints it, its range.
struct Flag {
  std::string default_text;
  std::optional<std::pair<double, double>> range;
};

template <class T>
std::pair<double, double> as_pair(vortexd::daemon::Range<T> r) {
  return {static_cast<double>(r.min), static_cast<double>(r.max)};
}

/// Every flag of vortexd (without --), from a default DaemonOptions.
std::map<std::string, Flag> flags_of(const DaemonOptions& o) {
  auto i = [](int v) { return std::to_string(v); };
  return {
      {"listen", {o.listen, {}}},
      {"port-file", {o.port_file, {}}},
      {"threads", {i(o.threads), as_pair(Bounds::threads)}},
      {"solver-threads", {i(o.solver_threads), as_pair(Bounds::solver_threads)}},
      {"max-solver-threads", {i(o.max_solver_threads), as_pair(Bounds::max_solver_threads)}},
      {"max-session-memory-mb",
       {i(o.max_session_memory_mb), as_pair(Bounds::max_session_memory_mb)}},
      {"max-sessions", {i(o.max_sessions), as_pair(Bounds::max_sessions)}},
      {"max-panels", {i(o.max_panels), as_pair(Bounds::max_panels)}},
      {"max-wake-panels", {i(o.max_wake_panels), as_pair(Bounds::max_wake_panels)}},
      {"max-saved-states", {i(o.max_saved_states), as_pair(Bounds::max_saved_states)}},
      {"max-message-bytes", {i(o.max_message_bytes), as_pair(Bounds::max_message_bytes)}},
      {"drain-timeout", {i(o.drain_timeout), as_pair(Bounds::drain_timeout)}},
      {"replica-id", {o.replica_id, {}}},
      {"metrics-listen", {o.metrics_listen, {}}},
      {"metrics-port-file", {o.metrics_port_file, {}}},
      {"data-dir", {o.data_dir, {}}},
      {"sync", {o.sync, {}}},
      {"idle-evict-seconds",
       {o.idle_evict_seconds == 0 ? "0" : "?", as_pair(Bounds::idle_evict_seconds)}},
      {"max-memory-mb", {i(o.max_memory_mb), as_pair(Bounds::max_memory_mb)}},
      {"max-sessions-per-owner",
       {i(o.max_sessions_per_owner), as_pair(Bounds::max_sessions_per_owner)}},
      {"auth-tokens", {o.auth_tokens, {}}},
      {"tls-cert", {o.tls_cert, {}}},
      {"tls-key", {o.tls_key, {}}},
      {"tls-client-ca", {o.tls_client_ca, {}}},
      {"allow-insecure-remote", {o.allow_insecure_remote ? "true" : "", {}}},
      {"log-level", {o.log_level, {}}},
  };
}

std::string run(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  while (const std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  EXPECT_EQ(pclose(p), 0) << command;
  return out;
}

TEST(DaemonOptions, DefaultsAndRangesAreTheFlagsOfVortexd) {
  const std::string help = run(std::string(VORTEXD_DAEMON) + " --help");
  // "  --threads N:INT in [2 - 100000]=64" or "  --port-file PATH   Write ...": the flag, the
  // range if any, the default if any.
  const std::regex line(R"(^  --([a-z-]+)(?: [A-Z]+)?(?::(?:INT|FLOAT) in \[(\S+) - (\S+)\])?(?::\{\S+\})?(?:=(\S+))?(?:\s.*)?$)");
  std::map<std::string, Flag> seen;
  std::size_t start = 0;
  for (std::size_t end; (end = help.find('\n', start)) != std::string::npos; start = end + 1) {
    std::smatch m;
    const std::string l = help.substr(start, end - start);
    if (!std::regex_match(l, m, line)) continue;
    Flag f{m[4].matched ? m[4].str() : std::string(), {}};
    if (m[2].matched) f.range = std::make_pair(std::stod(m[2]), std::stod(m[3]));
    seen[m[1]] = f;
  }
  for (const char* not_an_option : {"help", "version", "config"}) seen.erase(not_an_option);
  const auto want = flags_of(DaemonOptions{});
  for (const auto& [flag, f] : seen) {
    SCOPED_TRACE("--" + flag);
    const auto it = want.find(flag);
    ASSERT_NE(it, want.end()) << "a flag without a DaemonOptions field (or missing from this test)";
    EXPECT_EQ(f.default_text, it->second.default_text) << "default";
    EXPECT_EQ(f.range, it->second.range) << "range";
  }
  for (const auto& [flag, f] : want) EXPECT_TRUE(seen.count(flag)) << "--" << flag << " is not in --help:\n" << help;
}

TEST(DaemonOptions, DefaultsAreValidAndSetTheLimits) {
  const DaemonOptions o;
  EXPECT_FALSE(invalid(o));
  const vortexd::session::Limits l = o.limits();
  EXPECT_EQ(l.solver_threads, 1);
  EXPECT_EQ(l.max_sessions, o.max_sessions);
  EXPECT_EQ(l.max_panels_per_session, o.max_panels);
  EXPECT_EQ(l.max_wake_panels, o.max_wake_panels);
  EXPECT_EQ(l.max_saved_states, o.max_saved_states);
  EXPECT_EQ(l.max_message_bytes, o.max_message_bytes);
  EXPECT_EQ(l.max_sessions_per_owner, o.max_sessions_per_owner);
}

TEST(DaemonOptions, EveryNumericFieldOutOfRangeIsNamed) {
  struct Numeric {
    const char* field;
    std::function<void(DaemonOptions&, long long)> set;
    long long min, max;
  };
  auto int_field = [](int DaemonOptions::*member) {
    return [member](DaemonOptions& o, long long v) { o.*member = static_cast<int>(v); };
  };
  const std::vector<Numeric> fields = {
      {"threads", int_field(&DaemonOptions::threads), Bounds::threads.min, Bounds::threads.max},
      {"drain_timeout", int_field(&DaemonOptions::drain_timeout), Bounds::drain_timeout.min,
       Bounds::drain_timeout.max},
      {"solver_threads", int_field(&DaemonOptions::solver_threads), Bounds::solver_threads.min,
       Bounds::solver_threads.max},
      {"max_solver_threads", int_field(&DaemonOptions::max_solver_threads),
       Bounds::max_solver_threads.min, Bounds::max_solver_threads.max},
      {"max_sessions", int_field(&DaemonOptions::max_sessions), Bounds::max_sessions.min,
       Bounds::max_sessions.max},
      {"max_panels", int_field(&DaemonOptions::max_panels), Bounds::max_panels.min,
       Bounds::max_panels.max},
      {"max_wake_panels", int_field(&DaemonOptions::max_wake_panels), Bounds::max_wake_panels.min,
       Bounds::max_wake_panels.max},
      {"max_saved_states", int_field(&DaemonOptions::max_saved_states),
       Bounds::max_saved_states.min, Bounds::max_saved_states.max},
      {"max_message_bytes", int_field(&DaemonOptions::max_message_bytes),
       Bounds::max_message_bytes.min, Bounds::max_message_bytes.max},
      {"max_sessions_per_owner", int_field(&DaemonOptions::max_sessions_per_owner),
       Bounds::max_sessions_per_owner.min, Bounds::max_sessions_per_owner.max},
      {"max_memory_mb", int_field(&DaemonOptions::max_memory_mb), Bounds::max_memory_mb.min,
       Bounds::max_memory_mb.max},
      {"max_session_memory_mb", int_field(&DaemonOptions::max_session_memory_mb),
       Bounds::max_session_memory_mb.min, Bounds::max_session_memory_mb.max},
  };
  for (const auto& f : fields) {
    SCOPED_TRACE(f.field);
    const std::string rule = "must be in [" + std::to_string(f.min) + ", " + std::to_string(f.max) + "]";
    DaemonOptions o;
    o.data_dir = "/tmp/unused";                             // idle_evict_seconds > 0 needs it
    o.max_solver_threads = Bounds::max_solver_threads.max;  // solver_threads must not exceed it
    f.set(o, f.min);
    EXPECT_FALSE(invalid(o)) << "the minimum is accepted";
    f.set(o, f.max);
    EXPECT_FALSE(invalid(o)) << "the maximum is accepted";
    f.set(o, f.min - 1);
    expect_invalid(o, f.field, std::string(f.field) + " = " + std::to_string(f.min - 1) + ": " + rule);
    if (f.max < 2147483647) {
      f.set(o, f.max + 1);
      expect_invalid(o, f.field, std::string(f.field) + " = " + std::to_string(f.max + 1) + ": " + rule);
    }
  }
  DaemonOptions o;
  o.data_dir = "/tmp/unused";
  o.idle_evict_seconds = -0.5;
  expect_invalid(o, "idle_evict_seconds", "idle_evict_seconds = -0.5: must be in [0, 1e+09]");
  o.idle_evict_seconds = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(o, "idle_evict_seconds", "idle_evict_seconds = nan: must be in [0, 1e+09]");
}

// The rules between the thread fields: threads 0 follows max_sessions, 1 is refused; the default
// solver threads of a session must not exceed what a session may ask for.
TEST(DaemonOptions, ThreadRules) {
  DaemonOptions o;
  EXPECT_EQ(o.effective_threads(), 2 * o.max_sessions + DaemonOptions::kThreadHeadroom);
  o.max_sessions = 200;
  EXPECT_EQ(o.effective_threads(), 416);
  o.threads = 7;
  EXPECT_EQ(o.effective_threads(), 7);
  o.threads = 1;  // one call thread (and one call on gRPC's thread: call_pool.h)
  EXPECT_NO_THROW(o.validate());
  EXPECT_EQ(o.effective_threads(), 1);
  o = DaemonOptions{};
  o.max_solver_threads = 2;
  o.solver_threads = 3;
  expect_invalid(o, "solver_threads", "solver_threads = 3: must be <= max_solver_threads (2)");
  o.solver_threads = 2;
  EXPECT_FALSE(invalid(o));
  o.max_solver_threads = 0;
  EXPECT_GE(o.effective_max_solver_threads(), 1);
}

TEST(DaemonOptions, EveryTextFieldOutOfItsSetIsNamed) {
  {
    DaemonOptions o;
    o.sync = "sometimes";
    expect_invalid(o, "sync", "sync = \"sometimes\": must be one of normal, full");
  }
  {
    DaemonOptions o;
    o.log_level = "loud";
    expect_invalid(o, "log_level", "log_level = \"loud\": must be one of trace, debug, info, warn, error");
  }
  for (const char* bad : {"-a", "a-", "A", "a.b", "a_b"}) {
    DaemonOptions o;
    o.replica_id = bad;
    expect_invalid(o, "replica_id",
                   "replica_id = \"" + std::string(bad) +
                       "\": must be 1..63 characters of [a-z0-9-], starting and ending with [a-z0-9]");
  }
  DaemonOptions o;
  o.replica_id = "replica-7";
  EXPECT_FALSE(invalid(o));
}

TEST(DaemonOptions, RulesBetweenFieldsNameTheFields) {
  {
    DaemonOptions o;
    o.tls_cert = "c.pem";
    expect_invalid(o, "tls_key", "tls_key = \"\": tls_cert and tls_key go together");
    o.tls_cert.clear();
    o.tls_key = "k.pem";
    expect_invalid(o, "tls_cert", "tls_cert = \"\": tls_cert and tls_key go together");
    o.tls_cert = "c.pem";
    EXPECT_FALSE(invalid(o));
  }
  {
    DaemonOptions o;
    o.tls_client_ca = "ca.pem";
    expect_invalid(o, "tls_client_ca", "tls_client_ca = \"ca.pem\": tls_client_ca needs tls_cert and tls_key");
  }
  const std::string evict =
      "idle_evict_seconds needs data_dir (eviction without a store would lose sessions)";
  {
    DaemonOptions o;
    o.idle_evict_seconds = 5;
    expect_invalid(o, "idle_evict_seconds", "idle_evict_seconds = 5: " + evict);
    o.data_dir = "d";
    EXPECT_FALSE(invalid(o));
  }
  {
    DaemonOptions o;
    o.max_memory_mb = 5;  // without data_dir: an admission budget
    EXPECT_FALSE(invalid(o));
  }
  const std::string remote = "refusing a non-loopback address without TLS (tls_cert/tls_key) and tokens (auth_tokens); "
                             "pass allow_insecure_remote to accept it";
  for (const char* address : {"0.0.0.0:50051", "[::]:1", "10.0.0.1:5"}) {
    DaemonOptions o;
    o.listen = address;
    expect_invalid(o, "listen", "listen = \"" + std::string(address) + "\": " + remote);
    o.auth_tokens = "tokens.txt";  // tokens without TLS: still refused
    expect_invalid(o, "listen", "listen = \"" + std::string(address) + "\": " + remote);
    o.tls_cert = "c.pem";
    o.tls_key = "k.pem";
    EXPECT_FALSE(invalid(o)) << "TLS and tokens";
    o.auth_tokens.clear();
    o.tls_cert.clear();
    o.tls_key.clear();
    o.allow_insecure_remote = true;
    EXPECT_FALSE(invalid(o)) << "asked for";
  }
  // The metrics endpoint has no TLS and no tokens: not loopback only when asked for.
  const std::string metrics =
      "refusing a non-loopback metrics address (the endpoint has no TLS and no tokens); "
      "pass allow_insecure_remote to accept it";
  for (const char* address : {"0.0.0.0:0", "[::]:9464", "10.0.0.1:9464"}) {
    DaemonOptions o;
    o.metrics_listen = address;
    expect_invalid(o, "metrics_listen",
                   "metrics_listen = \"" + std::string(address) + "\": " + metrics);
    o.listen = "0.0.0.0:50051";  // TLS and tokens on the gRPC port do not cover it
    o.tls_cert = "c.pem";
    o.tls_key = "k.pem";
    o.auth_tokens = "tokens.txt";
    expect_invalid(o, "metrics_listen",
                   "metrics_listen = \"" + std::string(address) + "\": " + metrics);
    o.allow_insecure_remote = true;
    EXPECT_FALSE(invalid(o)) << "asked for";
  }
  for (const char* address : {"127.0.0.1:0", "[::1]:9464", "localhost:9464"}) {
    DaemonOptions o;
    o.metrics_listen = address;
    EXPECT_FALSE(invalid(o)) << address;
  }
}

TEST(DaemonOptions, FlagNamesGiveTheMessagesOfTheBinary) {
  DaemonOptions o;
  o.tls_cert = "c.pem";
  auto e = invalid(o, DaemonOptions::Names::kFlags);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->field(), "tls_key");
  EXPECT_EQ(e->reason(), "--tls-cert and --tls-key go together");
  EXPECT_EQ(std::string(e->what()), "--tls-key = \"\": --tls-cert and --tls-key go together");
  o = DaemonOptions{};
  o.max_sessions_per_owner = -1;
  e = invalid(o, DaemonOptions::Names::kFlags);
  ASSERT_TRUE(e);
  EXPECT_EQ(std::string(e->what()), "--max-sessions-per-owner = -1: must be in [0, 1048576]");
  o = DaemonOptions{};
  o.listen = "0.0.0.0:1";
  e = invalid(o, DaemonOptions::Names::kFlags);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->reason(),
            "refusing a non-loopback address without TLS (--tls-cert/--tls-key) and tokens (--auth-tokens); pass "
            "--allow-insecure-remote to accept it");
}

// ---------------------------------------------------------------------------------------------
// Daemon

/// A fresh directory, removed at the end.
struct TempDir {
  std::string path;
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "vortexd-daemon-lib-XXXXXX").string();
    path = mkdtemp(tmpl.data());
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

v1::CreateSessionRequest small_wing() {
  v1::CreateSessionRequest r;
  auto* body = r.add_bodies();
  body->set_name("wing");
  auto* w = body->add_surfaces()->mutable_wing();
  w->mutable_airfoil()->set_naca("0012");
  w->set_airfoil_panels(16);
  w->set_spanwise_panels(8);
  w->set_span(4.0);
  w->set_root_chord(1.0);
  return r;
}

/// Creates a session of the small wing with a wind; its id.
std::string create_session(v1::Aerodynamics::Stub& stub) {
  v1::CreateSessionResponse created;
  EXPECT_TRUE(stub.CreateSession(context().get(), small_wing(), &created).ok());
  v1::SetStateRequest set;
  set.set_session_id(created.session().session_id());
  set.mutable_wind()->set_x(20.0);
  set.mutable_wind()->set_z(2.0);
  v1::SetStateResponse set_r;
  EXPECT_TRUE(stub.SetState(context().get(), set, &set_r).ok());
  return created.session().session_id();
}

grpc::Status step(v1::Aerodynamics::Stub& stub, const std::string& id, v1::StepResponse* out) {
  v1::StepRequest r;
  r.set_session_id(id);
  r.set_dt(0.01);
  r.set_step_index(0);
  return stub.Step(context().get(), r, out);
}

/// A Step hook that holds the first Step at kStarted until release(); arrived() waits until a
/// Step is there.
class Gate {
 public:
  void operator()(StepPoint at, const grpc::ServerContextBase* context) {
    if (at != StepPoint::kStarted) return;
    std::unique_lock lock(mutex_);
    if (used_) return;
    used_ = true;
    context_ = context;
    wake_.notify_all();
    wake_.wait(lock, [this] { return open_ || (until_cancelled_ && context_->IsCancelled()); });
    if (until_cancelled_) saw_cancel_ = context_->IsCancelled();
  }
  /// Holds the Step until the server cancels the call (polled) instead of until release().
  void hold_until_cancelled() { until_cancelled_ = true; }
  bool arrived(std::chrono::seconds timeout = std::chrono::seconds(60)) {
    std::unique_lock lock(mutex_);
    return wake_.wait_for(lock, timeout, [this] { return used_; });
  }
  void release() {
    const std::lock_guard lock(mutex_);
    open_ = true;
    wake_.notify_all();
  }
  /// For hold_until_cancelled: wakes the held Step to look at IsCancelled() again.
  void poke() { wake_.notify_all(); }
  bool saw_cancel() {
    const std::lock_guard lock(mutex_);
    return saw_cancel_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  bool used_ = false, open_ = false, saw_cancel_ = false;
  std::atomic<bool> until_cancelled_{false};
  const grpc::ServerContextBase* context_ = nullptr;
};

/// Waits until a fresh call on `channel` is refused (the daemon stopped accepting); its status.
/// gRPC cancels a call that arrives on an open connection while the server shuts down
/// (CANCELLED); one that needs a new connection finds no listener (UNAVAILABLE).
grpc::Status refused(const std::shared_ptr<grpc::Channel>& channel) {
  auto stub = v1::Aerodynamics::NewStub(channel);
  grpc::Status s;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  do {
    v1::ServerInfoResponse info;
    s = stub->ServerInfo(context(std::chrono::milliseconds(2000)).get(), v1::ServerInfoRequest(), &info);
  } while (s.ok() && std::chrono::steady_clock::now() < give_up);
  return s;
}

TEST(DaemonLibrary, StartsServesAndDrains) {
  DaemonOptions o = InProcessDaemon::options();
  o.max_sessions = 3;
  InProcessDaemon daemon(o);
  EXPECT_GT(daemon.port(), 0);
  EXPECT_EQ(daemon.address(), "127.0.0.1:" + std::to_string(daemon.port()));
  int serving = -1;
  ASSERT_TRUE(vortexd::client::check_health(daemon.channel(), "vortexd.v1.Aerodynamics", &serving).ok());
  EXPECT_EQ(serving, 1);
  auto stub = daemon.stub();
  create_session(*stub);
  EXPECT_EQ(daemon.daemon().session_count(), 1);
  v1::ServerInfoResponse info;
  ASSERT_TRUE(stub->ServerInfo(context().get(), {}, &info).ok());
  EXPECT_EQ(info.max_sessions(), 3u);
  EXPECT_EQ(info.sessions(), 1u);
  EXPECT_THROW(daemon.daemon().start(), std::logic_error);
  daemon.daemon().drain();
  daemon.daemon().wait();
  daemon.daemon().drain();  // idempotent
  EXPECT_EQ(refused(daemon.channel()).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST(DaemonLibrary, ConstructorValidatesAndStartsNothing) {
  DaemonOptions o = InProcessDaemon::options();
  o.max_saved_states = 0;
  EXPECT_THROW(Daemon{o}, InvalidOption);
  o = InProcessDaemon::options();
  Daemon idle(o);  // never started: drain and wait return at once
  EXPECT_EQ(idle.port(), 0);
  EXPECT_EQ(idle.address(), "");
  idle.drain();
  idle.wait();
}

TEST(DaemonLibrary, PortInUseIsAStartError) {
  InProcessDaemon first;
  DaemonOptions o = InProcessDaemon::options();
  o.listen = first.address();
  Daemon second(o);
  try {
    second.start();
    FAIL() << "a second daemon bound " << o.listen;
  } catch (const StartError& e) {
    EXPECT_EQ(e.event(), "listen_failed");
    EXPECT_EQ(e.details(), "address=" + o.listen + " error=\"cannot bind\"");
    EXPECT_NE(std::string(e.what()).find("cannot bind " + o.listen), std::string::npos) << e.what();
  }
  EXPECT_EQ(second.port(), 0);
  auto stub = first.stub();  // the first one is undisturbed
  v1::ServerInfoResponse info;
  EXPECT_TRUE(stub->ServerInfo(context().get(), {}, &info).ok());
}

TEST(DaemonLibrary, StartErrorsNameTheirCause) {
  TempDir dir;
  auto start_error = [](DaemonOptions o) -> std::optional<StartError> {
    Daemon d(std::move(o));
    try {
      d.start();
    } catch (const StartError& e) {
      return e;
    }
    return std::nullopt;
  };
  const std::string missing = dir.path + "/no/such/dir/port";
  DaemonOptions o = InProcessDaemon::options();
  o.port_file = missing;
  auto e = start_error(o);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->event(), "port_file_failed");
  EXPECT_EQ(e->details(), "path=" + missing + " error=\"No such file or directory\"");

  o = InProcessDaemon::options();
  o.metrics_listen = "not-an-address";
  e = start_error(o);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->event(), "metrics_listen_failed");
  EXPECT_NE(e->details().find("address=not-an-address error="), std::string::npos) << e->details();

  o = InProcessDaemon::options();
  o.metrics_listen = "127.0.0.1:0";
  o.metrics_port_file = missing;
  e = start_error(o);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->event(), "port_file_failed");

  o = InProcessDaemon::options();
  o.tls_cert = dir.path + "/missing.pem";
  o.tls_key = dir.path + "/missing.key";
  e = start_error(o);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->event(), "tls_failed");
  EXPECT_NE(std::string(e->what()).find(o.tls_cert), std::string::npos) << e->what();

  o = InProcessDaemon::options();
  o.auth_tokens = dir.path + "/missing-tokens";
  EXPECT_THROW(Daemon(o).start(), std::runtime_error);

  o = InProcessDaemon::options();
  o.data_dir = dir.path + "/data";
  InProcessDaemon holder(o);  // holds the store's lock
  try {
    Daemon(o).start();
    FAIL() << "a second daemon opened " << o.data_dir;
  } catch (const StartError& wrong) {
    FAIL() << wrong.what();
  } catch (const std::runtime_error& in_use) {
    EXPECT_NE(std::string(in_use.what()).find("in use by another process"), std::string::npos) << in_use.what();
  }
}

TEST(DaemonLibrary, DrainFinishesTheCallInFlightAndRefusesNewOnes) {
  Gate gate;
  DaemonOptions o = InProcessDaemon::options();
  o.step_hook = [&gate](StepPoint at, const grpc::ServerContextBase* c) { gate(at, c); };
  InProcessDaemon daemon(o);
  auto stub = daemon.stub();
  const std::string id = create_session(*stub);
  grpc::Status in_flight;
  v1::StepResponse r;
  std::thread caller([&] { in_flight = step(*stub, id, &r); });
  ASSERT_TRUE(gate.arrived());
  std::thread drainer([&] { daemon.daemon().drain(); });
  // The daemon stops accepting while the Step is held: a new call is refused.
  const grpc::Status late = refused(daemon.channel());
  EXPECT_TRUE(late.error_code() == grpc::StatusCode::CANCELLED || late.error_code() == grpc::StatusCode::UNAVAILABLE)
      << text(late);
  gate.release();
  caller.join();
  drainer.join();
  daemon.daemon().wait();
  EXPECT_TRUE(in_flight.ok()) << text(in_flight);
  EXPECT_EQ(r.step_index(), 1u);
  EXPECT_FALSE(r.replayed());
}

TEST(DaemonLibrary, DrainCancelsTheCallsPastTheGrace) {
  Gate gate;
  gate.hold_until_cancelled();
  DaemonOptions o = InProcessDaemon::options();
  o.drain_timeout = 0;
  o.step_hook = [&gate](StepPoint at, const grpc::ServerContextBase* c) { gate(at, c); };
  InProcessDaemon daemon(o);
  auto stub = daemon.stub();
  const std::string id = create_session(*stub);
  grpc::Status in_flight;
  v1::StepResponse r;
  std::thread caller([&] { in_flight = step(*stub, id, &r); });
  ASSERT_TRUE(gate.arrived());
  std::atomic<bool> drained{false};
  std::thread drainer([&] {
    daemon.daemon().drain();
    drained = true;
  });
  while (!drained) {  // the held Step looks at IsCancelled() again at every poke
    gate.poke();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  drainer.join();
  caller.join();
  daemon.daemon().wait();
  EXPECT_TRUE(gate.saw_cancel()) << "drain cancelled the call in flight after a grace of 0 s";
  EXPECT_FALSE(in_flight.ok());
}

}  // namespace
