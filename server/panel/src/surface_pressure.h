// Surface velocity, dmu/dt and pressure of a solved system (internal header).
//
// - Gradient of mu on the surface: least squares over each panel's vertex neighbours, never
//   across a trailing edge or a patch boundary (BodyCache::gradient, gradient_weights), in the
//   panel's tangent frame (l, m).
// - Surface velocity relative to the panel (options.solver.surface_velocity, options.h):
//   kMaskew  v = vt + grad(mu),
//   kMarcov  v = vt + w_t + grad(mu) / 2, w_t the tangential part of the principal-value
//            velocity induced by every panel and the wake at the collocation point;
//   vt the tangential part of the kinematic velocity vkin (assembly.h).
// - dmu/dt: the backward difference (mu - (previous + correction)) / dt at fixed body-frame
//   panels, the correction taking out a remeshing of the wake (linear_solve.h); zero without a
//   previous solution (a steady solve, the first step).
// - Pressure, unsteady Bernoulli in the body frame: p - p_inf = rho/2 (|vkin|^2 - |v|^2)
//   - rho dmu/dt.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "assembly.h"
#include "engine.h"

namespace vortexd::panel::detail {

struct DoubletRate {
  Eigen::VectorXd rate;     ///< dmu/dt per panel, m^2/s^2
  Eigen::VectorXd carried;  ///< *previous + correction: the next step's State::previous_doublet
  double dt = 0.0;          ///< the next step's State::previous_dt (0: no history)
};

/// Body-fixed dmu/dt at the latest solve. carried = *previous + correction (a correction of
/// size n: the response to the wake's remeshing since previous was solved). With order 2 and a
/// history (before: the solve before previous, carried onto previous's wake; before_dt > 0)
/// the variable-step BDF2 formula over mu, carried and before + correction; otherwise
/// (mu - carried) / dt. Zero rate and no history when previous is null or of another size, or
/// dt <= 0.
DoubletRate doublet_rate(const Eigen::VectorXd& mu, const Eigen::VectorXd* previous,
                         const Eigen::VectorXd& correction, double dt,
                         const Eigen::VectorXd& before, double before_dt, int order);

/// Marcov's w_t at every collocation point (W, m/s): the cached self-influence velocities, the
/// Kutta rows (strength mu_upper - mu_lower), the frozen wake rows (system.wake_velocity) and,
/// with several bodies, the other bodies' panels; tangential part only.
std::vector<Vector3> marcov_tangential_velocity(const Context& ctx, const World& world,
                                                const WakePanels& wake, const System& system,
                                                const Eigen::VectorXd& sigma,
                                                const Eigen::VectorXd& mu);

/// Fills state.surface_velocity, state.dphi_dt (= dmu_dt) and state.pressure (n each) from the
/// doublets mu. w_t: Marcov's tangential velocity (ignored for Maskew). Needs the caches of the
/// state's shape (update_caches).
void surface_pressure(const Context& ctx, const World& world, const Sources& sources,
                      const Eigen::VectorXd& mu, const std::vector<Vector3>& w_t,
                      Eigen::VectorXd dmu_dt, State& state);

}  // namespace vortexd::panel::detail
