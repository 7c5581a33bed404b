// Scenes: several bodies in relative motion, and deformation of a body through the State.
#include <gtest/gtest.h>

#include "fixtures.h"
#include "vortexd/panel/sphere.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

Body sphere_body(double radius, int n) {
  Body b{"sphere", {make_sphere(radius, n)}, {}};
  b.reference.area = 3.14159 * radius * radius;
  return b;
}

}  // namespace

TEST(Scene, DistantBodiesDoNotInteractAndNearOnesDo) {
  Options options;
  const Body wing = validation_wing(16, 10);
  Solver alone(model_of(wing), options);
  Workspace alone_ws = alone.make_workspace();
  State s = alone.initial_state();
  s.wind = wind_at(20.0, 6.0 * kDeg);
  alone.solve_steady(alone_ws, s);
  const auto single = compute_loads(alone.model(), s, options.density)[0];

  auto pair_loads = [&](double gap, bool steady) {
    auto model = std::make_shared<const Model>(std::vector<Body>{wing, sphere_body(0.5, 8)});
    Solver solver(model, options);
    Workspace ws = solver.make_workspace();
    State t = solver.initial_state();
    t.wind = wind_at(20.0, 6.0 * kDeg);
    t.bodies[1].pose.position = Vector3(0.5, 0.0, gap);
    if (steady) solver.solve_steady(ws, t);
    else for (int k = 0; k < 3; ++k) solver.step(ws, t, 0.01);
    return compute_loads(solver.model(), t, options.density);
  };
  const auto far = pair_loads(1000.0, true);
  EXPECT_NEAR(far[0].CL(), single.CL(), 1e-6);
  EXPECT_NEAR(far[1].force.norm(), 0.0, 1e-6 * single.force.norm());  // d'Alembert
  const auto near = pair_loads(1.0, true);
  EXPECT_GT(std::abs(near[0].CL() - single.CL()), 1e-3);  // the sphere above changes the lift
  EXPECT_GT(near[1].force.norm(), 1e-3 * single.force.norm());
  const auto moving = pair_loads(1.0, false);
  EXPECT_TRUE(std::isfinite(moving[0].CL()));
}

TEST(Scene, TwoBodySolveIsReproducibleAndSeesTheOtherBodysMotion) {
  // Cross-body blocks are recomputed per solve: a second solver gives the same bits, and the
  // velocity of the second body enters through its sources.
  Options options;
  auto model = std::make_shared<const Model>(
      std::vector<Body>{validation_wing(16, 10), sphere_body(0.4, 6)});
  Solver solver(model, options);
  Workspace ws = solver.make_workspace();
  State a = solver.initial_state();
  a.wind = wind_at(20.0, 4.0 * kDeg);
  a.bodies[1].pose.position = Vector3(0.3, 1.0, 0.8);
  a.bodies[1].velocity = Vector3(0.0, 0.0, -5.0);
  State b = a;
  b.bodies[1].pose.position = Vector3(0.3, 1.0, 0.8);
  solver.solve_steady(ws, a);
  Solver other(model, options);
  Workspace other_ws = other.make_workspace();
  other.solve_steady(other_ws, b);
  EXPECT_EQ(compute_loads(*model, a, 1.225)[0].force, compute_loads(*model, b, 1.225)[0].force);
  // The moving sphere's sources differ from a sphere at rest.
  State c = b;
  c.bodies[1].velocity.setZero();
  other.solve_steady(other_ws, c);
  EXPECT_GT((compute_loads(*model, c, 1.225)[1].force - compute_loads(*model, b, 1.225)[1].force).norm(),
            1e-3);
}

TEST(Scene, DeformationThroughTheStateAndBack) {
  Options options;
  const Body wing = validation_wing(16, 10);
  Solver solver(model_of(wing), options);
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(20.0, 5.0 * kDeg);
  solver.solve_steady(ws, s);
  const auto rest = compute_loads(solver.model(), s, options.density)[0];
  // Camber the wing by bending the rear half down (a flap), through State::surface_nodes.
  std::vector<Vector3> nodes = wing.surfaces[0].nodes();
  for (auto& x : nodes)
    if (x.x() > 0.7) x.z() -= 0.1 * (x.x() - 0.7);
  State d = s;
  d.bodies[0].surface_nodes = {nodes};
  solver.solve_steady(ws, d);
  const auto flapped = compute_loads(solver.model(), d, options.density)[0];
  EXPECT_GT(flapped.CL(), rest.CL() + 0.02);  // a trailing-edge-down flap adds lift
  // Back to the rest shape: the same bits as before the deformation (the cache follows the
  // geometry; a fresh state has the same, empty, warm start as the first solve).
  State fresh = solver.initial_state();
  fresh.wind = s.wind;
  solver.solve_steady(ws, fresh);
  EXPECT_EQ(compute_loads(solver.model(), fresh, options.density)[0].force, rest.force);
}
