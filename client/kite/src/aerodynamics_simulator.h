// The aerodynamics simulator of the co-simulation (cosimulation.h, step 3): the vortexd
// session. Private to vortexd_kite.
//
// Over [t, t + h]: one Step(h) RPC carrying the kite's pose, velocity and angular velocity at
// t + h (the coupling's kite state, which the kite-tether simulator has just advanced) and the
// steering shape of the coupling (the same bits as SetState then Step); the session answers the
// pressure loads at t + h. It hands the kite-tether ODE the load to hold over the next step
// (coupling.h, OdeLoad): with implicit_added_mass, the session's load with its added-mass
// reaction -B (q_n - q_{n-1}) / h_n put back, and B itself (cosimulation.h, "Added mass"); with
// load_extrapolation, as the ramp through this load and the last one. With ode_before_aero
// off (the order before) the kinematics are those at t and the load is held over this step.
//
// Checkpoint: the session's step index (no RPC) and a copy of State; restore() is one
// RestoreState(before_step) back to the session's state before the step taken since (the
// server keeps it with every step), none when no step was taken. The
// added-mass table is an estimate, not state: it is measured at the first released step (and
// every added_mass_update seconds) and kept through rollbacks, so a retried step does not
// measure it again.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "coupling.h"
#include "vortexd/client/client.h"
#include "vortexd/cosim/master.h"
#include "vortexd/kite/cosimulation.h"
#include "vortexd/tether/kite.h"

namespace vortexd::kite::detail {

class AerodynamicsSimulator final : public cosim::Simulator {
 public:
  using AddedMass = tether::KiteSystem::AddedMass;
  using GeneralisedVelocity = tether::KiteSystem::GeneralisedVelocity;

  /// Everything the simulator carries from one step to the next, besides the session.
  struct State {
    client::Loads loads;           ///< the session's answer of the last step (W, at t + h)
    std::uint32_t iterations = 0;  ///< BiCGSTAB iterations of the last step
    /// q = (v_{N-1}, v_N, r) (tether/kite.h) of the kinematics handed to the last step.
    GeneralisedVelocity q_previous = GeneralisedVelocity::Zero();
    /// The load handed to the coupling at the last step (with ode_before_aero, the load the
    /// ODE holds over the next step; restore() hands it on again).
    OdeLoad published;
  };

  /// Takes the session over; keeps references to the other arguments (keep them alive).
  /// `initial` is the state before the first step (its loads are what sample() shows then).
  AerodynamicsSimulator(client::Session session, const CosimOptions& options,
                        const tether::KiteSystem& system, Coupling& coupling, Timing& timing,
                        State initial);

  const State& current() const { return state_; }
  const client::Session& session() const { return session_; }
  client::Session& session() { return session_; }

  /// The step index / RestoreState(before_step) (client::Error on an RPC failure) and a copy
  /// of State.
  void save() override;
  void restore() override;
  /// Throws client::Error on an RPC failure.
  void step(double t, double h) override;
  Eigen::VectorXd state() const override { return {}; }
  Eigen::VectorXd derivative() const override { return {}; }

 private:
  struct Checkpoint {
    std::uint64_t step_index = 0;  ///< the session's step index at save()
    State state;
  };
  client::BodyKinematics kinematics(const Eigen::VectorXd& y, double u, double u_rate,
                                    const GeneralisedVelocity& dq) const;
  Eigen::Vector4d probe(const client::BodyKinematics& k, const Eigen::Vector3d& y_b, double h,
                        const std::string& checkpoint);
  AddedMass measure_added_mass(double t, double u_probe);
  void estimate_added_mass(double t);
  AddedMass added_body(double u) const;
  AddedMass added_world(const Eigen::Matrix3d& R, double u) const;

  client::Session session_;
  const CosimOptions& options_;
  const tether::KiteSystem& system_;
  Coupling& coupling_;
  Timing& timing_;
  State state_;
  Checkpoint saved_;
  // The added-mass table: B (tether/kite.h: q = (v_{N-1}, v_N, r) -> (F, M_y)) with force rows
  // and velocity columns in the body frame, at added_mass_samples amplitudes u = -1 .. 1.
  std::vector<AddedMass> added_table_;
  bool added_ready_ = false;
  double next_estimate_ = 0;
};

}  // namespace vortexd::kite::detail
