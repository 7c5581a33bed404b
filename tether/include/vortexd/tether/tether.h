// The tether of ../shared/KITE.md ("Tether"): a chain of point masses joined by tension-only
// spring-dampers.
//
// Model
// - Nodes 0..N along the line; node 0 is fixed at the anchor (default the world origin), nodes
//   1..N are free point masses. Segment j (1..N) joins nodes j-1 and j; unstretched length
//   l0 = L / N, stiffness k = EA / l0, damping c = damping / l0 with damping = 473 N s (KITE.md:
//   "c = 473 N s / l0 per segment").
// - Node masses: every segment's mass rho_l l0 goes half to each end node (the anchor's half is
//   lost), so nodes 1..N-1 carry rho_l l0 and node N carries rho_l l0 / 2 + end_mass. Node N
//   also carries the external force F_ext (set by the caller; world frame, x downwind, z up).
// - Segment tension, tension only: T = k (l - l0) + c dl/dt and T_eff = smax(T) with the smooth
//   switch smax(T) = (T + sqrt(T^2 + eps^2)) / 2, eps = tension_smoothing (default 0.01 N,
//   i.e. 1.6e-8 EA). smax(T) - max(T, 0) is at most eps / 2 = 5 mN (at T = 0) and eps^2 / (4 |T|)
//   elsewhere (25 micro-N at |T| = 1 N), so figures at working tensions are unaffected, while
//   CVODE's Newton iteration never meets a kink. tension_smoothing = 0 gives the exact max(T, 0)
//   and leaves the kink to CVODE's error control (no event handling).
// - Gravity m g along -z on every free node (switchable).
// - Drag (switchable): for every segment, the apparent wind v_a = wind - (v_{j-1} + v_j) / 2,
//   its cross-flow part v_n = v_a - (v_a . t) t (t the unit segment direction) and
//   F_d = 1/2 rho_air C_d d l |v_n| v_n (l the current length), half to each end node.
//   Uniform wind only.
// - State y (size 6N): positions of nodes 1..N (3N: x1 y1 z1 x2 ...), then their velocities
//   (3N).
//
// Energy bookkeeping (exact for the model above, smoothing included)
// - Elastic energy of a segment: V(e) = integral_0^e smax(k s) ds, e = l - l0, which is
//   k e^2 / 2 for e > 0 and 0 for e < 0 when eps = 0 (tension-only). With eps > 0 it is the
//   closed form in elastic_energy() (slightly negative, of order eps^2 / k, when slack).
// - Mechanical energy E = kinetic + elastic + gravity potential (sum m g z over free nodes,
//   zero at z = 0; only when gravity is on).
// - dE/dt = external_power() - dissipated_power(), where dissipated_power() = damping_power()
//   - drag_power(): damping_power() = sum (smax(k e + c de/dt) - smax(k e)) de/dt >= 0 (the
//   part of the tension that is not the elastic one), drag_power() = the power of the drag
//   forces on the nodes (<= 0 in still air; the wind can feed energy in).
#pragma once

#include "vortexd/tether/cvode.h"

#include <Eigen/Core>

namespace vortexd::tether {

struct TetherParams {
  int segments = 10;                 // N
  double length = 100.0;             // L, unstretched [m]
  double EA = 614.6e3;               // axial stiffness [N]
  double mass_per_length = 0.011;    // rho_l [kg/m]
  double damping = 473.0;            // [N s]; segment damping coefficient c = damping / l0
  double end_mass = 0.0;             // M on node N [kg] (the kite's 6 kg in the co-simulation)
  double line_diameter = 0.004;      // [m]
  double drag_coefficient = 0.958;   // normal drag coefficient on the diameter
  double air_density = 1.225;        // [kg/m^3]
  double g = 9.81;                   // [m/s^2], along -z
  bool enable_gravity = true;
  bool enable_drag = true;
  bool enable_damping = true;
  Eigen::Vector3d wind{6.0, 0.0, 0.0};   // uniform wind [m/s]
  Eigen::Vector3d anchor{0.0, 0.0, 0.0}; // position of the fixed node 0
  double tension_smoothing = 1e-2;   // eps [N] of the smooth max; 0: exact max(T, 0)
};

class Tether {
 public:
  explicit Tether(TetherParams p = {});

  const TetherParams& params() const { return p_; }
  int segments() const { return p_.segments; }
  int state_size() const { return 6 * p_.segments; }
  double l0() const { return l0_; }
  double stiffness() const { return k_; }          // k = EA / l0
  double segment_damping() const { return c_; }    // c = damping / l0 (0 when disabled)
  double node_mass(int i) const;                   // i in 1..N
  double total_mass() const;                       // rho_l L + end_mass

  void set_external_force(const Eigen::Vector3d& f) { f_ext_ = f; }
  const Eigen::Vector3d& external_force() const { return f_ext_; }

  // Node i in 0..N (0: the anchor, velocity zero). y may be longer than state_size() (the
  // kite's state of kite.h starts with the tether's).
  Eigen::Vector3d position(const Eigen::VectorXd& y, int i) const;
  Eigen::Vector3d velocity(const Eigen::VectorXd& y, int i) const;
  // Where node i (1..N; not checked) sits in y: its position at y[position_offset(i) + 0..2]
  // and its velocity at y[velocity_offset(i) + 0..2] (x y z). The same offsets address the
  // node's velocity and acceleration in ydot.
  int position_offset(int i) const { return 3 * (i - 1); }
  int velocity_offset(int i) const { return 3 * p_.segments + 3 * (i - 1); }
  // Node i's velocity in y, writable. Throws std::out_of_range unless i is in 1..N.
  Eigen::VectorBlock<Eigen::VectorXd, 3> mutable_velocity(Eigen::VectorXd& y, int i) const;

  // ydot = (velocities, accelerations). Throws std::invalid_argument on a wrong size.
  void rhs(double t, const Eigen::VectorXd& y, Eigen::VectorXd& ydot) const;
  // Right-hand side in the form the Integrator takes; it refers to *this (keep it alive), and
  // reads the external force at every call.
  Integrator::Rhs make_rhs() const;

  // Total force on each free node (3 x N), and what the top segment pulls on node N with
  // (-T_eff t_N: the force the tether exerts on the kite).
  Eigen::Matrix3Xd nodal_forces(const Eigen::VectorXd& y) const;
  Eigen::Vector3d top_segment_force(const Eigen::VectorXd& y) const;
  // T_eff of every segment (index j-1 for segment j), and the current lengths.
  Eigen::VectorXd tensions(const Eigen::VectorXd& y) const;
  Eigen::VectorXd segment_lengths(const Eigen::VectorXd& y) const;
  // Arc length of the stretched line: sum of the segment lengths.
  double stretched_length(const Eigen::VectorXd& y) const;

  double kinetic_energy(const Eigen::VectorXd& y) const;
  double elastic_energy(const Eigen::VectorXd& y) const;
  double gravity_energy(const Eigen::VectorXd& y) const;
  double mechanical_energy(const Eigen::VectorXd& y) const;
  double damping_power(const Eigen::VectorXd& y) const;
  double drag_power(const Eigen::VectorXd& y) const;
  double dissipated_power(const Eigen::VectorXd& y) const;  // damping_power - drag_power
  double external_power(const Eigen::VectorXd& y) const;    // F_ext . v_N

  // The smooth switch and the elastic segment energy, exposed for tests and tools.
  static double smooth_max(double T, double eps);
  static double segment_elastic_energy(double e, double k, double eps);

  // --- static helpers -------------------------------------------------------------------
  // State with the nodes evenly on the straight line from the anchor along `direction`
  // (normalised here) of total length `length`, velocities zero.
  Eigen::VectorXd straight_state(const Eigen::Vector3d& direction, double length) const;
  // Stacks positions (3 x N) and velocities (3 x N) into a state, and back.
  static Eigen::VectorXd make_state(const Eigen::Matrix3Xd& positions,
                                    const Eigen::Matrix3Xd& velocities);
  Eigen::Matrix3Xd positions(const Eigen::VectorXd& y) const;
  Eigen::Matrix3Xd velocities(const Eigen::VectorXd& y) const;

  struct StaticOptions {
    int max_iterations = 200;
    double step_tolerance = 1e-10;  // [m], on the largest Newton correction
    double force_tolerance = 1e-7;  // [N], on the largest residual force
  };
  // Static equilibrium at zero velocity (gravity, F_ext and the drag of the wind on a line at
  // rest, as configured). Returns the state (zero velocities).
  // - A line whose segments all carry tension is statically determinate: segment N balances
  //   node N's loads, segment N-1 node N-1's loads and segment N, and so on down to the
  //   anchor, each direction and length following from its tension vector (the drag, which
  //   depends on the direction, by a fixed point per segment). That solution is taken first;
  //   `guess` plays no part in it, and Newton (below) only polishes it.
  // - Where that fails (a segment without tension: a slack line has a continuum of rest
  //   states), a damped Newton iteration on the nodal forces from the positions of `guess`,
  //   with the analytic tension Jacobian (difference quotients for the drag).
  // Throws std::runtime_error if neither converges.
  Eigen::VectorXd static_equilibrium(const Eigen::VectorXd& guess, StaticOptions o) const;
  Eigen::VectorXd static_equilibrium(const Eigen::VectorXd& guess) const {
    return static_equilibrium(guess, StaticOptions{});
  }

 private:
  struct Segment {
    Eigen::Vector3d t;   // unit direction from node j-1 to node j
    double l, e, edot, T_elastic, T_eff;
    Eigen::Vector3d drag;  // total drag force of the segment (half to each end)
  };
  Segment segment(const Eigen::VectorXd& y, int j) const;
  // The statically determinate solution of static_equilibrium (positions in y.head(3N)), or
  // false where a segment's tension vanishes or its fixed point does not settle.
  bool determinate_equilibrium(Eigen::VectorXd& y) const;
  // Damped Newton on the nodal forces from y (static_equilibrium's fallback and polish).
  bool newton_equilibrium(Eigen::VectorXd& y, StaticOptions o, double& largest) const;

  TetherParams p_;
  double l0_, k_, c_;
  Eigen::Vector3d f_ext_ = Eigen::Vector3d::Zero();
};

}  // namespace vortexd::tether
