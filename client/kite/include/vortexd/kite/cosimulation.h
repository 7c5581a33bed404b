// The tethered-kite co-simulation of ../shared/KITE.md: a vortexd session (the panel method)
// and the kite-tether ODE (tether/kite.h, integrated by CVODE), coupled by the paper's master
// (vortexd/cosim/master.h), with a steering controller (controller.h).
//
// One co-simulation step [t, t + h], in this order (the master's simulators; "Coupling order"):
//   1. Kite and tether: CVODE integrates the ODE from t to t + h holding the load the session
//      answered at t (the end of the last step), as the ramp through its last two answers
//      (load_extrapolation: a first-order hold) or constant; the parasitic drag is part of the
//      ODE.
//   2. Steering: the command u_cmd from the controller (or parked: 0, or a constant input),
//      evaluated on the kite state at t + h; the steering actuator (a rate-limited first-order
//      lag, CosimOptions) advances from u(t) to u(t + h).
//   3. Aerodynamics: one Step(h) RPC with the kite's pose, velocity and angular velocity omega
//      of kite.h at t + h and the steering amplitude u(t + h) (and its rate when steering_rate
//      is on): the session moves the kite over the step, sheds and convects the wake and
//      answers the pressure force F_a and the moment M_a about the attachment point at t + h
//      (world frame). The ODE of the next step gets F_a and the yaw moment M_a . y_b, with the
//      added-mass reaction put back (see "Added mass" below), and the added-mass matrix.
// Coupling order. The session's clock and the kinematics it is handed agree: every solve at
// t + h sees the kite at t + h, so the motion between two solves is the motion over the
// session's own step, and a halved step hands it a proportionally smaller change. The order
// before (ode_before_aero = false: steering on the state at t, then Step(h) to t + h with the
// kinematics at t, then the ODE with that load) handed the session, at step n, the change of
// the kinematics over step n - 1 as if it had happened over h_n. At a halving that is a
// fictitious acceleration Delta q / h_n (1e4-1e5 m/s^2 at h = 1e-6 s, raw pressure forces of
// 1e6 N), so a step rejected once was rejected at every halving down to h0; and at every
// change of step size the loads jumped by 5%. Measured over the first 20 s of the default
// flight: 38 steps forced at h0 and 146 rejections before, none and about 70 after; means at the
// largest step h1 = 5 ms within 0.25% (tension) and 0.4% (speed) of the step-converged values,
// against 0.8% and 0.1% before (README, "The kite").
// Each simulator is its own unit (src/steering_simulator.h, aerodynamics_simulator.h,
// kite_tether_simulator.h) with a State value: what it carries from one step to the next. What
// one hands the next within a step (the kite state y(t), u(t + h) and its rate, the load the
// ODE holds over the step) is a Coupling value (src/coupling.h). A rejected step restores all
// three: the steering State (the controller's memory, the actuator) by assignment, the session
// (SaveState taken before the step, RestoreState) with the aerodynamics State, and CVODE
// (checkpoint (t, y), see cvode.h) with the held load, so a run with rejections gives the same
// trajectory as one without.
// Added mass. The session's pressure contains the fluid's reaction to the kite's acceleration
// (the -rho dmu/dt term): over step n it answers about -A (v_n - v_{n-1}) / h_n, with v the
// velocities handed to SetState and A the added-mass matrix. Handing that to the ODE as an
// explicit force is unstable whatever the step size when A exceeds the kite's mass (the classic
// added-mass instability of partitioned fluid-structure coupling; here A_zz ~ 50 kg against
// 6 kg, and each step multiplies a velocity error by about -A/m). With implicit_added_mass
// (default) the co-simulation measures the added-mass matrix B of tether/kite.h (generalised
// velocity q = (v_{N-1}, v_N, r): the kite's attitude follows the last segment, so node N-1
// moves it too) from the session itself when the kite is released: eight probe steps of 1 ms
// with velocity changes of 1 cm/s along the body axes and 0.01 rad/s about y_b, each rolled
// back, at each of added_mass_samples steering amplitudes in [-1, 1] (B depends on the shape:
// its yaw entry grows by half from u = 0 to |u| = 0.5), interpolated linearly in u. It adds
// B (q_n - q_{n-1}) / h_n back to the load and carries B as mass in the ODE (set_added_mass):
// the coupling is then stable and the dynamics are those of the monolithic system up to the
// error of the estimate.
// The linearity test of the master sees the kite-tether state only (positions, velocities,
// yaw, yaw rate).
//
// Start: the kite at rest at the initial elevation/azimuth/yaw, the tether straight; or, with
// start_at_equilibrium, the parked static equilibrium: steady panel solves in process
// (vortexd_panel, no wake history) for the force, Tether::static_equilibrium for the line,
// solved for the force F that the kite hanging under F feels (Newton's method on the three
// components, difference-quotient Jacobian, from the force at the initial elevation; it throws
// std::runtime_error if that does not converge). During hold_time seconds
// the kite is held still (the ODE is not integrated) while the session's wake develops, so the
// released kite does not first see the impulsive-start loss of lift.
//
// Parked start: why a panel::Solver in process, beside the session. The equilibrium needs the
// steady force (Solver::solve_steady: a flat fixed wake of wake.steady_length spans along the
// relative wind) at some 20 attitudes, each without touching the session's state; the daemon's
// RPCs have no steady solve. Step is unsteady: its answer at rest depends on the wake shed so far,
// at most wake_max_rows rows (20 m) where the steady wake is 200 spans long, so Step calls (each
// rolled back) would give another force, hence another start and another flight. It is used for
// nothing else: it gives the initial state y0 and the force the ODE holds (and sample() shows)
// until the first step. Its aerodynamic model is the session's: the same mesh (build_kite of
// options.geometry, which to_body_spec sends to the session with the same doubles: nodes, panels,
// trailing edges, reference values), the shape at u = 0 (the body here has no steering mode; the
// session's at amplitude 0 is the same shape), the same density, and the same solver options
// (panel::Options defaults, which convert.cpp gives the session for every solver field the request
// leaves unset; the request sets only threads, and results do not depend on the thread count). The
// session's wake options (mode, row_length, max_rows) differ from the defaults used here, and a
// steady solve reads none of them (row_length sets the core radius, which only the Marcov surface
// velocity and the free-wake convection read). A SolveSteady RPC (the session solving a copy of its
// state at given kinematics and returning the loads) would replace it: parked_force() in
// cosimulation.cpp is the one call site.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "vortexd/client/client.h"
#include "vortexd/client/vtk_series.h"
#include "vortexd/cosim/master.h"
#include "vortexd/kite/controller.h"
#include "vortexd/kite/geometry.h"
#include "vortexd/tether/cvode.h"
#include "vortexd/tether/kite.h"

namespace vortexd::kite {

enum class Steering {
  kParked,    ///< u = 0
  kConstant,  ///< u = constant_u
  kPath,      ///< the controller, after controller_start seconds (u = 0 before)
};

struct CosimOptions {
  KiteGeometry geometry;
  tether::TetherParams tether;   ///< wind 6 m/s along +x by default (KITE.md)
  tether::KiteParams kite;       ///< reference_area is replaced by the mesh's S_p
  tether::Integrator::Options cvode;  ///< rtol = atol = 1e-6 (KITE.md)
  cosim::MasterOptions master;   ///< paper values by default
  // Aerodynamics (the session).
  double density = 1.225;        ///< kg/m^3; also the tether's and the parasitic drag's
  /// Prescribed wake (convected by the wind) by default: in crosswind flight the kite leaves its
  /// wake behind at 20+ m/s, and the free wake costs 3-5x more per step (README, "The kite").
  bool free_wake = false;
  double wake_row_length = 0.5;  ///< m (a quarter of the mean chord); 0 = the engine's 0.1 x chord
  int wake_max_rows = 40;        ///< 20 m of wake, about 10 chords
  int solver_threads = 0;        ///< 0 = the daemon's default
  /// Steering-amplitude spacing of the session's influence table (SolverOptions.mode_table_step):
  /// the steered kite's self-influence blocks are interpolated in u between exact blocks at
  /// multiples of it instead of rebuilt at every step; 0 = exact rebuilds. At 0.05 the loads
  /// differ from exact rebuilds by about 1e-5 (tests/kite/test_mode_table.cpp).
  double mode_table_step = 0.05;
  /// Far-field ratio of the wake's potential at the kite (SolverOptions.wake_far_field_ratio; 0 =
  /// the engine's far_field_ratio, 5). At 3 the wake term costs about half as much; a 20 s
  /// flight's figures move by at most 4e-5 relative (README, "Performance").
  double wake_far_field_ratio = 3.0;
  bool implicit_added_mass = true;  ///< see the header comment; false: plain explicit coupling
  /// Order of a master step (see the header, "Coupling order"): true, the kite-tether ODE
  /// (holding the load at t), steering, then the session steps to t + h with the kite's state at
  /// t + h; false, the order before: steering, the session steps to t + h with the state at t,
  /// then the ODE holds that load.
  bool ode_before_aero = true;
  /// With ode_before_aero: the ODE holds the load as the ramp through the session's last two
  /// answers (first-order hold, second-order coupling) instead of constant.
  bool load_extrapolation = true;
  double added_mass_update = 0.0;   ///< s between re-estimates of the added mass; 0: once
  int added_mass_samples = 5;       ///< steering amplitudes u in [-1, 1] at which B is measured
  // Start.
  double initial_elevation_deg = 60.0;
  double initial_azimuth_deg = 0.0;
  double initial_yaw_deg = 0.0;
  bool start_at_equilibrium = true;
  double hold_time = 1.0;        ///< s
  // Steering.
  Steering steering = Steering::kPath;
  double constant_u = 0.0;
  double controller_start = 0.0; ///< s; the command is 0 before it and during hold_time
  /// Steering actuator: du/dt = clamp((u_cmd - u) / tau, -rate, rate), u in [-1, 1]. A step
  /// change of the deformation between two steps would reach the pressure as -rho dmu/dt ~ du/h,
  /// unbounded as the master halves h; a finite actuator rate keeps it bounded.
  double actuator_time_constant = 0.05;  ///< tau, s
  double actuator_max_rate = 4.0;        ///< 1/s
  /// Hand the session the steering rate with the amplitude (mode_rates: the step's mean rate
  /// (u(t + h) - u(t)) / h), so that the panels move with the deformation velocity in the
  /// boundary condition and the pressure. Off by default: with this first-order actuator the
  /// rate jumps whenever the held command changes, the session's -rho dmu/dt then carries the
  /// steering mode's own added-mass reaction to that jump, and the master rejects about 20
  /// times as many steps (12 s flight: 586 against 31 rejections, 3x the wall time); a smooth
  /// (second-order) actuator is the way to turn it on by default.
  bool steering_rate = false;
  double max_speed = 300.0;      ///< m/s; a faster kite stops the run (diverged)
  PathSpec path;
  ControllerGains gains;
};

/// One accepted step, everything in SI and the world frame.
struct Sample {
  double t = 0, h = 0;
  int rejections = 0;
  Eigen::Vector3d position, velocity;
  double yaw = 0, yaw_rate = 0, u = 0, u_command = 0;
  double elevation = 0, azimuth = 0, heading = 0, path_s = 0, cross_track = 0;
  Eigen::Vector3d aero_force, aero_moment;  ///< pressure loads; moment about the attachment point
  Eigen::Vector3d parasitic_drag;
  double tension_kite = 0, tension_anchor = 0;
  double apparent_speed = 0, angle_of_attack = 0;  ///< |wind - v|, and atan2(v_a . y_b, v_a . x_b) (approx.)
  std::uint32_t solver_iterations = 0;
};

/// Where the wall time went (seconds, summed over all attempts).
struct Timing {
  double aero_rpc = 0;      ///< SetState + Step + SaveState + RestoreState round trips
  double aero_solver = 0;   ///< the daemon's Solver::step time (StepResponse summary)
  double cvode = 0;         ///< Integrator::advance / checkpoint / restore
  double total = 0;         ///< wall time inside run_until / advance
  long steps_attempted = 0;
};

class Cosimulation {
 public:
  /// Creates the session on `client` and sets up the initial state (see the header). Throws
  /// client::Error for an RPC failure, std::invalid_argument for bad options.
  Cosimulation(client::Client& client, CosimOptions options);
  ~Cosimulation();
  Cosimulation(const Cosimulation&) = delete;
  Cosimulation& operator=(const Cosimulation&) = delete;

  const CosimOptions& options() const { return options_; }
  const KiteMesh& mesh() const { return mesh_; }
  const tether::KiteSystem& system() const { return *system_; }
  const Eigen::VectorXd& state() const;
  double time() const;
  const cosim::Master& master() const;
  const Timing& timing() const { return timing_; }
  const std::string& session_id() const;

  /// The sample of the current state (as after the last accepted step).
  Sample sample() const;
  /// The session's panels, results and wake now (client::Session::fields), world frame W.
  client::Fields fields();
  /// The tether now as a polyline from the anchor (node 0) to the kite (node N), W, m, with
  /// the cell array "tension" (T_eff per segment, N).
  client::Polyline tether_line() const;
  /// One accepted step.
  Sample advance();
  /// Advance to t_end; on_sample after every accepted step.
  void run_until(double t_end, const std::function<void(const Sample&)>& on_sample = {});

  /// The parked equilibrium that start_at_equilibrium uses: state, force and elevation.
  struct Equilibrium {
    Eigen::VectorXd state;
    Eigen::Vector3d aero_force;  ///< steady pressure force, W
    int iterations = 0;          ///< Newton iterations on the force
  };
  static Equilibrium parked_equilibrium(const CosimOptions& options, const KiteMesh& mesh,
                                        const tether::KiteSystem& system);

 private:
  struct Parts;
  CosimOptions options_;
  KiteMesh mesh_;
  std::unique_ptr<tether::KiteSystem> system_;
  std::unique_ptr<Parts> parts_;
  Timing timing_;
};

}  // namespace vortexd::kite
