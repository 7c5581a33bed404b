// The steering simulator: see steering_simulator.h.
#include "steering_simulator.h"

#include <algorithm>

namespace vortexd::kite::detail {

SteeringSimulator::SteeringSimulator(const CosimOptions& options, const tether::KiteSystem& system,
                                     Coupling& coupling)
    : options_(options),
      system_(system),
      coupling_(coupling),
      controller_(options.path, options.gains) {}

void SteeringSimulator::step(double t, double h) {
  const CosimOptions& o = options_;
  const Eigen::VectorXd& y = coupling_.kite_state;
  const tether::KiteFrame f = system_.frame(y);
  const double r = system_.yaw_rate(y);
  state_.control = controller_.update(state_.controller, system_.position(y), f.x_b, r);
  switch (o.steering) {
    case Steering::kParked: state_.command = 0; break;
    case Steering::kConstant: state_.command = std::clamp(o.constant_u, -1.0, 1.0); break;
    case Steering::kPath: state_.command = t >= o.controller_start ? state_.control.u : 0.0; break;
  }
  if (held(o, t)) state_.command = 0.0;  // no steering while the kite is held
  // The actuator moves towards the command, du/dt = clamp((u_cmd - u) / tau, -rate, rate)
  // (explicit Euler; h <= tau / 10 in use), and the session gets the shape at t + h, where
  // it evaluates the loads: its -rho dmu/dt then sees (u(t+h) - u(t)) / h, the true rate,
  // whatever the previous step's length was.
  const double rate = std::clamp((state_.command - state_.u) / o.actuator_time_constant,
                                 -o.actuator_max_rate, o.actuator_max_rate);
  const double before = state_.u;
  state_.u = std::clamp(state_.u + h * rate, -1.0, 1.0);
  coupling_.u = state_.u;
  // The shape's mean rate over the step, (u(t + h) - u(t)) / h: the panels move with the
  // velocity that takes them from their last solved position to this one.
  coupling_.u_rate = (state_.u - before) / h;
}

}  // namespace vortexd::kite::detail
