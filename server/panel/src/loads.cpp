#include "vortexd/panel/loads.h"

#include "vortexd/panel/influence.h"

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#include <sleef.h>
#define VORTEXD_TREFFTZ_AVX2 1
#endif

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
  // make_panel's centroid and area vector, without the rest of PanelData (a tenth of a kite
  // step's session time went to the rest): the same corner order, the same formulas.
  const int diagonal = surface.diagonal(i);
  if (c == 4 && (diagonal < 0 ? shorter_diagonal(corners) : diagonal) == 1)
    corners = {corners[1], corners[2], corners[3], corners[0]};
  const auto& q = corners;
  Vector3 na;
  if (c == 3) {
    na = 0.5 * (q[1] - q[0]).cross(q[2] - q[0]);
    *centroid = (q[0] + q[1] + q[2]) / 3.0;
  } else {
    na = 0.5 * (q[2] - q[0]).cross(q[3] - q[1]);
    const double a1 = 0.5 * (q[1] - q[0]).cross(q[2] - q[0]).norm();
    const double a2 = 0.5 * (q[2] - q[0]).cross(q[3] - q[0]).norm();
    const Vector3 c1 = (q[0] + q[1] + q[2]) / 3.0, c2 = (q[0] + q[2] + q[3]) / 3.0;
    *centroid = (a1 + a2) > 0 ? Vector3((a1 * c1 + a2 * c2) / (a1 + a2))
                              : Vector3((q[0] + q[1] + q[2] + q[3]) / 4.0);
  }
  const double area = na.norm();
  *normal_area = area * (area > 0 ? Vector3(na / area) : Vector3::UnitZ());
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
// panel is 1/2 ln(r0^2/r1^2) e2 - theta e1, theta the angle the panel subtends at p (zero where
// p is an end of the sheet).
//
// The sheets of a Trefftz plane, each with what its velocity needs: q0, the frame e1, e2, the
// length and g / 2 pi. Sheets that induce nothing (zero length or strength) are left out. In
// structure-of-arrays layout padded to a multiple of four with sheets of zero strength far away,
// for the AVX2 path (which evaluates four sheets at once, atan2 and log from SLEEF, 1 ULP).
class Sheets {
 public:
  void add(const Vector3& q0, const Vector3& q1, double g, const Vector3& d) {
    const Vector3 t = q1 - q0;
    const double len = t.norm();
    if (!(len > 0) || g == 0.0) return;
    const Vector3 e1 = t / len, e2 = d.cross(e1);
    push(q0, e1, e2, len, g / (2.0 * std::numbers::pi));
  }
  void pad() {
    while (len_.size() % 4 != 0)
      push(Vector3::Constant(1e100), Vector3::UnitX(), Vector3::UnitZ(), 1.0, 0.0);
  }
  /// The velocity of all sheets at p (pad() first).
  Vector3 velocity(const Vector3& p) const;

 private:
  void push(const Vector3& q0, const Vector3& e1, const Vector3& e2, double len, double coef) {
    for (int a = 0; a < 3; ++a) {
      q0_[a].push_back(q0[a]);
      e1_[a].push_back(e1[a]);
      e2_[a].push_back(e2[a]);
    }
    len_.push_back(len);
    coef_.push_back(coef);
  }
  std::array<std::vector<double>, 3> q0_, e1_, e2_;
  std::vector<double> len_, coef_;
};

#ifdef VORTEXD_TREFFTZ_AVX2
Vector3 Sheets::velocity(const Vector3& p) const {
  using V = __m256d;
  const auto set1 = [](double a) { return _mm256_set1_pd(a); };
  const auto load = [](const std::vector<double>& v, std::size_t j) {
    return _mm256_loadu_pd(&v[j]);
  };
  V wx = _mm256_setzero_pd(), wy = wx, wz = wx;
  const V px = set1(p.x()), py = set1(p.y()), pz = set1(p.z()), tiny = set1(1e-300);
  for (std::size_t j = 0; j < len_.size(); j += 4) {
    const V rx = px - load(q0_[0], j), ry = py - load(q0_[1], j), rz = pz - load(q0_[2], j);
    const V e1x = load(e1_[0], j), e1y = load(e1_[1], j), e1z = load(e1_[2], j);
    const V e2x = load(e2_[0], j), e2y = load(e2_[1], j), e2z = load(e2_[2], j);
    const V len = load(len_, j);
    const V x = _mm256_fmadd_pd(rx, e1x, _mm256_fmadd_pd(ry, e1y, rz * e1z));
    const V z = _mm256_fmadd_pd(rx, e2x, _mm256_fmadd_pd(ry, e2y, rz * e2z));
    const V xm = x - len;
    const V r0 = _mm256_fmadd_pd(x, x, z * z), r1 = _mm256_fmadd_pd(xm, xm, z * z);
    const V ok =
        _mm256_and_pd(_mm256_cmp_pd(r0, tiny, _CMP_GE_OQ), _mm256_cmp_pd(r1, tiny, _CMP_GE_OQ));
    const V theta = Sleef_atan2d4_u10avx2(z * len, _mm256_fmadd_pd(x, xm, z * z));
    const V coef = load(coef_, j);
    const V a = _mm256_and_pd(ok, coef * set1(0.5) * Sleef_logd4_u10avx2(r0 / r1));
    const V b = _mm256_and_pd(ok, coef * theta);
    wx = wx + _mm256_fmsub_pd(a, e2x, b * e1x);
    wy = wy + _mm256_fmsub_pd(a, e2y, b * e1y);
    wz = wz + _mm256_fmsub_pd(a, e2z, b * e1z);
  }
  alignas(32) double sx[4], sy[4], sz[4];
  _mm256_store_pd(sx, wx);
  _mm256_store_pd(sy, wy);
  _mm256_store_pd(sz, wz);
  return {(sx[0] + sx[1]) + (sx[2] + sx[3]), (sy[0] + sy[1]) + (sy[2] + sy[3]),
          (sz[0] + sz[1]) + (sz[2] + sz[3])};
}
#else
Vector3 Sheets::velocity(const Vector3& p) const {
  Vector3 w = Vector3::Zero();
  for (std::size_t j = 0; j < len_.size(); ++j) {
    const Vector3 e1(e1_[0][j], e1_[1][j], e1_[2][j]), e2(e2_[0][j], e2_[1][j], e2_[2][j]);
    const Vector3 r = p - Vector3(q0_[0][j], q0_[1][j], q0_[2][j]);
    const double len = len_[j], x = r.dot(e1), z = r.dot(e2);
    const double r0 = x * x + z * z, r1 = (x - len) * (x - len) + z * z;
    if (r0 < 1e-300 || r1 < 1e-300) continue;
    const double theta = std::atan2(z * len, x * (x - len) + z * z);
    w += coef_[j] * (0.5 * std::log(r0 / r1) * e2 - theta * e1);
  }
  return w;
}
#endif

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
  Sheets sheets;
  for (std::size_t j = 0; j < pieces.size(); ++j)
    sheets.add(pieces[j].q0, pieces[j].q1, vorticity[j], d);
  sheets.pad();
  double drag = 0.0;
  for (const Piece& p : pieces) {
    const Vector3 t = p.q1 - p.q0;
    const double len = t.norm();
    if (!(len > 0)) continue;
    const Vector3 normal = t.cross(d) / len;  // t x d, unit
    for (int k = 0; k < 6; ++k) {
      const double f = 0.5 * (xg[k] + 1.0);
      const Vector3 x = p.q0 + f * t;
      const Vector3 w = sheets.velocity(x);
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
