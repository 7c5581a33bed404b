// The aerodynamics simulator: see aerodynamics_simulator.h.
#include "aerodynamics_simulator.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

namespace vortexd::kite::detail {

AerodynamicsSimulator::AerodynamicsSimulator(client::Session session, const CosimOptions& options,
                                             const tether::KiteSystem& system, Coupling& coupling,
                                             Timing& timing, State initial)
    : session_(std::move(session)),
      options_(options),
      system_(system),
      coupling_(coupling),
      timing_(timing),
      state_(std::move(initial)) {
  coupling_.load = state_.published;  // what the ODE holds until the first answer
}

void AerodynamicsSimulator::save() {
  const auto t0 = Clock::now();
  saved_.step_index = session_.step_index();
  saved_.state = state_;
  timing_.aero_rpc += seconds_since(t0);
}

void AerodynamicsSimulator::restore() {
  const auto t0 = Clock::now();
  // The probes of measure_added_mass restore their own checkpoint, so the session has moved
  // only by the step() since save(), if any.
  if (session_.step_index() != saved_.step_index) session_.restore_before_step(saved_.step_index);
  state_ = saved_.state;
  if (options_.ode_before_aero) coupling_.load = state_.published;
  timing_.aero_rpc += seconds_since(t0);
}

/// The kinematics handed to the session at kite state y with q perturbed by dq (tether/kite.h),
/// and the steering shape u (rate u_rate, handed on with steering_rate only).
client::BodyKinematics AerodynamicsSimulator::kinematics(const Eigen::VectorXd& y0, double u,
                                                         double u_rate,
                                                         const GeneralisedVelocity& dq) const {
  Eigen::VectorXd y = y0;
  system_.add_to_generalised_velocity(y, dq);
  const tether::KiteFrame f = system_.frame(y);
  client::BodyKinematics k;
  k.position = system_.position(y);
  k.velocity = system_.velocity(y);
  k.angular_velocity = f.omega;
  k.attitude = Eigen::Quaterniond(f.R).normalized();
  k.mode_amplitudes["steering"] = u;
  if (options_.steering_rate) k.mode_rates["steering"] = u_rate;
  return k;
}

/// Generalised loads (F in W, M . y_b) of one probe step of length h from the current session
/// state with the kinematics k; the session is restored to `checkpoint` afterwards.
Eigen::Vector4d AerodynamicsSimulator::probe(const client::BodyKinematics& k,
                                             const Eigen::Vector3d& y_b, double h,
                                             const std::string& checkpoint) {
  session_.set_body("kite", k);
  const client::StepResult r = session_.step(h);
  session_.restore(checkpoint);
  Eigen::Vector4d g;
  g.head<3>() = r.loads.at(0).force;
  g(3) = r.loads.at(0).moment.dot(y_b);
  return g;
}

/// The added-mass matrix of the panel method at the current state and steering amplitude
/// u_probe: the load response to a change of q over one short step, B e_k = -h dLoad / delta,
/// with q perturbed along the body axes (v_{N-1}, v_N: 1 cm/s) and in r (0.01 rad/s); rows
/// are then expressed in B too. Every probe starts from the same checkpoint with the same
/// shape (still: no rate), so the shape change to u_probe cancels in the differences.
AerodynamicsSimulator::AddedMass AerodynamicsSimulator::measure_added_mass(double t,
                                                                           double u_probe) {
  const Eigen::VectorXd& y = coupling_.kite_state;
  const tether::KiteFrame f = system_.frame(y);
  constexpr double h = 1e-3, dv = 1e-2, dr = 1e-2;
  const std::string c = session_.save();
  const GeneralisedVelocity none = GeneralisedVelocity::Zero();
  const Eigen::Vector4d base = probe(kinematics(y, u_probe, 0.0, none), f.y_b, h, c);
  AddedMass B = AddedMass::Zero();
  const int first = system_.tether().segments() >= 2 ? 0 : 3;
  for (int k = first; k < 7; ++k) {
    GeneralisedVelocity dq = GeneralisedVelocity::Zero();
    const double d = k == 6 ? dr : dv;
    if (k < 3) dq.head<3>() = d * f.R.col(k);
    else if (k < 6) dq.segment<3>(3) = d * f.R.col(k - 3);
    else dq(6) = d;
    B.col(k) = -(probe(kinematics(y, u_probe, 0.0, dq), f.y_b, h, c) - base) * h / d;
  }
  session_.restore(c, /*discard=*/true);  // back to where we were; drop the probes' checkpoint
  B.topRows<3>() = f.R.transpose() * B.topRows<3>().eval();
  if (std::getenv("VORTEXD_KITE_DEBUG")) {
    Eigen::IOFormat f6(4, 0, " ", "\n");
    std::fprintf(stderr, "added mass at t = %.4f, u = %.3f:\n", t, u_probe);
    std::cerr << B.format(f6) << "\n";
  }
  return B;
}

/// The table of B over the steering amplitude (the shape is what B depends on most).
void AerodynamicsSimulator::estimate_added_mass(double t) {
  const int n = std::max(2, options_.added_mass_samples);
  added_table_.clear();
  for (int i = 0; i < n; ++i) {
    const double uk = -1.0 + 2.0 * i / (n - 1);
    added_table_.push_back(measure_added_mass(t, uk));
  }
  added_ready_ = true;
}

/// B (body frame) at steering amplitude u, interpolated linearly in the table.
AerodynamicsSimulator::AddedMass AerodynamicsSimulator::added_body(double u) const {
  const int n = static_cast<int>(added_table_.size());
  if (n == 0) return AddedMass::Zero();
  const double x = (std::clamp(u, -1.0, 1.0) + 1.0) / 2.0 * (n - 1);
  const int i = std::min(n - 2, static_cast<int>(std::floor(x)));
  const double w = x - i;
  return (1 - w) * added_table_[i] + w * added_table_[i + 1];
}

/// B in the world frame at the attitude R (body -> world) and steering amplitude u.
AerodynamicsSimulator::AddedMass AerodynamicsSimulator::added_world(const Eigen::Matrix3d& R,
                                                                    double u) const {
  AddedMass B = added_body(u);
  B.topRows<3>() = R * B.topRows<3>().eval();
  B.leftCols<3>() = B.leftCols<3>().eval() * R.transpose();
  B.middleCols<3>(3) = B.middleCols<3>(3).eval() * R.transpose();
  return B;
}

void AerodynamicsSimulator::step(double t, double h) {
  const auto t0 = Clock::now();
  const Eigen::VectorXd& y = coupling_.kite_state;
  // The session's first solve has no previous one, so no dmu/dt and no added-mass reaction:
  // measure B from the second step on, and hand no lag to the first.
  const bool first = session_.step_index() == 0;
  if (options_.implicit_added_mass && !held(options_, t) && !first &&
      (!added_ready_ || (options_.added_mass_update > 0 && t >= next_estimate_))) {
    estimate_added_mass(t);
    next_estimate_ = t + options_.added_mass_update;
  }
  const client::BodyKinematics k =
      kinematics(y, coupling_.u, coupling_.u_rate, GeneralisedVelocity::Zero());
  const GeneralisedVelocity q = system_.generalised_velocity(y);
  // The generalised acceleration the session saw: (q_n - q_{n-1}) / h_n.
  const GeneralisedVelocity lag =
      first ? GeneralisedVelocity::Zero() : GeneralisedVelocity((q - state_.q_previous) / h);
  state_.q_previous = q;
  const client::StepResult r = session_.step(h, {{"kite", k}});
  state_.loads = r.loads.at(0);
  state_.iterations = r.iterations;
  timing_.aero_solver += r.wall_time;
  timing_.aero_rpc += seconds_since(t0);
  ++timing_.steps_attempted;
  // The session's load contains the added-mass reaction -B lag to the velocity change it saw;
  // put it back and let the ODE carry B as mass instead (kite.h), so that the added mass is
  // implicit and the coupling stable for any ratio of added to kite mass.
  const tether::KiteFrame f = system_.frame(y);
  const AddedMass B = added_world(f.R, coupling_.u);
  const Eigen::Vector4d back = B * lag;
  coupling_.load.added_mass = B;
  coupling_.load.force = state_.loads.force + back.head<3>();
  coupling_.load.yaw_moment = state_.loads.moment.dot(f.y_b) + back(3);
  if (options_.ode_before_aero) {
    // The load at t + h, held over the next step: with load_extrapolation as the ramp through
    // this load and the last one (a first-order hold), else constant.
    const OdeLoad& last = state_.published;
    const double since = t + h - last.t0;
    coupling_.load.t0 = t + h;
    coupling_.load.force_rate.setZero();
    coupling_.load.yaw_moment_rate = 0.0;
    if (options_.load_extrapolation && !first && since > 0) {
      coupling_.load.force_rate = (coupling_.load.force - last.force) / since;
      coupling_.load.yaw_moment_rate = (coupling_.load.yaw_moment - last.yaw_moment) / since;
    }
  }
  state_.published = coupling_.load;
}

}  // namespace vortexd::kite::detail
