#include "vortexd/panel/influence.h"

#include <cmath>
#include <numbers>

namespace vortexd::panel {

namespace {

constexpr double kInv4Pi = 0.25 / std::numbers::pi;

}  // namespace

PanelData make_panel(const std::array<Vector3, 4>& c, int corners) {
  PanelData p;
  p.corners = corners;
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
  double d = 0.0;
  for (int a = 0; a < corners; ++a) {
    for (int b = a + 1; b < corners; ++b) d = std::max(d, (p.corner[a] - p.corner[b]).norm());
    p.flat[a] = p.corner[a] - (p.corner[a] - p.centroid).dot(p.normal) * p.normal;
  }
  if (corners == 3) p.flat[3] = p.flat[2];
  p.diameter = d;
  for (int k = 0; k < corners; ++k) {
    const Vector3 e = p.flat[(k + 1) % corners] - p.flat[k];
    p.edge_length[k] = e.norm();
    p.edge_normal[k] = p.edge_length[k] > 0 ? Vector3(e.cross(p.normal) / p.edge_length[k])
                                            : Vector3::Zero();
  }
  return p;
}

double triangle_solid_angle(const Vector3& a, const Vector3& b, const Vector3& c,
                            const Vector3& x) {
  const Vector3 r1 = a - x, r2 = b - x, c3 = c - x;
  const double l1 = r1.norm(), l2 = r2.norm(), l3 = c3.norm();
  const double num = r1.dot(r2.cross(c3));
  const double den = l1 * l2 * l3 + r1.dot(r2) * l3 + r1.dot(c3) * l2 + r2.dot(c3) * l1;
  // Van Oosterom and Strackee: tan(Omega/2) = num/den, with Omega positive when x sees the
  // triangle clockwise, i.e. from the side opposite its right-hand normal; hence the minus.
  return 2.0 * std::atan2(-num, den);
}

namespace {

// Solid angle of the flat (projected) polygon, used by the source kernel.
double flat_solid_angle(const PanelData& p, const Vector3& x) {
  double omega = triangle_solid_angle(p.flat[0], p.flat[1], p.flat[2], x);
  if (p.corners == 4) omega += triangle_solid_angle(p.flat[0], p.flat[2], p.flat[3], x);
  return omega;
}

double true_solid_angle(const PanelData& p, const Vector3& x) {
  double omega = triangle_solid_angle(p.corner[0], p.corner[1], p.corner[2], x);
  if (p.corners == 4) omega += triangle_solid_angle(p.corner[0], p.corner[2], p.corner[3], x);
  return omega;
}

// Integral of 1/r over the flat polygon: sum_k s_k L_k - z Omega (Hess and Smith).
double source_integral(const PanelData& p, const Vector3& x) {
  double sum = 0.0;
  std::array<double, 4> r;
  for (int k = 0; k < p.corners; ++k) r[k] = (x - p.flat[k]).norm();
  for (int k = 0; k < p.corners; ++k) {
    const int k1 = (k + 1) % p.corners;
    const double l = p.edge_length[k];
    if (l <= 0) continue;
    // Signed in-plane distance of x from edge k, positive on the panel's inner side.
    const double s = -(x - p.flat[k]).dot(p.edge_normal[k]);
    if (s == 0.0) continue;
    const double den = r[k] + r[k1] - l;
    if (den <= 1e-14 * l) continue;  // on the edge: s is zero there too
    sum += s * std::log((r[k] + r[k1] + l) / den);
  }
  const double z = (x - p.centroid).dot(p.normal);
  return sum - z * flat_solid_angle(p, x);
}

}  // namespace

double source_potential(const PanelData& p, const Vector3& x, double far_field_ratio) {
  const Vector3 d = x - p.centroid;
  const double r2 = d.squaredNorm();
  if (far_field_ratio > 0 && r2 > far_field_ratio * far_field_ratio * p.diameter * p.diameter)
    return -kInv4Pi * p.area / std::sqrt(r2);
  return -kInv4Pi * source_integral(p, x);
}

double doublet_potential(const PanelData& p, const Vector3& x, double far_field_ratio) {
  const Vector3 d = x - p.centroid;
  const double r2 = d.squaredNorm();
  if (far_field_ratio > 0 && r2 > far_field_ratio * far_field_ratio * p.diameter * p.diameter)
    return kInv4Pi * p.area * p.normal.dot(d) / (r2 * std::sqrt(r2));
  return kInv4Pi * true_solid_angle(p, x);
}

void source_doublet_potential(const PanelData& p, const Vector3& x, double far_field_ratio,
                              double* source, double* doublet) {
  const Vector3 d = x - p.centroid;
  const double r2 = d.squaredNorm();
  if (far_field_ratio > 0 && r2 > far_field_ratio * far_field_ratio * p.diameter * p.diameter) {
    const double r = std::sqrt(r2);
    *source = -kInv4Pi * p.area / r;
    *doublet = kInv4Pi * p.area * p.normal.dot(d) / (r2 * r);
    return;
  }
  *source = -kInv4Pi * source_integral(p, x);
  *doublet = kInv4Pi * true_solid_angle(p, x);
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
  if (far_field_ratio > 0 && r2 > far_field_ratio * far_field_ratio * p.diameter * p.diameter)
    return kInv4Pi * p.area / (r2 * std::sqrt(r2)) * d;
  // v = 1/(4 pi) [ sum_k nu_k L_k + Omega n ], nu_k the outward in-plane edge normal.
  std::array<double, 4> r;
  for (int k = 0; k < p.corners; ++k) r[k] = (x - p.flat[k]).norm();
  Vector3 v = Vector3::Zero();
  for (int k = 0; k < p.corners; ++k) {
    const int k1 = (k + 1) % p.corners;
    const double l = p.edge_length[k];
    if (l <= 0) continue;
    const double s = r[k] + r[k1];
    // Regularised edge logarithm: the distance from the edge line enters as h^2 + core^2.
    double den = s - l;
    if (core > 0) den += core * core / (s + l);
    if (den <= 1e-14 * l) continue;
    v += std::log((s + l) / den) * p.edge_normal[k];
  }
  v += flat_solid_angle(p, x) * p.normal;
  return kInv4Pi * v;
}

Vector3 doublet_velocity(const PanelData& p, const Vector3& x, double far_field_ratio,
                         double core) {
  const Vector3 d = x - p.centroid;
  const double r2 = d.squaredNorm();
  if (far_field_ratio > 0 && r2 > far_field_ratio * far_field_ratio * p.diameter * p.diameter) {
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
