// The steering simulator of the co-simulation (cosimulation.h, step 2). Private to vortexd_kite.
//
// Over [t, t + h]: the command u_cmd from the controller (or parked: 0, or the constant input;
// 0 before controller_start and while the kite is held), evaluated on the kite state of the
// coupling (y(t + h), which the kite-tether simulator has just advanced; y(t) in the order
// before ode_before_aero); then the actuator du/dt = clamp((u_cmd - u) / tau, -rate, rate)
// (CosimOptions), explicit Euler from u(t) to u(t + h), clamped to [-1, 1]. It hands the coupling
// u(t + h) and the step's mean rate (u(t + h) - u(t)) / h. It takes no part in the linearity test.
#pragma once

#include "coupling.h"
#include "vortexd/cosim/master.h"
#include "vortexd/kite/controller.h"
#include "vortexd/kite/cosimulation.h"
#include "vortexd/tether/kite.h"

namespace vortexd::kite::detail {

class SteeringSimulator final : public cosim::Simulator {
 public:
  /// Everything the simulator carries from one step to the next.
  struct State {
    Controller::Memory controller;  ///< the controller's memory
    double u = 0;                   ///< actuator amplitude: u(t) before a step, u(t + h) after
    double command = 0;             ///< u_cmd of the last step
    Controller::Output control;     ///< the controller's last evaluation
  };

  /// Keeps references to all three arguments (keep them alive). Throws std::invalid_argument
  /// for bad path or gains (Controller).
  SteeringSimulator(const CosimOptions& options, const tether::KiteSystem& system,
                    Coupling& coupling);

  const State& current() const { return state_; }

  void save() override { saved_ = state_; }
  void restore() override { state_ = saved_; }
  void step(double t, double h) override;
  Eigen::VectorXd state() const override { return {}; }
  Eigen::VectorXd derivative() const override { return {}; }

 private:
  const CosimOptions& options_;
  const tether::KiteSystem& system_;
  Coupling& coupling_;
  const Controller controller_;
  State state_, saved_;
};

}  // namespace vortexd::kite::detail
