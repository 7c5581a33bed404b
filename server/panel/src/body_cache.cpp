#include "body_cache.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>

#include "influence_batch.h"
#include "parallel_for.h"

namespace vortexd::panel::detail {

// The gradient stencils of one body (body-local panel indices): the panels that share a node
// with panel i, reached around that node without crossing a trailing edge (the doublet jumps
// there). A property of the topology alone, so it is computed once per workspace.
std::vector<std::vector<int>> gradient_stencils(const Model& model, int b) {
  const Body& body = model.bodies()[b];
  std::vector<std::vector<int>> out;
  for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
    const Surface& surface = body.surfaces[s];
    const int base = model.offset(b, static_cast<int>(s)) - model.body_begin(b);
    const int np = static_cast<int>(surface.panel_count());
    // Panels around each node, split into fans that do not cross a trailing edge.
    std::vector<std::vector<int>> around(surface.node_count());
    for (int i = 0; i < np; ++i)
      for (int k = 0; k < surface.corner_count(i); ++k) around[surface.panels()[i][k]].push_back(i);
    std::vector<std::vector<int>> stencil(np);
    for (std::size_t v = 0; v < around.size(); ++v) {
      const auto& fan = around[v];
      std::vector<int> comp(fan.size());
      for (std::size_t a = 0; a < fan.size(); ++a) comp[a] = static_cast<int>(a);
      std::function<int(int)> find = [&](int x) { return comp[x] == x ? x : comp[x] = find(comp[x]); };
      for (std::size_t a = 0; a < fan.size(); ++a)
        for (int k = 0; k < surface.corner_count(fan[a]); ++k) {
          const int j = surface.neighbour(fan[a], k);
          if (j < 0 || surface.is_trailing_edge_pair(fan[a], j)) continue;
          const auto it = std::find(fan.begin(), fan.end(), j);
          if (it != fan.end()) comp[find(static_cast<int>(a))] = find(static_cast<int>(it - fan.begin()));
        }
      for (std::size_t a = 0; a < fan.size(); ++a)
        for (std::size_t c = 0; c < fan.size(); ++c)
          if (a != c && find(static_cast<int>(a)) == find(static_cast<int>(c)))
            stencil[fan[a]].push_back(fan[c]);
    }
    for (int i = 0; i < np; ++i) {
      auto& st = stencil[i];
      std::sort(st.begin(), st.end());
      st.erase(std::unique(st.begin(), st.end()), st.end());
      for (int& j : st) j += base;
      out.push_back(std::move(st));
    }
  }
  return out;
}

// Surface-gradient weights of one body, from its body-frame panels: grad(mu)_i =
// sum_k weight_k (mu_{neighbour_k} - mu_i), in (l, m) components, over the stencils above. A
// linear least-squares fit over that vertex stencil is second-order accurate on regular meshes
// (the stencil is symmetric) and stays well conditioned on the strongly stretched panels of a
// wing; a quadratic fit was tried and is not. The fit is solved by its 2 x 2 normal equations
// (the columns are scaled by the panel's diameter); a stencil of collinear neighbours (rank
// below 2) gets no weights.
std::vector<Gradient> gradient_weights(const std::vector<std::vector<int>>& stencils,
                                       const std::vector<PanelData>& panels,
                                       const std::vector<Vector3>& l, const std::vector<Vector3>& m,
                                       int threads) {
  const int n = static_cast<int>(stencils.size());
  std::vector<Gradient> out(n);
  parallel_for(n, threads, Schedule::fixed(), [&](int i) {
    const auto& st = stencils[i];
    const int k = static_cast<int>(st.size());
    const double h = std::max(panels[i].diameter, 1e-300);
    Eigen::Matrix<double, Eigen::Dynamic, 2> M(k, 2);
    for (int r = 0; r < k; ++r) {
      // Unfold the neighbour into the tangent plane, keeping its distance: on a curved
      // surface (a leading edge) plain projection would shorten it and inflate the gradient.
      const Vector3 dx = (panels[st[r]].centroid - panels[i].centroid) / h;
      double x = dx.dot(l[i]), y = dx.dot(m[i]);
      const double planar = std::hypot(x, y);
      if (planar > 0) {
        x *= dx.norm() / planar;
        y *= dx.norm() / planar;
      }
      M(r, 0) = x;
      M(r, 1) = y;
    }
    if (k < 2) return;
    const Eigen::Matrix2d G = M.transpose() * M;
    const double det = G(0, 0) * G(1, 1) - G(0, 1) * G(1, 0);
    const double scale = G.trace();
    if (!(det > 1e-24 * scale * scale)) return;  // sigma_min / sigma_max below ~1e-12
    Eigen::Matrix2d inv;
    inv << G(1, 1), -G(0, 1), -G(1, 0), G(0, 0);
    inv /= det;
    const Eigen::Matrix<double, 2, Eigen::Dynamic> pinv = inv * M.transpose();
    Gradient& g = out[i];
    for (int r = 0; r < k; ++r) {
      g.neighbour.push_back(st[r]);
      g.weight.emplace_back(pinv(0, r) / h, pinv(1, r) / h);
    }
  });
  return out;
}

void update_caches(const Context& ctx, const State& state) {
  const auto& bodies = ctx.model.bodies();
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    BodyCache& c = ctx.cache[b];
    std::vector<std::vector<Vector3>> nodes;
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s)
      nodes.push_back(surface_nodes(bodies[b], state.bodies[b], static_cast<int>(s)));
    if (c.valid && c.nodes == nodes && (!marcov || c.Vdl.size() > 0)) continue;
    build_body_cache(ctx, b, std::move(nodes), c);
  }
}

std::vector<PanelData> body_panels(const Body& body,
                                   const std::vector<std::vector<Vector3>>& nodes) {
  std::vector<PanelData> panels;
  for (std::size_t s = 0; s < body.surfaces.size(); ++s)
    for (std::size_t i = 0; i < body.surfaces[s].panel_count(); ++i)
      panels.push_back(
          panel_of(body.surfaces[s], nodes[s], static_cast<int>(i), Eigen::Isometry3d::Identity()));
  return panels;
}

void tangent_frames(const std::vector<PanelData>& panels, std::vector<Vector3>& l,
                    std::vector<Vector3>& m) {
  const std::size_t n = panels.size();
  l.resize(n);
  m.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Vector3 e = panels[i].corner[1] - panels[i].corner[0];
    e -= e.dot(panels[i].normal) * panels[i].normal;
    l[i] = e.norm() > 0 ? Vector3(e.normalized()) : panels[i].normal.unitOrthogonal();
    m[i] = panels[i].normal.cross(l[i]);
  }
}

void build_self_blocks(const Context& ctx, const Body& body, const std::vector<PanelData>& panels,
                       const std::vector<Vector3>& l, const std::vector<Vector3>& m,
                       SelfBlocks& out) {
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const double ffr = ctx.options.solver.far_field_ratio;
  const int n = static_cast<int>(panels.size());
  resize_huge(out.D, n, n);
  resize_huge(out.S, n, n);
  for (Eigen::MatrixXd* v : {&out.Vdl, &out.Vdm, &out.Vsl, &out.Vsm})
    v->resize(marcov ? n : 0, marcov ? n : 0);
  // Column-major storage: fill column j (source panel) for all rows i in one task.
  const PointSet points = PointSet::centroids(panels);
  parallel_for(n, ctx.threads, Schedule::dynamic_chunks(8), [&](int j) {
    const PanelData& pj = panels[j];
    panel_potentials(pj, points, 0, n, ffr, &out.S(0, j), &out.D(0, j));
    out.D(j, j) = 0.0;  // set below from the closed-surface identity
    if (!marcov) return;
    for (int i = 0; i < n; ++i) {
      const Vector3& x = panels[i].centroid;
      const Vector3 vd = doublet_velocity(pj, x, ffr, 0.0);
      const Vector3 vs = source_velocity(pj, x, ffr, 0.0);
      out.Vdl(i, j) = vd.dot(l[i]);
      out.Vdm(i, j) = vd.dot(m[i]);
      out.Vsl(i, j) = vs.dot(l[i]);
      out.Vsm(i, j) = vs.dot(m[i]);
    }
  });
  // Self term: the doublet sheet of a closed surface sums to -1 at an inner point, so
  // D_ii = -1 - sum_{j != i} D_ij over the panel's own surface. This is the inner-side limit
  // for a flat panel (-1/2) and the consistent one for a twisted panel, whose centroid is not
  // on its two triangles; it also makes a constant mu give exactly zero inner potential.
  for (std::size_t s = 0, begin = 0; s < body.surfaces.size(); ++s) {
    const std::size_t end = begin + body.surfaces[s].panel_count();
    for (std::size_t i = begin; i < end; ++i)
      out.D(i, i) = -1.0 - out.D.block(i, begin, 1, end - begin).sum();
    begin = end;
  }
}

void build_body_cache(const Context& ctx, std::size_t b, std::vector<std::vector<Vector3>> nodes,
                      BodyCache& c) {
  const Body& body = ctx.model.bodies()[b];
  const std::vector<PanelData> panels = body_panels(body, nodes);
  tangent_frames(panels, c.l, c.m);
  c.rest = true;
  for (std::size_t s = 0; s < body.surfaces.size(); ++s)
    c.rest = c.rest && nodes[s] == body.surfaces[s].nodes();
  c.nearest.reset();
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  if (!c.rest && ctx.options.solver.mode_table_step > 0 && mode_table_fits(panels.size(), marcov))
    if (const auto a = mode_amplitude(body, nodes))
      c.nearest = interpolate_self_blocks(ctx, b, *a, c.table, c);
  if (!c.nearest) build_self_blocks(ctx, body, panels, c.l, c.m, c);
  if (c.stencils.empty()) c.stencils = gradient_stencils(ctx.model, static_cast<int>(b));
  c.gradient = gradient_weights(c.stencils, panels, c.l, c.m, ctx.threads);
  c.lu.reset();
  c.nodes = std::move(nodes);
  c.valid = true;
}

}  // namespace vortexd::panel::detail
