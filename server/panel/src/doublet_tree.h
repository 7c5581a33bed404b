// DoubletTree (internal): the potential of the frozen wake rows at the collocation points, by a
// tree of multipole expansions.
//
// Every solve needs, at each collocation point x_i, the potential of the wake rows whose
// strengths are known (all rows but the Kutta row): sum_k mu_k phi_k(x_i), with phi_k the
// unit-strength doublet potential of panel k (influence.h). Panel by panel that is rows x
// segments x panels kernel calls, most of them on panels far from the body, and it was the
// largest part of a kite step (about 35% of the panel method's time).
//
// The tree
// - Built per wake over its row x segment grid of frozen panels: a node is a block of rows and
//   segments, split in two along its longer index range down to leaves of at most kLeafPanels
//   panels. The split depends on the topology alone, so the tree rotates and translates with
//   the scene. Segment ranges split symmetrically about the middle of the span (a range left
//   of the middle keeps its larger part next to it, its mirror range likewise, and a range
//   centred on an odd middle segment splits in three around it), so that a wake that is its own
//   mirror image in the segment order (a symmetric kite's) gets a mirror-symmetric tree, and
//   mirrored flights get mirrored loads to rounding.
// - Each node holds the moments of its doublet distribution about its centre c (the mean of its
//   panels' centroids), through second order: with s = y - c over the panels' flat surfaces,
//   P = sum mu A n, Q = sum mu n (integral of s dA)^T, M_a = sum mu n_a (integral of s s^T dA)
//   (the panel's second moment about its centroid plus A d d^T, d its offset from c). Children's
//   moments are shifted to the parent's centre.
// - Its potential at R = x - c, r = |R|, from the Taylor expansion of R / r^3:
//     4 pi phi = (P.R - tr Q) / r^3 + (3 R^T Q R - 1.5 (2 m1 + m2).R) / r^5 + 7.5 M(R, R, R) / r^7,
//   m1_c = sum_a M_a(a, c), m2_a = tr M_a. For one flat panel (Q = 0, M_a n = 0) this is exactly
//   the per-panel far field of influence.cpp.
//
// Accuracy: a node is expanded for a point farther than far_field_ratio node diameters (2 x the
// bounding radius, panel extents included) from its centre: the same rule, and the same
// truncation order, as the per-panel far field, so the relative error of a far contribution is
// of the same order, about (1 / (2 ratio))^3 (measured on a kite-sized wake: 5e-7 of the largest
// potential at ratio 5, tests/panel/test_doublet_tree.cpp). Nearer nodes are opened; a leaf's
// panels are evaluated by panel_potentials (influence_batch.h) as before, each point with its
// own near/far choice. far_field_ratio <= 0 evaluates every panel exactly (no expansions).
//
// Determinism: the tree is a function of the wake, and a point's value a function of the tree and
// the point alone (its decisions, the traversal order, batches of four from a padded PointSet):
// independent of the grouping and of the thread count.
#pragma once

#include <array>
#include <vector>

#include "engine.h"
#include "influence_batch.h"

namespace vortexd::panel::detail {

class DoubletTree {
 public:
  /// The frozen rows (1 .. rows - 1) of every wake grid of `wake`; wake.panels must outlive the
  /// tree.
  DoubletTree(const WakePanels& wake, double far_field_ratio);

  /// What one add_potentials did: nodes expanded, leaf panels evaluated panel by panel.
  struct Counts {
    int expansions = 0;
    int panels = 0;
  };

  /// out[i - begin] += sum over the frozen panels of mu_k phi_k(x_i), i in [begin, end), at most
  /// kMaxGroup points. Each point takes the expansion of every node it is far from (its own
  /// decision: the group only shares the traversal, so a point's value does not depend on the
  /// others of its group). Throws std::invalid_argument for more than kMaxGroup points.
  Counts add_potentials(const PointSet& points, int begin, int end, double* out) const;

  static constexpr int kLeafPanels = 4;
  static constexpr int kMaxGroup = 64;

 private:
  struct Node {
    Vector3 centre = Vector3::Zero();
    double radius = 0.0;
    int count = 0;  // panels below
    // Moments about centre (see above).
    Vector3 P = Vector3::Zero();
    Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
    std::array<Eigen::Matrix3d, 3> M{Eigen::Matrix3d::Zero(), Eigen::Matrix3d::Zero(),
                                     Eigen::Matrix3d::Zero()};
    // Evaluation coefficients: p = P, q0 = tr Q, q = 3 sym(Q) (xx yy zz, 2xy 2xz 2yz),
    // l = 1.5 (2 m1 + m2), c = 7.5 x the cubic form's ten coefficients
    // (xxx yyy zzz xxy xxz xyy yyz xzz yzz xyz).
    double q0 = 0.0;
    std::array<double, 6> q{};
    Vector3 l = Vector3::Zero();
    std::array<double, 10> c{};
    std::array<int, 3> child{-1, -1, -1};  // internal nodes: two or three children
    // Leaves: rows [r0, r1) x segments [s0, s1) of the grid at `first` with `segments` columns.
    int first = 0, segments = 0, r0 = 0, r1 = 0, s0 = 0, s1 = 0;
  };

  int build(int first, int segments, int r0, int r1, int s0, int s1);
  int leaf(int first, int segments, int r0, int r1, int s0, int s1);
  void finish(Node& node) const;

  const WakePanels* wake_;
  double ratio_;
  std::vector<Node> nodes_;
  std::vector<int> roots_;
};

}  // namespace vortexd::panel::detail
