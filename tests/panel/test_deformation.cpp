// Deformation velocity (state.h, "Deformation"): the panels of a deforming body move with their
// nodes' velocities in the boundary condition and the pressure.
// - A plunging wing whose plunge is a deformation (nodes displaced, body frame at rest) gives
//   the loads of the same wing plunging rigidly; without the node velocities it does not.
// - A breathing sphere in still air, R(t), has the uniform surface pressure of the
//   Rayleigh-Plesset balance, p - p_inf = rho (R R'' + 3/2 R'^2) (potential phi = -R^2 R' / r).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <utility>
#include <vector>

#include "fixtures.h"
#include "vortexd/panel/sphere.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

constexpr double kRho = 1.225;

std::vector<Vector3> shifted(const std::vector<Vector3>& nodes, const Vector3& d) {
  std::vector<Vector3> out = nodes;
  for (auto& x : out) x += d;
  return out;
}

Eigen::Map<const Eigen::VectorXd> as_vector(const std::vector<double>& v) {
  return {v.data(), static_cast<Eigen::Index>(v.size())};
}

}  // namespace

TEST(Deformation, PlungeAsDeformationEqualsRigidPlunge) {
  // Prescribed wake: a free wake is convected with the velocity field at the start of a step,
  // where the rigid wing is still at z(k) but the deformed one is already given at z(k + 1).
  const auto model = model_of(validation_wing(12, 10));
  Options options;
  options.wake.mode = WakeMode::kPrescribed;
  Solver solver(model, options);
  Workspace ws = solver.make_workspace();
  const std::vector<Vector3>& rest = model->bodies()[0].surfaces[0].nodes();
  const double amplitude = 0.05, omega = 2 * std::numbers::pi * 2.0, dt = 0.01;  // |z'| <= 0.63 m/s
  auto z = [&](int k) { return amplitude * std::sin(omega * k * dt); };

  State rigid = solver.initial_state();
  rigid.wind = wind_at(10.0, 4.0 * kDeg);
  State deformed = rigid, quasi_static = rigid;  // quasi_static: the shape without its rate
  for (State* s : {&rigid, &deformed, &quasi_static}) solver.solve_steady(ws, *s);

  double worst = 0.0, worst_state = 0.0, control = 0.0;
  for (int k = 0; k < 25; ++k) {
    const double rate = (z(k + 1) - z(k)) / dt;
    rigid.bodies[0].pose.position = Vector3(0, 0, z(k));
    rigid.bodies[0].velocity = Vector3(0, 0, rate);  // the step moves it to z(k + 1)
    for (State* s : {&deformed, &quasi_static})
      s->bodies[0].surface_nodes = {shifted(rest, Vector3(0, 0, z(k + 1)))};
    deformed.bodies[0].surface_node_velocities = {
        std::vector<Vector3>(rest.size(), Vector3(0, 0, rate))};
    solver.step(ws, rigid, dt);
    solver.step(ws, deformed, dt);
    solver.step(ws, quasi_static, dt);
    const Vector3 f = compute_loads(*model, rigid, kRho)[0].force;
    const Vector3 fd = compute_loads(*model, deformed, kRho)[0].force;
    const Vector3 fq = compute_loads(*model, quasi_static, kRho)[0].force;
    worst = std::max(worst, (fd - f).norm() / f.norm());
    // Not only the force: the whole state agrees (doublets, sources, dmu/dt, pressures, wake).
    ASSERT_EQ(rigid.wakes[0].strength.size(), deformed.wakes[0].strength.size());
    for (const auto& [a, b] : {std::pair{&rigid.doublet, &deformed.doublet},
                               std::pair{&rigid.source, &deformed.source},
                               std::pair{&rigid.dphi_dt, &deformed.dphi_dt},
                               std::pair{&rigid.pressure, &deformed.pressure}})
      worst_state = std::max(worst_state, (*a - *b).norm() / a->norm());
    worst_state = std::max(worst_state, (as_vector(rigid.wakes[0].strength) -
                                         as_vector(deformed.wakes[0].strength)).norm() /
                                            as_vector(rigid.wakes[0].strength).norm());
    control = std::max(control, (fq - f).norm() / f.norm());
  }
  char text[96];
  std::snprintf(text, sizeof text, "%.3e (state %.3e; quasi-static: %.3f)", worst, worst_state,
                control);
  RecordProperty("relative_force_difference", text);
  // The two differ by rounding only (the deformed nodes are shifted, the rigid ones moved with
  // the pose): measured 1.7e-14 for the force, 1.6e-13 for the state (dmu/dt, the largest).
  EXPECT_LT(worst, 1e-10) << "deformation and rigid plunge differ";
  EXPECT_LT(worst_state, 1e-10) << "deformation and rigid plunge differ";
  // The plunge velocity changes the incidence by up to 3.6 deg: leaving it out must show.
  EXPECT_GT(control, 0.2) << "the plunge velocity barely matters: the test would not see it";
}

// The mean and largest relative pressure errors of a breathing cube-sphere of n x n panels per
// face, over t in [0.04, 0.4] s (dt 5 ms; the first steps' dmu/dt starts from the steady mu = 0).
struct BreathingErrors {
  double mean = 0, pointwise = 0;
};
BreathingErrors breathing_sphere(int n, double rate0, double acceleration, int time_order = 1,
                                 double dt = 5e-3, Eigen::VectorXd* pressure_at_end = nullptr) {
  const double r0 = 1.0;
  Body body{"sphere", {make_sphere(r0, n)}, {}};
  body.reference.area = std::numbers::pi * r0 * r0;
  body.reference.chord = body.reference.span = 2 * r0;
  const auto model = model_of(std::move(body));
  Options options;
  options.solver.time_order = time_order;
  Solver solver(model, options);
  Workspace ws = solver.make_workspace();
  const std::vector<Vector3>& rest = model->bodies()[0].surfaces[0].nodes();
  auto radius = [&](double t) { return r0 + rate0 * t + 0.5 * acceleration * t * t; };
  auto rate = [&](double t) { return rate0 + acceleration * t; };
  State s = solver.initial_state();  // still air
  solver.solve_steady(ws, s);
  BreathingErrors e;
  const int steps = static_cast<int>(std::lround(0.4 / dt));
  for (int k = 1; k <= steps; ++k) {
    const double t = k * dt;
    std::vector<Vector3> nodes(rest.size()), velocities(rest.size());
    for (std::size_t v = 0; v < rest.size(); ++v) {
      nodes[v] = rest[v] * (radius(t) / r0);
      velocities[v] = rest[v] * (rate(t) / r0);
    }
    s.bodies[0].surface_nodes = {nodes};
    s.bodies[0].surface_node_velocities = {velocities};
    solver.step(ws, s, dt);
    if (t < 0.04 - 1e-12) continue;
    const double expected = kRho * (radius(t) * acceleration + 1.5 * rate(t) * rate(t));
    e.mean = std::max(e.mean, std::abs(s.pressure.mean() - expected) / expected);
    e.pointwise = std::max(e.pointwise, (s.pressure.array() - expected).abs().maxCoeff() / expected);
  }
  if (pressure_at_end) *pressure_at_end = s.pressure;
  return e;
}

TEST(Deformation, BreathingSphereMatchesRayleighPressure) {
  struct Case {
    const char* name;
    double rate0, acceleration;  // R(t) = 1 m + rate0 t + acceleration t^2 / 2
  };
  for (const Case& c : {Case{"constant rate", 0.5, 0.0}, Case{"accelerating", 0.0, 2.0}}) {
    SCOPED_TRACE(c.name);
    const BreathingErrors coarse = breathing_sphere(6, c.rate0, c.acceleration);
    const BreathingErrors fine = breathing_sphere(12, c.rate0, c.acceleration);
    char text[128];
    std::snprintf(text, sizeof text, "n = 6: mean %.3e, pointwise %.3e; n = 12: mean %.3e, pointwise %.3e",
                  coarse.mean, coarse.pointwise, fine.mean, fine.pointwise);
    RecordProperty(c.acceleration > 0 ? "accelerating" : "constant_rate", text);
    std::printf("%s: %s\n", c.name, text);
    EXPECT_LT(fine.mean, 0.01);
    EXPECT_LT(fine.pointwise, 0.03);
    // Constant rate: second order in the panel size (ratio 0.25); accelerating: the first-order
    // dmu/dt error (about 0.4% at dt = 5 ms) stays.
    EXPECT_LT(fine.mean, (c.acceleration > 0 ? 0.5 : 0.3) * coarse.mean) << "no convergence under refinement";
  }
}

// The time error of the pressure (against the same mesh at dt = 0.625 ms, at t = 0.4 s) of the
// accelerating breathing sphere: first order with time_order 1, second order with 2.
TEST(Deformation, SecondOrderDphiDtHasASecondOrderTimeError) {
  Eigen::VectorXd reference;
  breathing_sphere(6, 0.0, 2.0, 2, 0.625e-3, &reference);
  for (const int order : {1, 2}) {
    std::vector<double> err;
    for (const double dt : {10e-3, 5e-3, 2.5e-3}) {
      Eigen::VectorXd p;
      breathing_sphere(6, 0.0, 2.0, order, dt, &p);
      err.push_back((p - reference).cwiseAbs().maxCoeff() / reference.cwiseAbs().maxCoeff());
    }
    const double order_1 = std::log2(err[0] / err[1]), order_2 = std::log2(err[1] / err[2]);
    std::printf(
        "time_order %d: pressure error %.2e / %.2e / %.2e at dt = 10 / 5 / 2.5 ms "
        "(observed order %.2f, %.2f)\n",
        order, err[0], err[1], err[2], order_1, order_2);
    EXPECT_GT(order_2, order - 0.3);
    EXPECT_LT(order_2, order + 0.5);
  }
}

TEST(Deformation, NodeVelocitiesOfTheWrongShapeAreRefused) {
  const auto model = model_of(validation_wing(8, 4));
  Solver solver(model, Options{});
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(10.0, 2.0 * kDeg);
  const std::size_t n = model->bodies()[0].surfaces[0].node_count();
  s.bodies[0].surface_node_velocities = {std::vector<Vector3>(n - 1, Vector3::Zero())};
  EXPECT_THROW(solver.solve_steady(ws, s), std::invalid_argument);
  s.bodies[0].surface_node_velocities = {std::vector<Vector3>(n, Vector3::Zero())};
  s.bodies[0].surface_node_velocities[0][3].x() = std::nan("");
  EXPECT_THROW(solver.solve_steady(ws, s), std::invalid_argument);
  s.bodies[0].surface_node_velocities = {std::vector<Vector3>(n, Vector3::Zero()), {}};
  EXPECT_THROW(solver.solve_steady(ws, s), std::invalid_argument);
  s.bodies[0].surface_node_velocities = {std::vector<Vector3>(n, Vector3::Zero())};
  EXPECT_NO_THROW(solver.solve_steady(ws, s));
}
