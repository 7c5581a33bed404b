#include "linear_solve.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <string>

#include "preconditioner.h"
#include "vortexd/panel/format.h"

namespace vortexd::panel::detail {

namespace {

std::string not_converged(Eigen::Index iterations, double error) {
  return "BiCGSTAB did not converge in " + format_number(iterations) +
         " iterations (estimated error " + format_number(error) + ")";
}

struct Iteration {
  int iterations = 0;
  double error = 0.0;  ///< |r| / |b| at the end
  bool converged = false;
};

// Right-preconditioned BiCGSTAB (van der Vorst 1992), the iteration of Eigen's BiCGSTAB
// (restart when rho vanishes) with the matrix products on ctx.threads threads (multiply). x holds
// the initial guess on entry and the solution on return. It stops at |r| <= tolerance x
// max(|b|, reference): reference = |b| of the main solve makes a small correction's solve as
// accurate in absolute terms as the main one (not relative to its own, tiny right-hand side).
Iteration bicgstab(const Context& ctx, const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                   const BlockLUPreconditioner& M, Eigen::VectorXd& x, double reference = 0.0) {
  const Eigen::Index n = b.size();
  const int threads = ctx.threads;
  Iteration out;
  const double b2 = b.squaredNorm();
  if (b2 == 0.0) {
    x.setZero(n);
    out.converged = true;
    return out;
  }
  const double tol2 = ctx.options.solver.tolerance * ctx.options.solver.tolerance *
                      std::max(b2, reference * reference);
  const double eps2 = Eigen::NumTraits<double>::epsilon() * Eigen::NumTraits<double>::epsilon();
  Eigen::VectorXd r(n), v = Eigen::VectorXd::Zero(n), p = Eigen::VectorXd::Zero(n), y, z, s, t;
  multiply(A, x, r, threads);
  r = b - r;
  Eigen::VectorXd r0 = r;
  double r0_sqnorm = r0.squaredNorm(), rho = 1, alpha = 1, w = 1;
  int i = 0, restarts = 0;
  const int max_iterations = ctx.options.solver.max_iterations;
  while (r.squaredNorm() > tol2 && i < max_iterations) {
    const double rho_old = rho;
    rho = r0.dot(r);
    if (std::abs(rho) < eps2 * r0_sqnorm) {  // r is orthogonal to r0: restart from x
      multiply(A, x, r, threads);
      r = b - r;
      r0 = r;
      rho = r0_sqnorm = r.squaredNorm();
      if (restarts++ == 0) i = 0;
    }
    const double beta = (rho / rho_old) * (alpha / w);
    p = r + beta * (p - w * v);
    M.apply(p, y, threads);
    multiply(A, y, v, threads);
    alpha = rho / r0.dot(v);
    s = r - alpha * v;
    M.apply(s, z, threads);
    t.resize(n);
    multiply(A, z, t, threads);
    const double t2 = t.squaredNorm();
    w = t2 > 0 ? t.dot(s) / t2 : 0.0;
    x += alpha * y + w * z;
    r = s - w * t;
    ++i;
  }
  out.iterations = i;
  out.error = std::sqrt(r.squaredNorm() / b2);
  out.converged = r.squaredNorm() <= tol2 && x.allFinite();
  return out;
}

void run_block_lu_bicgstab(const Context& ctx, const Eigen::MatrixXd& A, const Eigen::VectorXd& rhs,
                           const Eigen::VectorXd& remesh_rhs, const Eigen::VectorXd* guess,
                           LinearSolution* out, SolveSummary& summary, const KuttaColumns& kutta) {
  const Eigen::Index n = A.rows();
  BlockLUPreconditioner M;
  M.set_blocks(block_lu_blocks(ctx));
  M.add_kutta(kutta, ctx.threads);
  Eigen::VectorXd& mu = out->mu;
  mu = guess ? *guess : Eigen::VectorXd::Zero(n);
  const Iteration it = bicgstab(ctx, A, rhs, M, mu);
  summary.iterations = it.iterations;
  summary.converged = it.converged;
  if (!summary.converged) summary.message = not_converged(it.iterations, it.error);
  if (remesh_rhs.size() && remesh_rhs.norm() > 0) {
    out->correction = Eigen::VectorXd::Zero(n);
    const Iteration ic = bicgstab(ctx, A, remesh_rhs, M, out->correction, rhs.norm());
    if (!ic.converged) out->correction.setZero(n);
  }
}

// Eigen's BiCGSTAB with its diagonal preconditioner (options.solver.preconditioner = kDiagonal).
void run_diagonal_bicgstab(const Context& ctx, const Eigen::MatrixXd& A, const Eigen::VectorXd& rhs,
                           const Eigen::VectorXd& remesh_rhs, const Eigen::VectorXd* guess,
                           LinearSolution* out, SolveSummary& summary) {
  const Eigen::Index n = A.rows();
  Eigen::BiCGSTAB<Eigen::MatrixXd> solver;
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
    summary.message = not_converged(solver.iterations(), solver.error());
  }
  if (remesh_rhs.size() && remesh_rhs.norm() > 0) {
    // As accurate in absolute terms as mu (Eigen's tolerance is relative to the rhs).
    solver.setTolerance(std::min(
        1.0, ctx.options.solver.tolerance * std::max(1.0, rhs.norm() / remesh_rhs.norm())));
    out->correction = solver.solve(remesh_rhs);
    if (solver.info() != Eigen::Success) out->correction.setZero(n);
  }
}

}  // namespace

SolveSummary solve_linear(const Context& ctx, const Eigen::MatrixXd& A, const Eigen::VectorXd& rhs,
                          const Eigen::VectorXd& remesh_rhs, const Eigen::VectorXd* guess,
                          LinearSolution* out, const KuttaColumns& kutta) {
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
    run_block_lu_bicgstab(ctx, A, rhs, remesh_rhs, guess, out, summary, kutta);
  } else {
    run_diagonal_bicgstab(ctx, A, rhs, remesh_rhs, guess, out, summary);
  }
  Eigen::VectorXd Amu(A.rows());
  multiply(A, mu, Amu, ctx.threads);
  summary.residual = bnorm > 0 ? (Amu - rhs).norm() / bnorm : Amu.norm();
  summary.solve_seconds = seconds_since(t0);
  return summary;
}

}  // namespace vortexd::panel::detail
