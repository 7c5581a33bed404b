// A hostile or careless client against the real daemon on loopback (issue 12): what one client
// sends must neither end the process nor leave anything behind, and every refusal is the right
// code with a message that names the field.
// - solver.threads beyond the machine's cores (1024 once ended the process in libgomp);
// - kinematics beyond the engine's range (1e300 was accepted and every Step then answered
//   INTERNAL "-nan"), positions beyond 1000 km (loads were wrong, answered OK), a tolerance
//   below what double precision reaches (every Step INTERNAL);
// - names, labels and ids of any length (two 40 MB labels broke ListSessions for everyone);
// - CreateSession whose deadline passes while the session is built (five such calls left five
//   sessions behind).
// After each refusal the session (or the daemon) is as it was: a good client's Step still
// answers, with the same loads as before the refusal.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "daemon_fixture.h"

namespace {

namespace v1 = vortexd::v1;
using vortexd::testing::Daemon;

v1::CreateSessionRequest small_wing(const std::string& label = "hostile") {
  v1::CreateSessionRequest r;
  r.set_label(label);
  auto* body = r.add_bodies();
  body->set_name("wing");
  auto* w = body->add_surfaces()->mutable_wing();
  w->mutable_airfoil()->set_naca("0012");
  w->set_airfoil_panels(8);
  w->set_spanwise_panels(4);
  w->set_span(4.0);
  w->set_root_chord(1.0);
  body->add_modes()->set_name("steering");
  body->mutable_modes(0)->set_steering_scale(0.2);
  return r;
}

/// small_wing() with more panels (airfoil x spanwise, plus the tip caps).
v1::CreateSessionRequest wing_of(int airfoil_panels, int spanwise_panels) {
  v1::CreateSessionRequest r = small_wing();
  auto* w = r.mutable_bodies(0)->mutable_surfaces(0)->mutable_wing();
  w->set_airfoil_panels(airfoil_panels);
  w->set_spanwise_panels(spanwise_panels);
  return r;
}

void expect_refused(const grpc::Status& s, grpc::StatusCode code, const std::string& names) {
  EXPECT_EQ(s.error_code(), code) << s.error_message();
  EXPECT_NE(s.error_message().find(names), std::string::npos)
      << "the message should name '" << names << "': " << s.error_message();
  EXPECT_LT(s.error_message().size(), 2000u) << "a refusal's message stays short";
}

class HostileClient : public ::testing::Test {
 protected:
  void SetUp() override {
    daemon_ = std::make_unique<Daemon>(std::vector<std::string>{"--log-level", "warn"});
    stub_ = daemon_->stub();
  }

  std::string create(const v1::CreateSessionRequest& r = small_wing()) {
    v1::CreateSessionResponse out;
    const grpc::Status s = stub_->CreateSession(vortexd::testing::context().get(), r, &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return out.session().session_id();
  }

  grpc::Status set_state(const v1::SetStateRequest& r) {
    v1::SetStateResponse out;
    return stub_->SetState(vortexd::testing::context().get(), r, &out);
  }

  // One step of dt 0.01 s at the session's step index; the force's z component.
  double step(const std::string& id, std::uint64_t index) {
    v1::StepRequest r;
    r.set_session_id(id);
    r.set_dt(0.01);
    r.set_step_index(index);
    v1::StepResponse out;
    const grpc::Status s = stub_->Step(vortexd::testing::context().get(), r, &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return out.loads_size() > 0 ? out.loads(0).force().z() : std::nan("");
  }

  int session_count() {
    v1::ListSessionsResponse out;
    const grpc::Status s =
        stub_->ListSessions(vortexd::testing::context().get(), v1::ListSessionsRequest(), &out);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return out.sessions_size();
  }

  std::unique_ptr<Daemon> daemon_;
  std::unique_ptr<v1::Aerodynamics::Stub> stub_;
};

}  // namespace

TEST_F(HostileClient, ThousandsOfSolverThreadsAreRefusedAndTheDaemonServesOn) {
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  for (int threads : {1024, 100000, cores + 1}) {
    v1::CreateSessionRequest r = small_wing();
    r.mutable_solver()->set_threads(static_cast<std::uint32_t>(threads));
    v1::CreateSessionResponse out;
    expect_refused(stub_->CreateSession(vortexd::testing::context().get(), r, &out),
                   grpc::StatusCode::INVALID_ARGUMENT,
                   "solver.threads = " + std::to_string(threads) +
                       ": must be <= max_solver_threads = " + std::to_string(cores));
  }
  EXPECT_EQ(session_count(), 0) << "a refused CreateSession leaves nothing";
  // As many as there are cores is fine, and steps.
  v1::CreateSessionRequest r = small_wing();
  r.mutable_solver()->set_threads(static_cast<std::uint32_t>(cores));
  const std::string id = create(r);
  v1::SetStateRequest wind;
  wind.set_session_id(id);
  wind.mutable_wind()->set_x(10.0);
  wind.mutable_wind()->set_z(1.0);
  ASSERT_TRUE(set_state(wind).ok());
  EXPECT_GT(step(id, 0), 0.0);
}

TEST_F(HostileClient, KinematicsBeyondTheEnginesRangeAreRefusedAtSetState) {
  const std::string id = create();
  v1::SetStateRequest wind;
  wind.set_session_id(id);
  wind.mutable_wind()->set_x(10.0);
  wind.mutable_wind()->set_z(1.0);
  ASSERT_TRUE(set_state(wind).ok());
  const double first = step(id, 0);

  struct Case {
    const char* names;
    std::function<void(v1::SetStateRequest&)> spoil;
  };
  const Case cases[] = {
      {"bodies[0].velocity = ",
       [](v1::SetStateRequest& r) { r.mutable_bodies(0)->mutable_velocity()->set_x(1e300); }},
      {"bodies[0].angular_velocity = ",
       [](v1::SetStateRequest& r) {
         r.mutable_bodies(0)->mutable_angular_velocity()->set_y(-1e300);
       }},
      {"bodies[0].position = ",
       [](v1::SetStateRequest& r) { r.mutable_bodies(0)->mutable_position()->set_x(1e12); }},
      {"bodies[0].velocity = ",
       [](v1::SetStateRequest& r) { r.mutable_bodies(0)->mutable_velocity()->set_z(2e4); }},
      {"bodies[0].mode_rates: the node velocity",
       [](v1::SetStateRequest& r) {
         (*r.mutable_bodies(0)->mutable_mode_rates())["steering"] = 1e300;
       }},
      {"bodies[0].mode_amplitudes: the node position",
       [](v1::SetStateRequest& r) {
         (*r.mutable_bodies(0)->mutable_mode_amplitudes())["steering"] = 1e12;
       }},
      {"wind = ", [](v1::SetStateRequest& r) { r.mutable_wind()->set_y(1e300); }},
  };
  for (const Case& c : cases) {
    v1::SetStateRequest r;
    r.set_session_id(id);
    r.add_bodies()->set_body("wing");
    c.spoil(r);
    const grpc::Status s = set_state(r);
    expect_refused(s, grpc::StatusCode::INVALID_ARGUMENT, c.names);
    EXPECT_NE(s.error_message().find("range"), std::string::npos) << s.error_message();
  }
  // Nothing changed: the next step is what it would have been (compare with a fresh session
  // stepped the same way).
  const double second = step(id, 1);
  const std::string control = create();
  wind.set_session_id(control);
  ASSERT_TRUE(set_state(wind).ok());
  EXPECT_EQ(step(control, 0), first);
  EXPECT_EQ(step(control, 1), second);
}

TEST_F(HostileClient, AToleranceDoublePrecisionCannotReachIsRefused) {
  v1::CreateSessionRequest r = small_wing();
  r.mutable_solver()->set_tolerance(1e-300);
  v1::CreateSessionResponse out;
  expect_refused(stub_->CreateSession(vortexd::testing::context().get(), r, &out),
                 grpc::StatusCode::INVALID_ARGUMENT,
                 "solver.tolerance = 1e-300: must be in [1e-14, 1)");
  EXPECT_EQ(session_count(), 0);
}

TEST_F(HostileClient, LongNamesLabelsAndIdsAreRefusedWithTheirLength) {
  const std::string huge(8 << 20, 'x');  // 8 MB: below the message limit, far above any name
  {
    v1::CreateSessionRequest r = small_wing(huge);
    v1::CreateSessionResponse out;
    expect_refused(stub_->CreateSession(vortexd::testing::context().get(), r, &out),
                   grpc::StatusCode::INVALID_ARGUMENT,
                   "label: " + std::to_string(huge.size()) + " characters, at most 4096");
  }
  {
    v1::CreateSessionRequest r = small_wing();
    r.mutable_bodies(0)->set_name(huge);
    v1::CreateSessionResponse out;
    expect_refused(stub_->CreateSession(vortexd::testing::context().get(), r, &out),
                   grpc::StatusCode::INVALID_ARGUMENT,
                   "bodies[0].name: 8388608 characters, at most 256");
  }
  {
    v1::CreateSessionRequest r = small_wing();
    r.mutable_bodies(0)->mutable_modes(0)->set_name(huge);
    v1::CreateSessionResponse out;
    expect_refused(stub_->CreateSession(vortexd::testing::context().get(), r, &out),
                   grpc::StatusCode::INVALID_ARGUMENT,
                   "bodies[0].modes[0].name: 8388608 characters");
  }
  EXPECT_EQ(session_count(), 0);
  const std::string id = create();
  {
    v1::SetStateRequest r;
    r.set_session_id(huge);
    expect_refused(set_state(r), grpc::StatusCode::INVALID_ARGUMENT,
                   "session_id: 8388608 characters");
  }
  {
    v1::SetStateRequest r;
    r.set_session_id(id);
    (*r.add_bodies()->mutable_mode_amplitudes())[huge] = 0.1;
    r.mutable_bodies(0)->set_body("wing");
    expect_refused(set_state(r), grpc::StatusCode::INVALID_ARGUMENT,
                   "bodies[0].mode_amplitudes: a key");
  }
  {
    v1::RestoreStateRequest r;
    r.set_session_id(id);
    r.set_checkpoint_id(huge);
    v1::RestoreStateResponse out;
    expect_refused(stub_->RestoreState(vortexd::testing::context().get(), r, &out),
                   grpc::StatusCode::INVALID_ARGUMENT, "checkpoint_id: 8388608 characters");
  }
  // A label at the limit is fine and ListSessions answers everyone.
  create(small_wing(std::string(4096, 'y')));
  EXPECT_EQ(session_count(), 2);
}

TEST_F(HostileClient, CreateSessionPastItsDeadlineLeavesNothingBehind) {
  // A body big enough that building it takes longer than the deadline on any machine.
  v1::CreateSessionRequest r = small_wing();
  auto* w = r.mutable_bodies(0)->mutable_surfaces(0)->mutable_wing();
  w->set_airfoil_panels(96);
  w->set_spanwise_panels(180);
  int expired = 0;
  for (int k = 0; k < 5; ++k) {
    v1::CreateSessionResponse out;
    const grpc::Status s = stub_->CreateSession(
        vortexd::testing::context(std::chrono::milliseconds(2)).get(), r, &out);
    if (s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) ++expired;
    else EXPECT_TRUE(s.ok()) << s.error_message();
  }
  EXPECT_GT(expired, 0) << "no call expired: the test proves nothing";
  // The daemon may still be finishing the last call: give it time, then count.
  int left = -1;
  for (int tries = 0; tries < 100; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    left = session_count();
    if (left == 5 - expired) break;
  }
  EXPECT_EQ(left, 5 - expired) << expired << " calls expired; the sessions of those must be gone";
}

TEST(HostileClientMemory, ASessionBeyondTheMemoryBudgetIsRefusedBeforeItAllocates) {
  // --max-session-memory-mb 256: a 2,880-panel wing needs about 330 MiB (five n^2 blocks of
  // doubles: system matrix, D, S, the LU and the rest shape's LU of a steerable body).
  Daemon daemon({"--log-level", "warn", "--max-session-memory-mb", "256"});
  auto stub = daemon.stub();
  const v1::CreateSessionRequest big = wing_of(48, 60);
  v1::CreateSessionResponse out;
  const grpc::Status s = stub->CreateSession(vortexd::testing::context().get(), big, &out);
  expect_refused(s, grpc::StatusCode::RESOURCE_EXHAUSTED, "the session would need about ");
  EXPECT_NE(s.error_message().find("more than the daemon's budget of 256 MiB per session"),
            std::string::npos)
      << s.error_message();
  // A small one is admitted and steps.
  ASSERT_TRUE(stub->CreateSession(vortexd::testing::context().get(), small_wing(), &out).ok());
  v1::ListSessionsResponse list;
  ASSERT_TRUE(
      stub->ListSessions(vortexd::testing::context().get(), v1::ListSessionsRequest(), &list).ok());
  EXPECT_EQ(list.sessions_size(), 1);
}

TEST(HostileClientMemory, AMemoryOnlyDaemonAdmitsSessionsWithinItsBudget) {
  // --max-memory-mb 100 without --data-dir: each 960-panel wing reserves about 40 MiB (five n^2
  // blocks and its wake), so two fit and a third does not, until one is closed. Without the
  // budget, sessions that each pass --max-session-memory-mb added up until the OOM killer came.
  Daemon daemon({"--log-level", "warn", "--max-memory-mb", "100"});
  auto stub = daemon.stub();
  const v1::CreateSessionRequest wing = wing_of(32, 30);
  std::vector<std::string> ids;
  for (int k = 0; k < 2; ++k) {
    v1::CreateSessionResponse out;
    const grpc::Status s = stub->CreateSession(vortexd::testing::context().get(), wing, &out);
    ASSERT_TRUE(s.ok()) << "session " << k << ": " << s.error_message();
    ids.push_back(out.session().session_id());
  }
  v1::CreateSessionResponse out;
  const grpc::Status s = stub->CreateSession(vortexd::testing::context().get(), wing, &out);
  expect_refused(s, grpc::StatusCode::RESOURCE_EXHAUSTED, "the session would need about ");
  EXPECT_NE(s.error_message().find("the 2 open sessions hold about"), std::string::npos)
      << s.error_message();
  EXPECT_NE(s.error_message().find("budget of 100 MiB (--max-memory-mb)"), std::string::npos)
      << s.error_message();
  // Nothing was left behind, and the two still step.
  v1::ListSessionsResponse list;
  ASSERT_TRUE(
      stub->ListSessions(vortexd::testing::context().get(), v1::ListSessionsRequest(), &list).ok());
  EXPECT_EQ(list.sessions_size(), 2);
  for (const auto& id : ids) {
    v1::StepRequest r;
    r.set_session_id(id);
    r.set_dt(0.01);
    v1::StepResponse answer;
    EXPECT_TRUE(stub->Step(vortexd::testing::context().get(), r, &answer).ok());
  }
  // Closing one gives its share back.
  v1::CloseSessionRequest close;
  close.set_session_id(ids[0]);
  v1::CloseSessionResponse closed;
  ASSERT_TRUE(stub->CloseSession(vortexd::testing::context().get(), close, &closed).ok());
  EXPECT_TRUE(stub->CreateSession(vortexd::testing::context().get(), wing, &out).ok());
}

namespace {

/// A closed unit cube of six quads, outward (counter-clockwise seen from outside) unless
/// `inward`; `flip_one` reverses face 3 alone.
v1::CreateSessionRequest cube(bool inward, bool flip_one = false) {
  v1::CreateSessionRequest r;
  auto* body = r.add_bodies();
  body->set_name("cube");
  body->mutable_reference()->set_area(1.0);
  auto* mesh = body->add_surfaces()->mutable_mesh();
  for (int i = 0; i < 8; ++i) {
    auto* n = mesh->add_nodes();
    n->set_x((i & 1) ? 0.5 : -0.5);
    n->set_y((i & 2) ? 0.5 : -0.5);
    n->set_z((i & 4) ? 0.5 : -0.5);
  }
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (int f = 0; f < 6; ++f) {
    const bool reverse = inward != (flip_one && f == 3);
    for (int k = 0; k < 4; ++k) mesh->add_corners(faces[f][reverse ? (4 - k) % 4 : k]);
  }
  return r;
}

}  // namespace

TEST_F(HostileClient, WronglyOrientedMeshesAreRefusedNamingThePanels) {
  v1::CreateSessionResponse out;
  // Every panel clockwise: a cube inside out (Cp was off by up to 2).
  expect_refused(stub_->CreateSession(vortexd::testing::context().get(), cube(true), &out),
                 grpc::StatusCode::INVALID_ARGUMENT,
                 "closed, but its panels face inward (signed volume -");
  // One panel the other way round (a spurious 8.7 N in uniform flow).
  expect_refused(stub_->CreateSession(vortexd::testing::context().get(), cube(false, true), &out),
                 grpc::StatusCode::INVALID_ARGUMENT, "their orientations disagree");
  const grpc::Status one =
      stub_->CreateSession(vortexd::testing::context().get(), cube(false, true), &out);
  EXPECT_NE(one.error_message().find("panel 3"), std::string::npos) << one.error_message();
  EXPECT_EQ(session_count(), 0);
  // The explicit flip turns the inside-out cube into the right one: same loads as the outward
  // cube in the same wind.
  v1::CreateSessionRequest flipped = cube(true);
  flipped.mutable_bodies(0)->mutable_surfaces(0)->mutable_mesh()->set_flip_orientation(true);
  double force[2];
  for (int k = 0; k < 2; ++k) {
    const std::string id = create(k == 0 ? cube(false) : flipped);
    v1::SetStateRequest wind;
    wind.set_session_id(id);
    wind.mutable_wind()->set_x(10.0);
    ASSERT_TRUE(set_state(wind).ok());
    v1::StepRequest r;
    r.set_session_id(id);
    r.set_dt(0.01);
    v1::StepResponse step;
    ASSERT_TRUE(stub_->Step(vortexd::testing::context().get(), r, &step).ok());
    force[k] = step.loads(0).force().x();
  }
  EXPECT_NEAR(force[1], force[0], 1e-9 * (1.0 + std::abs(force[0])));
  EXPECT_LT(std::abs(force[0]), 1e-6) << "a closed body in uniform flow feels no force";
}
