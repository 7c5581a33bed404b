#include "assembly.h"

#include <algorithm>

#include "body_cache.h"

namespace vortexd::panel::detail {

namespace {

// The body's own blocks from the caches into A; returns -S sigma of those blocks.
Eigen::VectorXd self_blocks(const Context& ctx, const Eigen::VectorXd& sigma, Eigen::MatrixXd& A) {
  const int n = ctx.model.panel_count();
  const int nb = static_cast<int>(ctx.model.bodies().size());
  Eigen::VectorXd source_rhs(n);  // -S sigma
  for (int b = 0; b < nb; ++b) {
    const int b0 = ctx.model.body_begin(b), nbp = ctx.model.body_end(b) - b0;
    A.block(b0, b0, nbp, nbp) = ctx.cache[b].D;
    source_rhs.segment(b0, nbp).noalias() = -ctx.cache[b].S * sigma.segment(b0, nbp);
  }
  return source_rhs;
}

// Row by row: the cross-body doublet entries of A, the Kutta-row potentials (kutta_col) and the
// right-hand side of the other bodies' sources and the frozen wake rows (returned); Marcov: the
// wake's velocities into *system.
Eigen::VectorXd cross_and_wake(const Context& ctx, const World& world, const WakePanels& wake,
                               const Eigen::VectorXd& sigma, Eigen::MatrixXd& A,
                               Eigen::MatrixXd& kutta_col, System& system) {
  const double ffr = ctx.options.solver.far_field_ratio;
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const int n = ctx.model.panel_count();
  const int nk = static_cast<int>(wake.kutta_list.size());
  std::vector<Vector3>& kutta_vel = system.kutta_velocity;
  std::vector<Vector3>& wake_w = system.wake_velocity;
  kutta_vel.resize(marcov ? static_cast<std::size_t>(n) * nk : 0);
  wake_w.assign(n, Vector3::Zero());
  Eigen::VectorXd wake_rhs = Eigen::VectorXd::Zero(n);
#pragma omp parallel for schedule(dynamic, 8) if (ctx.threads > 1) num_threads(ctx.threads)
  for (int i = 0; i < n; ++i) {
    const Vector3& x = world.panels[i].centroid;
    const int bi = world.body_of[i];
    double r_i = 0.0;
    for (int j = 0; j < n; ++j) {
      if (world.body_of[j] == bi) continue;
      double s, d;
      source_doublet_potential(world.panels[j], x, ffr, &s, &d);
      A(i, j) = d;
      r_i -= s * sigma[j];
    }
    Vector3 w = Vector3::Zero();
    for (std::size_t k = 0; k < wake.panels.size(); ++k) {
      const PanelData& p = wake.panels[k];
      const double d = doublet_potential(p, x, ffr);
      if (wake.kutta[k] >= 0) {
        kutta_col(i, wake.kutta[k]) = d;
        if (marcov)
          kutta_vel[static_cast<std::size_t>(i) * nk + wake.kutta[k]] =
              doublet_velocity(p, x, ffr, wake.core[k]);
      } else {
        r_i -= d * wake.strength[k];
        if (marcov) w += wake.strength[k] * doublet_velocity(p, x, ffr, wake.core[k]);
      }
    }
    wake_rhs[i] = r_i;
    wake_w[i] = w;
  }
  return wake_rhs;
}

}  // namespace

Sources panel_sources(const Context& ctx, const World& world, const State& state) {
  const int n = ctx.model.panel_count();
  // Rigid motion plus deformation velocity.
  const std::vector<Vector3> vdef = deformation_velocity(ctx, world, state);
  Sources out;
  Eigen::VectorXd& sigma = out.sigma;
  std::vector<Vector3>& vkin = out.vkin;
  sigma.resize(n);
  vkin.resize(n);
  for (int i = 0; i < n; ++i) {
    const BodyState& bs = state.bodies[world.body_of[i]];
    vkin[i] = state.wind - body_point_velocity(bs, world.panels[i].centroid);
    if (!vdef.empty()) vkin[i] -= vdef[i];
    sigma[i] = -world.panels[i].normal.dot(vkin[i]);
  }
  return out;
}

System assemble(const Context& ctx, const World& world, const WakePanels& wake,
                const Eigen::VectorXd& sigma) {
  const int n = ctx.model.panel_count();
  const int nk = static_cast<int>(wake.kutta_list.size());
  Eigen::MatrixXd& A = *ctx.work;
  resize_huge(A, n, n);
  const Eigen::VectorXd source_rhs = self_blocks(ctx, sigma, A);
  Eigen::MatrixXd kutta_col(n, std::max(nk, 1));
  System system;
  const Eigen::VectorXd wake_rhs = cross_and_wake(ctx, world, wake, sigma, A, kutta_col, system);
  // The Kutta columns: the Kutta row's strength is mu_upper - mu_lower.
  for (int k = 0; k < nk; ++k) {
    A.col(wake.kutta_list[k].upper) += kutta_col.col(k);
    A.col(wake.kutta_list[k].lower) -= kutta_col.col(k);
  }
  system.rhs = wake_rhs + source_rhs;
  return system;
}

Eigen::VectorXd remesh_rhs(const Context& ctx, const World& world, const WakeChange& remesh) {
  const double ffr = ctx.options.solver.far_field_ratio;
  const int n = ctx.model.panel_count();
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
#pragma omp parallel for schedule(static) if (ctx.threads > 1) num_threads(ctx.threads)
  for (int i = 0; i < n; ++i) {
    const Vector3& x = world.panels[i].centroid;
    double r = 0.0;
    for (std::size_t k = 0; k < remesh.removed.size(); ++k)
      r += remesh.removed_strength[k] * doublet_potential(remesh.removed[k], x, ffr);
    for (std::size_t k = 0; k < remesh.added.size(); ++k)
      r -= remesh.added_strength[k] * doublet_potential(remesh.added[k], x, ffr);
    out[i] = r;
  }
  return out;
}

}  // namespace vortexd::panel::detail
