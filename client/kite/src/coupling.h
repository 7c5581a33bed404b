// What the three simulators of the co-simulation (cosimulation.h) hand each other within one
// master step [t, t + h]. Private to vortexd_kite.
//
// The master steps them in the order kite-tether, steering, aerodynamics (ode_before_aero;
// the order before was steering, aerodynamics, kite-tether), and each one reads what the ones
// before it wrote in the same step, or what was left at the end of the last step:
//   kite-tether  -> steering, aerodynamics: the kite-tether state y(t + h);
//   steering     -> aerodynamics:           the steering amplitude u(t + h) and its rate;
//   aerodynamics -> kite-tether:            the load the ODE holds over the next step.
// The load crosses a step boundary, so it is part of the aerodynamics simulator's State (its
// `published` load, handed on again by restore()); the other fields are written before they are
// read in a step, and the kite-tether simulator rewrites `kite_state` when it is restored.
#pragma once

#include <chrono>

#include <Eigen/Core>

#include "vortexd/kite/cosimulation.h"
#include "vortexd/tether/kite.h"

namespace vortexd::kite::detail {

/// The aerodynamic load held by the kite-tether ODE over a step (tether/kite.h): the pressure
/// force on the kite (W, N) and its moment about y_b (N m), both with the added-mass reaction
/// taken out, constant or as a ramp, and the added-mass matrix B (world frame) the ODE carries
/// as mass instead.
struct OdeLoad {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  double yaw_moment = 0;
  /// The ramp of a first-order hold: the load at time t is force + (t - t0) force_rate (and the
  /// same for the moment); zero rates hold it constant.
  Eigen::Vector3d force_rate = Eigen::Vector3d::Zero();
  double yaw_moment_rate = 0;
  double t0 = 0;
  tether::KiteSystem::AddedMass added_mass = tether::KiteSystem::AddedMass::Zero();
};

struct Coupling {
  /// The kite-tether state at t + h (at t in the order before; tether/kite.h, size
  /// KiteSystem::state_size()).
  Eigen::VectorXd kite_state;
  /// The steering shape the session gets for the step: u(t + h) in [-1, 1], and the mean rate
  /// (u(t + h) - u(t)) / h [1/s] (handed on only with CosimOptions::steering_rate).
  double u = 0;
  double u_rate = 0;
  /// The load for the kite-tether ODE, from the session's answer at the end of the last step
  /// (in the order before: of this step).
  OdeLoad load;
};

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Whether the kite is held still at time t (CosimOptions::hold_time).
inline bool held(const CosimOptions& o, double t) { return t < o.hold_time - 1e-12; }

}  // namespace vortexd::kite::detail
