// What the three simulators of the co-simulation (cosimulation.h) hand each other within one
// master step [t, t + h]. Private to vortexd_kite.
//
// The master steps them in the order steering, aerodynamics, kite-tether, and each one reads
// only what the ones before it wrote in the same step, or (the kite-tether state) what the
// kite-tether simulator left at t:
//   kite-tether  -> steering, aerodynamics: the kite-tether state y(t);
//   steering     -> aerodynamics:           the steering amplitude u(t + h) and its rate;
//   aerodynamics -> kite-tether:            the load the ODE holds over the step.
// Every field is written before it is read in a step, so a Coupling holds no state of its own
// and is not part of any checkpoint; the kite-tether simulator rewrites `kite_state` when it
// is restored.
#pragma once

#include <chrono>

#include <Eigen/Core>

#include "vortexd/kite/cosimulation.h"
#include "vortexd/tether/kite.h"

namespace vortexd::kite::detail {

/// The aerodynamic load held by the kite-tether ODE over a step (tether/kite.h): the pressure
/// force on the kite (W, N) and its moment about y_b (N m), both with the added-mass reaction
/// taken out, and the added-mass matrix B (world frame) the ODE carries as mass instead.
struct OdeLoad {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  double yaw_moment = 0;
  tether::KiteSystem::AddedMass added_mass = tether::KiteSystem::AddedMass::Zero();
};

struct Coupling {
  /// The kite-tether state at t (tether/kite.h, size KiteSystem::state_size()).
  Eigen::VectorXd kite_state;
  /// The steering shape the session gets for the step: u(t + h) in [-1, 1], and the mean rate
  /// (u(t + h) - u(t)) / h [1/s] (handed on only with CosimOptions::steering_rate).
  double u = 0;
  double u_rate = 0;
  /// The load for the kite-tether ODE, from the session's answer at t + h.
  OdeLoad load;
};

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Whether the kite is held still at time t (CosimOptions::hold_time).
inline bool held(const CosimOptions& o, double t) { return t < o.hold_time - 1e-12; }

}  // namespace vortexd::kite::detail
