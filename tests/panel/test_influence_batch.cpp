// The batched kernels (src/influence_batch.h) against the scalar kernels of influence.h: the same
// potentials, point by point, for every kind of panel (planar and twisted quadrilaterals,
// triangles, slivers) and every kind of point (far, near, on the panel's plane, on its edges'
// lines, at its corners), and independent of how the points are split into calls.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "influence_batch.h"

namespace vp = vortexd::panel;
using vp::Vector3;

namespace {

std::vector<vp::PanelData> test_panels() {
  std::vector<vp::PanelData> out;
  out.push_back(
      vp::make_panel({Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(1, 0.5, 0), Vector3(0, 0.5, 0)},
                     4));  // planar rectangle
  out.push_back(vp::make_panel(
      {Vector3(0, 0, 0), Vector3(1, 0, 0.1), Vector3(1.1, 0.6, -0.05), Vector3(-0.1, 0.5, 0.08)},
      4));  // twisted quadrilateral
  out.push_back(vp::make_panel(
      {Vector3(0, 0, 0), Vector3(0.7, 0.1, 0), Vector3(0.2, 0.9, 0.1), Vector3::Zero()},
      3));  // triangle
  out.push_back(vp::make_panel(
      {Vector3(0, 0, 0), Vector3(3, 0, 0), Vector3(3, 0.01, 0.001), Vector3(0, 0.01, 0)},
      4));  // long sliver (a trailing-edge panel)
  out.push_back(
      vp::make_panel({Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(1, 1, 0.9), Vector3(0, 1, 0)},
                     4));  // strongly folded: points in its concave wedge see > 2 pi
  return out;
}

// Points of every kind around panel p: random near and far, on the plane, on edge lines, at
// corners and the centroid.
std::vector<Vector3> test_points(const vp::PanelData& p, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> radius(0.0, 8.0);
  std::vector<Vector3> x;
  for (int k = 0; k < 400; ++k) {
    const Vector3 d = Vector3(normal(rng), normal(rng), normal(rng)).normalized();
    x.push_back(p.centroid + radius(rng) * p.diameter * d);
  }
  for (int k = 0; k < 40; ++k) {  // on the mean plane
    Vector3 d(normal(rng), normal(rng), normal(rng));
    d -= d.dot(p.normal) * p.normal;
    x.push_back(p.centroid + radius(rng) * 0.3 * p.diameter * d);
  }
  for (int k = 0; k < p.corners; ++k) {
    const Vector3 a = p.flat[k], b = p.flat[(k + 1) % p.corners];
    // (Not on the corners or edges themselves: the doublet is undefined there.)
    x.push_back(a + 1.5 * (b - a));                // on the edge's line, outside the segment
    x.push_back(a + 1e-3 * (a - p.centroid));      // just outside a corner
    x.push_back(0.5 * (a + b) + 1e-3 * p.normal);  // just above the edge
  }
  // Above the fold (the split diagonal) on both sides, close and far.
  for (double h : {1e-3, 1e-2, 0.1, -1e-3, -1e-2, -0.1})
    for (double t : {0.2, 0.5, 0.8})
      x.push_back(p.corner[0] + t * (p.corner[2] - p.corner[0]) + h * p.diameter * p.normal);
  x.push_back(p.centroid);
  x.push_back(p.centroid + 1e-9 * p.normal);
  x.push_back(p.centroid - 1e-9 * p.normal);
  return x;
}

// |a - b| relative to the size of the potential of a unit panel at that distance.
double scaled_difference(double a, double b, double scale) { return std::abs(a - b) / scale; }

}  // namespace

TEST(InfluenceBatch, MatchesTheScalarKernelEverywhere) {
  std::mt19937 rng(7);
  for (double ffr : {5.0, 0.0, 2.0}) {
    for (const vp::PanelData& p : test_panels()) {
      const std::vector<Vector3> x = test_points(p, rng);
      const vp::detail::PointSet set(x);
      ASSERT_EQ(set.size(), static_cast<int>(x.size()));
      std::vector<double> s(x.size()), d(x.size()), d_only(x.size());
      vp::detail::panel_potentials(p, set, 0, set.size(), ffr, s.data(), d.data());
      vp::detail::panel_potentials(p, set, 0, set.size(), ffr, nullptr, d_only.data());
      double worst_s = 0.0, worst_d = 0.0;
      for (std::size_t i = 0; i < x.size(); ++i) {
        double es, ed;
        vp::source_doublet_potential(p, x[i], ffr, &es, &ed);
        ASSERT_TRUE(std::isfinite(s[i]) && std::isfinite(d[i])) << "point " << i;
        // Scaled by the size of each potential at that distance (floored at a tenth of the
        // panel): near the panel the formulas lose digits to cancellation, in both kernels.
        const double r = std::max((x[i] - p.centroid).norm(), 0.1 * p.diameter);
        worst_s = std::max(worst_s, scaled_difference(s[i], es, p.area / r));
        // On the sheet itself (height zero to rounding) the doublet is +-1/2, its sign that of a
        // rounding error in either kernel: both limits are right there.
        const double height = std::abs((x[i] - p.centroid).dot(p.normal));
        const bool on_sheet =
            height < 1e-12 * p.diameter && std::abs(std::abs(d[i] - ed) - 1) < 1e-9;
        // Within a diameter of a thin or twisted panel the solid-angle formula itself loses up
        // to six digits (the sliver's centroid is 5e-4 m off its triangles, 3 m long): there
        // the two kernels agree to 1e-9 of the value's range (|Omega / 4 pi| <= 1/2).
        const bool close = (x[i] - p.centroid).norm() < p.diameter;
        if (!on_sheet && close) EXPECT_LT(std::abs(d[i] - ed), 1e-9) << "point " << i;
        if (!on_sheet && !close)
          worst_d = std::max(worst_d, scaled_difference(d[i], ed, p.area / (r * r)));
        EXPECT_EQ(d[i], d_only[i]) << "the doublet must not depend on whether the source is asked";
      }
      EXPECT_LT(worst_s, 1e-11) << "ffr " << ffr << ", panel of " << p.corners << " corners";
      EXPECT_LT(worst_d, 1e-11) << "ffr " << ffr << ", panel of " << p.corners << " corners";
    }
  }
}

TEST(InfluenceBatch, ResultsDoNotDependOnHowPointsAreSplit) {
  std::mt19937 rng(11);
  const vp::PanelData p = test_panels()[1];
  const std::vector<Vector3> x = test_points(p, rng);
  const vp::detail::PointSet set(x);
  const int n = set.size();
  std::vector<double> s(n), d(n);
  vp::detail::panel_potentials(p, set, 0, n, 5.0, s.data(), d.data());
  for (int begin : {1, 2, 3, 5, 17}) {
    for (int end : {begin + 1, begin + 6, n}) {
      std::vector<double> s2(end - begin), d2(end - begin);
      vp::detail::panel_potentials(p, set, begin, end, 5.0, s2.data(), d2.data());
      for (int i = begin; i < end; ++i) {
        EXPECT_EQ(s2[i - begin], s[i]) << "[" << begin << ", " << end << ") at " << i;
        EXPECT_EQ(d2[i - begin], d[i]) << "[" << begin << ", " << end << ") at " << i;
      }
    }
  }
}
