#include "linear_solve.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/LU>

#include "preconditioner.h"
#include "vortexd/panel/format.h"

namespace vortexd::panel::detail {

namespace {

template <class Solver>
void run_bicgstab(const Context& ctx, Solver& solver, const Eigen::MatrixXd& A,
                  const Eigen::VectorXd& rhs, const Eigen::VectorXd& remesh_rhs,
                  const Eigen::VectorXd* guess, LinearSolution* out, SolveSummary& summary) {
  const Eigen::Index n = A.rows();
  Eigen::VectorXd& mu = out->mu;
  solver.setTolerance(ctx.options.solver.tolerance);
  solver.setMaxIterations(ctx.options.solver.max_iterations);
  solver.compute(A);
  if (guess)
    mu = solver.solveWithGuess(rhs, *guess);
  else
    mu = solver.solve(rhs);
  summary.iterations = static_cast<int>(solver.iterations());
  summary.converged = solver.info() == Eigen::Success && mu.allFinite();
  if (!summary.converged) {
    summary.message = "BiCGSTAB did not converge in " + format_number(solver.iterations()) +
                      " iterations (estimated error " + format_number(solver.error()) + ")";
  }
  if (remesh_rhs.size() && remesh_rhs.norm() > 0) {
    out->correction = solver.solve(remesh_rhs);
    if (solver.info() != Eigen::Success) out->correction.setZero(n);
  }
}

}  // namespace

SolveSummary solve_linear(const Context& ctx, const Eigen::MatrixXd& A, const Eigen::VectorXd& rhs,
                          const Eigen::VectorXd& remesh_rhs, const Eigen::VectorXd* guess,
                          LinearSolution* out) {
  SolveSummary summary;
  const auto t0 = Clock::now();
  Eigen::VectorXd& mu = out->mu;
  out->correction.resize(0);
  const double bnorm = rhs.norm();
  if (ctx.options.solver.linear_solver == LinearSolver::kDenseLU) {
    Eigen::PartialPivLU<Eigen::MatrixXd> lu(A);
    mu = lu.solve(rhs);
    if (remesh_rhs.size()) out->correction = lu.solve(remesh_rhs);
    summary.iterations = 0;
    summary.converged = mu.allFinite();
  } else if (ctx.options.solver.preconditioner == Preconditioner::kBlockLU) {
    Eigen::BiCGSTAB<Eigen::MatrixXd, BlockLUPreconditioner> solver;
    solver.preconditioner().set_blocks(block_lu_blocks(ctx));
    run_bicgstab(ctx, solver, A, rhs, remesh_rhs, guess, out, summary);
  } else {
    Eigen::BiCGSTAB<Eigen::MatrixXd> solver;
    run_bicgstab(ctx, solver, A, rhs, remesh_rhs, guess, out, summary);
  }
  summary.residual = bnorm > 0 ? (A * mu - rhs).norm() / bnorm : (A * mu).norm();
  summary.solve_seconds = seconds_since(t0);
  return summary;
}

}  // namespace vortexd::panel::detail
