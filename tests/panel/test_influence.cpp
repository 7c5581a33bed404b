// Panel kernels against brute-force quadrature, finite differences and exact identities.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "vortexd/panel/influence.h"

using namespace vortexd::panel;

namespace {

constexpr double kPi = std::numbers::pi;

// A skewed planar quadrilateral and a triangle, tilted in space.
PanelData skew_quad() {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Vector3(1, 2, 3).normalized()).toRotationMatrix();
  std::array<Vector3, 4> c = {Vector3(0, 0, 0), Vector3(1.0, 0.1, 0), Vector3(1.2, 0.9, 0),
                              Vector3(-0.1, 0.7, 0)};
  for (auto& v : c) v = R * v + Vector3(0.2, -0.1, 0.4);
  return make_panel(c, 4);
}

// Midpoint-rule quadrature of the defining integrals over the flat panel (fine grid, bilinear
// map of the quadrilateral).
void quadrature(const PanelData& p, const Vector3& x, double* src, double* dbl) {
  const int n = 400;
  double s = 0, d = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double u = (i + 0.5) / n, v = (j + 0.5) / n;
      const Vector3 y = (1 - u) * (1 - v) * p.flat[0] + u * (1 - v) * p.flat[1] +
                        u * v * p.flat[2] + (1 - u) * v * p.flat[3];
      const Vector3 yu = (1 - v) * (p.flat[1] - p.flat[0]) + v * (p.flat[2] - p.flat[3]);
      const Vector3 yv = (1 - u) * (p.flat[3] - p.flat[0]) + u * (p.flat[2] - p.flat[1]);
      const double jac = yu.cross(yv).norm() / (n * n);
      const Vector3 r = x - y;
      const double rn = r.norm();
      s += -1.0 / (4 * kPi) / rn * jac;
      d += 1.0 / (4 * kPi) * p.normal.dot(r) / (rn * rn * rn) * jac;
    }
  *src = s;
  *dbl = d;
}

}  // namespace

TEST(Influence, MatchesQuadratureNearAndFar) {
  const PanelData p = skew_quad();
  for (const Vector3& offset : {Vector3(0.3, 0.2, 0.5), Vector3(-0.4, 0.9, -0.3),
                                Vector3(1.5, -1.0, 2.0), Vector3(0.1, 0.1, 0.15)}) {
    const Vector3 x = p.centroid + offset;
    double qs, qd;
    quadrature(p, x, &qs, &qd);
    EXPECT_NEAR(source_potential(p, x, 0.0), qs, 2e-5 * std::abs(qs) + 1e-7) << offset.transpose();
    EXPECT_NEAR(doublet_potential(p, x, 0.0), qd, 2e-4 * std::abs(qd) + 1e-6) << offset.transpose();
  }
}

TEST(Influence, LimitsOnThePanel) {
  const PanelData p = skew_quad();
  const double h = 1e-9;
  EXPECT_NEAR(doublet_potential(p, p.centroid + h * p.normal, 0.0), 0.5, 1e-6);
  EXPECT_NEAR(doublet_potential(p, p.centroid - h * p.normal, 0.0), -0.5, 1e-6);
  // Source sheet: normal velocity +-1/2 on either side.
  EXPECT_NEAR(source_velocity(p, p.centroid + h * p.normal, 0.0, 0.0).dot(p.normal), 0.5, 1e-6);
  EXPECT_NEAR(source_velocity(p, p.centroid - h * p.normal, 0.0, 0.0).dot(p.normal), -0.5, 1e-6);
  // Potential of the source is continuous across the sheet.
  EXPECT_NEAR(source_potential(p, p.centroid + h * p.normal, 0.0),
              source_potential(p, p.centroid - h * p.normal, 0.0), 1e-8);
}

TEST(Influence, VelocitiesAreGradientsOfPotentials) {
  const PanelData p = skew_quad();
  const double h = 1e-5;
  for (const Vector3& offset : {Vector3(0.3, 0.2, 0.5), Vector3(-0.7, 0.9, -0.3),
                                Vector3(0.05, -0.02, 0.2), Vector3(4.0, 3.0, -2.0)}) {
    const Vector3 x = p.centroid + offset;
    Vector3 gs, gd;
    for (int k = 0; k < 3; ++k) {
      const Vector3 e = h * Vector3::Unit(k);
      gs[k] = (source_potential(p, x + e, 0.0) - source_potential(p, x - e, 0.0)) / (2 * h);
      gd[k] = (doublet_potential(p, x + e, 0.0) - doublet_potential(p, x - e, 0.0)) / (2 * h);
    }
    EXPECT_LT((source_velocity(p, x, 0.0, 0.0) - gs).norm(), 1e-6 * (1 + gs.norm()));
    EXPECT_LT((doublet_velocity(p, x, 0.0, 0.0) - gd).norm(), 1e-6 * (1 + gd.norm()));
  }
}

// The far-field bounds of influence.h, over 500 directions around each of a few panel shapes.
// Potentials: below 1e-4 at ratio 5 for a centrally symmetric panel, falling as (d/r)^4; below
// 3e-4 at ratio 5 for any other, falling as (d/r)^3 (the bounds at ratio 15 follow from those,
// so a lower order of fall-off fails). Velocities: below 0.3 (d/r)^2 (source) and 0.6 (d/r)^2
// (doublet). Measured here, worst over the directions: potentials 5.7e-5 (5:1 rectangle) and
// 2.2e-4 (equilateral triangle) at ratio 5, 7.0e-7 and 8.1e-6 at ratio 15; velocities 0.24 and
// 0.52 (d/r)^2 (5:1 rectangle).
TEST(Influence, FarFieldApproximationIsAccurateBeyondRatio) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Vector3(1, 2, 3).normalized()).toRotationMatrix();
  auto tilted = [&](std::array<Vector3, 4> c, int corners) {
    for (auto& v : c) v = R * v + Vector3(0.2, -0.1, 0.4);
    return make_panel(c, corners);
  };
  struct Shape {
    const char* name;
    PanelData panel;
    bool symmetric;  ///< centrally symmetric: no octupole
  };
  const double h = std::sqrt(0.75);
  const Vector3 o(0, 0, 0), x1(1, 0, 0);
  const Shape shapes[] = {
      {"skewed quadrilateral", skew_quad(), false},
      {"square", tilted({o, x1, Vector3(1, 1, 0), Vector3(0, 1, 0)}, 4), true},
      {"5:1 rectangle", tilted({o, x1, Vector3(1, 0.2, 0), Vector3(0, 0.2, 0)}, 4), true},
      {"parallelogram", tilted({o, x1, Vector3(1.4, 0.5, 0), Vector3(0.4, 0.5, 0)}, 4), true},
      {"equilateral triangle", tilted({o, x1, Vector3(0.5, h, 0), o}, 3), false},
      {"scalene triangle", tilted({o, x1, Vector3(0.3, 0.8, 0), o}, 3), false},
  };
  const int n = 500;  // directions, on a Fibonacci sphere
  for (const Shape& shape : shapes) {
    const PanelData& p = shape.panel;
    for (double ratio : {5.0, 15.0}) {
      const double tol = shape.symmetric ? 1e-4 * std::pow(5.0 / ratio, 4)
                                         : 3e-4 * std::pow(5.0 / ratio, 3);
      double worst_potential = 0.0;
      for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n, rho = std::sqrt(1.0 - z * z);
        const double phi = i * kPi * (3.0 - std::sqrt(5.0));
        const Vector3 dir(rho * std::cos(phi), rho * std::sin(phi), z);
        const Vector3 x = p.centroid + 1.0001 * ratio * p.diameter * dir;
        const double r = (x - p.centroid).norm(), dr2 = std::pow(p.diameter / r, 2);
        const double exact_d = doublet_potential(p, x, 0.0), far_d = doublet_potential(p, x, ratio);
        const double exact_s = source_potential(p, x, 0.0), far_s = source_potential(p, x, ratio);
        const double scale_d = p.area / (4 * kPi * r * r);
        ASSERT_NE(exact_s, far_s) << shape.name;  // the far-field branch was taken
        EXPECT_NEAR(far_d, exact_d, tol * scale_d)
            << shape.name << " ratio " << ratio << " dir " << i;
        EXPECT_NEAR(far_s, exact_s, tol * std::abs(exact_s))
            << shape.name << " ratio " << ratio << " dir " << i;
        worst_potential = std::max({worst_potential, std::abs(far_d - exact_d) / scale_d,
                                    std::abs(far_s - exact_s) / std::abs(exact_s)});
        const Vector3 vd = doublet_velocity(p, x, 0, 0), vs = source_velocity(p, x, 0, 0);
        EXPECT_LT((doublet_velocity(p, x, ratio, 0) - vd).norm(), 0.6 * dr2 * vd.norm())
            << shape.name << " ratio " << ratio << " dir " << i;
        EXPECT_LT((source_velocity(p, x, ratio, 0) - vs).norm(), 0.3 * dr2 * vs.norm())
            << shape.name << " ratio " << ratio << " dir " << i;
      }
      // The expansion is not exact: the bound is approached, not met trivially.
      EXPECT_GT(worst_potential, 0.05 * tol) << shape.name << " ratio " << ratio;
    }
  }
}

TEST(Influence, ClosedCubeDoubletSumIsMinusOneInside) {
  // Unit cube with outward-oriented faces.
  const std::array<Vector3, 8> v = {Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(1, 1, 0),
                                    Vector3(0, 1, 0), Vector3(0, 0, 1), Vector3(1, 0, 1),
                                    Vector3(1, 1, 1), Vector3(0, 1, 1)};
  const int faces[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                           {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
  for (const Vector3& x : {Vector3(0.5, 0.5, 0.5), Vector3(0.1, 0.8, 0.3), Vector3(2, 0.5, 0.5)}) {
    double sum = 0;
    for (const auto& f : faces) {
      const PanelData p = make_panel({v[f[0]], v[f[1]], v[f[2]], v[f[3]]}, 4);
      sum += doublet_potential(p, x, 0.0);
    }
    const bool inside = (x.array() > 0).all() && (x.array() < 1).all();
    EXPECT_NEAR(sum, inside ? -1.0 : 0.0, 1e-12) << x.transpose();
  }
}

TEST(Influence, VortexSegmentMatchesInfiniteLineAndCoreBoundsIt) {
  // A long segment along z; at distance h the speed tends to 1/(2 pi h), circulating +z.
  const Vector3 a(0, 0, -1e4), b(0, 0, 1e4);
  const Vector3 v = vortex_segment_velocity(a, b, Vector3(0.5, 0, 0), 0.0);
  EXPECT_NEAR(v.y(), 1.0 / (2 * kPi * 0.5), 1e-8);
  EXPECT_NEAR(v.x(), 0.0, 1e-15);
  // On the filament: zero with no core; bounded by 1/(2 pi core) with a core.
  EXPECT_EQ(vortex_segment_velocity(a, b, Vector3(0, 0, 0.3), 0.0).norm(), 0.0);
  const double core = 0.1;
  double vmax = 0;
  for (double h = 1e-6; h < 1; h *= 1.3)
    vmax = std::max(vmax, vortex_segment_velocity(a, b, Vector3(h, 0, 0), core).norm());
  EXPECT_LE(vmax, 1.0 / (2 * kPi * core));
  EXPECT_GT(vmax, 0.9 * 0.5 / (2 * kPi * core));
}

TEST(Influence, TriangleSolidAngleSignAndMagnitude) {
  // Octant triangle seen from the origin subtends 4 pi / 8.
  const Vector3 a(1, 0, 0), b(0, 1, 0), c(0, 0, 1);
  // Normal (b-a)x(c-a) = (1,1,1): the origin is on the negative side.
  EXPECT_NEAR(triangle_solid_angle(a, b, c, Vector3::Zero()), -kPi / 2, 1e-14);
  EXPECT_NEAR(triangle_solid_angle(a, c, b, Vector3::Zero()), kPi / 2, 1e-14);
}
