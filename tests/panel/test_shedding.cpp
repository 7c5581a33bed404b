// Shedding of the wake at the trailing edge (issue 16, unsteady goals): the Kutta row keeps its
// length at every step, so an impulsive start has no step-to-step oscillation at any step size,
// and the early (Wagner-type) response converges as dt is refined.
//
// Before the fix the Kutta row stretched from row_length to 2 x row_length between cuts. The
// loads followed its length: in the case below the oscillation was 0.9 / 1.3 / 1.5 / 0.9% of CL
// at dt = 0.02 / 0.01 / 0.005 / 0.001 s, and CL at Ut/c = 1 went 0.2684 / 0.2676 / 0.2698 /
// 0.2711 / 0.2715 at U dt / c = 0.1 / 0.05 / 0.025 / 0.0125 / 0.00625 (not monotonic).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "fixtures.h"
#include "vortexd/panel/wake.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

constexpr double kSpeed = 10.0;  // m/s; the wing's chord is 1 m, so U t / c = 10 t
constexpr double kAlpha = 4.0 * kDeg;

Solver impulsive_solver(WakeMode mode = WakeMode::kPrescribed) {
  Options options;
  options.density = 1.0;
  options.solver.threads = 2;
  options.wake.mode = mode;
  options.wake.max_rows = 200;
  return Solver(model_of(validation_wing(16, 10)), options);
}

/// CL after each step of an impulsive start to time t_end with steps of dt.
std::vector<double> impulsive_cl(const Solver& solver, double dt, double t_end) {
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(kSpeed, kAlpha);
  const int n = static_cast<int>(std::lround(t_end / dt));
  std::vector<double> cl;
  cl.reserve(n);
  for (int k = 0; k < n; ++k) {
    solver.step(ws, s, dt);
    cl.push_back(compute_loads(solver.model(), s, 1.0)[0].CL());
  }
  return cl;
}

/// Largest departure of CL from the cubic through its four neighbours (the five-point
/// smoother, exact for cubics), over the steps whose U t / c lies in [from, to]: a smooth
/// response gives O(dt^4), a step-to-step oscillation its own amplitude.
double oscillation(const std::vector<double>& cl, double dt, double from, double to) {
  double worst = 0.0;
  for (std::size_t k = 2; k + 2 < cl.size(); ++k) {
    const double ut = kSpeed * dt * static_cast<double>(k + 1);
    if (ut < from || ut > to) continue;
    const double smooth = (-cl[k - 2] + 4.0 * cl[k - 1] + 4.0 * cl[k + 1] - cl[k + 2]) / 6.0;
    worst = std::max(worst, std::abs(cl[k] - smooth));
  }
  return worst;
}

}  // namespace

// The goal: no step-to-step oscillation above 0.05% of CL at any dt from 1e-5 to 1e-2 s. Each
// dt is measured once the Kutta row is a row_length long (U t / c >= 0.2); the three coarser
// steps over U t / c in [1, 2], the finer ones over the window they reach in about 3000 steps.
TEST(Shedding, ImpulsiveStartHasNoStepToStepOscillation) {
  const Solver solver = impulsive_solver();
  struct Case {
    double dt, from, to;
  };
  for (const Case c : {Case{1e-2, 1.0, 2.0}, Case{3e-3, 1.0, 2.0}, Case{1e-3, 1.0, 2.0},
                       Case{1e-4, 0.2, 0.3}, Case{1e-5, 0.2, 0.3}}) {
    const std::vector<double> cl = impulsive_cl(solver, c.dt, (c.to + 0.01) / kSpeed);
    const double osc = oscillation(cl, c.dt, c.from, c.to);
    std::printf("dt %.0e s (U dt / c %.0e): CL %.5f, oscillation %.2e = %.4f%% of CL\n", c.dt,
                kSpeed * c.dt, cl.back(), osc, 100.0 * osc / cl.back());
    EXPECT_LT(osc, 5e-4 * cl.back()) << "dt = " << c.dt;
  }
}

// The free wake likewise (before: 1.3 / 1.1 / 0.9% at dt = 0.01 / 0.003 / 0.001 s).
TEST(Shedding, FreeWakeImpulsiveStartHasNoStepToStepOscillation) {
  const Solver solver = impulsive_solver(WakeMode::kFree);
  for (const double dt : {1e-2, 1e-3}) {
    const std::vector<double> cl = impulsive_cl(solver, dt, 2.01 / kSpeed);
    const double osc = oscillation(cl, dt, 1.0, 2.0);
    std::printf("free wake, dt %.0e s: CL %.5f, oscillation %.2e = %.4f%% of CL\n", dt, cl.back(),
                osc, 100.0 * osc / cl.back());
    EXPECT_LT(osc, 5e-4 * cl.back()) << "dt = " << dt;
  }
}

// The early response converges as dt is refined: CL at U t / c = 1 moves monotonically, by
// about half as much at each halving (first order in dt).
TEST(Shedding, EarlyResponseConvergesAsDtIsRefined) {
  const Solver solver = impulsive_solver();
  std::vector<double> at_one;
  for (double udt : {0.1, 0.05, 0.025, 0.0125, 0.00625}) {
    const double dt = udt / kSpeed;
    at_one.push_back(impulsive_cl(solver, dt, 1.0 / kSpeed).back());
    std::printf("U dt / c %.5f: CL(U t / c = 1) %.5f\n", udt, at_one.back());
  }
  for (std::size_t k = 2; k < at_one.size(); ++k) {
    const double before = at_one[k - 1] - at_one[k - 2], now = at_one[k] - at_one[k - 1];
    EXPECT_GT(now * before, 0.0) << "not monotonic at refinement " << k;
    EXPECT_LT(std::abs(now), 0.7 * std::abs(before)) << "not converging at refinement " << k;
  }
}

// The mechanism: after every step the Kutta row is row_length long, the young rows are one
// step's travel each, and no row behind them is shorter than needed (two neighbours shorter
// than row_length together are joined). The joins keep the sheet's dipole moment.
TEST(Shedding, KuttaRowKeepsItsLengthAndJoinsKeepTheDipoleMoment) {
  const Solver solver = impulsive_solver();
  const double row = solver.row_length(0);
  const WakeTopology& topo = solver.model().wakes()[0];
  for (double udt : {0.3 * row, 0.7 * row, 1.6 * row}) {
    Workspace ws = solver.make_workspace();
    State s = solver.initial_state();
    s.wind = wind_at(kSpeed, kAlpha);
    const double dt = udt / kSpeed;
    for (int k = 0; k < 40; ++k) {
      solver.step(ws, s, dt);
      const WakeState& w = s.wakes[0];
      if (kSpeed * s.time < row) continue;
      EXPECT_NEAR(kutta_row_length(w), row, 1e-9 * row) << "U dt = " << udt << ", step " << k;
      // Sheet moment before and after one more shedding by hand: the same.
      WakeState grown = w;
      for (int r = 1; r <= grown.rows(); ++r)
        for (int j = 0; j < grown.slots; ++j) grown.node(r, j) += dt * s.wind;
      auto moment = [&](const WakeState& x) {
        Vector3 m = Vector3::Zero();
        for (int r = 0; r < x.rows(); ++r)
          for (std::size_t g = 0; g < topo.segment_slots.size(); ++g) {
            const PanelData p = make_panel(wake_panel_corners(x, topo, r, static_cast<int>(g)), 4);
            m += x.strength[r * topo.segment_slots.size() + g] * p.area * p.normal;
          }
        return m;
      };
      const Vector3 m0 = moment(grown);
      WakeChange change;
      shed_kutta_row(grown, topo, row, &change);
      EXPECT_LT((moment(grown) - m0).norm(), 1e-9 * m0.norm()) << "U dt = " << udt;
      EXPECT_NEAR(kutta_row_length(grown), row, 1e-9 * row);
    }
    // Behind the row that takes the young rows in, no two neighbours could still be joined.
    const WakeState& w = s.wakes[0];
    for (int r = 1; r + 1 < w.rows(); ++r) {
      double a = 0.0, b = 0.0;
      for (int j = 0; j < w.slots; ++j) {
        a += (w.node(r + 1, j) - w.node(r, j)).norm() / w.slots;
        b += (w.node(r + 2, j) - w.node(r + 1, j)).norm() / w.slots;
      }
      if (r > kYoungWakeRows + 1)
        EXPECT_GT(a + b, row * (1 - 1e-9)) << "rows " << r << ", " << r + 1 << " could be joined";
    }
  }
}
