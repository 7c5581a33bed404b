// The mode table (SolverOptions::mode_table_step, server/panel/src/mode_table.h) on the kite of
// KITE.md (342 panels, steering scale 1 m): the steered kite's self-influence blocks interpolated
// in the steering amplitude u instead of rebuilt at every shape.
//
// Measured, not assumed: the loads with the table against exact rebuilds over the whole steering
// range, the fourth-order convergence of that error in the table step, bit-identical results
// from a fresh workspace and one with any history, exact rebuilds of shapes outside the family,
// and the flight's unsteady loads over a steering sweep.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "vortexd/kite/geometry.h"
#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/wing.h"
#include "vortexd/panel/workspace.h"

namespace vk = vortexd::kite;
namespace vp = vortexd::panel;

namespace {

const vk::KiteMesh& kite() {
  static const vk::KiteMesh k = vk::build_kite(vk::KiteGeometry{});
  return k;
}

std::shared_ptr<const vp::Model> kite_model(bool with_mode = true) {
  vp::Body body{"kite", {kite().surface}, kite().reference, {}};
  if (with_mode) body.modes.push_back({"steering", {kite().steering}});
  return std::make_shared<const vp::Model>(std::vector<vp::Body>{std::move(body)});
}

std::vector<vp::Vector3> deformed(double u) {
  std::vector<vp::Vector3> nodes = kite().surface.nodes();
  for (std::size_t i = 0; i < nodes.size(); ++i) nodes[i] += u * kite().steering[i];
  return nodes;
}

// far_field_ratio 0: exact kernels everywhere. The default far field (5 diameters) switches a
// pair to its multipole expansion where the shape moves it past the radius: a jump of ~1e-4 of
// that entry, which the exact blocks have and the interpolant smooths over.
vp::Options options(double step, double far_field_ratio = 5.0) {
  vp::Options o;
  o.solver.threads = 1;
  o.solver.mode_table_step = step;
  o.solver.far_field_ratio = far_field_ratio;
  o.wake.mode = vp::WakeMode::kPrescribed;
  o.wake.row_length = 0.5;
  o.wake.max_rows = 40;
  return o;
}

// The kite at 20 m/s apparent wind and 8 deg angle of attack (its body frame: x chord, y up,
// z span).
vp::State flying(const vp::Solver& solver, double u) {
  vp::State s = solver.initial_state();
  const double a = 8.0 * M_PI / 180.0;
  s.wind = vp::Vector3(20.0, 0.0, 0.0);
  Eigen::Matrix3d R;
  R.col(0) = vp::Vector3(std::cos(a), 0, -std::sin(a));
  R.col(1) = vp::Vector3(std::sin(a), 0, std::cos(a));
  R.col(2) = R.col(0).cross(R.col(1));
  s.bodies[0].pose.attitude = Eigen::Quaterniond(R);
  s.bodies[0].surface_nodes = {deformed(u)};
  return s;
}

struct Loads {
  vp::Vector3 force, moment;
};

Loads steady(const vp::Solver& solver, vp::Workspace& ws, double u) {
  vp::State s = flying(solver, u);
  const auto r = solver.solve_steady(ws, s);
  EXPECT_TRUE(r.converged) << r.message;
  const auto l = vp::compute_loads(solver.model(), s, solver.options().density);
  return {l[0].force, l[0].moment};
}

// Largest error of force and moment against the exact ones, relative to |F| (and |F| x chord).
double relative_error(const Loads& a, const Loads& exact) {
  const double f = exact.force.norm();
  return std::max((a.force - exact.force).norm() / f,
                  (a.moment - exact.moment).norm() / (f * kite().reference.chord));
}

// Amplitudes over the steering range, none of them on a grid of step 0.05 or 0.1.
const std::vector<double> kAmplitudes = {-0.97,  -0.613, -0.31, -0.1234, 0.0371,
                                         0.2718, 0.5,    0.777, 0.9913};

double worst_error(double step, double far_field_ratio) {
  const vp::Solver exact(kite_model(), options(0.0, far_field_ratio));
  const vp::Solver table(kite_model(), options(step, far_field_ratio));
  vp::Workspace we = exact.make_workspace(), wt = table.make_workspace();
  double worst = 0.0;
  for (double u : kAmplitudes)
    worst = std::max(worst, relative_error(steady(table, wt, u), steady(exact, we, u)));
  return worst;
}

}  // namespace

// Steady loads over u in [-1, 1] with exact kernels: within 1e-5 of exact rebuilds at the step
// the kite flies with (0.05), and the error falls by about 2^4 per halving of the step (cubic
// interpolation of smooth blocks; it needs the split of each panel fixed by the rest shape,
// Surface::diagonal: a split that followed the shape made the blocks jump near u = 0).
TEST(ModeTable, SteadyLoadsMatchExactRebuildsToFourthOrder) {
  const double e1 = worst_error(0.1, 0.0), e2 = worst_error(0.05, 0.0),
               e3 = worst_error(0.025, 0.0);
  std::printf("exact kernels, worst relative load error: step 0.1 %.3g, 0.05 %.3g, 0.025 %.3g\n",
              e1, e2, e3);
  EXPECT_LT(e2, 1e-5);
  EXPECT_GT(e1 / e2, 8.0);
  EXPECT_GT(e2 / e3, 8.0);
}

// The same with the default far field: the cut-off's jumps bound the agreement (not the table).
TEST(ModeTable, SteadyLoadsWithTheFarField) {
  const double e = worst_error(0.05, 5.0);
  std::printf("far field 5, step 0.05: worst relative load error %.3g\n", e);
  EXPECT_LT(e, 5e-5);
}

// At a grid amplitude the interpolant is the grid shape's exact blocks: the same loads as an
// exact rebuild to the solver's tolerance (only the preconditioner differs).
TEST(ModeTable, GridAmplitudesAreExact) {
  const vp::Solver exact(kite_model(), options(0.0));
  const vp::Solver table(kite_model(), options(0.05));
  vp::Workspace we = exact.make_workspace(), wt = table.make_workspace();
  for (double u : {-0.5, 0.05, 0.35})
    EXPECT_LT(relative_error(steady(table, wt, u), steady(exact, we, u)), 1e-9) << u;
}

// The table is a cache: a fresh workspace and one that has visited many other shapes give the
// same bits.
TEST(ModeTable, ResultsDoNotDependOnTheTablesHistory) {
  const vp::Solver table(kite_model(), options(0.05));
  vp::Workspace busy = table.make_workspace();
  for (double u = -1.0; u <= 1.0; u += 0.0731) steady(table, busy, u);
  for (double u : {0.3141, -0.777}) {
    vp::Workspace fresh = table.make_workspace();
    const Loads a = steady(table, fresh, u), b = steady(table, busy, u);
    EXPECT_EQ(a.force, b.force) << u;
    EXPECT_EQ(a.moment, b.moment) << u;
  }
}

// A shape outside the family (here a node moved off the mode), a body without modes, and a
// table step of 0 all rebuild exactly: the same bits as without the table.
TEST(ModeTable, OtherShapesAreRebuiltExactly) {
  const vp::Solver exact(kite_model(false), options(0.0));
  const vp::Solver table(kite_model(), options(0.05));
  vp::Workspace we = exact.make_workspace(), wt = table.make_workspace();
  vp::State a = flying(exact, 0.3), b = flying(table, 0.3);
  a.bodies[0].surface_nodes[0][7] += vp::Vector3(0.0, 1e-3, 0.0);
  b.bodies[0].surface_nodes = a.bodies[0].surface_nodes;
  exact.solve_steady(we, a);
  table.solve_steady(wt, b);
  EXPECT_EQ(a.doublet, b.doublet);
}

// The unsteady flight's loads: a steering sweep of 200 steps (dt 5 ms, u from -0.6 to 0.9 and
// back, changing at every step as under the controller) with the table at 0.05 and with exact
// rebuilds, default far field; the force and moment histories agree to 3e-4 of the force at
// every step (measured 1e-4: the far field's jumps enter dmu/dt; 1e-5 with exact kernels).
TEST(ModeTable, UnsteadyLoadsOverASteeringSweep) {
  const vp::Solver exact(kite_model(), options(0.0));
  const vp::Solver table(kite_model(), options(0.05));
  vp::Workspace we = exact.make_workspace(), wt = table.make_workspace();
  vp::State se = flying(exact, -0.6), st = flying(table, -0.6);
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double u = 0.15 - 0.75 * std::cos(2.0 * M_PI * k / 200.0);
    se.bodies[0].surface_nodes = {deformed(u)};
    st.bodies[0].surface_nodes = {deformed(u)};
    ASSERT_TRUE(exact.step(we, se, 5e-3).converged);
    ASSERT_TRUE(table.step(wt, st, 5e-3).converged);
    const auto le = vp::compute_loads(exact.model(), se, 1.225);
    const auto lt = vp::compute_loads(table.model(), st, 1.225);
    const double e = relative_error({lt[0].force, lt[0].moment}, {le[0].force, le[0].moment});
    worst = std::max(worst, e);
  }
  std::printf("worst relative load error over the sweep: %.3g\n", worst);
  EXPECT_LT(worst, 3e-4);
}

TEST(ModeTable, ModelRefusesModesOfTheWrongSize) {
  vp::Body body{"kite", {kite().surface}, kite().reference, {}};
  std::vector<vp::Vector3> short_mode(kite().steering.begin(), kite().steering.end() - 1);
  body.modes.push_back({"steering", {short_mode}});
  EXPECT_THROW(vp::Model({body}), vp::GeometryError);
  body.modes[0].displacement = {kite().steering, kite().steering};
  EXPECT_THROW(vp::Model({body}), vp::GeometryError);
  body.modes[0].displacement = {kite().steering};
  body.modes[0].displacement[0][3].x() = NAN;
  EXPECT_THROW(vp::Model({body}), vp::GeometryError);
}

// Exact rebuilds are smooth in the shape: each quadrilateral keeps the split of its rest shape
// (Surface::diagonal). When the split followed the shape, the shear of the steering mode made the
// diagonals of the kite's panels cross near u = 0 and the steady force jumped by ~1e-3 there
// (the unsteady one by 1%, through dmu/dt). Third differences of the force over u in
// [-0.05, 0.05] (exact kernels) stay at the level of a smooth function.
TEST(ModeTable, ExactLoadsAreSmoothInTheSteeringAmplitude) {
  const vp::Solver exact(kite_model(), options(0.0, 0.0));
  vp::Workspace ws = exact.make_workspace();
  const auto third_difference = [&](double h) {
    std::vector<vp::Vector3> f;
    for (int k = -10; k <= 10; ++k) f.push_back(steady(exact, ws, h * k).force);
    double worst = 0.0;
    for (std::size_t k = 3; k < f.size(); ++k)
      worst =
          std::max(worst, (f[k] - 3.0 * f[k - 1] + 3.0 * f[k - 2] - f[k - 3]).norm() / f[k].norm());
    return worst;
  };
  const double d1 = third_difference(0.01), d2 = third_difference(0.005);
  std::printf("largest third difference of the force / |F|: h 0.01 %.3g, h 0.005 %.3g\n", d1, d2);
  EXPECT_LT(d2, 1e-5);
  EXPECT_GT(d1 / d2, 4.0);  // ~8 for a smooth function, ~1 across a jump
}

// A body too large for four table entries in the table's budget (more than 1448 panels) is
// rebuilt exactly even with the table asked for: the same bits as without it. The table must not
// multiply a large body's memory.
TEST(ModeTable, LargeBodiesAreRebuiltExactly) {
  vp::WingSpec spec;
  spec.airfoil_panels = 40;
  spec.spanwise_panels = 38;
  const vp::Surface wing = vp::build_wing(spec);
  ASSERT_GT(wing.panel_count(), 1448u);
  std::vector<vp::Vector3> mode(wing.node_count());
  for (std::size_t i = 0; i < mode.size(); ++i)
    mode[i] = vp::Vector3(0.0, 0.0, 0.05 * wing.nodes()[i].x());
  vp::Body body{"wing", {wing}, {}, {{"bend", {mode}}}};
  body.reference.area = 8.0;
  auto model = std::make_shared<const vp::Model>(std::vector<vp::Body>{body});
  std::vector<vp::Vector3> nodes = wing.nodes();
  for (std::size_t i = 0; i < nodes.size(); ++i) nodes[i] += 0.37 * mode[i];
  Eigen::VectorXd mu[2];
  for (int k = 0; k < 2; ++k) {
    vp::Options o;
    o.solver.threads = 2;
    o.solver.mode_table_step = k == 0 ? 0.0 : 0.05;
    const vp::Solver solver(model, o);
    vp::Workspace ws = solver.make_workspace();
    vp::State s = solver.initial_state();
    s.wind = vp::Vector3(20.0, 0.0, 2.0);
    s.bodies[0].surface_nodes = {nodes};
    ASSERT_TRUE(solver.solve_steady(ws, s).converged);
    mu[k] = s.doublet;
    if (k == 1) EXPECT_LT(ws.memory_bytes(), std::size_t{256} << 20);  // no table entries
  }
  EXPECT_EQ(mu[0], mu[1]);
}
