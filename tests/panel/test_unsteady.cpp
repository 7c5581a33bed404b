// Unsteady stepping (issue acceptance 4): impulsive start converges to the steady fixed-wake
// solution independently of the step size; mixed step sizes 1e-6 .. 1e-2 s give the loads of a
// uniform sequence; wake rows never degenerate; a restored State reproduces a step bit for bit.
#include <gtest/gtest.h>

#include <cstdio>

#include "fixtures.h"
#include "vortexd/panel/wake.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

double steady_cl(const Solver& solver, Workspace& ws, const Vector3& wind) {
  State s = solver.initial_state();
  s.wind = wind;
  solver.solve_steady(ws, s);
  return compute_loads(solver.model(), s, solver.options().density)[0].CL();
}

// Impulsive start in a 30 m/s wind at 10 deg, stepped to t_end; returns CL at t_end.
double impulsive_cl(const Solver& solver, Workspace& ws, double dt, double t_end) {
  State s = solver.initial_state();
  s.wind = wind_at(30.0, 10.0 * kDeg);
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int k = 0; k < n; ++k) solver.step(ws, s, dt);
  return compute_loads(solver.model(), s, solver.options().density)[0].CL();
}

bool all_finite(const State& s) {
  if (!s.doublet.allFinite() || !s.pressure.allFinite() || !s.dphi_dt.allFinite()) return false;
  for (const auto& w : s.wakes) {
    for (const auto& x : w.nodes)
      if (!x.allFinite()) return false;
    for (double m : w.strength)
      if (!std::isfinite(m)) return false;
  }
  return true;
}

}  // namespace

TEST(Unsteady, ImpulsiveStartConvergesToSteadyFixedWakePrescribed) {
  Options options;
  options.density = 1.2;
  options.wake.mode = WakeMode::kPrescribed;
  Solver solver(model_of(validation_wing()), options);
  Workspace ws = solver.make_workspace();
  const double cl_steady = steady_cl(solver, ws, wind_at(30.0, 10.0 * kDeg));
  // 30 chords travelled.
  const double cl_coarse = impulsive_cl(solver, ws, 0.01, 1.0);
  const double cl_fine = impulsive_cl(solver, ws, 0.004, 1.0);
  std::printf("steady %.5f  dt=0.01: %.5f  dt=0.004: %.5f\n", cl_steady, cl_coarse, cl_fine);
  EXPECT_NEAR(cl_coarse, cl_steady, 0.01 * cl_steady);
  EXPECT_NEAR(cl_fine, cl_steady, 0.01 * cl_steady);
  EXPECT_NEAR(cl_fine, cl_coarse, 0.002 * cl_steady);  // the limit does not depend on dt
}

TEST(Unsteady, ImpulsiveStartConvergesToSteadyFixedWakeFreeWake) {
  Options options;
  options.density = 1.2;
  options.wake.mode = WakeMode::kFree;
  Solver solver(model_of(validation_wing(16, 20)), options);
  Workspace ws = solver.make_workspace();
  const double cl_steady = steady_cl(solver, ws, wind_at(30.0, 10.0 * kDeg));
  const double cl_coarse = impulsive_cl(solver, ws, 0.01, 1.0);
  const double cl_fine = impulsive_cl(solver, ws, 0.005, 1.0);
  std::printf("free wake: steady %.5f  dt=0.01: %.5f  dt=0.005: %.5f\n", cl_steady, cl_coarse,
              cl_fine);
  // Vortexje's free wake settles near 0.67 against 0.75 (-11%) and drifts with dt.
  EXPECT_NEAR(cl_coarse, cl_steady, 0.01 * cl_steady);
  EXPECT_NEAR(cl_fine, cl_steady, 0.01 * cl_steady);
  EXPECT_NEAR(cl_fine, cl_coarse, 0.003 * cl_steady);
}

namespace {

// A wing in a wind whose direction oscillates: alpha = 8 deg + 4 deg sin(2 pi f t), f = 1 Hz
// (reduced frequency omega c / 2V = 0.1, a kite's turn rate), so that dphi/dt matters. dphi/dt
// is a first-order backward difference: at f = 2 Hz the two sequences differ by 1.1%.
Vector3 gust(double t) {
  return wind_at(30.0, (8.0 + 4.0 * std::sin(2.0 * std::numbers::pi * 1.0 * t)) * kDeg);
}

// Steps from t to t_next, setting the wind of the end of each step before it.
void advance(const Solver& solver, Workspace& ws, State& s, double dt) {
  s.wind = gust(s.time + dt);
  solver.step(ws, s, dt);
}

void mixed_against_uniform(WakeMode mode) {
  Options options;
  options.density = 1.2;
  options.wake.mode = mode;
  options.wake.max_rows = 30;  // the far wake merges during the run
  Solver solver(model_of(validation_wing(16, 10)), options);
  Workspace ws = solver.make_workspace();
  State uniform = solver.initial_state(), mixed = solver.initial_state();
  const double h = 0.01;
  const double tiny[] = {1e-6, 3e-6, 1e-5, 1e-4, 1e-3};
  double worst = 0.0, cl_scale = 0.0;
  int merges_with_tiny_steps = 0;
  for (int k = 0; k < 60; ++k) {
    const double t_next = (k + 1) * h;
    advance(solver, ws, uniform, h);
    // The mixed run: a burst of tiny steps (different each interval), then the remainder.
    const int rows_before = mixed.wakes.empty() ? 0 : mixed.wakes[0].rows();
    for (int j = 0; j <= k % 5; ++j) {
      advance(solver, ws, mixed, tiny[(j + k) % 5]);
      ASSERT_TRUE(all_finite(mixed)) << "after a step of " << tiny[(j + k) % 5] << " s";
    }
    if (k > 0 && mixed.wakes[0].rows() == options.wake.max_rows &&
        rows_before == options.wake.max_rows)
      ++merges_with_tiny_steps;
    advance(solver, ws, mixed, t_next - mixed.time);
    ASSERT_TRUE(all_finite(mixed));
    ASSERT_NEAR(mixed.time, uniform.time, 1e-12);
    if (k < 10) continue;  // the impulsive-start transient depends on the first steps
    const double a = compute_loads(solver.model(), uniform, 1.2)[0].CL();
    const double b = compute_loads(solver.model(), mixed, 1.2)[0].CL();
    cl_scale = std::max(cl_scale, std::abs(a));
    worst = std::max(worst, std::abs(a - b));
  }
  std::printf("mode %d: max |CL_mixed - CL_uniform| = %.2e (CL up to %.3f)\n",
              static_cast<int>(mode), worst, cl_scale);
  EXPECT_LT(worst, 0.01 * cl_scale);
  EXPECT_GT(merges_with_tiny_steps, 0);  // the remeshing happened in the mixed run
  // Wake rows: every frozen row at least row_length long except the oldest (merged) ones.
  const WakeState& w = mixed.wakes[0];
  const double row = 0.1 * solver.model().wakes()[0].mean_chord;
  EXPECT_GE(kutta_row_length(w), 0.999 * row);
}

}  // namespace

TEST(Unsteady, MixedStepSizesMatchUniformPrescribedWake) { mixed_against_uniform(WakeMode::kPrescribed); }
TEST(Unsteady, MixedStepSizesMatchUniformFreeWake) { mixed_against_uniform(WakeMode::kFree); }

TEST(Unsteady, TinyStepsDoNotDegenerateTheWake) {
  Options options;
  Solver solver(model_of(validation_wing(16, 10)), options);
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(30.0, 5.0 * kDeg);
  for (int k = 0; k < 20; ++k) solver.step(ws, s, 0.01);
  const int rows = s.wakes[0].rows();
  for (int k = 0; k < 300; ++k) solver.step(ws, s, 1e-6);
  // 9 mm travelled in 300 steps: each step sheds a 30 um row, and the joins behind the young
  // rows keep the count within kYoungWakeRows + 1 of where it was.
  EXPECT_LE(s.wakes[0].rows(), rows + kYoungWakeRows + 1);
  EXPECT_TRUE(all_finite(s));
  const double cl = compute_loads(solver.model(), s, options.density)[0].CL();
  solver.step(ws, s, 0.01);
  const double cl_next = compute_loads(solver.model(), s, options.density)[0].CL();
  EXPECT_NEAR(cl, cl_next, 0.02 * std::abs(cl));
}

TEST(Unsteady, RestoredStateReproducesStepsBitForBit) {
  Options options;
  Solver solver(model_of(validation_wing(16, 10)), options);
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(30.0, 6.0 * kDeg);
  for (int k = 0; k < 15; ++k) solver.step(ws, s, 0.007);
  const State saved = s;
  solver.step(ws, s, 0.003);
  solver.step(ws, s, 0.01);
  const auto first = compute_loads(solver.model(), s, options.density)[0];
  const Eigen::VectorXd mu = s.doublet;
  s = saved;
  solver.step(ws, s, 0.003);
  solver.step(ws, s, 0.01);
  const auto second = compute_loads(solver.model(), s, options.density)[0];
  EXPECT_EQ(first.force, second.force);
  EXPECT_EQ(first.moment, second.moment);
  EXPECT_EQ(mu, s.doublet);
  // A fresh solver (cold caches) given the saved state gives the same bits too.
  Solver other(model_of(validation_wing(16, 10)), options);
  Workspace other_ws = other.make_workspace();
  State t = saved;
  other.step(other_ws, t, 0.003);
  other.step(other_ws, t, 0.01);
  EXPECT_EQ(compute_loads(other.model(), t, options.density)[0].force, first.force);
}

TEST(Unsteady, BadStepIsRejectedAndLeavesTheStateAlone) {
  Solver solver(model_of(validation_wing(8, 4)), Options{});
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(10.0, 2.0 * kDeg);
  solver.step(ws, s, 0.01);
  const State before = s;
  // After each refused step, everything the step would change is as it was.
  auto expect_unchanged = [&](const char* what) {
    EXPECT_EQ(s.doublet, before.doublet) << what;
    EXPECT_EQ(s.pressure, before.pressure) << what;
    EXPECT_EQ(s.time, before.time) << what;
    EXPECT_EQ(s.step_index, before.step_index) << what;
    EXPECT_EQ(s.wakes[0].nodes, before.wakes[0].nodes) << what;
    EXPECT_EQ(s.wakes[0].strength, before.wakes[0].strength) << what;
  };
  for (double dt : {0.0, -1e-3, std::numeric_limits<double>::quiet_NaN(),
                    std::numeric_limits<double>::infinity()}) {
    EXPECT_THROW(solver.step(ws, s, dt), std::invalid_argument);
    expect_unchanged("bad dt");
  }
  s.bodies[0].pose.attitude.coeffs().setZero();
  EXPECT_THROW(solver.step(ws, s, 0.01), std::invalid_argument);
  expect_unchanged("zero attitude");
  s = before;
  s.wind.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(solver.step(ws, s, 0.01), std::invalid_argument);
  expect_unchanged("non-finite wind");
}

// A huge dt (tests/fuzz found 1e189) must not overflow the engine's wake row count: step()
// refuses it with std::invalid_argument naming dt, and the State is unchanged.
TEST(Unsteady, HugeStepIsRefusedBeforeTheWakeRowCountOverflows) {
  Solver solver(model_of(validation_wing(8, 4)), Options{});
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(10.0, 2.0 * kDeg);
  solver.step(ws, s, 0.01);
  const State before = s;
  // Row length 0.1 m (0.1 chord): 1e189 s, 1e6 s and 2e3 s of 10 m/s wind are all far more
  // than kMaxKuttaCutRows rows.
  for (double dt : {1e189, 1e6, 2e3}) {
    try {
      solver.step(ws, s, dt);
      ADD_FAILURE() << "dt = " << dt << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("dt = "), std::string::npos) << e.what();
    }
    EXPECT_EQ(s.step_index, before.step_index);
    EXPECT_EQ(s.time, before.time);
    EXPECT_EQ(s.doublet, before.doublet);
    EXPECT_EQ(s.wakes[0].nodes, before.wakes[0].nodes);
  }
  // The guard itself: a Kutta row of 1e12 row lengths is refused by shed_kutta_row, unchanged.
  WakeState w = s.wakes[0];
  for (int k = 0; k < w.slots; ++k) w.node(1, k) = w.node(0, k) + Vector3(1e11, 0, 0);
  const WakeState w0 = w;
  EXPECT_THROW(shed_kutta_row(w, solver.model().wakes()[0], 0.1), std::invalid_argument);
  EXPECT_EQ(w.nodes, w0.nodes);
  EXPECT_EQ(w.strength, w0.strength);
  // A large but legitimate step (about 100 rows) is still taken.
  EXPECT_NO_THROW(solver.step(ws, s, 1.0));
  EXPECT_EQ(s.step_index, before.step_index + 1);
}
