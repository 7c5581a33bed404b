// The frozen wake's potential through the multipole tree (src/doublet_tree.h) against the sum
// panel by panel of panel_potentials (influence_batch.h): one flat panel's expansion is its own
// far field; a curved, twisted wake sheet agrees to the accuracy the far-field ratio sets, and
// better at a larger ratio; no expansions without a far field; rigid motions and a mirror move
// the result with the scene.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "doublet_tree.h"

namespace vp = vortexd::panel;
namespace vd = vortexd::panel::detail;
using vp::Vector3;

namespace {

// A wake sheet of `rows` x `segments` panels behind a trailing edge along y in [-span/2,
// span/2]: rows of length `row` along x, the sheet rolled up and twisted (non-planar panels),
// strengths smooth in the span with a ripple along the rows. Row 0 is the Kutta row. Symmetric
// about y = 0 (geometry and strengths) when `symmetric`.
Vector3 sheet_node(int r, int s, int segments, double span, double row, bool symmetric) {
  const double y = -0.5 * span + span * s / segments;
  const double x = 3.0 + row * r;
  const double eta = 2.0 * y / span;
  const double odd = symmetric ? 0.0 : 0.05 * std::sin(0.7 * x) * eta;
  return {x, y, 0.15 * x * eta * eta - 0.02 * x + odd};
}

double sheet_strength(int r, int s, int segments) {
  const double eta = (s + 0.5) / segments * 2.0 - 1.0;
  return std::sqrt(std::max(0.0, 1.0 - eta * eta)) * (1.0 + 0.1 * std::cos(r)) +
         0.02 * std::sin(3.0 * s + r);
}

// A wake sheet of `rows` x `segments` panels behind a trailing edge along y in [-span/2,
// span/2]: rows of length `row` along x, the sheet bent and twisted (non-planar panels),
// strengths elliptic in the span with a ripple; row 0 is the Kutta row. With `symmetric` the
// geometry and the strengths are their own mirror image about y = 0 (segment s <-> segments - 1
// - s). Mapped by t.
vd::WakePanels make_sheet(int rows, int segments, double span = 9.0, double row = 0.5,
                          const Eigen::Isometry3d& t = Eigen::Isometry3d::Identity(),
                          bool symmetric = false) {
  vd::WakePanels w;
  w.grids.push_back({0, rows, segments});
  for (int r = 0; r < rows; ++r)
    for (int s = 0; s < segments; ++s) {
      std::array<Vector3, 4> c = {sheet_node(r, s, segments, span, row, symmetric),
                                  sheet_node(r + 1, s, segments, span, row, symmetric),
                                  sheet_node(r + 1, s + 1, segments, span, row, symmetric),
                                  sheet_node(r, s + 1, segments, span, row, symmetric)};
      for (auto& x : c) x = t * x;
      w.panels.push_back(vp::make_panel(c, 4));
      w.strength.push_back(symmetric ? sheet_strength(r, s, segments) +
                                           sheet_strength(r, segments - 1 - s, segments)
                                     : sheet_strength(r, s, segments));
      w.core.push_back(0.0);
      w.kutta.push_back(r == 0 ? s : -1);
    }
  return w;
}

// Collocation-like points: a kite-sized cloud just ahead of the sheet's start, and a few
// downstream beside the sheet.
std::vector<Vector3> cloud(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> x(-0.5, 3.2), y(-4.5, 4.5), z(-1.0, 1.0);
  std::vector<Vector3> p;
  p.reserve(static_cast<std::size_t>(n) + 8);
  for (int i = 0; i < n; ++i) p.emplace_back(x(rng), y(rng), z(rng));
  for (int i = 0; i < 8; ++i) p.emplace_back(8.0 + 2.0 * i, 6.0, 1.5);
  return p;
}

// Panel-by-panel sum over the frozen rows, and the tree, in groups of `group` points.
struct Result {
  std::vector<double> direct, tree;
  int expansions = 0, panels = 0;
};

Result evaluate(const vd::WakePanels& w, const std::vector<Vector3>& points, double ratio,
                int group = 32) {
  const vd::PointSet pts(points);
  const int n = pts.size();
  Result out;
  out.direct.assign(n, 0.0);
  out.tree.assign(n, 0.0);
  std::vector<double> d(n);
  for (std::size_t k = 0; k < w.panels.size(); ++k) {
    if (w.kutta[k] >= 0) continue;
    vd::panel_potentials(w.panels[k], pts, 0, n, ratio, nullptr, d.data());
    for (int i = 0; i < n; ++i) out.direct[i] += w.strength[k] * d[i];
  }
  const vd::DoubletTree tree(w, ratio);
  for (int g = 0; g < n; g += group) {
    const auto c = tree.add_potentials(pts, g, std::min(n, g + group), out.tree.data() + g);
    out.expansions += c.expansions;
    out.panels += c.panels;
  }
  return out;
}

double max_abs(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

double max_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

}  // namespace

TEST(DoubletTree, OnePanelsExpansionIsItsFarField) {
  // Two rows of one segment: the frozen row is one leaf of one panel, whose expansion must be
  // the per-panel far field of influence.cpp (same formula, other rounding).
  const vd::WakePanels w = make_sheet(2, 1, 1.0, 0.7);
  std::vector<Vector3> far;
  far.reserve(12);
  for (int i = 0; i < 12; ++i)
    far.emplace_back(3.8 + 12.0 * std::cos(0.5 * i), 9.0 * std::sin(0.5 * i), 2.0 - 0.3 * i);
  const Result r = evaluate(w, far, 5.0, 1);
  EXPECT_EQ(r.expansions, static_cast<int>(far.size()));
  EXPECT_EQ(r.panels, 0);
  for (std::size_t i = 0; i < far.size(); ++i)
    EXPECT_NEAR(r.tree[i], r.direct[i], 1e-13 * std::abs(r.direct[i]) + 1e-18) << "point " << i;
}

TEST(DoubletTree, MatchesThePanelByPanelSumToTheFarFieldsAccuracy) {
  std::mt19937 rng(7);
  const vd::WakePanels w = make_sheet(40, 18);
  const std::vector<Vector3> points = cloud(rng, 320);
  const Result r5 = evaluate(w, points, 5.0);
  const Result r10 = evaluate(w, points, 10.0);
  // Both kinds of work happen: expansions of far blocks and panels of near ones.
  EXPECT_GT(r5.expansions, 0);
  EXPECT_GT(r5.panels, 0);
  EXPECT_LT(r5.panels, 320 / 32 * 39 * 18);  // fewer kernel calls than panel by panel
  const double scale = max_abs(r5.direct);
  const double e5 = max_diff(r5.tree, r5.direct) / scale;
  const double e10 = max_diff(r10.tree, r10.direct) / scale;
  std::printf(
      "tree vs panel by panel, max error / max potential: ratio 5: %.3g (%d expansions, "
      "%d panels), ratio 10: %.3g (%d expansions, %d panels)\n",
      e5, r5.expansions, r5.panels, e10, r10.expansions, r10.panels);
  EXPECT_LT(e5, 2e-4);
  EXPECT_LT(e10, e5);  // converges as the ratio grows
  EXPECT_GT(e5, 0.0);  // the expansions are approximations: a zero error means none ran
}

// Against the exact panel-by-panel sum (no far field at all): what the wake's far-field ratio
// (SolverOptions::wake_far_field_ratio) costs in accuracy, tree and leaves together.
TEST(DoubletTree, ErrorAgainstTheExactSumFallsWithTheRatio) {
  std::mt19937 rng(7);
  const vd::WakePanels w = make_sheet(40, 18);
  const std::vector<Vector3> points = cloud(rng, 320);
  const std::vector<double> exact = evaluate(w, points, 0.0).direct;
  const double scale = max_abs(exact);
  double previous = 1.0;
  for (const double ratio : {2.0, 3.0, 5.0, 10.0}) {
    const Result r = evaluate(w, points, ratio);
    const double e = max_diff(r.tree, exact) / scale;
    std::printf("ratio %4.1f: max error / max potential %.3g (%d expansions, %d panels)\n", ratio,
                e, r.expansions, r.panels);
    EXPECT_LT(e, previous) << "ratio " << ratio;
    if (ratio == 3.0) EXPECT_LT(e, 1e-3);  // vortexd-kite's choice
    if (ratio == 5.0) EXPECT_LT(e, 5e-4);  // the engine's default
    previous = e;
  }
}

TEST(DoubletTree, NoExpansionsWithoutAFarField) {
  std::mt19937 rng(11);
  const vd::WakePanels w = make_sheet(12, 10);
  const std::vector<Vector3> points = cloud(rng, 64);
  const Result r = evaluate(w, points, 0.0);
  EXPECT_EQ(r.expansions, 0);
  EXPECT_EQ(r.panels, 64 / 32 * 11 * 10 + 11 * 10);  // every frozen panel, every group
  EXPECT_LT(max_diff(r.tree, r.direct), 1e-13 * max_abs(r.direct));
}

TEST(DoubletTree, MovesWithTheScene) {
  std::mt19937 rng(3);
  const std::vector<Vector3> points = cloud(rng, 96);
  const Result base = evaluate(make_sheet(30, 18), points, 5.0);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(0.7, Vector3(0.3, -0.5, 0.8).normalized()));
  t.pretranslate(Vector3(120.0, -40.0, 35.0));
  std::vector<Vector3> moved;
  moved.reserve(points.size());
  for (const auto& p : points) moved.push_back(t * p);
  const Result r = evaluate(make_sheet(30, 18, 9.0, 0.5, t), moved, 5.0);
  EXPECT_EQ(r.expansions, base.expansions);
  EXPECT_EQ(r.panels, base.panels);
  EXPECT_LT(max_diff(r.tree, base.tree), 1e-9 * max_abs(base.tree));
}

TEST(DoubletTree, ASymmetricWakeGivesSymmetricPotentials) {
  // A wake that is its own mirror image about y = 0 (a symmetric kite's): the tree's
  // approximations must be mirror images too, or mirrored flights would differ by the far
  // field's error instead of rounding. Even and odd segment counts (the odd middle segment
  // splits three ways).
  std::mt19937 rng(5);
  std::vector<Vector3> points = cloud(rng, 64);
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; ++i)
    points.emplace_back(points[i].x(), -points[i].y(), points[i].z());
  for (int segments : {18, 17, 9}) {
    const vd::WakePanels w =
        make_sheet(24, segments, 9.0, 0.5, Eigen::Isometry3d::Identity(), true);
    // Each point and its mirror in groups of one, so that each sees the tree from its side.
    const Result r = evaluate(w, points, 5.0, 1);
    EXPECT_GT(r.expansions, 0);
    double worst = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      worst = std::max(worst, std::abs(r.tree[i] - r.tree[n + i]));
    EXPECT_LT(worst, 1e-13 * max_abs(r.tree)) << segments << " segments";
  }
}

TEST(DoubletTree, APointsValueDoesNotDependOnItsGroup) {
  // Each point decides for itself which nodes it expands, and batches of four come from the
  // padded PointSet: groups of 1, 7, 32 and 64 give the same bits (so do any thread counts).
  std::mt19937 rng(13);
  const vd::WakePanels w = make_sheet(40, 18);
  const std::vector<Vector3> points = cloud(rng, 120);
  const Result one = evaluate(w, points, 5.0, 1);
  for (int group : {7, 32, 64}) {
    const Result r = evaluate(w, points, 5.0, group);
    for (std::size_t i = 0; i < points.size(); ++i)
      EXPECT_EQ(r.tree[i], one.tree[i]) << "point " << i << ", groups of " << group;
  }
}
