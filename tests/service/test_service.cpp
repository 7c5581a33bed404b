// Integration tests of the vortexd daemon over localhost, through the generated vortexd.v1 stubs.
// Where a process is the point (signals, exit codes, the binary's health service, many client
// threads against it) a test starts the real binary (daemon_fixture.h); the others start the
// daemon library in this process (in_process_daemon.h), which is the same code behind the same
// gRPC port and also takes test hooks (step_hook.h). In-process reference results come from
// panel::Solver directly, built the way the daemon converts the
// request (server/daemon/convert.cpp: a NACA section from naca4(code, airfoil_panels) used
// unchanged, a .dat section re-panelled by resample(parse_dat(...)); reference values from
// wing_reference(); moment point at the root quarter chord).
//
// "Bitwise" below means EXPECT_EQ on doubles: the daemon runs the same engine code on the same
// inputs, and the engine's results do not depend on its thread count (solver.h).
#include <gtest/gtest.h>

#include <google/protobuf/util/message_differencer.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_fixture.h"
#include "in_process_daemon.h"
#include "kite_wing_request.h"
#include "vortexd/client/health.h"
#include "vortexd/panel/airfoil.h"
#include "vortexd/panel/body.h"
#include "vortexd/panel/loads.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/state.h"
#include "vortexd/panel/wing.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

#ifndef VORTEXD_SOURCE_DIR
#error "VORTEXD_SOURCE_DIR must be defined (tests/service/CMakeLists.txt)"
#endif

namespace {

namespace v1 = vortexd::v1;
namespace vp = vortexd::panel;
using vortexd::daemon::DaemonOptions;
using vortexd::daemon::StepPoint;
using vortexd::testing::context;
using vortexd::testing::Daemon;
using vortexd::testing::InProcessDaemon;
using vp::Vector3;
using Stub = v1::Aerodynamics::Stub;

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDensity = 1.2;
const std::vector<std::string> kOneThread = {"--solver-threads", "1"};

std::string text(const grpc::Status& s) {
  return "status " + std::to_string(static_cast<int>(s.error_code())) + ": " + s.error_message();
}

#define ASSERT_OK(expr)                                        \
  do {                                                         \
    const grpc::Status status_ = (expr);                       \
    ASSERT_TRUE(status_.ok()) << #expr << " -> " << text(status_); \
  } while (0)
#define EXPECT_OK(expr)                                        \
  do {                                                         \
    const grpc::Status status_ = (expr);                       \
    EXPECT_TRUE(status_.ok()) << #expr << " -> " << text(status_); \
  } while (0)

Vector3 wind_at(double speed, double alpha_deg) {
  return speed * Vector3(std::cos(alpha_deg * kDeg), 0.0, std::sin(alpha_deg * kDeg));
}

void set(v1::Vec3* out, const Vector3& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

/// Empty when equal (doubles compared exactly); else the differences, shortened.
std::string differences(const google::protobuf::Message& a, const google::protobuf::Message& b) {
  google::protobuf::util::MessageDifferencer d;
  std::string report;
  d.ReportDifferencesToString(&report);
  if (d.Compare(a, b)) return "";
  if (report.empty()) report = "(differ)";
  return report.size() > 3000 ? report.substr(0, 3000) + "..." : report;
}

// ---------------------------------------------------------------------------------------------
// Geometry: the same wing as a request and as an engine Body.

struct WingParams {
  const char* naca;
  int airfoil_panels;
  double span;
  int spanwise;
  double chord;
};
/// The paper's validation wing (1312 panels).
constexpr WingParams kValidationWing{"0012", 32, 6.0, 40, 1.0};
/// A small wing for the quick tests: 16 x 8 panels plus tip caps (144 panels).
constexpr WingParams kSmallWing{"0012", 16, 4.0, 8, 1.0};
/// A big wing for the deadline and shutdown tests (48 x 60 + 48 = 2928 panels).
constexpr WingParams kBigWing{"0012", 48, 6.0, 60, 1.0};

v1::BodySpec wing_message(const std::string& name, const WingParams& p) {
  v1::BodySpec body;
  body.set_name(name);
  auto* s = body.add_surfaces();
  s->set_name(name);
  auto* w = s->mutable_wing();
  w->mutable_airfoil()->set_naca(p.naca);
  w->set_airfoil_panels(static_cast<std::uint32_t>(p.airfoil_panels));
  w->set_span(p.span);
  w->set_spanwise_panels(static_cast<std::uint32_t>(p.spanwise));
  w->set_spacing(v1::WingSpec::SPACING_UNIFORM);
  w->set_root_chord(p.chord);
  w->set_tip_chord(p.chord);
  return body;
}

vp::Body body_of(const std::string& name, const vp::WingSpec& spec) {
  vp::Body body{name, {vp::build_wing(spec)}, {}};
  const vp::WingReference ref = vp::wing_reference(spec);
  body.reference.area = ref.area;
  body.reference.chord = ref.mean_aerodynamic_chord;
  body.reference.span = ref.span;
  body.reference.moment_point = Vector3(0.25 * spec.root_chord, 0.0, 0.0);
  return body;
}

vp::Body wing_body(const std::string& name, const WingParams& p) {
  vp::WingSpec spec;
  spec.name = name;
  spec.airfoil = vp::naca4(p.naca, p.airfoil_panels);
  spec.airfoil_panels = 0;  // already in panel layout (as the daemon does)
  spec.span = p.span;
  spec.spanwise_panels = p.spanwise;
  spec.spacing = vp::SpanSpacing::kUniform;
  spec.root_chord = spec.tip_chord = p.chord;
  return body_of(name, spec);
}

std::string clark_y_text() {
  const std::string path = VORTEXD_SOURCE_DIR "/server/panel/data/clark-y.dat";
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  if (s.str().empty()) ADD_FAILURE() << "cannot read " << path;
  return s.str();
}

/// The kite as a parametric wing (Clark-Y, 18 x 18 panels plus tip caps; kite_wing_request.h).
v1::BodySpec kite_message(bool steering_mode) {
  return vortexd::testing::kite_wing_body(clark_y_text(), steering_mode);
}

/// A closed unit cube (6 outward quads), non-lifting: nodes (+-0.5)^3, index x + 2y + 4z.
v1::BodySpec cube_message(const std::string& name) {
  v1::BodySpec body;
  body.set_name(name);
  auto* mesh = body.add_surfaces()->mutable_mesh();
  for (int i = 0; i < 8; ++i)
    set(mesh->add_nodes(), Vector3((i & 1) ? 0.5 : -0.5, (i & 2) ? 0.5 : -0.5, (i & 4) ? 0.5 : -0.5));
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces)
    for (int c : f) mesh->add_corners(c);
  body.mutable_reference()->set_area(1.0);
  return body;
}

v1::CreateSessionRequest create_request(const v1::BodySpec& body, double density = kDensity) {
  v1::CreateSessionRequest r;
  *r.add_bodies() = body;
  r.set_density(density);
  return r;
}

// ---------------------------------------------------------------------------------------------
// The daemon's API with a deadline on every call.

class Api {
 public:
  /// On the channel of a Daemon or an InProcessDaemon.
  template <class AnyDaemon>
  explicit Api(const AnyDaemon& daemon) : stub_(daemon.stub()) {}
  Stub& stub() { return *stub_; }

  grpc::Status create(const v1::CreateSessionRequest& request, std::string* id,
                      v1::SessionInfo* info = nullptr) {
    v1::CreateSessionResponse response;
    const grpc::Status s = stub_->CreateSession(context().get(), request, &response);
    if (s.ok()) {
      *id = response.session().session_id();
      if (info) *info = response.session();
    }
    return s;
  }
  grpc::Status set_state(const v1::SetStateRequest& request) {
    v1::SetStateResponse response;
    return stub_->SetState(context().get(), request, &response);
  }
  grpc::Status set_wind(const std::string& id, const Vector3& wind) {
    v1::SetStateRequest r;
    r.set_session_id(id);
    set(r.mutable_wind(), wind);
    return set_state(r);
  }
  grpc::Status step(const std::string& id, double dt, std::uint64_t index, v1::StepResponse* out,
                    std::chrono::milliseconds timeout = vortexd::testing::kRpcTimeout) {
    v1::StepRequest r;
    r.set_session_id(id);
    r.set_dt(dt);
    r.set_step_index(index);
    return stub_->Step(context(timeout).get(), r, out);
  }
  grpc::Status loads(const std::string& id, bool fields, bool wakes, v1::GetLoadsResponse* out) {
    v1::GetLoadsRequest r;
    r.set_session_id(id);
    r.set_panel_fields(fields);
    r.set_wake_geometry(wakes);
    return stub_->GetLoads(context().get(), r, out);
  }
  grpc::Status list(v1::ListSessionsResponse* out) {
    return stub_->ListSessions(context().get(), v1::ListSessionsRequest(), out);
  }
  /// SessionInfo from ListSessions; NOT_FOUND when the id is not listed.
  grpc::Status info(const std::string& id, v1::SessionInfo* out) {
    v1::ListSessionsResponse all;
    const grpc::Status s = list(&all);
    if (!s.ok()) return s;
    for (const auto& i : all.sessions())
      if (i.session_id() == id) {
        *out = i;
        return grpc::Status::OK;
      }
    return grpc::Status(grpc::StatusCode::NOT_FOUND, "not listed: " + id);
  }
  int session_count() {
    v1::ListSessionsResponse all;
    return list(&all).ok() ? all.sessions_size() : -1;
  }
  grpc::Status save(const std::string& id, std::string* checkpoint) {
    v1::SaveStateRequest r;
    r.set_session_id(id);
    v1::SaveStateResponse response;
    const grpc::Status s = stub_->SaveState(context().get(), r, &response);
    if (s.ok()) *checkpoint = response.checkpoint_id();
    return s;
  }
  grpc::Status restore(const std::string& id, const std::string& checkpoint, bool discard = false,
                       v1::SessionInfo* info = nullptr) {
    v1::RestoreStateRequest r;
    r.set_session_id(id);
    r.set_checkpoint_id(checkpoint);
    r.set_discard(discard);
    v1::RestoreStateResponse response;
    const grpc::Status s = stub_->RestoreState(context().get(), r, &response);
    if (s.ok() && info) *info = response.session();
    return s;
  }
  grpc::Status restore_before(const std::string& id, std::uint64_t index,
                              v1::SessionInfo* info = nullptr, bool discard = false) {
    v1::RestoreStateRequest r;
    r.set_session_id(id);
    r.set_before_step(index);
    r.set_discard(discard);
    v1::RestoreStateResponse response;
    grpc::Status s = stub_->RestoreState(context().get(), r, &response);
    if (s.ok() && info) *info = response.session();
    return s;
  }
  grpc::Status step(const v1::StepRequest& request, v1::StepResponse* out) {
    return stub_->Step(context().get(), request, out);
  }

 private:
  std::unique_ptr<Stub> stub_;
};

// ---------------------------------------------------------------------------------------------
// In-process reference: one Solver, one State, stepped like a session.

struct Engine {
  Engine(vp::Body body, const Vector3& wind, double density = kDensity, int threads = 1)
      : model(std::make_shared<const vp::Model>(std::vector<vp::Body>{std::move(body)})),
        options(make_options(density, threads)),
        solver(model, options),
        workspace(solver.make_workspace()),
        state(solver.initial_state()) {
    state.wind = wind;
  }
  static vp::Options make_options(double density, int threads) {
    vp::Options o;
    o.density = density;
    o.solver.threads = threads;
    return o;
  }
  std::vector<vp::BodyLoads> step(double dt) {
    const vp::SolveSummary s = solver.step(workspace, state, dt);
    EXPECT_TRUE(s.converged) << s.message;
    return vp::compute_loads(*model, state, options.density);
  }
  std::shared_ptr<const vp::Model> model;
  vp::Options options;
  vp::Solver solver;
  vp::Workspace workspace;
  vp::State state;
};

void expect_bitwise(const v1::BodyLoads& got, const vp::BodyLoads& want, const std::string& where) {
  SCOPED_TRACE(where);
  EXPECT_EQ(got.force().x(), want.force.x());
  EXPECT_EQ(got.force().y(), want.force.y());
  EXPECT_EQ(got.force().z(), want.force.z());
  EXPECT_EQ(got.moment().x(), want.moment.x());
  EXPECT_EQ(got.moment().y(), want.moment.y());
  EXPECT_EQ(got.moment().z(), want.moment.z());
  EXPECT_EQ(got.dynamic_pressure(), want.dynamic_pressure);
  EXPECT_EQ(got.coefficients().cl(), want.CL());
  EXPECT_EQ(got.coefficients().cd(), want.CD());
  EXPECT_EQ(got.coefficients().cm(), want.Cm());
  EXPECT_EQ(got.coefficients().cl_trefftz(), want.CL_trefftz);
}

/// GetLoads panel fields and wake geometry of body 0 against the engine state, bitwise.
void expect_state_bitwise(const v1::GetLoadsResponse& got, const vp::State& want) {
  ASSERT_EQ(got.fields_size(), 1);
  const auto& f = got.fields(0);
  ASSERT_EQ(f.doublet_size(), want.doublet.size());
  for (int i = 0; i < f.doublet_size(); ++i) {
    EXPECT_EQ(f.doublet(i), want.doublet[i]) << "doublet[" << i << "]";
    EXPECT_EQ(f.pressure(i), want.pressure[i]) << "pressure[" << i << "]";
    if (f.doublet(i) != want.doublet[i] || f.pressure(i) != want.pressure[i]) return;
  }
  ASSERT_EQ(got.wakes_size(), 1);
  const auto& w = got.wakes(0);
  const vp::WakeState& ws = want.wakes.at(0);
  EXPECT_EQ(w.slots(), static_cast<std::uint32_t>(ws.slots));
  ASSERT_EQ(static_cast<std::size_t>(w.nodes_size()), ws.nodes.size());
  ASSERT_EQ(static_cast<std::size_t>(w.strength_size()), ws.strength.size());
  for (int i = 0; i < w.nodes_size(); ++i) {
    const bool same = w.nodes(i).x() == ws.nodes[i].x() && w.nodes(i).y() == ws.nodes[i].y() &&
                      w.nodes(i).z() == ws.nodes[i].z();
    EXPECT_TRUE(same) << "wake node " << i;
    if (!same) return;
  }
  for (int i = 0; i < w.strength_size(); ++i) EXPECT_EQ(w.strength(i), ws.strength[i]) << i;
}

/// A session as seen from outside: its info and its loads with fields and wakes (or the code
/// GetLoads answered).
struct Snapshot {
  v1::SessionInfo info;
  grpc::StatusCode loads_code = grpc::StatusCode::UNKNOWN;
  v1::GetLoadsResponse loads;
};

Snapshot snapshot(Api& api, const std::string& id) {
  Snapshot s;
  EXPECT_OK(api.info(id, &s.info));
  s.loads_code = api.loads(id, true, true, &s.loads).error_code();
  return s;
}

void expect_unchanged(const Snapshot& before, const Snapshot& after) {
  EXPECT_EQ(differences(before.info, after.info), "") << "SessionInfo changed";
  EXPECT_EQ(before.loads_code, after.loads_code) << "GetLoads answers differently";
  EXPECT_EQ(differences(before.loads, after.loads), "") << "GetLoads changed";
}

// ---------------------------------------------------------------------------------------------
// 1. The daemon's loads are the engine's, to the last bit.

TEST(Service, ValidationWingMatchesEngineBitwise) {
  InProcessDaemon daemon;
  Api api(daemon);
  const Vector3 wind = wind_at(30.0, 10.0);
  std::string id;
  v1::SessionInfo info;
  ASSERT_OK(api.create(create_request(wing_message("wing", kValidationWing)), &id, &info));
  EXPECT_EQ(info.panels(), 1312u);
  EXPECT_EQ(info.step_index(), 0u);
  ASSERT_OK(api.set_wind(id, wind));

  Engine engine(wing_body("wing", kValidationWing), wind);
  for (std::uint64_t k = 0; k < 5; ++k) {
    v1::StepResponse r;
    ASSERT_OK(api.step(id, 0.01, k, &r));
    const auto want = engine.step(0.01);
    EXPECT_FALSE(r.replayed());
    EXPECT_EQ(r.step_index(), k + 1);
    EXPECT_EQ(r.time_s(), engine.state.time);
    EXPECT_TRUE(r.summary().converged());
    ASSERT_EQ(r.loads_size(), 1);
    EXPECT_EQ(r.loads(0).body(), "wing");
    expect_bitwise(r.loads(0), want[0], "step " + std::to_string(k));
  }
  v1::GetLoadsResponse full;
  ASSERT_OK(api.loads(id, true, true, &full));
  expect_bitwise(full.loads(0), vp::compute_loads(*engine.model, engine.state, kDensity)[0], "GetLoads");
  expect_state_bitwise(full, engine.state);
}

// A wing sent as a Mesh with its patches (proto Mesh.patches) is the WingSpec's wing to the last
// bit; without them its tip caps are fitted together with the skin and the loads move.
TEST(Service, AWingMeshWithItsPatchesIsTheWingSpecsWing) {
  InProcessDaemon daemon;
  Api api(daemon);
  const vp::Body engine_wing = wing_body("wing", kSmallWing);
  const vp::Surface& surface = engine_wing.surfaces[0];
  ASSERT_TRUE(surface.has_patches());
  auto mesh_body = [&](bool with_patches) {
    v1::BodySpec body;
    body.set_name("wing");
    auto* m = body.add_surfaces()->mutable_mesh();
    for (const Vector3& x : surface.nodes()) set(m->add_nodes(), x);
    for (const auto& p : surface.panels())
      for (int c : p) m->add_corners(c);
    for (const auto& e : surface.trailing_edges()) {
      auto* t = m->add_trailing_edges();
      t->set_node_a(e.node_a);
      t->set_node_b(e.node_b);
      t->set_upper_panel(e.upper_panel);
      t->set_lower_panel(e.lower_panel);
    }
    if (with_patches)
      for (std::size_t i = 0; i < surface.panel_count(); ++i) m->add_patches(surface.patch(i));
    auto* r = body.mutable_reference();
    r->set_area(engine_wing.reference.area);
    r->set_chord(engine_wing.reference.chord);
    r->set_span(engine_wing.reference.span);
    set(r->mutable_moment_point(), engine_wing.reference.moment_point);
    return body;
  };
  const Vector3 wind = wind_at(30.0, 8.0);
  auto first_step = [&](const v1::BodySpec& body) {
    std::string id;
    EXPECT_OK(api.create(create_request(body), &id));
    EXPECT_OK(api.set_wind(id, wind));
    v1::StepResponse r;
    EXPECT_OK(api.step(id, 0.01, 0, &r));
    return r;
  };
  const v1::StepResponse spec = first_step(wing_message("wing", kSmallWing));
  const v1::StepResponse patched = first_step(mesh_body(true));
  const v1::StepResponse plain = first_step(mesh_body(false));
  ASSERT_EQ(spec.loads_size(), 1);
  ASSERT_EQ(patched.loads_size(), 1);
  ASSERT_EQ(plain.loads_size(), 1);
  EXPECT_EQ(patched.loads(0).force().x(), spec.loads(0).force().x());
  EXPECT_EQ(patched.loads(0).force().z(), spec.loads(0).force().z());
  EXPECT_EQ(patched.loads(0).moment().y(), spec.loads(0).moment().y());
  const double cd_spec = spec.loads(0).coefficients().cd();
  const double cd_plain = plain.loads(0).coefficients().cd();
  std::printf("CD with patches %.6f, one patch %.6f\n", cd_spec, cd_plain);
  EXPECT_GT(std::abs(cd_plain - cd_spec), 0.05 * std::abs(cd_spec));

  // A patch list of the wrong length is refused, naming the field.
  v1::BodySpec bad = mesh_body(true);
  bad.mutable_surfaces(0)->mutable_mesh()->mutable_patches()->RemoveLast();
  std::string id;
  const grpc::Status refused = api.create(create_request(bad), &id);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(refused.error_message().find("patches has 143 values for 144 panels"),
            std::string::npos)
      << refused.error_message();
}

// A steady step (StepRequest.steady): the engine's solve_steady to the last bit, time kept, the
// index advanced; retried, aborted, refused and rolled back as any step; an unsteady step after
// it starts from its wake.
TEST(Service, SteadyStepIsTheEnginesSteadySolution) {
  InProcessDaemon daemon;
  Api api(daemon);
  const Vector3 wind = wind_at(30.0, 10.0);
  std::string id;
  ASSERT_OK(api.create(create_request(wing_message("wing", kValidationWing)), &id));
  ASSERT_OK(api.set_wind(id, wind));
  auto steady_request = [&](std::uint64_t index, double dt = 0.0) {
    v1::StepRequest r;
    r.set_session_id(id);
    r.set_dt(dt);
    r.set_step_index(index);
    r.set_steady(true);
    return r;
  };
  {  // dt must be 0; the session is unchanged (still no step)
    v1::StepResponse r;
    const grpc::Status s = api.step(steady_request(0, 0.01), &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(s.error_message().find("dt = 0.01: must be 0 with steady"), std::string::npos)
        << s.error_message();
    v1::GetLoadsResponse none;
    EXPECT_EQ(api.loads(id, false, false, &none).error_code(),
              grpc::StatusCode::FAILED_PRECONDITION);
  }
  v1::StepResponse first;
  ASSERT_OK(api.step(steady_request(0), &first));
  Engine engine(wing_body("wing", kValidationWing), wind);
  ASSERT_TRUE(engine.solver.solve_steady(engine.workspace, engine.state).converged);
  const auto want = vp::compute_loads(*engine.model, engine.state, kDensity);
  EXPECT_EQ(first.step_index(), 1u);
  EXPECT_EQ(first.time_s(), 0.0);
  expect_bitwise(first.loads(0), want[0], "steady step");
  std::printf("steady step: CL %.5f (engine %.5f)\n", first.loads(0).coefficients().cl(),
              want[0].CL());

  {  // the retry replays; a retry as an unsteady step is ABORTED, saying why
    v1::StepResponse again;
    ASSERT_OK(api.step(steady_request(0), &again));
    EXPECT_TRUE(again.replayed());
    expect_bitwise(again.loads(0), want[0], "replayed steady step");
    v1::StepResponse wrong;
    const grpc::Status s = api.step(id, 0.01, 0, &wrong);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::ABORTED);
    EXPECT_NE(s.error_message().find("it was a steady step"), std::string::npos)
        << s.error_message();
  }

  // An unsteady step continues from the steady wake: the same lift to within 0.2%.
  v1::StepResponse next;
  ASSERT_OK(api.step(id, 0.01, 1, &next));
  const auto unsteady = engine.step(0.01);
  expect_bitwise(next.loads(0), unsteady[0], "unsteady step after the steady one");
  const double cl0 = first.loads(0).coefficients().cl(), cl1 = next.loads(0).coefficients().cl();
  std::printf("unsteady step after it: CL %.5f (%+.3f%%)\n", cl1, 100.0 * (cl1 / cl0 - 1.0));
  EXPECT_NEAR(cl1, cl0, 0.002 * cl0);

  // Rolled back as any step: RestoreState(before_step) and the same step again, bit for bit; a
  // steady step rolled back leaves the state before it.
  ASSERT_OK(api.restore_before(id, 1));
  v1::StepResponse redo;
  ASSERT_OK(api.step(id, 0.01, 1, &redo));
  EXPECT_FALSE(redo.replayed());
  EXPECT_EQ(redo.step_index(), 2u);
  expect_bitwise(redo.loads(0), unsteady[0], "the unsteady step again after the rollback");
  ASSERT_OK(api.restore_before(id, 1));
  v1::StepResponse steady_again;
  ASSERT_OK(api.step(steady_request(1), &steady_again));
  EXPECT_EQ(steady_again.step_index(), 2u);
  expect_bitwise(steady_again.loads(0), want[0], "a second steady step at the same kinematics");
  ASSERT_OK(api.restore_before(id, 1));

  {  // no relative wind at the trailing edge: INVALID_ARGUMENT, the session unchanged
    v1::StepRequest still = steady_request(1);
    set(still.mutable_wind(), Vector3::Zero());
    v1::StepResponse r;
    const grpc::Status s = api.step(still, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(s.error_message().find("no relative wind"), std::string::npos) << s.error_message();
    v1::GetLoadsResponse now;
    ASSERT_OK(api.loads(id, false, false, &now));
    EXPECT_EQ(now.step_index(), 1u);
    expect_bitwise(now.loads(0), want[0], "after the refused steady step");
  }
}

// ---------------------------------------------------------------------------------------------
// 2. Checkpoints: save, step, restore, step again.

TEST(Service, SaveStepRestoreStepIsIdentical) {
  InProcessDaemon daemon;
  Api api(daemon);
  std::string id;
  ASSERT_OK(api.create(create_request(wing_message("wing", kSmallWing)), &id));
  ASSERT_OK(api.set_wind(id, wind_at(25.0, 6.0)));
  v1::StepResponse r;
  for (std::uint64_t k = 0; k < 3; ++k) ASSERT_OK(api.step(id, 0.01, k, &r));

  std::string cp;
  ASSERT_OK(api.save(id, &cp));
  const Snapshot at_save = snapshot(api, id);
  ASSERT_EQ(at_save.info.saved_states(), 1u);

  auto run = [&](std::vector<v1::StepResponse>* steps, v1::GetLoadsResponse* end) {
    for (std::uint64_t k = 3; k < 7; ++k) {
      v1::StepResponse s;
      ASSERT_OK(api.step(id, k % 2 ? 0.01 : 0.015, k, &s));
      s.clear_summary();  // timings differ
      steps->push_back(s);
    }
    ASSERT_OK(api.loads(id, true, true, end));
  };
  std::vector<v1::StepResponse> first, second;
  v1::GetLoadsResponse first_end, second_end;
  run(&first, &first_end);

  v1::SessionInfo restored;
  ASSERT_OK(api.restore(id, cp, false, &restored));
  EXPECT_EQ(differences(restored, at_save.info), "");
  expect_unchanged(at_save, snapshot(api, id));  // the whole state is back, bit for bit

  run(&second, &second_end);
  ASSERT_EQ(first.size(), second.size());
  for (std::size_t k = 0; k < first.size(); ++k) {
    EXPECT_EQ(differences(first[k], second[k]), "") << "step " << k + 3;
    EXPECT_EQ(first[k].loads(0).force().z(), second[k].loads(0).force().z());
    EXPECT_EQ(first[k].loads(0).moment().y(), second[k].loads(0).moment().y());
  }
  ASSERT_EQ(first_end.fields_size(), 1);
  ASSERT_EQ(first_end.wakes_size(), 1);
  EXPECT_GT(first_end.wakes(0).nodes_size(), 0);
  EXPECT_EQ(differences(first_end.fields(0), second_end.fields(0)), "") << "panel fields";
  EXPECT_EQ(differences(first_end.wakes(0), second_end.wakes(0)), "") << "wake geometry";

  // discard = true drops the checkpoint: a second restore of it is NOT_FOUND.
  v1::SessionInfo after_discard;
  ASSERT_OK(api.restore(id, cp, true, &after_discard));
  EXPECT_EQ(after_discard.saved_states(), 0u);
  EXPECT_EQ(after_discard.step_index(), 3u);
  EXPECT_EQ(api.restore(id, cp).error_code(), grpc::StatusCode::NOT_FOUND);
}

// ---------------------------------------------------------------------------------------------
// 3. Interleaved sessions do not disturb each other.

TEST(Service, InterleavedSessionsAreIndependent) {
  InProcessDaemon daemon;
  Api api(daemon);
  const std::array<Vector3, 2> winds = {wind_at(30.0, 10.0), wind_at(18.0, -3.0)};
  std::array<std::string, 2> ids;
  for (int s = 0; s < 2; ++s) {
    ASSERT_OK(api.create(create_request(wing_message("wing", kSmallWing)), &ids[s]));
    ASSERT_OK(api.set_wind(ids[s], winds[s]));
  }
  Engine a(wing_body("wing", kSmallWing), winds[0]), b(wing_body("wing", kSmallWing), winds[1]);
  std::array<Engine*, 2> alone = {&a, &b};
  for (std::uint64_t k = 0; k < 6; ++k)
    for (int s = 0; s < 2; ++s) {
      v1::StepResponse r;
      ASSERT_OK(api.step(ids[s], 0.01, k, &r));
      expect_bitwise(r.loads(0), alone[s]->step(0.01)[0],
                     "session " + std::to_string(s) + " step " + std::to_string(k));
    }
  for (int s = 0; s < 2; ++s) {
    v1::GetLoadsResponse full;
    ASSERT_OK(api.loads(ids[s], true, true, &full));
    expect_state_bitwise(full, alone[s]->state);
  }
}

// ---------------------------------------------------------------------------------------------
// 4. Idempotent retry; wrong index -> ABORTED.

TEST(Service, RetryIsIdempotentAndWrongIndexAborts) {
  InProcessDaemon daemon;
  Api api(daemon);
  std::string id;
  ASSERT_OK(api.create(create_request(wing_message("wing", kSmallWing)), &id));
  ASSERT_OK(api.set_wind(id, wind_at(30.0, 5.0)));
  v1::StepResponse r0, r1;
  ASSERT_OK(api.step(id, 0.01, 0, &r0));
  ASSERT_OK(api.step(id, 0.02, 1, &r1));
  EXPECT_FALSE(r1.replayed());
  EXPECT_EQ(r1.step_index(), 2u);
  const Snapshot before = snapshot(api, id);
  EXPECT_EQ(before.info.step_index(), 2u);

  for (int attempt = 0; attempt < 2; ++attempt) {
    v1::StepResponse again;
    ASSERT_OK(api.step(id, 0.02, 1, &again));
    EXPECT_TRUE(again.replayed());
    EXPECT_EQ(again.step_index(), 2u);
    EXPECT_EQ(again.time_s(), r1.time_s());
    ASSERT_EQ(again.loads_size(), 1);
    EXPECT_EQ(again.loads(0).force().x(), r1.loads(0).force().x());
    EXPECT_EQ(again.loads(0).force().z(), r1.loads(0).force().z());
    EXPECT_EQ(again.loads(0).moment().y(), r1.loads(0).moment().y());
    EXPECT_EQ(differences(again.loads(0), r1.loads(0)), "");
    expect_unchanged(before, snapshot(api, id));
  }

  struct Bad {
    double dt;
    std::uint64_t index;
  };
  for (const Bad bad : {Bad{0.01, 0}, Bad{0.01, 3}, Bad{0.01, 100}, Bad{0.01, 1} /* dt differs */}) {
    v1::StepResponse r;
    const grpc::Status s = api.step(id, bad.dt, bad.index, &r);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::ABORTED) << "index " << bad.index << ": " << text(s);
    expect_unchanged(before, snapshot(api, id));
  }

  v1::StepResponse r2;
  ASSERT_OK(api.step(id, 0.01, 2, &r2));
  EXPECT_FALSE(r2.replayed());
  EXPECT_EQ(r2.step_index(), 3u);

  // The engine agrees with the whole sequence (the retries did not step).
  Engine engine(wing_body("wing", kSmallWing), wind_at(30.0, 5.0));
  engine.step(0.01);
  engine.step(0.02);
  expect_bitwise(r2.loads(0), engine.step(0.01)[0], "after the retries");
}

// ---------------------------------------------------------------------------------------------
// 5. Error classes: the status code, and the session unchanged afterwards.
//
// Two identical sessions ("subject" and "control") take the same valid calls; only the subject
// gets the bad one. Afterwards the subject's SessionInfo and GetLoads (with panel fields and
// wakes) are compared with the snapshot taken before the bad call, and then both sessions take
// one more step: their answers must still be identical, which catches a bad call that changed
// hidden state (wind, pose, amplitudes) without showing it in GetLoads.

class ServiceErrors : public ::testing::Test {
 protected:
  void start(DaemonOptions options = InProcessDaemon::options(), const v1::BodySpec* body = nullptr) {
    daemon_ = std::make_unique<InProcessDaemon>(std::move(options));
    api_ = std::make_unique<Api>(*daemon_);
    v1::BodySpec spec = body ? *body : wing_message("wing", kSmallWing);
    if (!body) {
      auto* m = spec.add_modes();
      m->set_name("steering");
      m->set_steering_scale(0.2);
    }
    body_name_ = spec.name();
    for (std::string* id : {&subject_, &control_}) {
      ASSERT_OK(api_->create(create_request(spec), id));
      ASSERT_OK(api_->set_wind(*id, wind_at(20.0, 7.0)));
      v1::StepResponse r;
      for (std::uint64_t k = 0; k < 2; ++k) ASSERT_OK(api_->step(*id, 0.01, k, &r));
    }
    take_snapshot();
  }
  void take_snapshot() { before_ = snapshot(*api_, subject_); }

  void expect_subject_unchanged() {
    SCOPED_TRACE("subject unchanged");
    expect_unchanged(before_, snapshot(*api_, subject_));
    const std::uint64_t index = before_.info.step_index();
    v1::StepResponse a, b;
    ASSERT_OK(api_->step(subject_, 0.01, index, &a));
    ASSERT_OK(api_->step(control_, 0.01, index, &b));
    a.clear_summary();
    b.clear_summary();
    EXPECT_EQ(differences(a, b), "") << "the next step differs from the control session's";
    v1::GetLoadsResponse la, lb;
    ASSERT_OK(api_->loads(subject_, true, true, &la));
    ASSERT_OK(api_->loads(control_, true, true, &lb));
    EXPECT_EQ(differences(la, lb), "") << "the state after the next step differs from the control's";
  }

  v1::SetStateRequest request_for_subject() const {
    v1::SetStateRequest r;
    r.set_session_id(subject_);
    return r;
  }

  void expect_code(const grpc::Status& s, grpc::StatusCode code, const std::string& in_message = "") {
    EXPECT_EQ(s.error_code(), code) << text(s);
    if (!in_message.empty()) {
      EXPECT_NE(s.error_message().find(in_message), std::string::npos)
          << "the message should name '" << in_message << "': " << s.error_message();
    }
  }

  std::unique_ptr<InProcessDaemon> daemon_;
  std::unique_ptr<Api> api_;
  std::string subject_, control_, body_name_;
  Snapshot before_;
};

TEST_F(ServiceErrors, NanWindIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  for (int axis = 0; axis < 3; ++axis) {
    v1::SetStateRequest r = request_for_subject();
    Vector3 w = wind_at(20.0, 7.0);
    w[axis] = kNaN;
    set(r.mutable_wind(), w);
    expect_code(api_->set_state(r), grpc::StatusCode::INVALID_ARGUMENT, "wind");
  }
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, NanVelocityIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  {
    v1::SetStateRequest r = request_for_subject();
    auto* b = r.add_bodies();
    b->set_body(body_name_);
    set(b->mutable_velocity(), Vector3(1.0, kNaN, 0.0));
    expect_code(api_->set_state(r), grpc::StatusCode::INVALID_ARGUMENT, "velocity");
  }
  {  // a valid wind in the same request must not be applied either
    v1::SetStateRequest r = request_for_subject();
    set(r.mutable_wind(), wind_at(40.0, 2.0));
    auto* b = r.add_bodies();
    b->set_body(body_name_);
    set(b->mutable_angular_velocity(), Vector3(0.0, 0.0, std::numeric_limits<double>::infinity()));
    expect_code(api_->set_state(r), grpc::StatusCode::INVALID_ARGUMENT, "angular_velocity");
  }
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, ZeroQuaternionIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  v1::SetStateRequest r = request_for_subject();
  set(r.mutable_wind(), wind_at(40.0, 2.0));
  auto* b = r.add_bodies();
  b->set_body(body_name_);
  set(b->mutable_position(), Vector3(1.0, 2.0, 3.0));
  b->mutable_attitude();  // all four components zero
  expect_code(api_->set_state(r), grpc::StatusCode::INVALID_ARGUMENT, "attitude");
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, NonPositiveDtIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  for (double dt : {0.0, -0.01, kNaN, std::numeric_limits<double>::infinity()}) {
    v1::StepResponse r;
    expect_code(api_->step(subject_, dt, before_.info.step_index(), &r),
                grpc::StatusCode::INVALID_ARGUMENT, "dt");
  }
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, UnknownBodyIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  v1::SetStateRequest r = request_for_subject();
  set(r.mutable_wind(), wind_at(40.0, 2.0));
  auto* b = r.add_bodies();
  b->set_body("no_such_body");
  set(b->mutable_velocity(), Vector3(1.0, 0.0, 0.0));
  expect_code(api_->set_state(r), grpc::StatusCode::INVALID_ARGUMENT, "no_such_body");
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, UnknownModeIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  v1::SetStateRequest r = request_for_subject();
  auto* b = r.add_bodies();
  b->set_body(body_name_);
  (*b->mutable_mode_amplitudes())["steering"] = 0.5;  // valid, must not be applied
  (*b->mutable_mode_amplitudes())["no_such_mode"] = 1.0;
  expect_code(api_->set_state(r), grpc::StatusCode::INVALID_ARGUMENT, "no_such_mode");
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, MalformedMeshIsInvalidArgument) {
  ASSERT_NO_FATAL_FAILURE(start());
  const int sessions = api_->session_count();
  {  // a panel corner out of range
    v1::BodySpec cube = cube_message("cube");
    cube.mutable_surfaces(0)->mutable_mesh()->set_corners(5, 8);
    std::string id;
    const grpc::Status s = api_->create(create_request(cube), &id);
    expect_code(s, grpc::StatusCode::INVALID_ARGUMENT, "corners");
  }
  {  // an open mesh: one face missing
    v1::BodySpec cube = cube_message("cube");
    auto* corners = cube.mutable_surfaces(0)->mutable_mesh()->mutable_corners();
    corners->Truncate(corners->size() - 4);
    std::string id;
    expect_code(api_->create(create_request(cube), &id), grpc::StatusCode::INVALID_ARGUMENT);
  }
  {  // the intact cube is accepted (the two failures were the defects, not the cube)
    std::string id;
    ASSERT_OK(api_->create(create_request(cube_message("cube")), &id));
    v1::CloseSessionRequest close;
    close.set_session_id(id);
    v1::CloseSessionResponse closed;
    ASSERT_OK(api_->stub().CloseSession(context().get(), close, &closed));
  }
  EXPECT_EQ(api_->session_count(), sessions);
  expect_subject_unchanged();
}

// Options are converted by convert.cpp and checked once, by the session (its limits) and the
// engine (Options::validate): the client still sees INVALID_ARGUMENT naming the field, with the
// value given to the last digit.
TEST_F(ServiceErrors, InvalidOptionsAreInvalidArgumentNamingTheField) {
  ASSERT_NO_FATAL_FAILURE(start());
  const int sessions = api_->session_count();
  const struct {
    const char* message;
    std::function<void(v1::CreateSessionRequest&)> spoil;
  } cases[] = {
      {"options: density = -0.1234567891: must be > 0",
       [](v1::CreateSessionRequest& r) { r.set_density(-0.1234567891); }},
      {"options: solver.tolerance = 2: must be in [1e-14, 1)",
       [](v1::CreateSessionRequest& r) { r.mutable_solver()->set_tolerance(2.0); }},
      {"options: wake.row_length = -1e-300: must be >= 0",
       [](v1::CreateSessionRequest& r) { r.mutable_wake()->set_row_length(-1e-300); }},
      {"options: wake.core_radius = nan: must be >= 0",
       [](v1::CreateSessionRequest& r) { r.mutable_wake()->set_core_radius(kNaN); }},
      {"options: wake.max_rows = 1: must be >= 2",
       [](v1::CreateSessionRequest& r) { r.mutable_wake()->set_max_rows(1); }},
      {"solver.far_field_ratio = -inf: must be finite",
       [](v1::CreateSessionRequest& r) {
         r.mutable_solver()->set_far_field_ratio(-std::numeric_limits<double>::infinity());
       }},
      {"options: solver.time_order = 3: must be 1 or 2",
       [](v1::CreateSessionRequest& r) { r.mutable_solver()->set_time_order(3); }},
      {"options: solver.wake_far_field_ratio = -1: must be >= 0 and finite",
       [](v1::CreateSessionRequest& r) { r.mutable_solver()->set_wake_far_field_ratio(-1.0); }},
      {"options: solver.wake_far_field_ratio = nan: must be >= 0 and finite",
       [](v1::CreateSessionRequest& r) { r.mutable_solver()->set_wake_far_field_ratio(kNaN); }},
      {"options: solver.threads = 5000: must be <= max_solver_threads = ",
       [](v1::CreateSessionRequest& r) { r.mutable_solver()->set_threads(5000); }},
      // convert.cpp's own messages print with the same formatter
      {"bodies[0].reference.area = -0.1234567891: must be >= 0",
       [](v1::CreateSessionRequest& r) {
         r.mutable_bodies(0)->mutable_reference()->set_area(-0.1234567891);
       }},
  };
  for (const auto& c : cases) {
    v1::CreateSessionRequest r = create_request(cube_message("cube"));
    c.spoil(r);
    std::string id;
    expect_code(api_->create(r, &id), grpc::StatusCode::INVALID_ARGUMENT, c.message);
  }
  EXPECT_EQ(api_->session_count(), sessions);
  // A step above the engine's max_step from the session's state names dt.
  v1::StepResponse step;
  expect_code(api_->step(subject_, 1e6, before_.info.step_index(), &step),
              grpc::StatusCode::INVALID_ARGUMENT, "dt = 1e+06: more than the engine's max_step");
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, UnknownSessionIsNotFound) {
  ASSERT_NO_FATAL_FAILURE(start());
  const std::string nope = "s-999-0123456789abcdef";
  auto& stub = api_->stub();
  {
    v1::SetStateRequest r;
    r.set_session_id(nope);
    set(r.mutable_wind(), wind_at(1.0, 0.0));
    expect_code(api_->set_state(r), grpc::StatusCode::NOT_FOUND);
  }
  v1::StepResponse step;
  expect_code(api_->step(nope, 0.01, 0, &step), grpc::StatusCode::NOT_FOUND);
  v1::GetLoadsResponse loads;
  expect_code(api_->loads(nope, false, false, &loads), grpc::StatusCode::NOT_FOUND);
  std::string cp;
  expect_code(api_->save(nope, &cp), grpc::StatusCode::NOT_FOUND);
  expect_code(api_->restore(nope, "cp-1"), grpc::StatusCode::NOT_FOUND);
  v1::CloseSessionRequest close;
  close.set_session_id(nope);
  v1::CloseSessionResponse closed;
  expect_code(stub.CloseSession(context().get(), close, &closed), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(api_->session_count(), 2);
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, MaxSessionsIsResourceExhausted) {
  DaemonOptions options = InProcessDaemon::options();
  options.max_sessions = 2;
  ASSERT_NO_FATAL_FAILURE(start(options));
  v1::ServerInfoResponse server;
  ASSERT_OK(api_->stub().ServerInfo(context().get(), v1::ServerInfoRequest(), &server));
  EXPECT_EQ(server.max_sessions(), 2u);
  EXPECT_EQ(server.sessions(), 2u);
  EXPECT_EQ(server.api(), "vortexd.v1");
  std::string id;
  const grpc::Status s = api_->create(create_request(wing_message("wing", kSmallWing)), &id);
  expect_code(s, grpc::StatusCode::RESOURCE_EXHAUSTED, "max_sessions");
  EXPECT_EQ(api_->session_count(), 2);
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, MaxPanelsIsResourceExhausted) {
  // The subject is a 6-panel cube: the wing is the session that does not fit.
  const v1::BodySpec cube = cube_message("cube");
  DaemonOptions options = InProcessDaemon::options();
  options.max_panels = 100;
  ASSERT_NO_FATAL_FAILURE(start(options, &cube));
  for (const auto& params : {kSmallWing, kValidationWing}) {
    std::string id;
    const grpc::Status s = api_->create(create_request(wing_message("wing", params)), &id);
    expect_code(s, grpc::StatusCode::RESOURCE_EXHAUSTED, "max_panels");
  }
  EXPECT_EQ(api_->session_count(), 2);
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, LoadsBeforeStepIsFailedPrecondition) {
  ASSERT_NO_FATAL_FAILURE(start());
  std::string fresh;
  ASSERT_OK(api_->create(create_request(wing_message("wing", kSmallWing)), &fresh));
  v1::SessionInfo info_before, info_after;
  ASSERT_OK(api_->info(fresh, &info_before));
  for (const bool fields : {false, true}) {
    v1::GetLoadsResponse r;
    expect_code(api_->loads(fresh, fields, fields, &r), grpc::StatusCode::FAILED_PRECONDITION);
  }
  ASSERT_OK(api_->info(fresh, &info_after));
  EXPECT_EQ(differences(info_before, info_after), "");
  EXPECT_EQ(info_after.step_index(), 0u);
  // The fresh session then works like any other.
  ASSERT_OK(api_->set_wind(fresh, wind_at(20.0, 7.0)));
  v1::StepResponse r;
  ASSERT_OK(api_->step(fresh, 0.01, 0, &r));
  EXPECT_EQ(r.step_index(), 1u);
  expect_subject_unchanged();
}

TEST_F(ServiceErrors, RestoreUnknownCheckpointIsNotFound) {
  ASSERT_NO_FATAL_FAILURE(start());
  std::string cp;
  ASSERT_OK(api_->save(subject_, &cp));
  take_snapshot();  // with saved_states = 1
  for (const std::string& bad : {std::string("cp-999"), cp + "x"}) {
    expect_code(api_->restore(subject_, bad), grpc::StatusCode::NOT_FOUND, bad);
    expect_code(api_->restore(subject_, bad, true), grpc::StatusCode::NOT_FOUND, bad);
  }
  {  // an empty id is malformed rather than unknown: either answer is fine, the session stays
    const grpc::Status s = api_->restore(subject_, "");
    EXPECT_TRUE(s.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
                s.error_code() == grpc::StatusCode::NOT_FOUND)
        << text(s);
  }
  expect_code(api_->restore(control_, cp), grpc::StatusCode::NOT_FOUND);  // not the control's
  expect_subject_unchanged();
}

// ---------------------------------------------------------------------------------------------
// 6. Deadlines: a step that runs out of time leaves the session exactly as before when its
//    deadline passes before the commit, and exactly as after (the retry replays it) when the
//    deadline passes after the commit, before the answer is sent (service.h, session.h).
//
// The daemon runs in process with a Step hook (step_hook.h) that holds the step at a known
// point until the server's view of the call is cancelled, i.e. its deadline has passed: the test
// knows which side of the commit the deadline fell on instead of guessing it from timings.

/// Holds a probed Step at `point` (for kCancelCheck: at its `poll`-th cancel check) until the
/// call's deadline has passed (ServerContext::IsCancelled()); records what the step reached.
struct DeadlineProbe {
  StepPoint point = StepPoint::kCommitted;
  int poll = 2;  ///< the session asks once before the solver starts, so 2 = inside the solver
  std::atomic<bool> armed{false}, held{false}, committed{false};
  std::atomic<int> polls{0};

  void arm() {
    polls = 0;
    held = committed = false;
    armed = true;
  }
  void operator()(StepPoint at, const grpc::ServerContextBase* context) {
    if (!armed || !context) return;
    if (at == StepPoint::kCommitted) committed = true;
    if (at == StepPoint::kCancelCheck && ++polls != poll) return;
    if (at != point) return;
    held = true;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (!context->IsCancelled() && std::chrono::steady_clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
};

/// A session as seen after every call on it has finished: GetLoads first (it waits for the
/// session's lock, so for a step given up by its client to end on the server), then the info.
Snapshot settled_snapshot(Api& api, const std::string& id) {
  Snapshot s;
  s.loads_code = api.loads(id, true, true, &s.loads).error_code();
  EXPECT_OK(api.info(id, &s.info));
  return s;
}

/// Steps `id` (at index 1, after one warm-up step) with the probe armed and a deadline, until
/// the probe held the step at its point (the deadline doubles from 250 ms after an attempt that
/// ran out of time before it got there: such an attempt must have left the session unchanged).
/// Returns whether the probed step committed.
bool run_probed_step(Api& api, const std::string& id, DeadlineProbe& probe, const Snapshot& before) {
  std::chrono::milliseconds deadline(250);
  for (int attempt = 0; attempt < 6; ++attempt, deadline *= 2) {
    probe.arm();
    v1::StepResponse r;
    const grpc::Status s = api.step(id, 0.01, 1, &r, deadline);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << text(s);
    const Snapshot after = settled_snapshot(api, id);
    probe.armed = false;
    if (probe.held) return probe.committed;
    EXPECT_FALSE(probe.committed) << "a step that was not held cannot have outlived its deadline";
    expect_unchanged(before, after);  // ran out of time before the point: nothing changed
  }
  ADD_FAILURE() << "the probed step never reached its point within its deadline";
  return false;
}

/// Runs one probe scenario: a session of the validation wing, one warm-up step, the probed step
/// (index 1), then the index-1 retry and one more step, compared with the engine bitwise.
void deadline_scenario(DeadlineProbe& probe, bool expect_commit) {
  DaemonOptions options = InProcessDaemon::options();
  options.step_hook = [&probe](StepPoint at, const grpc::ServerContextBase* context) {
    probe(at, context);
  };
  InProcessDaemon daemon(options);
  Api api(daemon);
  const Vector3 wind = wind_at(30.0, 10.0);
  std::string id;
  ASSERT_OK(api.create(create_request(wing_message("wing", kValidationWing)), &id));
  ASSERT_OK(api.set_wind(id, wind));
  Engine engine(wing_body("wing", kValidationWing), wind);
  v1::StepResponse warm_up;
  ASSERT_OK(api.step(id, 0.01, 0, &warm_up));
  expect_bitwise(warm_up.loads(0), engine.step(0.01)[0], "warm-up step");
  const Snapshot before = settled_snapshot(api, id);
  ASSERT_EQ(before.info.step_index(), 1u);

  const bool committed = run_probed_step(api, id, probe, before);
  ASSERT_TRUE(probe.held);
  ASSERT_EQ(committed, expect_commit);
  const Snapshot after = settled_snapshot(api, id);
  const auto want = engine.step(0.01);
  v1::StepResponse retry;
  ASSERT_OK(api.step(id, 0.01, 1, &retry));
  if (expect_commit) {  // exactly as after the step: its state, and the retry replays its answer
    EXPECT_EQ(after.info.step_index(), 2u);
    EXPECT_EQ(after.info.time_s(), engine.state.time);
    ASSERT_EQ(after.loads_code, grpc::StatusCode::OK);
    expect_bitwise(after.loads.loads(0), want[0], "GetLoads after the committed step");
    expect_state_bitwise(after.loads, engine.state);
    EXPECT_TRUE(retry.replayed());
  } else {  // exactly as before: the same index computes the step afresh
    expect_unchanged(before, after);
    EXPECT_FALSE(retry.replayed());
  }
  EXPECT_EQ(retry.step_index(), 2u);
  expect_bitwise(retry.loads(0), want[0], "the step at index 1 after the deadline");
  v1::StepResponse next;
  ASSERT_OK(api.step(id, 0.01, 2, &next));
  expect_bitwise(next.loads(0), engine.step(0.01)[0], "the step after that");
}

TEST(Service, DeadlineInsideTheSolverLeavesTheSessionUnchanged) {
  DeadlineProbe probe;
  probe.point = StepPoint::kCancelCheck;  // the solver's first cancel check
  deadline_scenario(probe, /*expect_commit=*/false);
}

TEST(Service, DeadlineAfterTheCommitKeepsTheStepAndTheRetryReplaysIt) {
  DeadlineProbe probe;
  probe.point = StepPoint::kCommitted;
  deadline_scenario(probe, /*expect_commit=*/true);
}

// ---------------------------------------------------------------------------------------------
// 7. Health and graceful shutdown.

TEST(Service, HealthCheckIsServing) {
  Daemon daemon;
  int serving = -1;
  const grpc::Status s = vortexd::client::check_health(daemon.channel(), "", &serving);
  ASSERT_TRUE(s.ok()) << text(s);
  EXPECT_EQ(serving, 1) << "grpc.health.v1 SERVING";
}

TEST(Service, SigtermExitsZero) {
  Daemon daemon;
  Api api(daemon);
  std::string id;
  ASSERT_OK(api.create(create_request(wing_message("wing", kSmallWing)), &id));
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  EXPECT_FALSE(daemon.running());
}

TEST(Service, SigtermFinishesTheCallInFlight) {
  // At trace level the daemon logs "method=Step session=<id> event=call_started" when the Step
  // reaches its handler; SIGTERM is sent once that line is in the log. The first step of a
  // 2928-panel wing assembles the influence matrix (about a second on one thread), orders of
  // magnitude longer than the time from that line to the signal; the log then proves the order:
  // event=shutdown (the daemon took the signal) comes before the Step's own line (code=OK).
  Daemon daemon({"--solver-threads", "1", "--log-level", "trace"});
  Api api(daemon);
  std::string id;
  ASSERT_OK(api.create(create_request(wing_message("wing", kBigWing)), &id));
  ASSERT_OK(api.set_wind(id, wind_at(30.0, 10.0)));
  grpc::Status in_flight;
  v1::StepResponse r;
  std::thread caller([&] { in_flight = api.step(id, 0.01, 0, &r); });
  const std::string started = "method=Step session=" + id + " event=call_started";
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (daemon.log().find(started) == std::string::npos && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const int status = daemon.stop();
  caller.join();
  const std::string log = daemon.log();
  ASSERT_NE(log.find(started), std::string::npos) << log;
  EXPECT_TRUE(in_flight.ok()) << "the call in flight at SIGTERM: " << text(in_flight);
  EXPECT_EQ(r.step_index(), 1u);
  EXPECT_EQ(status, 0) << log;
  const auto shutdown = log.find("event=shutdown signal=SIGTERM");
  const auto step_done = log.find("method=Step session=" + id + " code=OK");
  ASSERT_NE(shutdown, std::string::npos) << log;
  ASSERT_NE(step_done, std::string::npos) << log;
  EXPECT_LT(log.find(started), shutdown) << log;
  EXPECT_LT(shutdown, step_done) << "the Step finished before the daemon took SIGTERM:\n" << log;
}

// ---------------------------------------------------------------------------------------------
// 8. Concurrency: 8 client threads share 4 sessions; each session's result is its serial replay.
//    Up to 4 Step calls are in flight at once (one per session, under the client-side lock), with
//    the daemon's default --threads. A gRPC sync server whose thread quota is too small for that
//    answers RESOURCE_EXHAUSTED "Server Threadpool Exhausted", which this test reports as an
//    RPC error.

TEST(Service, ConcurrentClientsMatchSerialReplay) {
  Daemon daemon(kOneThread);
  constexpr int kSessions = 4, kThreads = 8;
  constexpr std::uint64_t kSteps = 20;
  auto dt_of = [](std::uint64_t k) { return 0.01 + 0.0025 * static_cast<double>(k % 3); };
  auto wind_of = [](int s) { return wind_at(20.0 + 3.0 * s, 2.0 + 2.5 * s); };

  struct Slot {
    std::mutex mutex;  // client side: one call per session at a time, so indices stay correct
    std::string id;
    // Written under mutex; atomic because a thread holding one slot's mutex checks whether the
    // other slot of its pair is done (a data race on a plain integer, found by TSan).
    std::atomic<std::uint64_t> next{0};
    v1::StepResponse last;
  };
  std::array<Slot, kSessions> slots;
  {
    Api api(daemon);
    for (int s = 0; s < kSessions; ++s) {
      ASSERT_OK(api.create(create_request(wing_message("wing", kSmallWing)), &slots[s].id));
      ASSERT_OK(api.set_wind(slots[s].id, wind_of(s)));
    }
  }

  std::mutex errors_mutex;
  std::vector<std::string> errors;
  std::atomic<bool> stop{false};
  std::atomic<int> calls{0};
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      const std::array<int, 2> pair = {t % kSessions, (t + 1) % kSessions};
      auto stub = daemon.stub();
      for (int turn = 0; turn < 4 * static_cast<int>(kSteps) && !stop; ++turn) {
        if (std::chrono::steady_clock::now() > give_up) {
          const std::lock_guard<std::mutex> lock(errors_mutex);
          errors.push_back("thread " + std::to_string(t) + ": out of time");
          stop = true;
          return;
        }
        Slot& slot = slots[pair[turn % 2]];
        const std::lock_guard<std::mutex> lock(slot.mutex);
        if (slot.next >= kSteps) {
          if (slots[pair[0]].next >= kSteps && slots[pair[1]].next >= kSteps) return;
          continue;
        }
        v1::StepRequest request;
        request.set_session_id(slot.id);
        request.set_dt(dt_of(slot.next.load()));
        request.set_step_index(slot.next.load());
        v1::StepResponse response;
        const grpc::Status s = stub->Step(context().get(), request, &response);
        ++calls;
        if (!s.ok() || response.replayed() || response.step_index() != slot.next + 1) {
          const std::lock_guard<std::mutex> errors_lock(errors_mutex);
          errors.push_back("thread " + std::to_string(t) + " session " + std::to_string(pair[turn % 2]) +
                           " step " + std::to_string(slot.next.load()) + ": " + text(s) +
                           (response.replayed() ? " (replayed)" : ""));
          stop = true;
          return;
        }
        slot.last = std::move(response);
        ++slot.next;
      }
    });
  for (auto& th : threads) th.join();
  for (const auto& e : errors) ADD_FAILURE() << e;
  ASSERT_TRUE(errors.empty());
  EXPECT_EQ(calls.load(), kSessions * static_cast<int>(kSteps));

  Api api(daemon);
  for (int s = 0; s < kSessions; ++s) {
    SCOPED_TRACE("session " + std::to_string(s));
    ASSERT_EQ(slots[s].next.load(), kSteps);
    Engine engine(wing_body("wing", kSmallWing), wind_of(s));
    std::vector<vp::BodyLoads> want;
    for (std::uint64_t k = 0; k < kSteps; ++k) want = engine.step(dt_of(k));
    expect_bitwise(slots[s].last.loads(0), want[0], "last step");
    v1::GetLoadsResponse full;
    ASSERT_OK(api.loads(slots[s].id, true, true, &full));
    EXPECT_EQ(full.step_index(), kSteps);
    expect_state_bitwise(full, engine.state);
  }
}

// ---------------------------------------------------------------------------------------------
// 9. The kite of KITE.md with its steering mode.

TEST(Service, KiteSteeringMirrorsSideForce) {
  InProcessDaemon daemon;
  Api api(daemon);
  const Vector3 wind = wind_at(10.0, 8.0);
  std::array<double, 3> amplitudes = {0.5, -0.5, 0.0};
  std::array<v1::BodyLoads, 3> loads;
  for (int i = 0; i < 3; ++i) {
    std::string id;
    v1::SessionInfo info;
    ASSERT_OK(api.create(create_request(kite_message(true)), &id, &info));
    EXPECT_EQ(info.panels(), 18u * 18u + 18u);  // strips plus two tip caps of 9 panels
    ASSERT_EQ(info.bodies_size(), 1);
    EXPECT_EQ(info.bodies(0), "kite");
    v1::SetStateRequest r;
    r.set_session_id(id);
    set(r.mutable_wind(), wind);
    auto* b = r.add_bodies();
    b->set_body("kite");
    (*b->mutable_mode_amplitudes())["steering"] = amplitudes[i];
    ASSERT_OK(api.set_state(r));
    v1::StepResponse step;
    for (std::uint64_t k = 0; k < 4; ++k) ASSERT_OK(api.step(id, 0.02, k, &step));
    ASSERT_EQ(step.loads_size(), 1);
    loads[i] = step.loads(0);
    EXPECT_GT(loads[i].force().z(), 100.0) << "the kite lifts";
  }
  const double plus = loads[0].force().y(), minus = loads[1].force().y(), zero = loads[2].force().y();
  const double lift = loads[2].force().z();
  EXPECT_LT(plus * minus, 0.0) << "side force " << plus << " vs " << minus;
  EXPECT_GT(std::abs(plus), 0.05 * lift) << "steering at 0.5 m gives a real side force";
  EXPECT_NEAR(plus, -minus, 1e-6 * std::abs(plus)) << "mirror images";
  EXPECT_NEAR(loads[0].force().z(), loads[1].force().z(), 1e-6 * lift);
  EXPECT_NEAR(loads[0].force().x(), loads[1].force().x(), 1e-6 * lift);
  EXPECT_LT(std::abs(zero), 1e-6 * lift) << "no steering, no side force";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// 9. The one-call step (StepRequest.bodies, wind) and RestoreState(before_step).

namespace {

/// Kinematics and wind of step k of a flight that changes every step (pose, rates, shape).
v1::StepRequest flight_step(const std::string& id, std::uint64_t k, double dt,
                            const std::string& body) {
  v1::StepRequest r;
  r.set_session_id(id);
  r.set_dt(dt);
  r.set_step_index(k);
  set(r.mutable_wind(), wind_at(20.0 + 0.5 * static_cast<double>(k), 6.0));
  auto* b = r.add_bodies();
  b->set_body(body);
  set(b->mutable_position(), Vector3(0.1 * static_cast<double>(k), 0.0, 0.02));
  set(b->mutable_velocity(), Vector3(1.0, 0.2, 0.3 + 0.1 * static_cast<double>(k)));
  set(b->mutable_angular_velocity(), Vector3(0.02, 0.05 * static_cast<double>(k), 0.0));
  const Eigen::Quaterniond q(
      Eigen::AngleAxisd(2.0 * kDeg * static_cast<double>(k), Vector3::UnitX()));
  auto* a = b->mutable_attitude();
  a->set_w(q.w());
  a->set_x(q.x());
  a->set_y(q.y());
  a->set_z(q.z());
  (*b->mutable_mode_amplitudes())["steering"] = 0.1 * static_cast<double>(k);
  (*b->mutable_mode_rates())["steering"] = 0.1 / dt;
  return r;
}

/// The same bodies and wind as a SetStateRequest.
v1::SetStateRequest as_set_state(const v1::StepRequest& step) {
  v1::SetStateRequest r;
  r.set_session_id(step.session_id());
  *r.mutable_bodies() = step.bodies();
  if (step.has_wind()) *r.mutable_wind() = step.wind();
  return r;
}

v1::BodySpec steering_wing() {
  v1::BodySpec spec = wing_message("wing", kSmallWing);
  auto* m = spec.add_modes();
  m->set_name("steering");
  m->set_steering_scale(0.2);
  return spec;
}

}  // namespace

TEST(Service, StepWithBodiesEqualsSetStateThenStep) {
  InProcessDaemon daemon;
  Api api(daemon);
  std::string two_calls, one_call;
  ASSERT_OK(api.create(create_request(steering_wing()), &two_calls));
  ASSERT_OK(api.create(create_request(steering_wing()), &one_call));
  for (std::uint64_t k = 0; k < 4; ++k) {
    SCOPED_TRACE("step " + std::to_string(k));
    const double dt = k % 2 ? 0.01 : 0.015;
    v1::StepResponse a, b;
    ASSERT_OK(api.set_state(as_set_state(flight_step(two_calls, k, dt, "wing"))));
    ASSERT_OK(api.step(two_calls, dt, k, &a));
    ASSERT_OK(api.step(flight_step(one_call, k, dt, "wing"), &b));
    EXPECT_FALSE(b.replayed());
    a.clear_summary();
    b.clear_summary();
    EXPECT_EQ(differences(a, b), "");
    EXPECT_NE(a.loads(0).force().z(), 0.0);
  }
  v1::GetLoadsResponse la, lb;
  ASSERT_OK(api.loads(two_calls, true, true, &la));
  ASSERT_OK(api.loads(one_call, true, true, &lb));
  EXPECT_EQ(differences(la, lb), "") << "fields and wakes";
  // The retry of the last one-call step answers its stored result (its bodies are not applied).
  v1::StepResponse again;
  v1::StepRequest retry = flight_step(one_call, 3, 0.01, "wing");
  set(retry.mutable_bodies(0)->mutable_velocity(), Vector3(9.0, 9.0, 9.0));
  ASSERT_OK(api.step(retry, &again));
  EXPECT_TRUE(again.replayed());
  v1::GetLoadsResponse lc;
  ASSERT_OK(api.loads(one_call, true, true, &lc));
  EXPECT_EQ(differences(lb, lc), "");
}

TEST_F(ServiceErrors, FailingStepWithBodiesLeavesTheSessionUnchanged) {
  ASSERT_NO_FATAL_FAILURE(start());
  const std::uint64_t index = before_.info.step_index();
  struct Bad {
    const char* what;
    std::function<void(v1::StepRequest&)> spoil;
    grpc::StatusCode code;
    const char* in_message;
  };
  const std::vector<Bad> bad = {
      {"dt = 0", [](v1::StepRequest& r) { r.set_dt(0.0); }, grpc::StatusCode::INVALID_ARGUMENT,
       "dt"},
      {"dt over max_step", [](v1::StepRequest& r) { r.set_dt(1e3); },
       grpc::StatusCode::INVALID_ARGUMENT, "max_step"},
      {"unknown body", [](v1::StepRequest& r) { r.mutable_bodies(0)->set_body("nope"); },
       grpc::StatusCode::INVALID_ARGUMENT, "unknown body 'nope'"},
      {"NaN velocity",
       [](v1::StepRequest& r) { r.mutable_bodies(0)->mutable_velocity()->set_y(kNaN); },
       grpc::StatusCode::INVALID_ARGUMENT, "bodies[0].velocity"},
      {"NaN wind", [](v1::StepRequest& r) { r.mutable_wind()->set_x(kNaN); },
       grpc::StatusCode::INVALID_ARGUMENT, "wind"},
      {"unknown mode",
       [](v1::StepRequest& r) { (*r.mutable_bodies(0)->mutable_mode_amplitudes())["u"] = 1.0; },
       grpc::StatusCode::INVALID_ARGUMENT, "unknown mode 'u'"},
      {"wrong index", [&](v1::StepRequest& r) { r.set_step_index(index + 1); },
       grpc::StatusCode::ABORTED, "step_index"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.what);
    v1::StepRequest r = flight_step(subject_, index, 0.01, body_name_);
    b.spoil(r);
    v1::StepResponse response;
    expect_code(api_->step(r, &response), b.code, b.in_message);
  }
  // No failed step became the last step: the previous state is still the one before step 1.
  expect_code(api_->restore_before(subject_, index), grpc::StatusCode::FAILED_PRECONDITION,
              "before_step = " + std::to_string(index - 1));
  // The next (plain) step of subject and control agree: no kinematics, wind or shape was applied.
  expect_subject_unchanged();
}

TEST(Service, RestoreBeforeStepRestoresAndTheRetriedStepEqualsAFreshOne) {
  InProcessDaemon daemon;
  Api api(daemon);
  std::string id, fresh, untouched;
  for (std::string* s : {&id, &fresh, &untouched})
    ASSERT_OK(api.create(create_request(steering_wing()), s));
  v1::StepResponse r;
  EXPECT_EQ(api.restore_before(untouched, 0).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  for (std::uint64_t k = 0; k < 3; ++k) {
    ASSERT_OK(api.step(flight_step(id, k, 0.01, "wing"), &r));
    ASSERT_OK(api.step(flight_step(fresh, k, 0.01, "wing"), &r));
  }
  const Snapshot before = snapshot(api, id);

  // A rejected step (dt 0.02), rolled back, and retried with a smaller dt.
  ASSERT_OK(api.step(flight_step(id, 3, 0.02, "wing"), &r));
  EXPECT_EQ(r.step_index(), 4u);
  v1::SessionInfo info;
  EXPECT_EQ(api.restore_before(id, 3, nullptr, /*discard=*/true).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  ASSERT_OK(api.restore_before(id, 3, &info));
  EXPECT_EQ(info.step_index(), 3u);
  EXPECT_EQ(info.session_id(), id);
  expect_unchanged(before, snapshot(api, id));
  ASSERT_OK(api.restore_before(id, 3));  // a retried RestoreState: the same state
  expect_unchanged(before, snapshot(api, id));
  // The step before it still replays.
  v1::StepResponse replay;
  ASSERT_OK(api.step(id, 0.01, 2, &replay));
  EXPECT_TRUE(replay.replayed());

  v1::StepResponse retried, once;
  ASSERT_OK(api.step(flight_step(id, 3, 0.01, "wing"), &retried));
  ASSERT_OK(api.step(flight_step(fresh, 3, 0.01, "wing"), &once));
  EXPECT_FALSE(retried.replayed());
  retried.clear_summary();
  once.clear_summary();
  EXPECT_EQ(differences(retried, once), "");
  v1::GetLoadsResponse la, lb;
  ASSERT_OK(api.loads(id, true, true, &la));
  ASSERT_OK(api.loads(fresh, true, true, &lb));
  EXPECT_EQ(differences(la, lb), "") << "fields and wakes";

  // Only the last step's previous state is held.
  for (std::uint64_t wrong : {std::uint64_t{2}, std::uint64_t{4}}) {
    const grpc::Status s = api.restore_before(id, wrong);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << text(s);
    EXPECT_NE(s.error_message().find("before_step = 3"), std::string::npos) << s.error_message();
  }
  // Checkpoints still work next to it.
  std::string cp;
  ASSERT_OK(api.save(id, &cp));
  ASSERT_OK(api.restore(id, cp));
}
