#include "vortexd/panel/influence.h"

#include <cmath>
#include <numbers>

namespace vortexd::panel {

namespace {

constexpr double kInv4Pi = 0.25 / std::numbers::pi;

}  // namespace

int shorter_diagonal(const std::array<Vector3, 4>& c) {
  return (c[3] - c[1]).squaredNorm() < (1.0 - 1e-9) * (c[2] - c[0]).squaredNorm() ? 1 : 0;
}

PanelData make_panel(const std::array<Vector3, 4>& given, int corners, int diagonal) {
  PanelData p;
  p.corners = corners;
  // A non-planar quadrilateral is two triangles split along a diagonal (see the header):
  // split along 1-3 is the given corners rotated by one.
  std::array<Vector3, 4> c = given;
  if (corners == 4 && (diagonal < 0 ? shorter_diagonal(given) : diagonal) == 1)
    c = {given[1], given[2], given[3], given[0]};
  p.corner = c;
  Vector3 normal_area;
  if (corners == 3) {
    p.corner[3] = c[2];
    normal_area = 0.5 * (c[1] - c[0]).cross(c[2] - c[0]);
    p.centroid = (c[0] + c[1] + c[2]) / 3.0;
  } else {
    normal_area = 0.5 * (c[2] - c[0]).cross(c[3] - c[1]);
    const double a1 = 0.5 * (c[1] - c[0]).cross(c[2] - c[0]).norm();
    const double a2 = 0.5 * (c[2] - c[0]).cross(c[3] - c[0]).norm();
    const Vector3 c1 = (c[0] + c[1] + c[2]) / 3.0, c2 = (c[0] + c[2] + c[3]) / 3.0;
    p.centroid = (a1 + a2) > 0 ? Vector3((a1 * c1 + a2 * c2) / (a1 + a2))
                               : Vector3((c[0] + c[1] + c[2] + c[3]) / 4.0);
  }
  p.area = normal_area.norm();
  p.normal = p.area > 0 ? Vector3(normal_area / p.area) : Vector3::UnitZ();
  double d = 0.0, offset = 0.0;
  for (int a = 0; a < corners; ++a) {
    for (int b = a + 1; b < corners; ++b) d = std::max(d, (p.corner[a] - p.corner[b]).norm());
    const double h = (p.corner[a] - p.centroid).dot(p.normal);
    offset = std::max(offset, std::abs(h));
    p.flat[a] = p.corner[a] - h * p.normal;
  }
  p.diameter = d;
  p.planar = offset <= 1e-12 * d;
  if (p.planar) p.flat = p.corner;
  if (corners == 3) p.flat[3] = p.flat[2];
  for (int k = 0; k < corners; ++k) {
    const Vector3 e = p.flat[(k + 1) % corners] - p.flat[k];
    p.edge_length[k] = e.norm();
    p.edge_normal[k] = p.edge_length[k] > 0 ? Vector3(e.cross(p.normal) / p.edge_length[k])
                                            : Vector3::Zero();
  }
  // Second moment: triangles (0,1,2) and (0,2,3) about the centroid; for a triangle with
  // vertices v_i (relative), integral of v v^T dA = A/12 (sum v_i v_i^T + s s^T), s = sum v_i.
  auto add_triangle = [&](const Vector3& v0, const Vector3& v1, const Vector3& v2) {
    const double area = 0.5 * (v1 - v0).cross(v2 - v0).norm();
    const Vector3 s = v0 + v1 + v2;
    p.second_moment += area / 12.0 *
        (v0 * v0.transpose() + v1 * v1.transpose() + v2 * v2.transpose() + s * s.transpose());
  };
  const Vector3 f0 = p.flat[0] - p.centroid, f1 = p.flat[1] - p.centroid,
                f2 = p.flat[2] - p.centroid;
  add_triangle(f0, f1, f2);
  if (corners == 4) add_triangle(f0, f2, p.flat[3] - p.centroid);
  p.second_moment_trace = p.second_moment.trace();
  return p;
}

namespace {

// Solid angle of triangle (a, b, c) from relative vectors and their lengths (Van Oosterom and
// Strackee: tan(Omega/2) = num/den). Omega is positive when x sees the triangle clockwise, i.e.
// from the side its right-hand normal points to; hence the minus.
inline double solid_angle(const Vector3& r1, double l1, const Vector3& r2, double l2,
                          const Vector3& r3, double l3) {
  const double num = r1.dot(r2.cross(r3));
  const double den = l1 * l2 * l3 + r1.dot(r2) * l3 + r1.dot(r3) * l2 + r2.dot(r3) * l1;
  return 2.0 * std::atan2(-num, den);
}

// Solid angle of a polygon (3 or 4 corners) from its corner vectors relative to x.
inline double polygon_solid_angle(const std::array<Vector3, 4>& r, const std::array<double, 4>& l,
                                  int corners) {
  double omega = solid_angle(r[0], l[0], r[1], l[1], r[2], l[2]);
  if (corners == 4) omega += solid_angle(r[0], l[0], r[2], l[2], r[3], l[3]);
  return omega;
}

inline bool is_far(const PanelData& p, double r2, double far_field_ratio) {
  return far_field_ratio > 0 && r2 > far_field_ratio * far_field_ratio * p.diameter * p.diameter;
}

// Far-field potentials with the quadrupole term (see the header).
inline void far_potentials(const PanelData& p, const Vector3& R, double r2, double* source,
                           double* doublet) {
  const double r = std::sqrt(r2);
  const double inv_r2 = 1.0 / r2, inv_r3 = inv_r2 / r, inv_r5 = inv_r3 * inv_r2;
  const double RJR = R.dot(p.second_moment * R);
  const double nR = p.normal.dot(R);
  if (source)
    *source = -kInv4Pi * (p.area / r + 0.5 * (3.0 * RJR - r2 * p.second_moment_trace) * inv_r5);
  if (doublet)
    *doublet = kInv4Pi * nR *
               (p.area * inv_r3 + 0.5 * (15.0 * RJR * inv_r5 * inv_r2 - 3.0 * p.second_moment_trace * inv_r5));
}

// Exact near field. Integral of 1/r over the flat polygon: sum_k s_k L_k - z Omega_flat (Hess and
// Smith); doublet: Omega of the true corners.
inline void near_potentials(const PanelData& p, const Vector3& x, double* source, double* doublet) {
  std::array<Vector3, 4> r;
  std::array<double, 4> l;
  for (int k = 0; k < p.corners; ++k) {
    r[k] = p.corner[k] - x;
    l[k] = r[k].norm();
  }
  const double omega_true = polygon_solid_angle(r, l, p.corners);
  if (doublet) *doublet = kInv4Pi * omega_true;
  if (!source) return;
  double omega_flat = omega_true;
  if (!p.planar) {
    for (int k = 0; k < p.corners; ++k) {
      r[k] = p.flat[k] - x;
      l[k] = r[k].norm();
    }
    omega_flat = polygon_solid_angle(r, l, p.corners);
  }
  double sum = 0.0;
  for (int k = 0; k < p.corners; ++k) {
    const int k1 = k + 1 == p.corners ? 0 : k + 1;
    const double len = p.edge_length[k];
    if (len <= 0) continue;
    // Signed in-plane distance of x from edge k, positive on the panel's inner side.
    const double s = r[k].dot(p.edge_normal[k]);
    if (s == 0.0) continue;
    const double den = l[k] + l[k1] - len;
    if (den <= 1e-14 * len) continue;  // on the edge line segment, where s vanishes too
    sum += s * std::log((l[k] + l[k1] + len) / den);
  }
  const double z = (x - p.centroid).dot(p.normal);
  *source = -kInv4Pi * (sum - z * omega_flat);
}

}  // namespace

double triangle_solid_angle(const Vector3& a, const Vector3& b, const Vector3& c,
                            const Vector3& x) {
  const Vector3 r1 = a - x, r2 = b - x, r3 = c - x;
  return solid_angle(r1, r1.norm(), r2, r2.norm(), r3, r3.norm());
}

double source_potential(const PanelData& p, const Vector3& x, double far_field_ratio) {
  double s;
  source_doublet_potential(p, x, far_field_ratio, &s, nullptr);
  return s;
}

double doublet_potential(const PanelData& p, const Vector3& x, double far_field_ratio) {
  const Vector3 R = x - p.centroid;
  const double r2 = R.squaredNorm();
  double d;
  if (is_far(p, r2, far_field_ratio)) far_potentials(p, R, r2, nullptr, &d);
  else near_potentials(p, x, nullptr, &d);
  return d;
}

void source_doublet_potential(const PanelData& p, const Vector3& x, double far_field_ratio,
                              double* source, double* doublet) {
  const Vector3 R = x - p.centroid;
  const double r2 = R.squaredNorm();
  if (is_far(p, r2, far_field_ratio)) far_potentials(p, R, r2, source, doublet);
  else near_potentials(p, x, source, doublet);
}

Vector3 vortex_segment_velocity(const Vector3& a, const Vector3& b, const Vector3& x,
                                double core) {
  const Vector3 r1 = x - a, r2 = x - b, r0 = b - a;
  const double l1 = r1.norm(), l2 = r2.norm();
  if (l1 < 1e-300 || l2 < 1e-300) return Vector3::Zero();
  const Vector3 cross = r1.cross(r2);
  const double denom = cross.squaredNorm() + core * core * r0.squaredNorm();
  if (denom < 1e-300) return Vector3::Zero();
  const double k = kInv4Pi * r0.dot(r1 / l1 - r2 / l2) / denom;
  return k * cross;
}

Vector3 source_velocity(const PanelData& p, const Vector3& x, double far_field_ratio,
                        double core) {
  const Vector3 d = x - p.centroid;
  const double r2 = d.squaredNorm();
  if (is_far(p, r2, far_field_ratio)) return kInv4Pi * p.area / (r2 * std::sqrt(r2)) * d;
  // v = 1/(4 pi) [ sum_k nu_k L_k + Omega n ], nu_k the outward in-plane edge normal.
  std::array<Vector3, 4> r;
  std::array<double, 4> l;
  for (int k = 0; k < p.corners; ++k) {
    r[k] = p.flat[k] - x;
    l[k] = r[k].norm();
  }
  Vector3 v = Vector3::Zero();
  for (int k = 0; k < p.corners; ++k) {
    const int k1 = k + 1 == p.corners ? 0 : k + 1;
    const double len = p.edge_length[k];
    if (len <= 0) continue;
    const double s = l[k] + l[k1];
    // Regularised edge logarithm: the distance from the edge line enters as h^2 + core^2.
    double den = s - len;
    if (core > 0) den += core * core / (s + len);
    if (den <= 1e-14 * len) continue;
    v += std::log((s + len) / den) * p.edge_normal[k];
  }
  v += polygon_solid_angle(r, l, p.corners) * p.normal;
  return kInv4Pi * v;
}

Vector3 doublet_velocity(const PanelData& p, const Vector3& x, double far_field_ratio,
                         double core) {
  const Vector3 d = x - p.centroid;
  const double r2 = d.squaredNorm();
  if (is_far(p, r2, far_field_ratio)) {
    const double r = std::sqrt(r2);
    const double inv3 = 1.0 / (r2 * r);
    return kInv4Pi * p.area * (p.normal * inv3 - 3.0 * p.normal.dot(d) * inv3 / r2 * d);
  }
  Vector3 v = Vector3::Zero();
  for (int k = 0; k < p.corners; ++k) {
    const int k1 = (k + 1) % p.corners;
    v += vortex_segment_velocity(p.corner[k1], p.corner[k], x, core);  // clockwise ring
  }
  return v;
}

}  // namespace vortexd::panel
