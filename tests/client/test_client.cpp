// Tests of the C++ client library (client/include/vortexd/client/client.h) against the real
// vortexd daemon started by tests/service/daemon_fixture, and of its retry policy against a
// stand-in server that answers UNAVAILABLE and counts the attempts.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "daemon_fixture.h"
#include "vortexd/client/client.h"

namespace {

using vortexd::client::BodyKinematics;
using vortexd::client::Client;
using vortexd::client::ClientOptions;
using vortexd::client::Error;
using vortexd::client::Session;
using vortexd::testing::Daemon;

const std::vector<std::string> kOneThread = {"--solver-threads", "1"};

vortexd::v1::CreateSessionRequest small_wing(const std::string& label = "client-test") {
  vortexd::v1::CreateSessionRequest req;
  req.set_label(label);
  auto* body = req.add_bodies();
  body->set_name("wing");
  auto* surface = body->add_surfaces();
  surface->set_name("main");
  auto* w = surface->mutable_wing();
  w->mutable_airfoil()->set_naca("0012");
  w->set_span(6.0);
  w->set_root_chord(1.0);
  w->set_airfoil_panels(16);
  w->set_spanwise_panels(8);
  return req;
}

Eigen::Vector3d wind(double speed = 30.0, double alpha_deg = 5.0) {
  const double a = alpha_deg * M_PI / 180.0;
  return {speed * std::cos(a), 0.0, speed * std::sin(a)};
}

bool listed(Client& client, const std::string& id) {
  for (const auto& s : client.list_sessions())
    if (s.session_id() == id) return true;
  return false;
}

class ClientTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { daemon_ = std::make_unique<Daemon>(kOneThread); }
  static void TearDownTestSuite() { daemon_.reset(); }
  void SetUp() override {
    ClientOptions o;
    o.address = daemon_->address();
    client_ = std::make_unique<Client>(o);
  }
  static std::unique_ptr<Daemon> daemon_;
  std::unique_ptr<Client> client_;
};
std::unique_ptr<Daemon> ClientTest::daemon_;

TEST_F(ClientTest, ServerInfo) {
  const auto info = client_->server_info();
  EXPECT_EQ(info.api(), "vortexd.v1");
  EXPECT_NE(client_->channel(), nullptr);
}

TEST_F(ClientTest, StepsIncrementIndexAndGiveLift) {
  Session s = client_->create_session(small_wing());
  EXPECT_FALSE(s.id().empty());
  EXPECT_EQ(s.step_index(), 0u);
  s.set_wind(wind());
  for (std::uint64_t k = 0; k < 5; ++k) {
    const auto r = s.step(0.02);
    EXPECT_EQ(r.step_index, k + 1);
    EXPECT_EQ(s.step_index(), k + 1);
    EXPECT_NEAR(r.time, 0.02 * double(k + 1), 1e-12);
    EXPECT_NEAR(s.time(), r.time, 1e-12);
    EXPECT_FALSE(r.replayed);
    ASSERT_EQ(r.loads.size(), 1u);
    EXPECT_EQ(r.loads[0].body, "wing");
    EXPECT_TRUE(std::isfinite(r.loads[0].CL));
    EXPECT_GT(r.loads[0].CL, 0.0);
    EXPECT_GT(r.loads[0].dynamic_pressure, 0.0);
  }
  const auto loads = s.loads();
  ASSERT_EQ(loads.size(), 1u);
  EXPECT_GT(loads[0].CL, 0.0);
}

TEST_F(ClientTest, SaveStepRestoreStepIsIdentical) {
  Session s = client_->create_session(small_wing());
  s.set_wind(wind());
  s.step(0.02);
  s.step(0.02);
  const std::string checkpoint = s.save();
  EXPECT_FALSE(checkpoint.empty());
  const auto first = s.step(0.02);
  EXPECT_EQ(s.step_index(), 3u);
  s.step(0.02);  // move on, then go back
  EXPECT_EQ(s.step_index(), 4u);
  s.restore(checkpoint);
  EXPECT_EQ(s.step_index(), 2u);
  EXPECT_NEAR(s.time(), 0.04, 1e-12);
  const auto second = s.step(0.02);
  EXPECT_EQ(second.step_index, 3u);
  ASSERT_EQ(first.loads.size(), second.loads.size());
  for (std::size_t i = 0; i < first.loads.size(); ++i) {
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(first.loads[i].force[j], second.loads[i].force[j]);
      EXPECT_EQ(first.loads[i].moment[j], second.loads[i].moment[j]);
    }
    EXPECT_EQ(first.loads[i].CL, second.loads[i].CL);
  }
}

/// Kinematics of step k of a flight that changes every step.
BodyKinematics flight(std::uint64_t k) {
  BodyKinematics b;
  b.position = Eigen::Vector3d(0.1 * double(k), 0.0, 0.0);
  b.velocity = Eigen::Vector3d(0.0, 0.2, 0.3 * double(k));
  b.angular_velocity = Eigen::Vector3d(0.0, 0.02 * double(k), 0.0);
  return b;
}

void expect_same_loads(const vortexd::client::StepResult& a, const vortexd::client::StepResult& b) {
  EXPECT_EQ(a.step_index, b.step_index);
  EXPECT_EQ(a.time, b.time);
  ASSERT_EQ(a.loads.size(), b.loads.size());
  for (std::size_t i = 0; i < a.loads.size(); ++i) {
    EXPECT_EQ(a.loads[i].force, b.loads[i].force);
    EXPECT_EQ(a.loads[i].moment, b.loads[i].moment);
  }
}

TEST_F(ClientTest, OneCallStepAndRestoreBeforeStep) {
  Session two = client_->create_session(small_wing());
  Session one = client_->create_session(small_wing());
  for (std::uint64_t k = 0; k < 3; ++k) {
    two.set_wind(wind());
    two.set_body("wing", flight(k));
    const auto a = two.step(0.02);
    const auto b = one.step(0.02, {{"wing", flight(k)}}, wind());
    expect_same_loads(a, b);
  }
  try {
    one.step(0.02, {{"nope", flight(3)}});
    ADD_FAILURE() << "no Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), grpc::StatusCode::INVALID_ARGUMENT) << e.what();
  }
  EXPECT_EQ(one.step_index(), 3u);
  one.step(0.04, {{"wing", flight(3)}});  // rejected by the caller: take it back
  EXPECT_EQ(one.step_index(), 4u);
  one.restore_before_step(3);
  EXPECT_EQ(one.step_index(), 3u);
  EXPECT_NEAR(one.time(), 0.06, 1e-12);
  two.set_body("wing", flight(3));
  expect_same_loads(two.step(0.02), one.step(0.02, {{"wing", flight(3)}}));
  try {
    one.restore_before_step(2);
    ADD_FAILURE() << "no Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), grpc::StatusCode::FAILED_PRECONDITION) << e.what();
    EXPECT_NE(e.message().find("before_step = 3"), std::string::npos) << e.what();
  }
}

TEST_F(ClientTest, InvalidDtThrowsInvalidArgument) {
  Session s = client_->create_session(small_wing());
  s.set_wind(wind());
  try {
    s.step(0.0);
    FAIL() << "step(0) did not throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(e.message().find("dt"), std::string::npos) << e.message();
    EXPECT_EQ(std::string(e.what()).rfind("Step: INVALID_ARGUMENT: ", 0), 0u) << e.what();
  }
  EXPECT_EQ(s.step_index(), 0u);  // unchanged by the failure
  EXPECT_EQ(s.step(0.02).step_index, 1u);
}

TEST_F(ClientTest, UnknownBodyThrowsInvalidArgument) {
  Session s = client_->create_session(small_wing());
  BodyKinematics k;
  k.velocity = Eigen::Vector3d(1, 0, 0);
  try {
    s.set_body("no-such-body", k);
    FAIL() << "set_body did not throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), grpc::StatusCode::INVALID_ARGUMENT) << e.what();
  }
  // A known body is fine.
  k.attitude = Eigen::Quaterniond::Identity();
  k.position = Eigen::Vector3d::Zero();
  EXPECT_NO_THROW(s.set_body("wing", k));
}

TEST_F(ClientTest, DestructorClosesSession) {
  std::string id;
  {
    Session s = client_->create_session(small_wing("dtor"));
    id = s.id();
    EXPECT_TRUE(listed(*client_, id));
    Session moved = std::move(s);  // the moved-from one must not close it
    EXPECT_TRUE(listed(*client_, id));
  }
  EXPECT_FALSE(listed(*client_, id));
}

TEST_F(ClientTest, ExplicitClose) {
  Session s = client_->create_session(small_wing("close"));
  const std::string id = s.id();
  s.close();
  EXPECT_TRUE(s.closed());
  EXPECT_FALSE(listed(*client_, id));
  EXPECT_NO_THROW(s.close());
}

// LocalDaemon::Options::unix_socket (what vortexd-kite's own daemon uses): the daemon listens on
// a unix socket in LocalDaemon's private directory, the client library reaches it at address(),
// and the directory is gone once the LocalDaemon is.
TEST(LocalDaemonUnixSocket, ServesAndCleansUp) {
  std::string dir;
  {
    vortexd::client::LocalDaemon::Options lo;
    lo.unix_socket = true;
    vortexd::client::LocalDaemon daemon(VORTEXD_DAEMON, {"--solver-threads", "1"}, lo);
    const std::string address = daemon.address();
    ASSERT_EQ(address.rfind("unix:/tmp/vortexd-daemon-", 0), 0u) << address;
    EXPECT_EQ(daemon.port(), 0);
    dir = address.substr(5, address.rfind('/') - 5);
    EXPECT_TRUE(std::filesystem::exists(address.substr(5)));
    ClientOptions o;
    o.address = address;
    Client client(o);
    EXPECT_EQ(client.server_info().api(), "vortexd.v1");
    EXPECT_EQ(daemon.stop(), 0);
  }
  EXPECT_FALSE(std::filesystem::exists(dir)) << dir;
}

TEST(ClientDaemonDown, UnavailableAfterRetriesWithoutWaitingOutTheDeadline) {
  Daemon daemon(kOneThread);
  ClientOptions o;
  o.address = daemon.address();
  o.deadline = std::chrono::milliseconds(60000);
  o.retries = 2;
  o.retry_backoff = std::chrono::milliseconds(20);
  Client client(o);
  EXPECT_EQ(client.server_info().api(), "vortexd.v1");
  daemon.stop();
  // Nobody listens any more: every attempt fails at once with UNAVAILABLE. An attempt that
  // waited for the port instead would end in DEADLINE_EXCEEDED after its 60 s.
  try {
    client.list_sessions();
    FAIL() << "list_sessions did not throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), grpc::StatusCode::UNAVAILABLE) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("ListSessions: UNAVAILABLE: ", 0), 0u) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// The retry policy of client.h, counted: a stand-in server answers every call UNAVAILABLE (but
// CreateSession OK, so that there is a Session to call) and records each attempt.

class UnavailableServer final : public vortexd::v1::Aerodynamics::Service {
 public:
  struct Attempt {
    std::string rpc, session_header;
    std::chrono::system_clock::duration deadline_left;
    std::uint64_t step_index = 0;
    double dt = 0;
    int bodies = 0;
  };
  UnavailableServer() {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port_);
    builder.RegisterService(this);
    server_ = builder.BuildAndStart();
  }
  ~UnavailableServer() override { server_->Shutdown(std::chrono::system_clock::now()); }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  std::vector<Attempt> take() {
    const std::lock_guard lock(mutex_);
    return std::exchange(attempts_, {});
  }
  std::atomic<bool> create_ok{true};

  using S = grpc::ServerContext;
  grpc::Status CreateSession(S* c, const vortexd::v1::CreateSessionRequest*, vortexd::v1::CreateSessionResponse* r) override {
    if (!create_ok) return refuse(c, "CreateSession");
    r->mutable_session()->set_session_id("s-1-fake");
    return grpc::Status::OK;
  }
  grpc::Status SetState(S* c, const vortexd::v1::SetStateRequest*, vortexd::v1::SetStateResponse*) override {
    return refuse(c, "SetState");
  }
  grpc::Status Step(S* c, const vortexd::v1::StepRequest* q, vortexd::v1::StepResponse*) override {
    return refuse(c, "Step", q->step_index(), q->dt(), q->bodies_size());
  }
  grpc::Status GetLoads(S* c, const vortexd::v1::GetLoadsRequest*, vortexd::v1::GetLoadsResponse*) override {
    return refuse(c, "GetLoads");
  }
  grpc::Status SaveState(S* c, const vortexd::v1::SaveStateRequest*, vortexd::v1::SaveStateResponse*) override {
    return refuse(c, "SaveState");
  }
  grpc::Status RestoreState(S* c, const vortexd::v1::RestoreStateRequest*, vortexd::v1::RestoreStateResponse*) override {
    return refuse(c, "RestoreState");
  }
  grpc::Status CloseSession(S* c, const vortexd::v1::CloseSessionRequest*, vortexd::v1::CloseSessionResponse*) override {
    return refuse(c, "CloseSession");
  }
  grpc::Status ListSessions(S* c, const vortexd::v1::ListSessionsRequest*, vortexd::v1::ListSessionsResponse*) override {
    return refuse(c, "ListSessions");
  }
  grpc::Status ServerInfo(S* c, const vortexd::v1::ServerInfoRequest*, vortexd::v1::ServerInfoResponse*) override {
    return refuse(c, "ServerInfo");
  }

 private:
  grpc::Status refuse(S* c, const char* rpc, std::uint64_t step_index = 0, double dt = 0,
                      int bodies = 0) {
    Attempt a{rpc, "", c->deadline() - std::chrono::system_clock::now(), step_index, dt, bodies};
    const auto header = c->client_metadata().find("x-vortexd-session");
    if (header != c->client_metadata().end()) a.session_header.assign(header->second.data(), header->second.size());
    const std::lock_guard lock(mutex_);
    attempts_.push_back(std::move(a));
    return grpc::Status(grpc::StatusCode::UNAVAILABLE, "stand-in: unavailable");
  }
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
  std::mutex mutex_;
  std::vector<Attempt> attempts_;
};

TEST(ClientRetries, UnavailableIsRetriedExactlyWhereSafe) {
  UnavailableServer server;
  ClientOptions o;
  o.address = server.address();
  o.deadline = std::chrono::milliseconds(5000);
  o.retries = 2;
  o.retry_backoff = std::chrono::milliseconds(1);
  Client client(o);
  Session s = client.create_session(small_wing());
  ASSERT_EQ(s.id(), "s-1-fake");
  /// The attempts of one call, which must fail with the server's UNAVAILABLE.
  auto attempts = [&](const char* rpc, const std::function<void()>& call) {
    SCOPED_TRACE(rpc);
    try {
      call();
      ADD_FAILURE() << "did not throw";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), grpc::StatusCode::UNAVAILABLE) << e.what();
      EXPECT_EQ(e.message(), "stand-in: unavailable");
      EXPECT_EQ(e.rpc(), rpc);
    }
    const auto seen = server.take();
    for (const auto& a : seen) {
      EXPECT_EQ(a.rpc, rpc);
      EXPECT_GT(a.deadline_left, std::chrono::system_clock::duration::zero()) << "every attempt has a deadline";
      // of ClientOptions::deadline (gRPC sends the timeout rounded up to its wire precision)
      EXPECT_LE(a.deadline_left, o.deadline + std::chrono::milliseconds(50));
      const std::string r = rpc;
      if (r != "ListSessions" && r != "ServerInfo" && r != "CreateSession") {
        EXPECT_EQ(a.session_header, "s-1-fake") << "the router header names the session";
      }
    }
    return seen;
  };
  EXPECT_EQ(attempts("ListSessions", [&] { client.list_sessions(); }).size(), 3u);
  EXPECT_EQ(attempts("ServerInfo", [&] { client.server_info(); }).size(), 3u);
  EXPECT_EQ(attempts("SetState", [&] { s.set_wind(wind()); }).size(), 3u);
  const auto steps = attempts("Step", [&] { s.step(0.025); });
  ASSERT_EQ(steps.size(), 3u);
  for (const auto& a : steps) {
    EXPECT_EQ(a.step_index, 0u) << "a retried Step repeats its step_index";
    EXPECT_EQ(a.dt, 0.025) << "and its dt";
  }
  EXPECT_EQ(s.step_index(), 0u);
  const auto one_call = attempts("Step", [&] { s.step(0.025, {{"wing", BodyKinematics{}}}); });
  ASSERT_EQ(one_call.size(), 3u);
  for (const auto& a : one_call) {
    EXPECT_EQ(a.step_index, 0u) << "a retried one-call Step repeats its step_index";
    EXPECT_EQ(a.dt, 0.025) << "and its dt";
    EXPECT_EQ(a.bodies, 1) << "and its bodies";
  }
  EXPECT_EQ(attempts("RestoreState", [&] { s.restore_before_step(0); }).size(), 3u);
  EXPECT_EQ(attempts("GetLoads", [&] { s.loads(); }).size(), 3u);
  EXPECT_EQ(attempts("SaveState", [&] { s.save(); }).size(), 1u) << "each SaveState makes a checkpoint";
  EXPECT_EQ(attempts("RestoreState", [&] { s.restore("cp-1"); }).size(), 3u);
  EXPECT_EQ(attempts("RestoreState", [&] { s.restore("cp-1", true); }).size(), 1u) << "discard is not idempotent";
  EXPECT_EQ(attempts("CloseSession", [&] { s.close(); }).size(), 3u);
  server.create_ok = false;
  EXPECT_EQ(attempts("CreateSession", [&] { client.create_session(small_wing()); }).size(), 1u)
      << "a lost reply would leak a second session";
  o.retries = 0;
  Client no_retries(o);
  EXPECT_EQ(attempts("ListSessions", [&] { no_retries.list_sessions(); }).size(), 1u);
}

}  // namespace
