// Solver: the source-doublet panel method over a Model, advancing a State.
//
// Formulation (Katz and Plotkin, Low-Speed Aerodynamics, 2nd ed., ch. 9-13; the Vortexje paper)
// - Unknowns: constant doublet strength mu per panel; sources are known,
//   sigma_i = n_i . (v_body(x_i) - v_wind), with v_body the rigid-body velocity of the panel.
// - Dirichlet condition at every collocation point (panel centroid, inner side):
//     sum_j D_ij mu_j + sum_j S_ij sigma_j + sum_w D_iw mu_w = 0,
//   D_ii = -1/2. The Kutta row of each trailing-edge segment (wake.h) carries
//   mu_upper - mu_lower and enters the matrix; every older wake row has a known strength and
//   enters the right-hand side as doublet potential. One consistent formulation for every row.
// - Surface velocity relative to the panel: Marcov (default) or Maskew (options.h); gradients of
//   mu by least squares over neighbours, never across a trailing edge.
// - Pressure: unsteady Bernoulli in the body frame,
//     p - p_inf = rho/2 (|v_kin|^2 - |v|^2) - rho dmu/dt,  v_kin = v_wind - v_body(x),
//   with dmu/dt the backward difference of mu at fixed body-frame panels over the step (zero for
//   a steady solve and for the first solve). When the far wake coarsens during a step (two
//   oldest rows merged), the previous mu is corrected by the exact response to that change, so
//   remeshing never shows up as a pressure impulse, however small dt is.
//
// Stepping: step(state, dt) advances state.time by dt:
//   1. wake nodes move with the velocity of the flow at time t (free wake) or the wind;
//   2. bodies move rigidly with their (constant over the step) linear and angular velocity;
//   3. the Kutta row is cut into rows when long enough, the far wake merged past max_rows;
//   4. the system is solved at t + dt; pressure, surface velocity and dmu/dt are stored.
// Loads and fields read from the returned state refer to time t + dt.
//
// Caches: the body-on-body influence blocks of each body are computed in the body frame and
// reused while its nodes are unchanged (they are exact, not approximations); cross-body blocks
// and everything involving the wake are recomputed per solve. Results do not depend on the
// cache: a restored State gives bit-identical results. The block-LU preconditioner of a body
// is the LU of its own doublet block at the rest shape, and the LU of the rest shape when the
// body is deformed (built once), so a body that deforms at every step is not refactorised at
// every step; both are functions of the model and the state only.
//
// Threading: one Solver may be used by one thread at a time (caches are mutable); use one
// Solver per session. Internally the assembly and wake velocities use options.solver.threads
// threads; results are independent of the thread count.
//
// Errors: std::invalid_argument for bad arguments (dt <= 0, non-finite or mismatched state),
// with the field named, and for a dt so large that a wake would shed more than
// kMaxKuttaCutRows (wake.h, 100000) rows in one step (the message names dt); std::runtime_error if the linear solve fails; Cancelled if the cancel
// check turns true (it is polled between the phases of a step). On any throw the State is
// unchanged.
#pragma once

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "vortexd/panel/body.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/state.h"

namespace vortexd::panel {

/// Thrown by step() when its cancel check returns true; the State is unchanged.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("step cancelled") {}
};

struct SolveSummary {
  int iterations = 0;           ///< BiCGSTAB iterations (0 for LU)
  double residual = 0.0;        ///< relative residual |A mu - b| / |b|
  bool converged = false;
  double assembly_seconds = 0.0;
  double solve_seconds = 0.0;
  double wake_seconds = 0.0;    ///< wake convection and remeshing
  double total_seconds = 0.0;
  int wake_panels = 0;
  std::string message;          ///< why it did not converge, if so
};

class Solver {
 public:
  /// Validates the options (std::invalid_argument).
  Solver(std::shared_ptr<const Model> model, Options options);
  ~Solver();
  Solver(Solver&&) noexcept;
  Solver& operator=(Solver&&) noexcept;

  const Model& model() const { return *model_; }
  const Options& options() const { return options_; }

  /// A state at t = 0: bodies at the origin with identity attitude, at rest, no wind, no wake.
  State initial_state() const;

  /// Checks a state against the model: sizes, finite values, unit-normalisable quaternions.
  /// Throws std::invalid_argument naming the field.
  void check(const State& state) const;

  /// Steady solution at the state's current kinematics with a flat fixed wake that leaves each
  /// trailing edge along the local kinematic velocity; time does not advance.
  SolveSummary solve_steady(State& state) const;

  /// One unsteady step of dt seconds (see the header comment). dt > 0 and finite. cancel, if
  /// given, is polled between phases (wake convection, assembly, solve).
  SolveSummary step(State& state, double dt, const std::function<bool()>& cancel = {}) const;

  /// Velocity of the flow (wind plus induced) at world points, given a solved state.
  std::vector<Vector3> flow_velocity(const State& state, const std::vector<Vector3>& points) const;

 private:
  struct Impl;
  std::shared_ptr<const Model> model_;
  Options options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vortexd::panel
