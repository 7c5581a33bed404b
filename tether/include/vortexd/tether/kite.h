// The kite on its tether (../shared/KITE.md, "Kite dynamics"): the lumped-mass tether of
// tether.h with the kite's mass on the top node and the kite's yaw as two more states.
//
// Model
// - The kite is a point mass on the top tether node N (TetherParams::end_mass is set to
//   KiteParams::mass; whatever the caller put there is replaced). Its attitude has no dynamics
//   of its own in roll and pitch: the body axis y_b is the direction of the last tether segment,
//   y_b = (p_N - p_{N-1}) / |p_N - p_{N-1}|.
// - Yaw (rotation about y_b) is a state. Its zero is the "nose up" attitude: with the reference
//   axes e_up = unit(z - (z . y_b) y_b) (towards the zenith, in the plane normal to y_b),
//   x_0 = -e_up and z_0 = x_0 x y_b, the body axes are the right-handed rotation of (x_0, y_b,
//   z_0) about y_b by the yaw angle psi:
//       x_b = cos(psi) x_0 - sin(psi) z_0,   z_b = sin(psi) x_0 + cos(psi) z_0.
//   So at psi = 0 the chord runs from the leading edge (towards the zenith) down to the trailing
//   edge (x_b = -e_up), the span z_b is horizontal, and psi > 0 turns the nose (-x_b) to the
//   right seen from the anchor. Undefined when y_b is vertical (the zenith).
// - Angular velocity (KITE.md): omega = y_b x dy_b/dt + r y_b, r the yaw rate (the component of
//   omega along y_b), dy_b/dt = (I - y_b y_b^T) (v_N - v_{N-1}) / |p_N - p_{N-1}|. The yaw angle
//   follows from r by d psi / dt = r - tau, where tau is the rotation rate of the reference axes
//   about y_b (tau = (z . y_b) (dy_b/dt . (e_up x y_b)) / |z - (z . y_b) y_b|), so that the
//   body axes above rotate with exactly omega.
// - Forces on node N: the tether's own (tension, damping, drag, gravity on the node mass), the
//   aerodynamic force F_a (pressure loads from the panel method, world frame, held over a
//   co-simulation step, constant or as a ramp F_a + (t - t_0) dF_a/dt: set_aerodynamic_load)
//   and the empirical parasitic drag
//       F_p = 1/2 rho C_D0 S_ref |v_a| v_a,   v_a = wind - v_N
//   (evaluated at every right-hand side call, so it is integrated implicitly with the tether).
// - Yaw: I_yaw dr/dt = M_y, the aerodynamic moment about y_b through the attachment point (set
//   with the force, held over the step). Nothing else acts on yaw: the aerodynamic yaw damping
//   comes from the panel method through r in omega.
// - Added mass (optional, set_added_mass): the fluid's reaction to acceleration, F = -B dq/dt,
//   as a 4 x 7 matrix B from the generalised velocity q = (v_{N-1}, v_N, r) (world frame) to
//   the generalised aerodynamic load (force on node N [world frame], yaw moment). v_{N-1}
//   enters because the kite's attitude follows the last segment: its angular velocity depends on
//   v_N - v_{N-1}. With B, nodes N-1, N and the yaw obey
//       m_{N-1} dv_{N-1}/dt                     = F_{N-1}
//       m_N dv_N/dt + B_F dq/dt                 = F_N + F_a + F_p
//       I_yaw dr/dt + B_M dq/dt                 = M_y
//   (F_{N-1}, F_N: the tether's forces on those nodes: tension, damping, drag, gravity), one
//   7 x 7 linear system per right-hand side. This is how a partitioned co-simulation keeps the
//   fluid's added mass implicit: the caller hands in an aerodynamic load from which it has
//   removed the added-mass reaction (see client/kite/include/vortexd/kite/cosimulation.h).
//   B = 0 (the default) is the plain model. With N = 1 the v_{N-1} columns are unused.
// - State y (size 6N + 2): the tether state of tether.h (positions, then velocities of nodes
//   1..N, world frame), then psi [rad] and r [rad/s].
#pragma once

#include "vortexd/tether/cvode.h"
#include "vortexd/tether/tether.h"

#include <Eigen/Core>
#include <Eigen/LU>

namespace vortexd::tether {

struct KiteParams {
  double mass = 6.0;                 // kite mass [kg] (paper), on the top tether node
  double yaw_inertia = 5.0;          // [kg m^2] (paper)
  double parasitic_drag_coefficient = 0.1;  // C_D0 (KITE.md)
  double reference_area = 18.17;     // S_ref of the parasitic drag [m^2] (KITE.md: S_p)
};

// Body axes of the kite in the world frame, and its angular velocity.
struct KiteFrame {
  Eigen::Vector3d x_b, y_b, z_b;     // unit, right-handed
  Eigen::Vector3d omega;             // angular velocity [rad/s], world frame
  Eigen::Matrix3d R;                 // columns x_b, y_b, z_b: body -> world
  double reference_rate = 0.0;       // tau [rad/s] (header comment)
};

class KiteSystem {
 public:
  // Throws std::invalid_argument for a non-positive mass, inertia or area, a negative C_D0, or
  // what Tether's constructor refuses.
  KiteSystem(TetherParams tether, KiteParams kite);

  const Tether& tether() const { return tether_; }
  const KiteParams& params() const { return kite_; }
  int state_size() const { return tether_.state_size() + 2; }
  int yaw_index() const { return tether_.state_size(); }
  int yaw_rate_index() const { return tether_.state_size() + 1; }
  // psi [rad] and r [rad/s] of state y.
  double yaw(const Eigen::VectorXd& y) const { return y(yaw_index()); }
  double yaw_rate(const Eigen::VectorXd& y) const { return y(yaw_rate_index()); }
  // The generalised velocity q = (v_{N-1}, v_N, r) of the added mass (header comment) at state
  // y (v_0 = 0 for N = 1), and y with q changed by dq (its v_{N-1} part ignored for N = 1).
  using GeneralisedVelocity = Eigen::Matrix<double, 7, 1>;
  GeneralisedVelocity generalised_velocity(const Eigen::VectorXd& y) const;
  void add_to_generalised_velocity(Eigen::VectorXd& y, const GeneralisedVelocity& dq) const;

  // The aerodynamic force (world frame, N) on the kite and its moment about y_b (N m), held
  // until the next call: constant, or with rates (N/s, N m/s) the ramp force + (t - t0) rate
  // (the rhs's t).
  void set_aerodynamic_load(const Eigen::Vector3d& force, double yaw_moment,
                            const Eigen::Vector3d& force_rate = Eigen::Vector3d::Zero(),
                            double yaw_moment_rate = 0.0, double t0 = 0.0);
  const Eigen::Vector3d& aerodynamic_force() const { return aero_force_; }
  // The added-mass matrix B of the header comment, held until the next call. Throws
  // std::invalid_argument if it is not finite or makes the effective mass matrix singular
  // (reciprocal condition number below 1e-12).
  using AddedMass = Eigen::Matrix<double, 4, 7>;
  void set_added_mass(const AddedMass& B);
  const AddedMass& added_mass() const { return added_; }
  double aerodynamic_yaw_moment() const { return aero_yaw_moment_; }
  const Eigen::Vector3d& aerodynamic_force_rate() const { return aero_force_rate_; }
  double aerodynamic_yaw_moment_rate() const { return aero_yaw_moment_rate_; }
  double aerodynamic_load_time() const { return aero_t0_; }

  // Kite position and velocity (the top node), and its frame.
  Eigen::Vector3d position(const Eigen::VectorXd& y) const;
  Eigen::Vector3d velocity(const Eigen::VectorXd& y) const;
  KiteFrame frame(const Eigen::VectorXd& y) const;
  // The parasitic drag F_p at state y.
  Eigen::Vector3d parasitic_drag(const Eigen::VectorXd& y) const;
  // The tether part of y.
  Eigen::VectorXd tether_state(const Eigen::VectorXd& y) const { return y.head(tether_.state_size()); }
  // Tension (T_eff) of the bottom (anchor) and top (kite) segments [N].
  double anchor_tension(const Eigen::VectorXd& y) const;
  double kite_tension(const Eigen::VectorXd& y) const;

  // ydot = f(t, y). Throws std::invalid_argument for a wrong size (the Integrator turns that into
  // a CvodeError; the rhs from make_rhs() returns 0).
  void rhs(double t, const Eigen::VectorXd& y, Eigen::VectorXd& ydot) const;
  // Refers to *this (keep it alive); reads the aerodynamic load at every call.
  Integrator::Rhs make_rhs() const;

  // A state with the tether straight from the anchor towards the direction of elevation
  // `elevation` and azimuth `azimuth` (rad; azimuth 0 is downwind, +x; positive towards +y),
  // stretched length `length`, at rest, with yaw `yaw` and no yaw rate.
  Eigen::VectorXd straight_state(double elevation, double azimuth, double length,
                                 double yaw = 0.0) const;

 private:
  Tether tether_;
  KiteParams kite_;
  Eigen::Vector3d aero_force_ = Eigen::Vector3d::Zero();
  double aero_yaw_moment_ = 0.0;
  Eigen::Vector3d aero_force_rate_ = Eigen::Vector3d::Zero();
  double aero_yaw_moment_rate_ = 0.0;
  double aero_t0_ = 0.0;
  AddedMass added_ = AddedMass::Zero();
  Eigen::Matrix<double, 7, 7> inverse_mass_;  // of the 7 x 7 system in the header comment
};

}  // namespace vortexd::tether
