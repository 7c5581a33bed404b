// Tests of the C++ client library (client/include/vortexd/client/client.h) against the real
// vortexd daemon started by tests/service/daemon_fixture.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>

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

TEST(ClientDaemonDown, UnavailableAfterRetriesWithinBoundedTime) {
  Daemon daemon(kOneThread);
  ClientOptions o;
  o.address = daemon.address();
  o.deadline = std::chrono::milliseconds(5000);
  o.retries = 2;
  o.retry_backoff = std::chrono::milliseconds(20);
  Client client(o);
  EXPECT_EQ(client.server_info().api(), "vortexd.v1");
  daemon.stop();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    client.list_sessions();
    FAIL() << "list_sessions did not throw";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), grpc::StatusCode::UNAVAILABLE) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("ListSessions: UNAVAILABLE: ", 0), 0u) << e.what();
  }
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(elapsed, std::chrono::seconds(10));
}

}  // namespace
