// workspace.h and the engine boundary of solver.h: results never depend on a workspace's
// history; one Solver serves several threads; a workspace of another model, a malformed wake or
// malformed results are refused naming the field; max_step and row_length.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <thread>

#include "fixtures.h"
#include "vortexd/panel/format.h"
#include "vortexd/panel/sphere.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void expect_same_bits(const State& a, const State& b, const std::string& where) {
  EXPECT_EQ(a.time, b.time) << where;
  EXPECT_EQ(a.doublet, b.doublet) << where;
  EXPECT_EQ(a.source, b.source) << where;
  EXPECT_EQ(a.pressure, b.pressure) << where;
  EXPECT_EQ(a.dphi_dt, b.dphi_dt) << where;
  EXPECT_EQ(a.previous_doublet, b.previous_doublet) << where;
  EXPECT_EQ(a.previous_dt, b.previous_dt) << where;
  EXPECT_EQ(a.surface_velocity, b.surface_velocity) << where;
  ASSERT_EQ(a.wakes.size(), b.wakes.size()) << where;
  for (std::size_t w = 0; w < a.wakes.size(); ++w) {
    EXPECT_EQ(a.wakes[w].nodes, b.wakes[w].nodes) << where;
    EXPECT_EQ(a.wakes[w].strength, b.wakes[w].strength) << where;
  }
}

Options one_thread() {
  Options o;
  o.solver.threads = 1;  // no OpenMP team inside a step (threads are the test's own)
  return o;
}

// A bent shape of the wing (its rest nodes with z += a y^2).
std::vector<std::vector<Vector3>> bent(const Model& model, double a) {
  std::vector<Vector3> nodes = model.bodies()[0].surfaces[0].nodes();
  for (auto& x : nodes) x.z() += a * x.y() * x.y();
  return {nodes};
}

// One run: `steps` steps of dt from `start`, the wing bent by `bend` from the second on.
State run(const Solver& solver, Workspace& ws, State s, double dt, double bend, int steps) {
  for (int k = 0; k < steps; ++k) {
    if (k > 0 && bend != 0.0) s.bodies[0].surface_nodes = bent(solver.model(), bend * k);
    solver.step(ws, s, dt);
  }
  return s;
}

template <class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no std::invalid_argument)";
}

}  // namespace

TEST(Workspace, AFreshWorkspaceGivesBitIdenticalResults) {
  const auto model = model_of(validation_wing(16, 8));
  const Solver solver(model, one_thread());
  Options marcov = one_thread();
  marcov.solver.surface_velocity = SurfaceVelocity::kMarcov;
  marcov.solver.far_field_ratio = 0.0;
  const Solver other(model, marcov);  // same model, caches of other options
  Workspace used = solver.make_workspace();
  // A history: steady solves at other angles, a bent shape, another solver's caches.
  State h = solver.initial_state();
  h.wind = wind_at(20.0, 3.0 * kDeg);
  solver.solve_steady(used, h);
  h.bodies[0].surface_nodes = bent(*model, 0.05);
  solver.step(used, h, 0.02);
  other.step(used, h, 0.02);
  State start = solver.initial_state();
  start.wind = wind_at(15.0, 7.0 * kDeg);
  start = run(solver, used, start, 0.01, 0.0, 3);

  Workspace fresh(solver);
  EXPECT_EQ(fresh.model(), &solver.model());
  const State a = run(solver, used, start, 0.01, 0.02, 3);
  const State b = run(solver, fresh, start, 0.01, 0.02, 3);
  expect_same_bits(a, b, "solver");
  // And the other solver, whose caches `used` drops and rebuilds, against a fresh workspace.
  Workspace fresh_other = other.make_workspace();
  const State c = run(other, used, start, 0.01, 0.0, 2);
  const State d = run(other, fresh_other, start, 0.01, 0.0, 2);
  expect_same_bits(c, d, "other");
  const std::vector<Vector3> points = {Vector3(2.0, 0.5, 0.3), Vector3(-1.0, 4.0, -0.2)};
  EXPECT_EQ(solver.flow_velocity(used, a, points), solver.flow_velocity(fresh, b, points));
}

TEST(Workspace, TwoThreadsSharingOneSolverMatchASerialRun) {
  const auto model = model_of(validation_wing(16, 8));
  const Solver solver(model, one_thread());  // shared, const: no mutable state of its own
  State start = solver.initial_state();
  start.wind = wind_at(15.0, 6.0 * kDeg);
  {
    Workspace ws = solver.make_workspace();
    start = run(solver, ws, start, 0.01, 0.0, 3);
  }
  // Two different runs (one deforms the wing), serially first.
  const struct {
    double dt, bend;
  } runs[2] = {{0.01, 0.0}, {0.007, 0.03}};
  State serial[2];
  for (int r = 0; r < 2; ++r) {
    Workspace ws = solver.make_workspace();
    serial[r] = run(solver, ws, start, runs[r].dt, runs[r].bend, 4);
  }
  // Then at once, each thread with its own workspace, each run twice over.
  State parallel[2][2];
  std::vector<std::thread> threads;
  for (int r = 0; r < 2; ++r)
    threads.emplace_back([&, r] {
      Workspace ws = solver.make_workspace();
      for (int k = 0; k < 2; ++k)
        parallel[r][k] = run(solver, ws, start, runs[r].dt, runs[r].bend, 4);
    });
  for (auto& t : threads) t.join();
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k)
      expect_same_bits(parallel[r][k], serial[r],
                       "run " + std::to_string(r) + " #" + std::to_string(k));
  EXPECT_NE(serial[0].doublet, serial[1].doublet);  // the runs did differ
}

TEST(Workspace, AWorkspaceOfAnotherModelIsRefused) {
  const Solver a(model_of(validation_wing(8, 4)), Options{});
  const Solver b(model_of(validation_wing(8, 4)), Options{});  // equal, but another Model
  const Solver c(a.shared_model(), [] {
    Options o;
    o.solver.far_field_ratio = 0.0;
    return o;
  }());  // the same Model: may share
  Workspace ws = a.make_workspace();
  State s = a.initial_state();
  s.wind = wind_at(10.0, 0.05);
  const State before = s;
  EXPECT_NE(message_of([&] { b.step(ws, s, 0.01); }).find("workspace: built for another model"),
            std::string::npos);
  EXPECT_THROW(b.solve_steady(ws, s), std::invalid_argument);
  EXPECT_THROW(b.flow_velocity(ws, s, {Vector3::Zero()}), std::invalid_argument);
  expect_same_bits(s, before, "refused");
  EXPECT_NO_THROW(c.step(ws, s, 0.01));
  Workspace moved = std::move(ws);
  EXPECT_EQ(ws.model(), nullptr);  // NOLINT(bugprone-use-after-move): the documented empty state
  EXPECT_NE(message_of([&] { a.step(ws, s, 0.01); }).find("workspace: empty"), std::string::npos);
  EXPECT_NO_THROW(a.step(moved, s, 0.01));
  EXPECT_THROW(Workspace{std::shared_ptr<const Model>()}, std::invalid_argument);
}

// Every malformed wake layout is refused by each entry point, naming the field, before anything
// reads it (it used to be read out of bounds); the state is unchanged.
TEST(Workspace, MalformedWakesAreRefusedNamingTheField) {
  Options options;
  options.wake.max_rows = 6;
  options.wake.mode = WakeMode::kPrescribed;
  const Solver solver(model_of(validation_wing(8, 4)), options);
  Workspace ws = solver.make_workspace();
  State good = solver.initial_state();
  good.wind = wind_at(10.0, 4.0 * kDeg);
  for (int k = 0; k < 8; ++k) solver.step(ws, good, 0.02);
  ASSERT_EQ(good.wakes[0].rows(), 6);
  const std::size_t nseg = solver.model().wakes()[0].segment_slots.size();
  const struct {
    const char* field;
    std::function<void(State&)> spoil;
  } cases[] = {
      {"state.wakes: expected 1 wakes, got 2", [](State& s) { s.wakes.emplace_back(); }},
      {".slots = 0", [](State& s) { s.wakes[0].slots = 0; }},
      {".slots = -3", [](State& s) { s.wakes[0].slots = -3; }},
      {".slots = ", [](State& s) { s.wakes[0].slots += 1; }},
      {".nodes: ", [](State& s) { s.wakes[0].nodes.pop_back(); }},
      {".nodes: ", [](State& s) { s.wakes[0].nodes.resize(2); }},
      {".strength: expected rows * segments", [](State& s) { s.wakes[0].strength.pop_back(); }},
      {".strength: expected rows * segments", [](State& s) { s.wakes[0].strength.push_back(1); }},
      {".nodes[7] is not finite", [](State& s) { s.wakes[0].nodes[7].y() = kNaN; }},
      {".strength[3] is not finite",
       [](State& s) { s.wakes[0].strength[3] = std::numeric_limits<double>::infinity(); }},
      {"7 rows, more than wake.max_rows = 6",
       [&](State& s) {
         WakeState& w = s.wakes[0];
         for (int k = 0; k < w.slots; ++k) w.nodes.push_back(w.nodes.back() + Vector3(0.1, 0, 0));
         w.strength.insert(w.strength.end(), nseg, 0.5);
       }},
  };
  for (const auto& c : cases) {
    State s = good;
    c.spoil(s);
    const State spoilt = s;
    const std::vector<std::pair<const char*, std::function<void()>>> calls = {
        {"step", [&] { solver.step(ws, s, 0.01); }},
        {"solve_steady", [&] { solver.solve_steady(ws, s); }},
        {"flow_velocity", [&] { solver.flow_velocity(ws, s, {Vector3(3, 0, 0)}); }},
        {"max_step", [&] { (void)solver.max_step(s); }},
        {"check", [&] { solver.check(s); }},
    };
    for (const auto& [name, call] : calls) {
      const std::string m = message_of(call);
      EXPECT_NE(m.find(c.field), std::string::npos) << name << ": " << m;
      if (std::string(c.field).rfind(".", 0) == 0) {
        EXPECT_NE(m.find("state.wakes[0] (body 'validation_wing')"), std::string::npos) << m;
      }
      EXPECT_EQ(s.wakes.size(), spoilt.wakes.size()) << name;
      EXPECT_EQ(s.wakes[0].nodes.size(), spoilt.wakes[0].nodes.size()) << name;
      EXPECT_EQ(s.time, spoilt.time) << name;
    }
  }
  // An unstarted wake (no slots, nodes or strengths) is valid: the next step starts it.
  State fresh = good;
  fresh.wakes[0] = WakeState{};
  EXPECT_NO_THROW(solver.step(ws, fresh, 0.01));
  EXPECT_EQ(fresh.wakes[0].rows(), 1);
}

TEST(Workspace, MalformedResultsAreRefusedNamingTheField) {
  const Solver solver(model_of(validation_wing(8, 4)), Options{});
  Workspace ws = solver.make_workspace();
  State good = solver.initial_state();
  good.wind = wind_at(10.0, 4.0 * kDeg);
  solver.step(ws, good, 0.02);
  const struct {
    const char* field;
    std::function<void(State&)> spoil;
  } cases[] = {
      {"state.doublet: 3 values", [](State& s) { s.doublet.resize(3); }},
      {"state.solved is set but state.source is empty", [](State& s) { s.source.resize(0); }},
      {"state.pressure: 5 values", [](State& s) { s.pressure.resize(5); }},
      {"state.dphi_dt: 1 values", [](State& s) { s.dphi_dt.resize(1); }},
      {"state.previous_doublet: 4 values", [](State& s) { s.previous_doublet.resize(4); }},
      {"state.previous_dt = -1", [](State& s) { s.previous_dt = -1.0; }},
      {"state.previous_doublet[0] is not finite",
       [](State& s) {
         s.previous_doublet = s.doublet;
         s.previous_doublet[0] = kNaN;
       }},
      {"state.surface_velocity: 2 values", [](State& s) { s.surface_velocity.resize(2); }},
      {"state.source[2] is not finite", [](State& s) { s.source[2] = kNaN; }},
      {"state.doublet[0] is not finite", [](State& s) { s.doublet[0] = -kNaN; }},
  };
  for (const auto& c : cases) {
    State s = good;
    c.spoil(s);
    const std::string m = message_of([&] { solver.step(ws, s, 0.01); });
    EXPECT_NE(m.find(c.field), std::string::npos) << m;
    EXPECT_EQ(s.time, good.time);
  }
  // Unsolved, the results are not read: empty arrays are fine, wrong sizes still are not.
  State unsolved = solver.initial_state();
  unsolved.wind = good.wind;
  EXPECT_NO_THROW(solver.check(unsolved));
  unsolved.doublet.resize(4);
  EXPECT_THROW(solver.check(unsolved), std::invalid_argument);
}

TEST(Workspace, MaxStepIsTheKinematicBoundAndStepKeepsToIt) {
  Options options;
  options.wake.mode = WakeMode::kPrescribed;
  const Solver solver(model_of(validation_wing(8, 4)), options);
  const double row = 0.1 * solver.model().wakes()[0].mean_chord;
  EXPECT_EQ(solver.row_length(0), row);
  EXPECT_THROW((void)solver.row_length(1), std::invalid_argument);
  EXPECT_THROW((void)solver.row_length(-1), std::invalid_argument);
  Options fixed = options;
  fixed.wake.row_length = 0.25;
  EXPECT_EQ(Solver(solver.shared_model(), fixed).row_length(0), 0.25);

  State s = solver.initial_state();
  EXPECT_EQ(solver.max_step(s), std::numeric_limits<double>::infinity());  // nothing moves
  s.wind = wind_at(10.0, 4.0 * kDeg);
  EXPECT_DOUBLE_EQ(solver.max_step(s), kMaxStepTravelRows * row / (2.0 * s.wind.norm()));
  s.bodies[0].angular_velocity = Vector3(0.0, 0.0, 2.0);
  double radius = 0.0;
  for (const auto& x : solver.model().bodies()[0].surfaces[0].nodes())
    radius = std::max(radius, x.norm());
  EXPECT_DOUBLE_EQ(solver.max_step(s),
                   kMaxStepTravelRows * row / (2.0 * (s.wind.norm() + 2.0 * radius)));
  s.bodies[0].angular_velocity.setZero();
  // A body without a wake has no bound.
  const Solver ball(model_of(Body{"ball", {make_sphere(1.0, 4)}, {}}), Options{});
  State b = ball.initial_state();
  b.wind = Vector3(30.0, 0.0, 0.0);
  EXPECT_EQ(ball.max_step(b), std::numeric_limits<double>::infinity());

  Workspace ws = solver.make_workspace();
  solver.step(ws, s, 0.02);
  const double max = solver.max_step(s);
  const State before = s;
  const std::string m = message_of([&] { solver.step(ws, s, 1.5 * max); });
  EXPECT_EQ(m.rfind("dt = " + format_number(1.5 * max) + ": ", 0), 0u) << m;
  EXPECT_NE(m.find("max_step = " + format_number(max) + " s"), std::string::npos) << m;
  expect_same_bits(s, before, "refused");
  EXPECT_NO_THROW(solver.step(ws, s, max));  // the bound itself is accepted
  EXPECT_EQ(s.step_index, before.step_index + 1);
}
