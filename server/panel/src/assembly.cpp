#include "assembly.h"

#include <algorithm>
#include <array>

#include "body_cache.h"
#include "doublet_tree.h"
#include "influence_batch.h"
#include "parallel_for.h"

namespace vortexd::panel::detail {

namespace {

// The body's own blocks from the caches into A; returns -S sigma of those blocks.
Eigen::VectorXd self_blocks(const Context& ctx, const Eigen::VectorXd& sigma, Eigen::MatrixXd& A) {
  const int n = ctx.model.panel_count();
  const int nb = static_cast<int>(ctx.model.bodies().size());
  Eigen::VectorXd source_rhs(n);  // -S sigma
  for (int b = 0; b < nb; ++b) {
    const int b0 = ctx.model.body_begin(b), nbp = ctx.model.body_end(b) - b0;
    const Eigen::MatrixXd& D = ctx.cache[b].D;
    parallel_for(nbp, nbp > 64 ? ctx.threads : 1, Schedule::fixed(),
                 [&](int j) { A.col(b0 + j).segment(b0, nbp) = D.col(j); });
    source_rhs.segment(b0, nbp).noalias() = -ctx.cache[b].S * sigma.segment(b0, nbp);
  }
  return source_rhs;
}

// Marcov: the velocity of each Kutta-row panel (system.kutta_velocity) and of the frozen wake
// (system.wake_velocity) at the collocation points; zero-sized / zero without Marcov.
void wake_velocities(const Context& ctx, const World& world, const WakePanels& wake,
                     System& system) {
  const double ffr = ctx.options.solver.far_field_ratio;
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const int n = ctx.model.panel_count();
  const int nk = static_cast<int>(wake.kutta_list.size());
  std::vector<Vector3>& kutta_vel = system.kutta_velocity;
  std::vector<Vector3>& wake_w = system.wake_velocity;
  kutta_vel.resize(marcov ? static_cast<std::size_t>(n) * nk : 0);
  wake_w.assign(n, Vector3::Zero());
  if (!marcov) return;
  parallel_for(n, ctx.threads, Schedule::dynamic_chunks(8), [&](int i) {
    const Vector3& x = world.panels[i].centroid;
    Vector3 w = Vector3::Zero();
    for (std::size_t k = 0; k < wake.panels.size(); ++k) {
      const PanelData& p = wake.panels[k];
      if (wake.kutta[k] >= 0)
        kutta_vel[static_cast<std::size_t>(i) * nk + wake.kutta[k]] =
            doublet_velocity(p, x, ffr, wake.core[k]);
      else w += wake.strength[k] * doublet_velocity(p, x, ffr, wake.core[k]);
    }
    for (const WakePanels::Implicit& m : wake.implicit)
      kutta_vel[static_cast<std::size_t>(i) * nk + m.kutta] +=
          m.weight * doublet_velocity(wake.panels[m.panel], x, ffr, wake.core[m.panel]);
    wake_w[i] = w;
  });
}

// The rows in chunks of kChunk collocation points, each chunk computed by one thread with the
// panels in a fixed order: the cross-body doublet entries of A, the Kutta-row potentials
// (kutta_col) and the right-hand side of the other bodies' sources and the frozen wake rows
// (returned). Results do not depend on the thread count. Marcov: the wake's velocities into
// *system.
constexpr int kChunk = 32;

// f(i0, i1) for every chunk [i0, i1) of kChunk of the n collocation points, the chunks shared
// among the threads; each chunk is one call, so its results do not depend on the thread count.
template <class F>
void for_each_chunk(int n, int threads, const F& f) {
  const int chunks = (n + kChunk - 1) / kChunk;
  parallel_for(chunks, threads, Schedule::dynamic_chunks(1),
               [&](int c) { f(c * kChunk, std::min(n, c * kChunk + kChunk)); });
}

Eigen::VectorXd cross_and_wake(const Context& ctx, const World& world, const WakePanels& wake,
                               const Eigen::VectorXd& sigma, Eigen::MatrixXd& A,
                               Eigen::MatrixXd& kutta_col, System& system) {
  const double ffr = ctx.options.solver.far_field_ratio;
  const int n = ctx.model.panel_count();
  const int nb = static_cast<int>(ctx.model.bodies().size());
  Eigen::VectorXd wake_rhs = Eigen::VectorXd::Zero(n);
  const PointSet points = PointSet::centroids(world.panels);
  const double wake_ffr = ffr > 0 && ctx.options.solver.wake_far_field_ratio > 0
                              ? ctx.options.solver.wake_far_field_ratio
                              : ffr;
  const DoubletTree frozen_rows(wake, wake_ffr);  // every wake row but the Kutta row
  for_each_chunk(n, ctx.threads, [&](int i0, int i1) {
    std::array<double, kChunk> r{}, s{}, d{};
    for (int b = 0; b < nb; ++b) {
      const int j0 = ctx.model.body_begin(b), j1 = ctx.model.body_end(b);
      if (world.body_of[i0] == b && world.body_of[i1 - 1] == b) continue;  // own block only
      for (int j = j0; j < j1; ++j) {
        panel_potentials(world.panels[j], points, i0, i1, ffr, s.data(), d.data());
        for (int i = i0; i < i1; ++i) {
          if (world.body_of[i] == b) continue;
          A(i, j) = d[i - i0];
          r[i - i0] -= s[i - i0] * sigma[j];
        }
      }
    }
    for (std::size_t k = 0; k < wake.panels.size(); ++k) {
      if (wake.kutta[k] < 0) continue;
      panel_potentials(wake.panels[k], points, i0, i1, ffr, nullptr, d.data());
      for (int i = i0; i < i1; ++i) kutta_col(i, wake.kutta[k]) = d[i - i0];
    }
    for (const WakePanels::Implicit& m : wake.implicit) {
      panel_potentials(wake.panels[m.panel], points, i0, i1, ffr, nullptr, d.data());
      for (int i = i0; i < i1; ++i) kutta_col(i, m.kutta) += m.weight * d[i - i0];
    }
    std::array<double, kChunk> frozen{};
    frozen_rows.add_potentials(points, i0, i1, frozen.data());
    for (int i = i0; i < i1; ++i) wake_rhs[i] = r[i - i0] - frozen[i - i0];
  });
  wake_velocities(ctx, world, wake, system);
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
    system.kutta_pairs.emplace_back(wake.kutta_list[k].upper, wake.kutta_list[k].lower);
  }
  if (nk > 0) system.kutta_columns = std::move(kutta_col);
  system.rhs = wake_rhs + source_rhs;
  return system;
}

Eigen::VectorXd remesh_rhs(const Context& ctx, const World& world, const WakeChange& remesh) {
  const double ffr = ctx.options.solver.far_field_ratio;
  const int n = ctx.model.panel_count();
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
  const PointSet points = PointSet::centroids(world.panels);
  for_each_chunk(n, ctx.threads, [&](int i0, int i1) {
    std::array<double, kChunk> r{}, d{};
    for (std::size_t k = 0; k < remesh.removed.size(); ++k) {
      panel_potentials(remesh.removed[k], points, i0, i1, ffr, nullptr, d.data());
      for (int i = i0; i < i1; ++i) r[i - i0] += remesh.removed_strength[k] * d[i - i0];
    }
    for (std::size_t k = 0; k < remesh.added.size(); ++k) {
      panel_potentials(remesh.added[k], points, i0, i1, ffr, nullptr, d.data());
      for (int i = i0; i < i1; ++i) r[i - i0] -= remesh.added_strength[k] * d[i - i0];
    }
    for (int i = i0; i < i1; ++i) out[i] = r[i - i0];
  });
  return out;
}

}  // namespace vortexd::panel::detail
