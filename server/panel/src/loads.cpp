#include "vortexd/panel/loads.h"

#include "vortexd/panel/influence.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace vortexd::panel {

namespace {

Eigen::Isometry3d transform_of(const BodyState& bs) {
  Pose p = bs.pose;
  p.attitude.normalize();
  return p.transform();
}

// World positions of a surface's nodes.
std::vector<Vector3> world_nodes(const Body& body, const BodyState& bs, int s) {
  const auto& nodes = bs.surface_nodes.empty() ? body.surfaces[s].nodes() : bs.surface_nodes[s];
  const Eigen::Isometry3d t = transform_of(bs);
  std::vector<Vector3> out;
  out.reserve(nodes.size());
  for (const auto& x : nodes) out.push_back(t * x);
  return out;
}

// Centroid and vector area of panel i from world nodes, as the solver builds them.
void panel_area(const Surface& surface, const std::vector<Vector3>& nodes, std::size_t i,
                Vector3* centroid, Vector3* normal_area) {
  const auto& p = surface.panels()[i];
  const int c = p[3] < 0 ? 3 : 4;
  std::array<Vector3, 4> corners;
  for (int k = 0; k < c; ++k) corners[k] = nodes[p[k]];
  if (c == 3) corners[3] = corners[2];
  const PanelData d = make_panel(corners, c, surface.diagonal(i));
  *centroid = d.centroid;
  *normal_area = d.area * d.normal;
}

void fill(Coefficients* c, const Eigen::Matrix3d& axes, const Vector3& f, const Vector3& m,
          double q, const ReferenceValues& ref) {
  if (!(q > 0)) return;
  for (int k = 0; k < 3; ++k) {
    c->force[k] = f.dot(axes.col(k)) / (q * ref.area);
    c->moment[k] = m.dot(axes.col(k)) / (q * ref.area * (k == 1 ? ref.chord : ref.span));
  }
}

}  // namespace

namespace {

// 2-D velocity at p of a straight vortex sheet from q0 to q1 of constant strength g (trailing
// vorticity per unit length, directed downstream along d), in the Trefftz plane.
// Local frame e1 = (q1 - q0)/len, e2 = d x e1; the integral of d x (p - q)/|p - q|^2 over the
// panel is 1/2 ln(r0^2/r1^2) e2 - theta e1, theta the angle the panel subtends at p.
Vector3 sheet_velocity(const Vector3& q0, const Vector3& q1, double g, const Vector3& d,
                       const Vector3& p) {
  const Vector3 t = q1 - q0;
  const double len = t.norm();
  if (!(len > 0) || g == 0.0) return Vector3::Zero();
  const Vector3 e1 = t / len, e2 = d.cross(e1);
  const Vector3 r = p - q0;
  const double x = r.dot(e1), z = r.dot(e2);
  const double r0 = x * x + z * z, r1 = (x - len) * (x - len) + z * z;
  if (r0 < 1e-300 || r1 < 1e-300) return Vector3::Zero();
  const double theta = std::atan2(z * len, x * (x - len) + z * z);
  return g / (2.0 * std::numbers::pi) * (0.5 * std::log(r0 / r1) * e2 - theta * e1);
}

}  // namespace

TrefftzResult trefftz(const std::vector<Vector3>& nodes,
                      const std::vector<std::array<int, 2>>& strips, const std::vector<double>& gamma,
                      const Vector3& v, const Vector3& lift_dir, double density) {
  TrefftzResult out;
  const double speed = v.norm();
  if (!(speed > 0) || strips.empty()) return out;
  const Vector3 d = v / speed;
  auto project = [&](const Vector3& x) -> Vector3 { return x - x.dot(d) * d; };

  // Lift: Kutta-Joukowski on the bound vortices of the strips (exact for strip-wise Gamma).
  for (std::size_t s = 0; s < strips.size(); ++s)
    out.lift += density * gamma[s] * v.cross(nodes[strips[s][1]] - nodes[strips[s][0]]).dot(lift_dir);

  // Induced drag: Gamma(s) interpolated linearly between strip midpoints (zero at free ends),
  // so the trailing sheet has finite energy; D = rho/2 integral Gamma (w . (t x d)) ds, the
  // integral by Gauss-Legendre on every piece of the polyline. Chains follow a -> b links.
  std::vector<int> next(strips.size(), -1), prev(strips.size(), -1);
  for (std::size_t s = 0; s < strips.size(); ++s)
    for (std::size_t r = 0; r < strips.size(); ++r)
      if (r != s && strips[s][1] == strips[r][0] && next[s] < 0 && prev[r] < 0) {
        next[s] = static_cast<int>(r);
        prev[r] = static_cast<int>(s);
      }
  struct Piece {
    Vector3 q0, q1;
    double g0, g1;  // Gamma at the ends
  };
  std::vector<Piece> pieces;
  std::vector<bool> used(strips.size(), false);
  auto walk = [&](int start, bool loop) {
    std::vector<Vector3> q;
    std::vector<double> g;
    if (!loop) {
      q.push_back(project(nodes[strips[start][0]]));
      g.push_back(0.0);
    }
    int s = start;
    do {
      used[s] = true;
      q.push_back(project(0.5 * (nodes[strips[s][0]] + nodes[strips[s][1]])));
      g.push_back(gamma[s]);
      if (next[s] < 0) {
        q.push_back(project(nodes[strips[s][1]]));
        g.push_back(0.0);
      }
      s = next[s];
    } while (s >= 0 && s != start);
    if (loop) {
      q.push_back(q.front());
      g.push_back(g.front());
    }
    for (std::size_t k = 0; k + 1 < q.size(); ++k) pieces.push_back({q[k], q[k + 1], g[k], g[k + 1]});
  };
  for (std::size_t s = 0; s < strips.size(); ++s)
    if (prev[s] < 0 && !used[s]) walk(static_cast<int>(s), false);
  for (std::size_t s = 0; s < strips.size(); ++s)
    if (!used[s]) walk(static_cast<int>(s), true);

  // Trailing vorticity per length of each piece: -dGamma/ds.
  std::vector<double> vorticity(pieces.size());
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    const double len = (pieces[k].q1 - pieces[k].q0).norm();
    vorticity[k] = len > 0 ? -(pieces[k].g1 - pieces[k].g0) / len : 0.0;
  }
  static constexpr double xg[6] = {-0.9324695142031521, -0.6612093864662645, -0.2386191860831969,
                                   0.2386191860831969,  0.6612093864662645,  0.9324695142031521};
  static constexpr double wg[6] = {0.1713244923791704, 0.3607615730481386, 0.4679139345726910,
                                   0.4679139345726910, 0.3607615730481386, 0.1713244923791704};
  double drag = 0.0;
  for (const Piece& p : pieces) {
    const Vector3 t = p.q1 - p.q0;
    const double len = t.norm();
    if (!(len > 0)) continue;
    const Vector3 normal = t.cross(d) / len;  // t x d, unit
    for (int k = 0; k < 6; ++k) {
      const double f = 0.5 * (xg[k] + 1.0);
      const Vector3 x = p.q0 + f * t;
      Vector3 w = Vector3::Zero();
      for (std::size_t j = 0; j < pieces.size(); ++j)
        w += sheet_velocity(pieces[j].q0, pieces[j].q1, vorticity[j], d, x);
      const double g = p.g0 + f * (p.g1 - p.g0);
      drag += 0.5 * wg[k] * len * g * w.dot(normal);
    }
  }
  out.induced_drag = 0.5 * density * drag;
  return out;
}

std::vector<BodyLoads> compute_loads(const Model& model, const State& state, double density,
                                     const std::vector<Vector3>& reference_points) {
  if (!state.solved || state.pressure.size() != model.panel_count())
    throw std::invalid_argument("compute_loads: the state has no solution yet (call a solve first)");
  if (!reference_points.empty() && reference_points.size() != model.bodies().size())
    throw std::invalid_argument("compute_loads: expected one reference point per body");
  std::vector<BodyLoads> out(model.bodies().size());
  for (std::size_t b = 0; b < model.bodies().size(); ++b) {
    const Body& body = model.bodies()[b];
    const BodyState& bs = state.bodies[b];
    const Eigen::Isometry3d t = transform_of(bs);
    BodyLoads& L = out[b];
    L.reference_point = reference_points.empty() ? Vector3(t * body.reference.moment_point)
                                                 : reference_points[b];
    for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
      const Surface& surface = body.surfaces[s];
      const std::vector<Vector3> nodes = world_nodes(body, bs, static_cast<int>(s));
      const int g0 = model.offset(static_cast<int>(b), static_cast<int>(s));
      for (std::size_t i = 0; i < surface.panel_count(); ++i) {
        Vector3 c, na;
        panel_area(surface, nodes, i, &c, &na);
        const Vector3 f = -state.pressure[g0 + static_cast<int>(i)] * na;
        L.force += f;
        L.moment += (c - L.reference_point).cross(f);
      }
    }
    const Vector3 vrel = state.wind - bs.velocity;
    L.dynamic_pressure = 0.5 * density * vrel.squaredNorm();
    const Eigen::Matrix3d R = t.linear();
    const Vector3 lift_b = R * body.reference.lift_axis;
    Vector3 xa = vrel.norm() > 0 ? Vector3(vrel.normalized()) : Vector3(R * Vector3::UnitX());
    Vector3 za = lift_b - lift_b.dot(xa) * xa;
    if (za.norm() < 1e-12) za = xa.unitOrthogonal();
    za.normalize();
    const Vector3 ya = za.cross(xa);
    L.wind_axes.col(0) = xa;
    L.wind_axes.col(1) = ya;
    L.wind_axes.col(2) = za;
    fill(&L.wind, L.wind_axes, L.force, L.moment, L.dynamic_pressure, body.reference);
    fill(&L.body, R, L.force, L.moment, L.dynamic_pressure, body.reference);

    // Trefftz plane over every lifting surface of the body.
    std::vector<Vector3> te;
    std::vector<std::array<int, 2>> strips;
    std::vector<double> gamma;
    for (std::size_t w = 0; w < model.wakes().size(); ++w) {
      const WakeTopology& topo = model.wakes()[w];
      if (topo.body != static_cast<int>(b) || w >= state.wakes.size() || state.wakes[w].rows() < 1)
        continue;
      const int base = static_cast<int>(te.size());
      const std::vector<Vector3> nodes = world_nodes(body, bs, topo.surface);
      for (int node : topo.slot_node) te.push_back(nodes[node]);
      for (std::size_t s = 0; s < topo.segment_slots.size(); ++s) {
        strips.push_back({base + topo.segment_slots[s][0], base + topo.segment_slots[s][1]});
        gamma.push_back(state.wakes[w].strength[s]);
      }
    }
    if (L.dynamic_pressure > 0 && !strips.empty()) {
      const TrefftzResult tr = trefftz(te, strips, gamma, vrel, za, density);
      L.CL_trefftz = tr.lift / (L.dynamic_pressure * body.reference.area);
      L.CDi_trefftz = tr.induced_drag / (L.dynamic_pressure * body.reference.area);
    }
  }
  return out;
}

Eigen::VectorXd pressure_coefficients(const Model& model, const State& state, double density) {
  if (!state.solved || state.pressure.size() != model.panel_count())
    throw std::invalid_argument("pressure_coefficients: the state has no solution yet");
  Eigen::VectorXd cp(model.panel_count());
  for (std::size_t b = 0; b < model.bodies().size(); ++b) {
    const double q = 0.5 * density * (state.wind - state.bodies[b].velocity).squaredNorm();
    for (int g = model.body_begin(static_cast<int>(b)); g < model.body_end(static_cast<int>(b)); ++g)
      cp[g] = q > 0 ? state.pressure[g] / q : 0.0;
  }
  return cp;
}

}  // namespace vortexd::panel
