// Batched influence kernels: see influence_batch.h. The formulas are those of influence.cpp
// (Van Oosterom and Strackee solid angles, Hess and Smith source, quadrupole far field), written
// for four points at once.
#include "influence_batch.h"

#include <algorithm>
#include <numbers>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#include <sleef.h>
#define VORTEXD_BATCH_AVX2 1
#endif

namespace vortexd::panel::detail {

PointSet::PointSet(const std::vector<Vector3>& points) : n_(static_cast<int>(points.size())) {
  // n + 3 entries: a batch of four starting at any i < n stays inside.
  const std::size_t padded = points.empty() ? 0 : points.size() + 3;
  x_.resize(padded);
  y_.resize(padded);
  z_.resize(padded);
  for (std::size_t i = 0; i < padded; ++i) {
    const Vector3& p = points[std::min(i, points.size() - 1)];
    x_[i] = p.x();
    y_[i] = p.y();
    z_[i] = p.z();
  }
}

PointSet PointSet::centroids(const std::vector<PanelData>& panels) {
  std::vector<Vector3> c(panels.size());
  for (std::size_t i = 0; i < panels.size(); ++i) c[i] = panels[i].centroid;
  return PointSet(c);
}

#ifdef VORTEXD_BATCH_AVX2

namespace {

using V = __m256d;
constexpr double kInv4Pi = 0.25 / std::numbers::pi;

inline V set1(double a) { return _mm256_set1_pd(a); }
inline V fmadd(V a, V b, V c) { return _mm256_fmadd_pd(a, b, c); }
inline V select(V mask, V if_true, V if_false) { return _mm256_blendv_pd(if_false, if_true, mask); }

struct Vec3 {
  V x, y, z;
};
inline V dot(const Vec3& a, const Vec3& b) { return fmadd(a.x, b.x, fmadd(a.y, b.y, a.z * b.z)); }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline V norm(const Vec3& a) { return _mm256_sqrt_pd(dot(a, a)); }
inline Vec3 minus(const Vector3& c, const Vec3& x) {
  return {set1(c.x()) - x.x, set1(c.y()) - x.y, set1(c.z()) - x.z};
}

// tan(Omega/2) = num / den of triangle (r1, r2, r3) (the scalar solid_angle of influence.cpp):
// y = -num, x = den, so that Omega = 2 atan2(y, x).
inline void half_angle(const Vec3& r1, V l1, const Vec3& r2, V l2, const Vec3& r3, V l3, V* y,
                       V* x) {
  *y = _mm256_xor_pd(dot(r1, cross(r2, r3)), set1(-0.0));
  *x = l1 * l2 * l3 + dot(r1, r2) * l3 + dot(r1, r3) * l2 + dot(r2, r3) * l1;
}

// Solid angle of the panel's triangles (0, 1, 2) and (0, 2, 3). For a quadrilateral the two
// half angles are added as the argument of the product (x1 + i y1)(x2 + i y2), one atan2
// instead of two; the sum lies in (-2 pi, 2 pi), and atan2 returns it modulo 2 pi, so where
// both half angles have the same sign and the argument came out with the other, it is put
// back (a point in the concave wedge of a folded panel sees more than 2 pi).
inline V polygon_solid_angle(const Vec3* r, const V* l, int corners) {
  V y1, x1;
  half_angle(r[0], l[0], r[1], l[1], r[2], l[2], &y1, &x1);
  if (corners == 3) return set1(2.0) * Sleef_atan2d4_u35avx2(y1, x1);
  V y2, x2;
  half_angle(r[0], l[0], r[2], l[2], r[3], l[3], &y2, &x2);
  const V x = x1 * x2 - y1 * y2, y = x1 * y2 + x2 * y1;
  V theta = Sleef_atan2d4_u35avx2(y, x);
  const V zero = _mm256_setzero_pd();
  const V both_up =
      _mm256_and_pd(_mm256_cmp_pd(y1, zero, _CMP_GT_OQ), _mm256_cmp_pd(y2, zero, _CMP_GT_OQ));
  const V both_down =
      _mm256_and_pd(_mm256_cmp_pd(y1, zero, _CMP_LT_OQ), _mm256_cmp_pd(y2, zero, _CMP_LT_OQ));
  const V two_pi = set1(2.0 * std::numbers::pi);
  theta =
      select(_mm256_and_pd(both_up, _mm256_cmp_pd(theta, zero, _CMP_LT_OQ)), theta + two_pi, theta);
  theta = select(_mm256_and_pd(both_down, _mm256_cmp_pd(theta, zero, _CMP_GT_OQ)), theta - two_pi,
                 theta);
  return set1(2.0) * theta;
}

// The exact near field (near_potentials of influence.cpp) at four points.
// The source part is skipped when want_source is false (*source is then left alone).
void near(const PanelData& p, const Vec3& x, const Vec3& R, bool want_source, V* source,
          V* doublet) {
  Vec3 r[4];
  V l[4];
  for (int k = 0; k < p.corners; ++k) {
    r[k] = minus(p.corner[k], x);
    l[k] = norm(r[k]);
  }
  const V omega_true = polygon_solid_angle(r, l, p.corners);
  *doublet = set1(kInv4Pi) * omega_true;
  if (!want_source) return;
  V omega_flat = omega_true;
  if (!p.planar) {
    for (int k = 0; k < p.corners; ++k) {
      r[k] = minus(p.flat[k], x);
      l[k] = norm(r[k]);
    }
    omega_flat = polygon_solid_angle(r, l, p.corners);
  }
  V sum = _mm256_setzero_pd();
  for (int k = 0; k < p.corners; ++k) {
    const int k1 = k + 1 == p.corners ? 0 : k + 1;
    const double len = p.edge_length[k];
    if (len <= 0) continue;
    const Vec3 en{set1(p.edge_normal[k].x()), set1(p.edge_normal[k].y()),
                  set1(p.edge_normal[k].z())};
    const V s = dot(r[k], en);
    const V lsum = l[k] + l[k1];
    const V den = lsum - set1(len);
    // Skipped as in the scalar kernel: s == 0, or x on the edge's line segment.
    const V use = _mm256_and_pd(_mm256_cmp_pd(s, _mm256_setzero_pd(), _CMP_NEQ_UQ),
                                _mm256_cmp_pd(den, set1(1e-14 * len), _CMP_GT_OQ));
    const V arg = select(use, (lsum + set1(len)) / den, set1(1.0));
    sum = select(use, fmadd(s, Sleef_logd4_u35avx2(arg), sum), sum);
  }
  const Vec3 n{set1(p.normal.x()), set1(p.normal.y()), set1(p.normal.z())};
  const V z = dot(R, n);  // height of x above the panel's plane
  *source = set1(-kInv4Pi) * (sum - z * omega_flat);
}

// The quadrupole far field (far_potentials of influence.cpp) at four points, R = x - centroid.
void far(const PanelData& p, const Vec3& R, V r2, V* source, V* doublet) {
  const V inv_r = set1(1.0) / _mm256_sqrt_pd(r2);
  const V inv_r2 = inv_r * inv_r, inv_r3 = inv_r2 * inv_r, inv_r5 = inv_r3 * inv_r2;
  const Eigen::Matrix3d& J = p.second_moment;
  const Vec3 JR{fmadd(set1(J(0, 0)), R.x, fmadd(set1(J(0, 1)), R.y, set1(J(0, 2)) * R.z)),
                fmadd(set1(J(1, 0)), R.x, fmadd(set1(J(1, 1)), R.y, set1(J(1, 2)) * R.z)),
                fmadd(set1(J(2, 0)), R.x, fmadd(set1(J(2, 1)), R.y, set1(J(2, 2)) * R.z))};
  const V RJR = dot(R, JR);
  const Vec3 n{set1(p.normal.x()), set1(p.normal.y()), set1(p.normal.z())};
  const V n_dot_r = dot(n, R);
  const V trace = set1(p.second_moment_trace), area = set1(p.area);
  *source = set1(-kInv4Pi) * (area * inv_r + set1(0.5) * (set1(3.0) * RJR - r2 * trace) * inv_r5);
  *doublet = set1(kInv4Pi) * n_dot_r *
             (area * inv_r3 +
              set1(0.5) * (set1(15.0) * RJR * inv_r5 * inv_r2 - set1(3.0) * trace * inv_r5));
}

// The batches of four from begin; with `masked`, only those holding a set bit of lanes.
void potentials(const PanelData& p, const PointSet& pts, int begin, int end, double far_field_ratio,
                bool masked, std::uint64_t lanes, double* source, double* doublet) {
  const bool use_far = far_field_ratio > 0;
  const V threshold = set1(far_field_ratio * far_field_ratio * p.diameter * p.diameter);
  for (int i = begin; i < end; i += 4) {
    if (masked && ((lanes >> (i - begin)) & 0xFu) == 0) continue;
    const Vec3 x{_mm256_loadu_pd(pts.x() + i), _mm256_loadu_pd(pts.y() + i),
                 _mm256_loadu_pd(pts.z() + i)};
    const Vec3 R{x.x - set1(p.centroid.x()), x.y - set1(p.centroid.y()),
                 x.z - set1(p.centroid.z())};
    const V r2 = dot(R, R);
    const V is_far = use_far ? _mm256_cmp_pd(r2, threshold, _CMP_GT_OQ) : _mm256_setzero_pd();
    const int far_lanes = _mm256_movemask_pd(is_far);
    V s = _mm256_setzero_pd(), d;
    if (far_lanes == 0xF) {
      far(p, R, r2, &s, &d);
    } else if (far_lanes == 0) {
      near(p, x, R, source != nullptr, &s, &d);
    } else {
      V fs, fd;
      far(p, R, r2, &fs, &fd);
      near(p, x, R, source != nullptr, &s, &d);
      s = select(is_far, fs, s);
      d = select(is_far, fd, d);
    }
    const int count = std::min(4, end - i);
    if (count == 4) {
      if (source) _mm256_storeu_pd(source + (i - begin), s);
      if (doublet) _mm256_storeu_pd(doublet + (i - begin), d);
      continue;
    }
    alignas(32) double bs[4], bd[4];
    _mm256_store_pd(bs, s);
    _mm256_store_pd(bd, d);
    for (int k = 0; k < count; ++k) {
      if (source) source[i - begin + k] = bs[k];
      if (doublet) doublet[i - begin + k] = bd[k];
    }
  }
}

}  // namespace

void panel_potentials(const PanelData& p, const PointSet& pts, int begin, int end,
                      double far_field_ratio, double* source, double* doublet) {
  potentials(p, pts, begin, end, far_field_ratio, false, 0, source, doublet);
}

void panel_doublet_potentials(const PanelData& p, const PointSet& pts, int begin, int end,
                              double far_field_ratio, std::uint64_t lanes, double* doublet) {
  potentials(p, pts, begin, end, far_field_ratio, true, lanes, nullptr, doublet);
}

#else  // the scalar kernel, point by point

void panel_doublet_potentials(const PanelData& p, const PointSet& pts, int begin, int end,
                              double far_field_ratio, std::uint64_t lanes, double* doublet) {
  for (int i = begin; i < end; ++i) {
    if (!((lanes >> (i - begin)) & 1u)) continue;
    double s, d;
    source_doublet_potential(p, Vector3(pts.x()[i], pts.y()[i], pts.z()[i]), far_field_ratio, &s,
                             &d);
    doublet[i - begin] = d;
  }
}

void panel_potentials(const PanelData& p, const PointSet& pts, int begin, int end,
                      double far_field_ratio, double* source, double* doublet) {
  for (int i = begin; i < end; ++i) {
    double s, d;
    source_doublet_potential(p, Vector3(pts.x()[i], pts.y()[i], pts.z()[i]), far_field_ratio, &s,
                             &d);
    if (source) source[i - begin] = s;
    if (doublet) doublet[i - begin] = d;
  }
}

#endif

}  // namespace vortexd::panel::detail
