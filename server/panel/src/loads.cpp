#include "vortexd/panel/loads.h"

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

// Centroid, vector area of panel i from world nodes (same construction as the solver).
void panel_area(const Surface& surface, const std::vector<Vector3>& nodes, std::size_t i,
                Vector3* centroid, Vector3* normal_area) {
  const auto& p = surface.panels()[i];
  if (p[3] < 0) {
    *normal_area = 0.5 * (nodes[p[1]] - nodes[p[0]]).cross(nodes[p[2]] - nodes[p[0]]);
    *centroid = (nodes[p[0]] + nodes[p[1]] + nodes[p[2]]) / 3.0;
    return;
  }
  const Vector3 &p0 = nodes[p[0]], &p1 = nodes[p[1]], &p2 = nodes[p[2]], &p3 = nodes[p[3]];
  *normal_area = 0.5 * (p2 - p0).cross(p3 - p1);
  const double a1 = 0.5 * (p1 - p0).cross(p2 - p0).norm();
  const double a2 = 0.5 * (p2 - p0).cross(p3 - p0).norm();
  *centroid = (a1 * (p0 + p1 + p2) / 3.0 + a2 * (p0 + p2 + p3) / 3.0) / (a1 + a2);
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

TrefftzResult trefftz(const std::vector<Vector3>& nodes,
                      const std::vector<std::array<int, 2>>& strips, const std::vector<double>& gamma,
                      const Vector3& v, const Vector3& lift_dir, double density) {
  TrefftzResult out;
  const double speed = v.norm();
  if (!(speed > 0) || strips.empty()) return out;
  const Vector3 d = v / speed;
  // Project onto the Trefftz plane (through the origin, normal d).
  std::vector<Vector3> y(nodes.size());
  for (std::size_t k = 0; k < nodes.size(); ++k) y[k] = nodes[k] - nodes[k].dot(d) * d;
  // Trailing filaments (directed downstream) at the strip ends.
  std::vector<double> filament(nodes.size(), 0.0);
  for (std::size_t s = 0; s < strips.size(); ++s) {
    filament[strips[s][1]] += gamma[s];
    filament[strips[s][0]] -= gamma[s];
  }
  for (std::size_t s = 0; s < strips.size(); ++s) {
    const Vector3 a = y[strips[s][0]], b = y[strips[s][1]];
    const Vector3 mid = 0.5 * (a + b);
    Vector3 w = Vector3::Zero();
    for (std::size_t k = 0; k < y.size(); ++k) {
      if (filament[k] == 0.0) continue;
      const Vector3 r = mid - y[k];
      const double r2 = r.squaredNorm();
      if (r2 < 1e-300) continue;
      w += filament[k] / (2.0 * std::numbers::pi * r2) * d.cross(r);
    }
    const Vector3 bound = b - a;
    out.induced_drag += density * gamma[s] * (0.5 * w).cross(bound).dot(d);
    out.lift += density * gamma[s] * v.cross(bound).dot(lift_dir);
  }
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
