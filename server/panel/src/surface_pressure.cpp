#include "surface_pressure.h"

#include "body_cache.h"
#include "parallel_for.h"

namespace vortexd::panel::detail {

DoubletRate doublet_rate(const Eigen::VectorXd& mu, const Eigen::VectorXd* previous,
                         const Eigen::VectorXd& correction, double dt,
                         const Eigen::VectorXd& before, double before_dt, int order) {
  const Eigen::Index n = mu.size();
  DoubletRate out;
  out.rate.setZero(n);
  if (!previous || previous->size() != n || !(dt > 0)) return out;
  const bool corrected = correction.size() == n;
  out.carried = corrected ? Eigen::VectorXd(*previous + correction) : *previous;
  out.dt = dt;
  if (order >= 2 && before.size() == n && before_dt > 0 && dt <= kMaxBdf2StepRatio * before_dt) {
    // Variable-step BDF2 at t_n over t_n, t_n - dt, t_n - dt - before_dt (w = dt / before_dt):
    // exact for quadratics in time.
    const double w = dt / before_dt;
    const double a0 = (1.0 + 2.0 * w) / (1.0 + w), a1 = 1.0 + w, a2 = w * w / (1.0 + w);
    if (corrected) out.rate = (a0 * mu - a1 * out.carried + a2 * (before + correction)) / dt;
    else out.rate = (a0 * mu - a1 * out.carried + a2 * before) / dt;
  } else {
    out.rate = (mu - out.carried) / dt;
  }
  return out;
}

std::vector<Vector3> marcov_tangential_velocity(const Context& ctx, const World& world,
                                                const WakePanels& wake, const System& system,
                                                const Eigen::VectorXd& sigma,
                                                const Eigen::VectorXd& mu) {
  const double ffr = ctx.options.solver.far_field_ratio;
  const int n = ctx.model.panel_count();
  const int nb = static_cast<int>(ctx.model.bodies().size());
  const int nk = static_cast<int>(wake.kutta_list.size());
  std::vector<Vector3> w_t(n, Vector3::Zero());
  for (int b = 0; b < nb; ++b) {
    const int b0 = ctx.model.body_begin(b), nbp = ctx.model.body_end(b) - b0;
    const BodyCache& c = ctx.cache[b];
    const Eigen::VectorXd wl = c.Vdl * mu.segment(b0, nbp) + c.Vsl * sigma.segment(b0, nbp);
    const Eigen::VectorXd wm = c.Vdm * mu.segment(b0, nbp) + c.Vsm * sigma.segment(b0, nbp);
    for (int i = 0; i < nbp; ++i) w_t[b0 + i] = wl[i] * world.l[b0 + i] + wm[i] * world.m[b0 + i];
  }
  parallel_for(n, ctx.threads, Schedule::dynamic_chunks(8), [&](int i) {
    Vector3 w = system.wake_velocity[i];
    for (int k = 0; k < nk; ++k)
      w += (mu[wake.kutta_list[k].upper] - mu[wake.kutta_list[k].lower]) *
           system.kutta_velocity[static_cast<std::size_t>(i) * nk + k];
    if (nb > 1) {
      const Vector3& x = world.panels[i].centroid;
      for (int j = 0; j < n; ++j) {
        if (world.body_of[j] == world.body_of[i]) continue;
        w += sigma[j] * source_velocity(world.panels[j], x, ffr, 0.0) +
             mu[j] * doublet_velocity(world.panels[j], x, ffr, 0.0);
      }
    }
    const Vector3& nrm = world.panels[i].normal;
    w_t[i] += w - w.dot(nrm) * nrm;
  });
  return w_t;
}

void surface_pressure(const Context& ctx, const World& world, const Sources& sources,
                      const Eigen::VectorXd& mu, const std::vector<Vector3>& w_t,
                      Eigen::VectorXd dmu_dt, State& state) {
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const int n = ctx.model.panel_count();
  const int nb = static_cast<int>(ctx.model.bodies().size());
  const std::vector<Vector3>& vkin = sources.vkin;
  state.dphi_dt = std::move(dmu_dt);
  state.surface_velocity.resize(n);
  state.pressure.resize(n);
  const double rho = ctx.options.density;
  for (int b = 0; b < nb; ++b) {
    const int b0 = ctx.model.body_begin(b), b1 = ctx.model.body_end(b);
    for (int i = b0; i < b1; ++i) {
      const Gradient& g = ctx.cache[b].gradient[i - b0];
      Eigen::Vector2d grad = Eigen::Vector2d::Zero();
      for (std::size_t k = 0; k < g.neighbour.size(); ++k)
        grad += g.weight[k] * (mu[g.neighbour[k] + b0] - mu[i]);
      const Vector3 gmu = grad[0] * world.l[i] + grad[1] * world.m[i];
      const Vector3& nrm = world.panels[i].normal;
      const Vector3 vt = vkin[i] - vkin[i].dot(nrm) * nrm;
      const Vector3 v = marcov ? Vector3(vt + w_t[i] + 0.5 * gmu) : Vector3(vt + gmu);
      state.surface_velocity[i] = v;
      state.pressure[i] =
          0.5 * rho * (vkin[i].squaredNorm() - v.squaredNorm()) - rho * state.dphi_dt[i];
    }
  }
}

}  // namespace vortexd::panel::detail
