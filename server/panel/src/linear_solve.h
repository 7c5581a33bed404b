// The linear solve of one system (internal header).
//
// options.solver.linear_solver:
// - kDenseLU: Eigen's PartialPivLU of A, O(n^3); iterations = 0.
// - kBiCGSTAB: BiCGSTAB (the iteration of Eigen's, with kBlockLU our own whose matrix
//   products run on ctx.threads threads over fixed row blocks, so results do not depend on the
//   thread count) to the relative tolerance options.solver.tolerance within
//   max_iterations, warm-started from `guess` when given, preconditioned with the block LU of
//   each body (preconditioner.h, options.solver.preconditioner = kBlockLU) or Eigen's diagonal
//   (Jacobi) preconditioner (kDiagonal).
// The remesh correction (remesh_rhs, assembly.h), when non-empty, is solved with the same
// factorisation or solver (BiCGSTAB: from zero; a correction that does not converge is zero).
#pragma once

#include <Eigen/Core>

#include "engine.h"
#include "preconditioner.h"
#include "vortexd/panel/solver.h"

namespace vortexd::panel::detail {

struct LinearSolution {
  Eigen::VectorXd mu;          ///< doublet strength per panel, n
  Eigen::VectorXd correction;  ///< response to the remeshing; empty without one
};

/// Solves A mu = rhs (and A correction = remesh_rhs if remesh_rhs is non-empty) into *out.
/// guess: the previous solution of the same size, or nullptr. Returns the summary's
/// iterations, residual (|A mu - rhs| / |rhs|, or |A mu| for rhs = 0), converged (also false for
/// non-finite mu), message (why not converged) and solve_seconds; the other fields are zero.
/// BiCGSTAB with kBlockLU builds the caches' missing LU factors (block_lu_blocks). Never throws
/// for a failed solve (converged = false).
/// kutta: the Kutta columns of A (assembly.h), for the block-LU preconditioner's correction;
/// empty: none.
SolveSummary solve_linear(const Context& ctx, const Eigen::MatrixXd& A, const Eigen::VectorXd& rhs,
                          const Eigen::VectorXd& remesh_rhs, const Eigen::VectorXd* guess,
                          LinearSolution* out, const KuttaColumns& kutta = {});

}  // namespace vortexd::panel::detail
