// Options of a simulation: parameters, never state. Validated once, at the boundary.
//
// Contract
// - Every field has a documented default; validate() throws std::invalid_argument with a
//   message that names the field, the value given (every digit, format.h) and what is required
//   ("wake.row_length = -1: must be >= 0 and finite (0 = 0.1 x mean chord)").
#pragma once

#include <string>

namespace vortexd::panel {

/// The smallest accepted SolverOptions::tolerance: below it double precision cannot converge.
inline constexpr double kMinTolerance = 1e-14;

enum class LinearSolver {
  /// Eigen BiCGSTAB with SolverOptions::preconditioner (block LU by default), warm-started from
  /// the state's doublets (the last solution) when it has them.
  kBiCGSTAB,
  kDenseLU,  ///< Eigen PartialPivLU of the whole system: direct, O(N^3) per solve
};

enum class Preconditioner {
  /// Block Jacobi with the LU factorisation of each body's own doublet block (no wake, no other
  /// body) at the body's rest shape, cached in the Workspace: factorised once per body and used
  /// for every shape of it, so a deforming body is not refactorised (O(N_b^3) once, then
  /// O(N_b^2) per iteration). A handful of iterations on a wing.
  kBlockLU,
  kDiagonal,  ///< Eigen's default (Jacobi); no factorisation, ~50 iterations on a wing
};

enum class SurfaceVelocity {
  /// v = v_t + grad(mu), v_t the tangential part of the kinematic velocity
  /// v_wind - v_body - v_deformation at the panel (Maskew 1987; XFLR5's choice). The default:
  /// with the least-squares gradient (body_cache.cpp) it converges at order 1.5 (cube-sphere:
  /// max |dCp| 0.0031 at 2166 panels, 0.0009 rms) and gives near-field drag within 6% of the
  /// Trefftz-plane value on wings.
  kMaskew,
  /// v = v_t + w_t + grad(mu)/2, w_t the tangential part of the principal value of the velocity
  /// induced by every panel and by the wake at the collocation point (the paper's eq. for
  /// N. Marcov's formula). Identical in the continuum; with constant-strength panels w_t is
  /// only first-order accurate (sphere: max |dCp| 0.05 at 2400 panels, 0.03 rms, halving with
  /// the panel size) and costs four cached N x N velocity matrices per body. Offered for
  /// comparison with the paper.
  kMarcov,
};
// Sign note: the paper writes v = w - grad(mu)/2 and v = -grad(mu) with mu of the opposite sign
// (mu = phi_inside - phi_outside); here mu = phi_outside - phi_inside (influence.h).

enum class WakeMode {
  kFree,        ///< wake nodes move with the local flow (wind + induced by bodies and wake)
  kPrescribed,  ///< wake nodes move with the wind only (the unsteady "fixed wake")
};

/// Largest ratio of a step to the one before for which time_order = 2 uses BDF2.
inline constexpr double kMaxBdf2StepRatio = 4.0;

struct SolverOptions {
  LinearSolver linear_solver = LinearSolver::kBiCGSTAB;
  double tolerance = 1e-10;    ///< BiCGSTAB relative residual (paper, Table 3), >= kMinTolerance
  int max_iterations = 20000;  ///< BiCGSTAB (paper, Table 3)
  Preconditioner preconditioner = Preconditioner::kBlockLU;  ///< for BiCGSTAB
  /// Beyond this many panel diameters from a panel's centroid, its potentials are the multipole
  /// expansion up to the quadrupole (error ~ (d/r)^4) and its velocities the point source or
  /// doublet (error ~ (d/r)^2) (influence.h); 0 = exact everywhere.
  double far_field_ratio = 5.0;
  /// The far-field ratio of the frozen wake rows' potential at the collocation points: the
  /// multipole tree over the wake (its nodes expanded beyond this many node diameters) and the
  /// per-panel far field of its leaves; 0 = far_field_ratio. Ignored (exact) when
  /// far_field_ratio is 0. Error of the whole sum against the exact one on a kite-sized wake
  /// (tests/panel/test_doublet_tree.cpp, 40 x 18 panels, 328 points): 9.0e-4 / 6.1e-4 / 2.9e-4
  /// / 4.4e-5 of the largest potential at 2 / 3 / 5 / 10, and the cost about halves from 5 to 3.
  double wake_far_field_ratio = 0.0;
  SurfaceVelocity surface_velocity = SurfaceVelocity::kMaskew;
  /// Worker threads of the engine's parallel loops (assembly, wake convection, the LU
  /// factorisation); 0 = all cores. Results do not depend on it.
  int threads = 0;
  /// Amplitude spacing of the influence table of a body with exactly one deformation mode
  /// (Body::modes); 0 = off. With it, a shape rest + a x mode has the body's self-influence
  /// blocks interpolated (cubic Lagrange, in a) between exact blocks at the amplitudes k x step,
  /// each built once on first use, and BiCGSTAB preconditioned with the LU of the nearest one.
  /// The blocks' error is O(step^4) (mode_table.h gives measured figures); results remain a pure
  /// function of the state. Any other shape, and a body of more than 1448 panels (1024 with
  /// Marcov: four table entries must fit in 256 MiB), is rebuilt exactly.
  double mode_table_step = 0.0;
  /// Order of the body-fixed dmu/dt of the unsteady pressure.
  /// - 1 (default): the backward difference of the last two solves. Over any sequence of steps
  ///   the pressure's impulse is exact (the rates times the steps sum to the change of mu), so
  ///   a co-simulation master that holds the kinematics constant over each step and halves
  ///   steps at will (mixed 1e-6 and 1e-2 s steps, the kite's added-mass coupling) sees the
  ///   same loads whatever its steps.
  /// - 2: the variable-step BDF2 formula over the last three solves, for smooth prescribed
  ///   kinematics (forced oscillations, deformation histories): its time error is O(dt^2)
  ///   against O(dt). It is first order on the first step after a start or a steady solve and
  ///   when the step grew more than kMaxBdf2StepRatio times (the older difference would be
  ///   amplified). It does not keep the per-step impulse: with kinematics that jump at every
  ///   step it spreads the jump over two steps (1.5 / -0.5 of it at equal steps), which the
  ///   kite's added-mass coupling cannot follow.
  int time_order = 1;
};

struct WakeOptions {
  WakeMode mode = WakeMode::kFree;
  /// Streamwise length of a shed wake row, m. The Kutta row (trailing edge to the first free
  /// node row) grows with the flow and is cut into rows of at least this length once it is twice
  /// as long, so rows never degenerate however small the time step. 0 = 0.1 x the lifting
  /// surface's mean chord (Solver::row_length gives the effective value).
  double row_length = 0.0;
  /// At most this many rows; beyond it the two oldest rows merge (the far wake coarsens but is
  /// never cut off, so the starting vortex stays where it was shed).
  int max_rows = 100;
  /// Vortex core radius of wake and body vortex rings evaluated at wake nodes and of wake rings
  /// evaluated at body collocation points, m. 0 = 0.25 x row_length.
  double core_radius = 0.0;
  /// Length of the flat fixed wake of a steady solve, in multiples of the body's reference span.
  double steady_length = 200.0;
};

struct Options {
  double density = 1.225;  ///< fluid density, kg/m^3
  SolverOptions solver;
  WakeOptions wake;

  /// Throws std::invalid_argument naming the first invalid field.
  void validate() const;
};

}  // namespace vortexd::panel
