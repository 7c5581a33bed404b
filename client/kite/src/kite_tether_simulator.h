// The kite-tether simulator of the co-simulation (cosimulation.h, step 1): the ODE of
// tether/kite.h integrated by CVODE. Private to vortexd_kite.
//
// Over [t, t + h]: the ODE holds the coupling's load (OdeLoad: force, yaw moment, added mass)
// and CVODE integrates from t to t + h; while the kite is held (hold_time) the state does not
// change and only the integrator's clock moves on. It hands the coupling the kite-tether state
// at t + h (and at the restored time after a restore). Its state() for the master's linearity
// test is the whole kite-tether state y (positions, velocities, yaw, yaw rate).
#pragma once

#include "coupling.h"
#include "vortexd/cosim/master.h"
#include "vortexd/kite/cosimulation.h"
#include "vortexd/tether/cvode.h"
#include "vortexd/tether/kite.h"

namespace vortexd::kite::detail {

class KiteTetherSimulator final : public cosim::Simulator {
 public:
  /// Everything the simulator carries from one step to the next: CVODE's saveable state and
  /// the load the ODE holds (the KiteSystem's, see tether/kite.h).
  struct State {
    tether::Integrator::State ode;  ///< (t, y)
    OdeLoad load;
  };

  /// Integrates `system` (keep it, options and the others alive) from (0, y0), with the load
  /// `load0` held until the first step; publishes y0 in the coupling.
  KiteTetherSimulator(const CosimOptions& options, tether::KiteSystem& system, Coupling& coupling,
                      Timing& timing, const Eigen::VectorXd& y0, const OdeLoad& load0);

  const Eigen::VectorXd& y() const { return integrator_.y(); }
  double t() const { return integrator_.t(); }

  /// A checkpoint (Integrator::checkpoint: CVODE restarts there) and a copy of the load.
  void save() override;
  void restore() override;
  /// Throws std::runtime_error if the state is not finite or the kite is faster than
  /// max_speed (diverged), tether::CvodeError for a CVODE failure, std::invalid_argument for
  /// an added mass that makes the ODE's mass matrix singular.
  void step(double t, double h) override;
  Eigen::VectorXd state() const override { return integrator_.y(); }
  /// dy/dt at the current state (0 while the kite is held).
  Eigen::VectorXd derivative() const override;

 private:
  void hold(const OdeLoad& load);

  const CosimOptions& options_;
  tether::KiteSystem& system_;
  Coupling& coupling_;
  Timing& timing_;
  tether::Integrator integrator_;
  State saved_;
};

}  // namespace vortexd::kite::detail
