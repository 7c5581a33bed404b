// The kite-tether simulator: see kite_tether_simulator.h.
#include "kite_tether_simulator.h"

#include <stdexcept>
#include <string>

namespace vortexd::kite::detail {

KiteTetherSimulator::KiteTetherSimulator(const CosimOptions& options, tether::KiteSystem& system,
                                         Coupling& coupling, Timing& timing,
                                         const Eigen::VectorXd& y0, const OdeLoad& load0)
    : options_(options),
      system_(system),
      coupling_(coupling),
      timing_(timing),
      integrator_(system.state_size(), system.make_rhs(), options.cvode) {
  system_.set_aerodynamic_load(load0.force, load0.yaw_moment);
  integrator_.reset(0.0, y0);
  coupling_.kite_state = integrator_.y();
}

void KiteTetherSimulator::hold(const OdeLoad& load) {
  system_.set_added_mass(load.added_mass);
  system_.set_aerodynamic_load(load.force, load.yaw_moment, load.force_rate, load.yaw_moment_rate,
                               load.t0);
}

void KiteTetherSimulator::save() {
  const auto t0 = Clock::now();
  // A step starts: from here on the ODE holds the coupling's load (with ode_before_aero, the
  // load the session answered at the end of the last step, for the state now; otherwise the
  // one it already holds), so that derivative() is the derivative the coming step starts with.
  hold(coupling_.load);
  saved_.ode = integrator_.checkpoint();
  saved_.load.force = system_.aerodynamic_force();
  saved_.load.yaw_moment = system_.aerodynamic_yaw_moment();
  saved_.load.force_rate = system_.aerodynamic_force_rate();
  saved_.load.yaw_moment_rate = system_.aerodynamic_yaw_moment_rate();
  saved_.load.t0 = system_.aerodynamic_load_time();
  saved_.load.added_mass = system_.added_mass();
  timing_.cvode += seconds_since(t0);
}

void KiteTetherSimulator::restore() {
  const auto t0 = Clock::now();
  integrator_.restore(saved_.ode);
  hold(saved_.load);
  coupling_.kite_state = integrator_.y();
  timing_.cvode += seconds_since(t0);
}

void KiteTetherSimulator::step(double t, double h) {
  const auto t0 = Clock::now();
  hold(coupling_.load);
  if (held(options_, t)) {
    // Held still: the state does not change; the integrator's clock moves on.
    integrator_.reset(t + h, integrator_.y());
  } else {
    integrator_.advance(t + h);
  }
  const Eigen::VectorXd& y = integrator_.y();
  const double speed = system_.velocity(y).norm();
  if (!y.allFinite() || speed > options_.max_speed)
    throw std::runtime_error("co-simulation diverged at t = " + std::to_string(t + h) +
                             " s: kite speed " + std::to_string(speed) + " m/s exceeds max_speed");
  coupling_.kite_state = y;
  timing_.cvode += seconds_since(t0);
}

Eigen::VectorXd KiteTetherSimulator::derivative() const {
  if (held(options_, integrator_.t())) return Eigen::VectorXd::Zero(integrator_.y().size());
  Eigen::VectorXd ydot;
  system_.rhs(integrator_.t(), integrator_.y(), ydot);
  return ydot;
}

}  // namespace vortexd::kite::detail
