// The phases of a solve, each alone (server/panel/src: assembly.h, linear_solve.h,
// surface_pressure.h, preconditioner.h, body_cache.h), against direct evaluations of the kernels
// of influence.h and the formulas of solver.h.
#include <gtest/gtest.h>

#include <cmath>

#include "assembly.h"
#include "body_cache.h"
#include "engine.h"
#include "fixtures.h"
#include "linear_solve.h"
#include "preconditioner.h"
#include "surface_pressure.h"
#include "vortexd/panel/influence.h"
#include "vortexd/panel/sphere.h"
#include "vortexd/panel/wake.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;
namespace d = vortexd::panel::detail;

namespace {

// A Context of its own over a model: the caches and the work matrix of one engine call.
struct Engine {
  std::shared_ptr<const Model> model;
  Options options;
  std::vector<d::BodyCache> cache;
  Eigen::MatrixXd work;
  Engine(std::shared_ptr<const Model> m, Options o)
      : model(std::move(m)), options(o), cache(model->bodies().size()) {}
  d::Context ctx() { return d::Context{*model, options, cache, 1, &work}; }
};

// A closed cube [-1, 1]^3 with n x n planar panels per face (the cube-sphere mapped back onto
// the cube), so that a linear field has an exact least-squares gradient on interior panels.
Surface cube(int n) {
  const Surface sphere = make_sphere(1.0, n);
  std::vector<Vector3> nodes = sphere.nodes();
  for (auto& x : nodes) x /= x.cwiseAbs().maxCoeff();
  return Surface("cube", SurfaceKind::kNonLifting, nodes, sphere.panels());
}

Body body_of(std::string name, Surface s) {
  Body b{std::move(name), {std::move(s)}, {}};
  return b;
}

// Wing plus a ball above it, both at the identity pose (body frame = world frame, bit for bit),
// with a wake of several rows from a few prescribed-wake steps.
struct TwoBodies {
  std::shared_ptr<const Model> model = std::make_shared<const Model>(std::vector<Body>{
      validation_wing(8, 3), body_of("ball", make_sphere(0.3, 2, Vector3(0.5, 0.4, 1.2)))});
  Options options = [] {
    Options o;
    o.solver.far_field_ratio = 0.0;  // exact kernels: no near/far switch to depend on rounding
    o.wake.mode = WakeMode::kPrescribed;
    return o;
  }();
  State state;
  TwoBodies() {
    Solver solver(model, options);
    Workspace ws = solver.make_workspace();
    state = solver.initial_state();
    state.wind = wind_at(10.0, 6.0 * kDeg);
    for (int k = 0; k < 4; ++k) solver.step(ws, state, 0.03);
  }
};

double max_abs(const Eigen::MatrixXd& m) { return m.cwiseAbs().maxCoeff(); }

// The wake panels of a state straight from wake.h: (panel, strength, kutta (upper, lower) or -1).
struct DirectWake {
  std::vector<PanelData> panels;
  std::vector<double> strength;
  std::vector<std::array<int, 2>> kutta;  // {-1, -1} for frozen rows
};

DirectWake direct_wake(const Model& model, const State& state) {
  DirectWake out;
  for (std::size_t w = 0; w < state.wakes.size(); ++w) {
    const WakeTopology& topo = model.wakes()[w];
    const int nseg = static_cast<int>(topo.segment_slots.size());
    for (int r = 0; r < state.wakes[w].rows(); ++r)
      for (int s = 0; s < nseg; ++s) {
        out.panels.push_back(make_panel(wake_panel_corners(state.wakes[w], topo, r, s), 4));
        out.strength.push_back(state.wakes[w].strength[static_cast<std::size_t>(r) * nseg + s]);
        out.kutta.push_back(r == 0 ? std::array<int, 2>{topo.upper_panel[s], topo.lower_panel[s]}
                                   : std::array<int, 2>{-1, -1});
      }
  }
  return out;
}

}  // namespace

TEST(Phases, PanelSourcesAreTheNormalWashOfRigidMotionAndDeformation) {
  const auto model = model_of(validation_wing(8, 3));
  Engine e(model, Options{});
  State s = Solver(model, Options{}).initial_state();
  s.wind = Vector3(9.0, -1.0, 2.0);
  BodyState& bs = s.bodies[0];
  bs.pose.position = Vector3(1.0, 2.0, -0.5);
  bs.pose.attitude = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vector3(1, 2, 3).normalized()));
  bs.velocity = Vector3(-3.0, 0.5, 0.2);
  bs.angular_velocity = Vector3(0.1, -0.7, 0.3);
  const Surface& surface = model->bodies()[0].surfaces[0];
  std::vector<Vector3> rate(surface.node_count());
  for (std::size_t v = 0; v < rate.size(); ++v) rate[v] = Vector3(0.01 * v, -0.2, 0.05 * (v % 3));
  bs.surface_node_velocities = {rate};
  const d::Context ctx = e.ctx();
  d::update_caches(ctx, s);
  const d::World world = d::build_world(ctx, s);
  const d::Sources src = d::panel_sources(ctx, world, s);
  const Eigen::Isometry3d t = bs.pose.transform();
  ASSERT_EQ(src.sigma.size(), model->panel_count());
  for (std::size_t i = 0; i < surface.panel_count(); ++i) {
    const auto& p = surface.panels()[i];
    std::array<Vector3, 4> c;
    Vector3 mean = Vector3::Zero();
    const int corners = p[3] < 0 ? 3 : 4;
    for (int k = 0; k < corners; ++k) {
      c[k] = t * surface.nodes()[p[k]];
      mean += rate[p[k]];
    }
    if (corners == 3) c[3] = c[2];
    const PanelData panel = make_panel(c, corners);
    const Vector3 v_panel = bs.velocity +
                            bs.angular_velocity.cross(panel.centroid - bs.pose.position) +
                            t.linear() * (mean / corners);
    const Vector3 vkin = s.wind - v_panel;
    EXPECT_NEAR((src.vkin[i] - vkin).norm(), 0.0, 1e-12 * vkin.norm()) << i;
    EXPECT_NEAR(src.sigma[i], panel.normal.dot(v_panel - s.wind), 1e-12 * vkin.norm()) << i;
  }
}

TEST(Phases, AssembleBuildsTheDirichletSystemOfInfluenceH) {
  TwoBodies scene;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  const State& s = scene.state;
  ASSERT_GE(s.wakes[0].rows(), 3);  // a Kutta row and frozen rows
  d::update_caches(ctx, s);
  const d::World world = d::build_world(ctx, s);
  const d::WakePanels wake = d::collect_wake(ctx, s);
  const d::Sources src = d::panel_sources(ctx, world, s);
  const d::System system = d::assemble(ctx, world, wake, src.sigma);
  const Eigen::MatrixXd& A = e.work;

  // Directly: doublet influence of every panel at every collocation point; the self term from
  // the closed-surface identity; the Kutta rows' potential in the columns of their panel pair.
  const Model& m = *scene.model;
  const int n = m.panel_count();
  ASSERT_EQ(A.rows(), n);
  ASSERT_EQ(A.cols(), n);
  const DirectWake dw = direct_wake(m, s);
  Eigen::MatrixXd E(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    const Vector3& x = world.panels[i].centroid;
    double own = 0.0;
    for (int j = 0; j < n; ++j) {
      const double dij = doublet_potential(world.panels[j], x, 0.0);
      E(i, j) = dij;
      if (j != i && m.panel_ref(j).body == m.panel_ref(i).body &&
          m.panel_ref(j).surface == m.panel_ref(i).surface)
        own += dij;
      b[i] -= source_potential(world.panels[j], x, 0.0) * src.sigma[j];
    }
    E(i, i) = -1.0 - own;
    for (std::size_t k = 0; k < dw.panels.size(); ++k) {
      const double phi = doublet_potential(dw.panels[k], x, 0.0);
      if (dw.kutta[k][0] >= 0) {
        E(i, dw.kutta[k][0]) += phi;
        E(i, dw.kutta[k][1]) -= phi;
      } else {
        b[i] -= phi * dw.strength[k];
      }
    }
  }
  EXPECT_LT(max_abs(A - E), 1e-13 * max_abs(E));
  EXPECT_LT((system.rhs - b).cwiseAbs().maxCoeff(), 1e-12 * b.cwiseAbs().maxCoeff());
  // The sources enter with their sign: the rhs is not that of sigma = 0.
  EXPECT_GT(src.sigma.cwiseAbs().maxCoeff(), 1.0);
  EXPECT_TRUE(system.kutta_velocity.empty());  // Maskew needs no wake velocities
}

TEST(Phases, RemeshRhsIsThePotentialOfTheRemovedMinusTheAddedPanels) {
  TwoBodies scene;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  d::update_caches(ctx, scene.state);
  const d::World world = d::build_world(ctx, scene.state);
  WakeState wake = scene.state.wakes[0];
  WakeChange change;
  merge_far_wake(wake, scene.model->wakes()[0], wake.rows() - 2, &change);
  ASSERT_FALSE(change.empty());
  const Eigen::VectorXd r = d::remesh_rhs(ctx, world, change);
  for (int i = 0; i < scene.model->panel_count(); ++i) {
    const Vector3& x = world.panels[i].centroid;
    double want = 0.0;
    for (std::size_t k = 0; k < change.removed.size(); ++k)
      want += change.removed_strength[k] * doublet_potential(change.removed[k], x, 0.0);
    for (std::size_t k = 0; k < change.added.size(); ++k)
      want -= change.added_strength[k] * doublet_potential(change.added[k], x, 0.0);
    EXPECT_NEAR(r[i], want, 1e-14 * (std::abs(want) + 1.0)) << i;
  }
  EXPECT_GT(r.cwiseAbs().maxCoeff(), 0.0);
}

TEST(Phases, SolveLinearGivesTheSameSolutionWithLUAndBiCGSTAB) {
  TwoBodies scene;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  d::update_caches(ctx, scene.state);
  const d::World world = d::build_world(ctx, scene.state);
  const d::WakePanels wake = d::collect_wake(ctx, scene.state);
  const d::Sources src = d::panel_sources(ctx, world, scene.state);
  const d::System system = d::assemble(ctx, world, wake, src.sigma);
  WakeState merged = scene.state.wakes[0];
  WakeChange change;
  merge_far_wake(merged, scene.model->wakes()[0], merged.rows() - 1, &change);
  const Eigen::VectorXd remesh = d::remesh_rhs(ctx, world, change);

  auto solve_with = [&](LinearSolver linear, Preconditioner pre, const Eigen::VectorXd* guess) {
    e.options.solver.linear_solver = linear;
    e.options.solver.preconditioner = pre;
    d::LinearSolution x;
    const SolveSummary summary = d::solve_linear(e.ctx(), e.work, system.rhs, remesh, guess, &x);
    EXPECT_TRUE(summary.converged) << summary.message;
    const double residual = (e.work * x.mu - system.rhs).norm() / system.rhs.norm();
    EXPECT_DOUBLE_EQ(summary.residual, residual);
    return std::make_pair(summary, x);
  };
  const auto [lu_summary, lu] =
      solve_with(LinearSolver::kDenseLU, Preconditioner::kBlockLU, nullptr);
  EXPECT_EQ(lu_summary.iterations, 0);
  EXPECT_LT(lu_summary.residual, 1e-13);
  for (Preconditioner pre : {Preconditioner::kBlockLU, Preconditioner::kDiagonal}) {
    const auto [summary, it] = solve_with(LinearSolver::kBiCGSTAB, pre, nullptr);
    EXPECT_GT(summary.iterations, 0);
    EXPECT_LT(summary.residual, 1e-10);
    EXPECT_LT((it.mu - lu.mu).norm(), 1e-8 * lu.mu.norm());
    ASSERT_EQ(it.correction.size(), lu.correction.size());
    // The correction is solved as accurately as mu in absolute terms (to the main right-hand
    // side's tolerance), not relative to its own, much smaller norm.
    EXPECT_LT((it.correction - lu.correction).norm(), 1e-8 * lu.mu.norm());
  }
  EXPECT_GT(lu.correction.norm(), 0.0);
  // Warm-started from the solution itself, BiCGSTAB has nothing left to do.
  const auto [warm, _] = solve_with(LinearSolver::kBiCGSTAB, Preconditioner::kBlockLU, &lu.mu);
  EXPECT_LE(warm.iterations, 1);
  // An iteration limit it cannot meet is a summary, not a throw; the message keeps every digit.
  e.options.solver.linear_solver = LinearSolver::kBiCGSTAB;
  e.options.solver.preconditioner = Preconditioner::kDiagonal;
  e.options.solver.max_iterations = 1;
  e.options.solver.tolerance = 1e-15;
  d::LinearSolution x;
  const SolveSummary failed = d::solve_linear(e.ctx(), e.work, system.rhs, {}, nullptr, &x);
  EXPECT_FALSE(failed.converged);
  EXPECT_NE(failed.message.find("did not converge in 1 iterations"), std::string::npos)
      << failed.message;
  EXPECT_EQ(x.correction.size(), 0);
}

// The preconditioner's Woodbury correction for the Kutta columns (preconditioner.h): applied to
// the system matrix of bodies at their rest shape, M A is the identity on each body's own block
// (to rounding), and BiCGSTAB needs fewer iterations with it than without.
// The phases of a solve up to the assembled system (into the engine's work matrix).
d::System assembled(const d::Context& ctx, const State& s) {
  d::update_caches(ctx, s);
  const d::World world = d::build_world(ctx, s);
  return d::assemble(ctx, world, d::collect_wake(ctx, s), d::panel_sources(ctx, world, s).sigma);
}

TEST(Phases, KuttaCorrectionInvertsEachBodysBlock) {
  TwoBodies scene;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  const d::System system = assembled(ctx, scene.state);
  ASSERT_FALSE(system.kutta_pairs.empty());
  d::BlockLUPreconditioner M;
  M.set_blocks(d::block_lu_blocks(ctx));
  M.add_kutta({&system.kutta_columns, &system.kutta_pairs}, ctx.threads);
  for (int b = 0; b < 2; ++b) {
    const int b0 = scene.model->body_begin(b), nb = scene.model->body_end(b) - b0;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(e.work.rows());
    x.segment(b0, nb) = Eigen::VectorXd::LinSpaced(nb, -1.0, 2.0);
    // Only the block's own rows: A restricted to the body's block.
    Eigen::VectorXd Ax = Eigen::VectorXd::Zero(e.work.rows());
    Ax.segment(b0, nb) = e.work.block(b0, b0, nb, nb) * x.segment(b0, nb);
    Eigen::VectorXd y;
    M.apply(Ax, y, ctx.threads);
    EXPECT_LT((y.segment(b0, nb) - x.segment(b0, nb)).norm(), 1e-10 * x.norm()) << b;
  }
  d::LinearSolution with, without;
  const SolveSummary a = d::solve_linear(ctx, e.work, system.rhs, {}, nullptr, &with,
                                         {&system.kutta_columns, &system.kutta_pairs});
  const SolveSummary c = d::solve_linear(ctx, e.work, system.rhs, {}, nullptr, &without);
  ASSERT_TRUE(a.converged && c.converged);
  EXPECT_LT(a.iterations, c.iterations);
  EXPECT_LT((with.mu - without.mu).norm(), 1e-8 * without.mu.norm());
}

TEST(Phases, BlockLUBlocksFactoriseEachBodyAtItsRestShape) {
  TwoBodies scene;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  State s = scene.state;
  std::vector<Vector3> bent = scene.model->bodies()[0].surfaces[0].nodes();
  for (auto& x : bent) x.z() += 0.02 * x.y() * x.y();
  s.bodies[0].surface_nodes = {bent};
  d::update_caches(ctx, s);
  ASSERT_FALSE(e.cache[0].rest);
  ASSERT_TRUE(e.cache[1].rest);
  const auto blocks = d::block_lu_blocks(ctx);
  ASSERT_EQ(blocks.size(), 2u);
  d::BodyCache rest;
  d::build_body_cache(ctx, 0, {scene.model->bodies()[0].surfaces[0].nodes()}, rest);
  const Eigen::MatrixXd* D[] = {&rest.D, &e.cache[1].D};  // the deformed wing: its rest shape
  for (int b = 0; b < 2; ++b) {
    EXPECT_EQ(blocks[b].begin, scene.model->body_begin(b));
    EXPECT_EQ(blocks[b].size, scene.model->body_end(b) - scene.model->body_begin(b));
    const Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(blocks[b].size, -1.0, 2.0);
    const Eigen::VectorXd x = blocks[b].lu->solve(y);
    EXPECT_LT((*D[b] * x - y).norm(), 1e-12 * y.norm()) << b;
  }
  EXPECT_GT(max_abs(rest.D - e.cache[0].D), 1e-6);  // not the deformed shape's block
  // Built once: a later call (another shape) reuses the factors.
  const auto* lu0 = blocks[0].lu;
  for (auto& x : bent) x.z() += 0.01;
  s.bodies[0].surface_nodes = {bent};
  d::update_caches(ctx, s);
  EXPECT_EQ(d::block_lu_blocks(ctx)[0].lu, lu0);
}

TEST(Phases, UpdateCachesRebuildsOnlyChangedBodies) {
  TwoBodies scene;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  State s = scene.state;
  d::update_caches(ctx, s);
  e.cache[0].D(0, 0) = 42.0;  // a mark that a rebuild would overwrite
  const Eigen::MatrixXd ball = e.cache[1].D;
  s.bodies[1].surface_nodes = {scene.model->bodies()[1].surfaces[0].nodes()};
  s.bodies[1].surface_nodes[0][0] *= 1.01;
  d::update_caches(ctx, s);
  EXPECT_EQ(e.cache[0].D(0, 0), 42.0);  // the wing's shape did not change: not rebuilt
  EXPECT_FALSE(e.cache[1].rest);
  EXPECT_GT(max_abs(e.cache[1].D - ball), 0.0);
  s.bodies[1].surface_nodes.clear();
  d::update_caches(ctx, s);
  EXPECT_TRUE(e.cache[1].rest);
  EXPECT_EQ(e.cache[1].D, ball);  // a pure function of the nodes
}

TEST(Phases, GradientWeightsAreExactForALinearFieldOnAFlatStencil) {
  const auto model = model_of(body_of("cube", cube(6)));
  Engine e(model, Options{});
  const d::Context ctx = e.ctx();
  const State s = Solver(model, Options{}).initial_state();
  d::update_caches(ctx, s);
  const d::World world = d::build_world(ctx, s);
  const Vector3 g(0.3, -1.2, 0.7);
  int interior = 0;
  for (int i = 0; i < model->panel_count(); ++i) {
    const PanelData& p = world.panels[i];
    // Interior panels of a face: no corner on a cube edge, so every neighbour is coplanar.
    bool inner = true;
    for (int k = 0; k < p.corners; ++k)
      inner = inner && (p.corner[k].cwiseAbs().array() > 1.0 - 1e-12).count() == 1;
    if (!inner) continue;
    ++interior;
    const d::Gradient& w = e.cache[0].gradient[i];
    Eigen::Vector2d grad = Eigen::Vector2d::Zero();
    for (std::size_t k = 0; k < w.neighbour.size(); ++k)
      grad += w.weight[k] * g.dot(world.panels[w.neighbour[k]].centroid - p.centroid);
    const Vector3 tangential = g - g.dot(p.normal) * p.normal;
    EXPECT_LT((grad[0] * world.l[i] + grad[1] * world.m[i] - tangential).norm(), 1e-12) << i;
  }
  EXPECT_EQ(interior, 6 * 4 * 4);
}

TEST(Phases, DoubletRateIsTheCorrectedBackwardDifference) {
  auto vec = [](std::initializer_list<double> v) {
    Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
    std::copy(v.begin(), v.end(), out.data());
    return out;
  };
  const Eigen::VectorXd mu = vec({1.0, 2.0, 4.0}), previous = vec({0.5, 2.5, 4.0}),
                        correction = vec({0.25, 0.0, -1.0}), zero = vec({0.0, 0.0, 0.0});
  const Eigen::VectorXd none;
  auto first = [&](const Eigen::VectorXd* p, const Eigen::VectorXd& c, double dt) {
    return d::doublet_rate(mu, p, c, dt, none, 0.0, 2).rate;
  };
  EXPECT_EQ(first(&previous, correction, 0.5), vec({0.5, -1.0, 2.0}));
  EXPECT_EQ(first(&previous, Eigen::VectorXd(), 0.5), vec({1.0, -1.0, 0.0}));
  EXPECT_EQ(first(nullptr, correction, 0.5), zero);
  EXPECT_EQ(first(&previous, correction, 0.0), zero);
  const Eigen::VectorXd other = vec({1.0, 1.0});
  EXPECT_EQ(first(&other, correction, 0.5), zero);
  // The history it hands on: previous carried onto the new wake, and dt.
  const d::DoubletRate r = d::doublet_rate(mu, &previous, correction, 0.5, none, 0.0, 2);
  EXPECT_EQ(r.carried, vec({0.75, 2.5, 3.0}));
  EXPECT_EQ(r.dt, 0.5);
  EXPECT_EQ(d::doublet_rate(mu, nullptr, correction, 0.5, none, 0.0, 2).carried.size(), 0);
}

// Second order: exact for a quadratic in time on any three unequal steps (the remeshing
// correction applied to both older solves), and the first-order difference with order 1.
TEST(Phases, DoubletRateIsVariableStepBdf2) {
  const auto f = [](double t) {
    Eigen::VectorXd v(2);
    v << 1.0 + 2.0 * t - 3.0 * t * t, -0.5 * t * t;
    return v;
  };
  const auto df = [](double t) {
    Eigen::VectorXd v(2);
    v << 2.0 - 6.0 * t, -t;
    return v;
  };
  const Eigen::VectorXd c = Eigen::Vector2d(0.125, -0.25);
  for (const auto& [h2, h1] : {std::pair{0.1, 0.1}, {0.3, 0.01}, {0.02, 0.05}, {0.05, 0.2}}) {
    const double t = 0.7;
    // The older solves as they are stored: without this step's correction c, which the rate
    // adds back to both.
    const Eigen::VectorXd mu = f(t), previous = f(t - h1) - c, before = f(t - h1 - h2) - c;
    const d::DoubletRate r = d::doublet_rate(mu, &previous, c, h1, before, h2, 2);
    EXPECT_LT((r.rate - df(t)).norm(), 1e-9 * (1 + 1 / h1)) << h2 << " then " << h1;
    const d::DoubletRate r1 = d::doublet_rate(mu, &previous, c, h1, before, h2, 1);
    EXPECT_LT((r1.rate - (f(t) - f(t - h1)) / h1).norm(), 1e-9 * (1 + 1 / h1));
  }
  // A step more than kMaxBdf2StepRatio times the one before: first order.
  const double h2 = 1e-4, h1 = 0.2, t = 0.7;
  const Eigen::VectorXd previous = f(t - h1) - c, before = f(t - h1 - h2) - c;
  const d::DoubletRate r = d::doublet_rate(f(t), &previous, c, h1, before, h2, 2);
  EXPECT_LT((r.rate - (f(t) - f(t - h1)) / h1).norm(), 1e-9 * (1 + 1 / h1));
}

TEST(Phases, SurfacePressureIsUnsteadyBernoulliOfTheSurfaceVelocity) {
  const auto model = model_of(body_of("cube", cube(6)));
  Options options;
  options.density = 1.3;
  Engine e(model, options);
  const d::Context ctx = e.ctx();
  State s = Solver(model, options).initial_state();
  s.wind = Vector3(7.0, 1.0, -2.0);
  s.bodies[0].angular_velocity = Vector3(0.0, 0.0, 0.5);
  d::update_caches(ctx, s);
  const d::World world = d::build_world(ctx, s);
  const d::Sources src = d::panel_sources(ctx, world, s);
  const int n = model->panel_count();
  const Eigen::VectorXd rate = Eigen::VectorXd::LinSpaced(n, -3.0, 5.0);
  const Vector3 g(0.3, -1.2, 0.7);
  Eigen::VectorXd linear(n);
  for (int i = 0; i < n; ++i) linear[i] = 2.0 + g.dot(world.panels[i].centroid);
  for (const bool marcov : {false, true}) {
    e.options.solver.surface_velocity =
        marcov ? SurfaceVelocity::kMarcov : SurfaceVelocity::kMaskew;
    std::vector<Vector3> w_t(n);  // any tangential velocity: it is added as given
    for (int i = 0; i < n; ++i) w_t[i] = 0.1 * i * world.l[i];
    {
      State out = s;
      d::surface_pressure(e.ctx(), world, src, Eigen::VectorXd::Constant(n, 0.7), w_t, rate, out);
      ASSERT_EQ(out.pressure.size(), n);
      EXPECT_EQ(out.dphi_dt, rate);
      for (int i = 0; i < n; ++i) {
        // A constant mu has no gradient: v is the tangential kinematic velocity (plus w_t).
        const Vector3& nrm = world.panels[i].normal;
        const Vector3 vt = src.vkin[i] - src.vkin[i].dot(nrm) * nrm;
        const Vector3 v = marcov ? Vector3(vt + w_t[i]) : vt;
        EXPECT_LT((out.surface_velocity[i] - v).norm(), 1e-12 * src.vkin[i].norm()) << i;
        const double p = 0.5 * 1.3 * (src.vkin[i].squaredNorm() - v.squaredNorm()) - 1.3 * rate[i];
        EXPECT_NEAR(out.pressure[i], p, 1e-12 * (std::abs(p) + 1.0)) << i;
      }
      // A linear mu: grad(mu) is the tangential part of g on the interior panels of each face
      // (Maskew adds it, Marcov half of it).
      d::surface_pressure(e.ctx(), world, src, linear, w_t, rate, out);
      for (int i = 0; i < n; ++i) {
        const PanelData& p = world.panels[i];
        bool inner = true;
        for (int k = 0; k < p.corners; ++k)
          inner = inner && (p.corner[k].cwiseAbs().array() > 1.0 - 1e-12).count() == 1;
        if (!inner) continue;
        const Vector3 vt = src.vkin[i] - src.vkin[i].dot(p.normal) * p.normal;
        const Vector3 gt = g - g.dot(p.normal) * p.normal;
        const Vector3 v = marcov ? Vector3(vt + w_t[i] + 0.5 * gt) : Vector3(vt + gt);
        EXPECT_LT((out.surface_velocity[i] - v).norm(), 1e-11) << i;
      }
    }
  }
}

TEST(Phases, MarcovVelocityIsTheTangentialPrincipalValueOfEveryPanelAndTheWake) {
  TwoBodies scene;
  scene.options.solver.surface_velocity = SurfaceVelocity::kMarcov;
  Engine e(scene.model, scene.options);
  const d::Context ctx = e.ctx();
  const State& s = scene.state;
  d::update_caches(ctx, s);
  const d::World world = d::build_world(ctx, s);
  const d::WakePanels wake = d::collect_wake(ctx, s);
  const d::Sources src = d::panel_sources(ctx, world, s);
  const d::System system = d::assemble(ctx, world, wake, src.sigma);
  const int n = scene.model->panel_count();
  Eigen::VectorXd mu(n);
  for (int i = 0; i < n; ++i) mu[i] = std::sin(0.37 * i) + 0.2;
  const std::vector<Vector3> w_t =
      d::marcov_tangential_velocity(ctx, world, wake, system, src.sigma, mu);
  const DirectWake dw = direct_wake(*scene.model, s);
  const double core = d::core_radius(scene.options, scene.model->wakes()[0]);
  double scale = 0.0, worst = 0.0;
  for (int i = 0; i < n; ++i) {
    const Vector3& x = world.panels[i].centroid;
    Vector3 w = Vector3::Zero();
    for (int j = 0; j < n; ++j)
      w += src.sigma[j] * source_velocity(world.panels[j], x, 0.0, 0.0) +
           mu[j] * doublet_velocity(world.panels[j], x, 0.0, 0.0);
    for (std::size_t k = 0; k < dw.panels.size(); ++k) {
      const double strength = dw.kutta[k][0] >= 0 ? mu[dw.kutta[k][0]] - mu[dw.kutta[k][1]]
                                                 : dw.strength[k];
      w += strength * doublet_velocity(dw.panels[k], x, 0.0, core);
    }
    const Vector3& nrm = world.panels[i].normal;
    const Vector3 want = w - w.dot(nrm) * nrm;
    scale = std::max(scale, want.norm());
    worst = std::max(worst, (w_t[i] - want).norm());
  }
  EXPECT_GT(scale, 0.1);
  EXPECT_LT(worst, 1e-11 * scale);
}
