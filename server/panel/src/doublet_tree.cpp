// DoubletTree: see doublet_tree.h (the expansion and its accuracy).
#include "doublet_tree.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define VORTEXD_TREE_AVX2 1
#endif

namespace vortexd::panel::detail {

namespace {

constexpr double kInv4Pi = 0.25 / std::numbers::pi;

// Index of the monomial R_a R_b R_c among xxx yyy zzz xxy xxz xyy yyz xzz yzz xyz.
int cubic_index(int a, int b, int c) {
  int n[3] = {0, 0, 0};
  ++n[a];
  ++n[b];
  ++n[c];
  if (n[0] == 3) return 0;
  if (n[1] == 3) return 1;
  if (n[2] == 3) return 2;
  if (n[0] == 2) return n[1] == 1 ? 3 : 4;
  if (n[1] == 2) return n[0] == 1 ? 5 : 6;
  if (n[2] == 2) return n[0] == 1 ? 7 : 8;
  return 9;
}

}  // namespace

DoubletTree::DoubletTree(const WakePanels& wake, double far_field_ratio)
    : wake_(&wake), ratio_(far_field_ratio) {
  std::size_t frozen = 0;
  for (const WakePanels::Grid& g : wake.grids)
    frozen += static_cast<std::size_t>(std::max(0, g.rows - 1)) * g.segments;
  nodes_.reserve(2 * frozen + wake.grids.size());  // a node has at least two children
  for (const WakePanels::Grid& g : wake.grids)
    if (g.rows > 1 && g.segments > 0)
      roots_.push_back(build(g.first, g.segments, 1, g.rows, 0, g.segments));
}

// The leaf of rows [r0, r1) x segments [s0, s1): moments from its panels about its centre.
int DoubletTree::leaf(int first, int segments, int r0, int r1, int s0, int s1) {
  const int id = static_cast<int>(nodes_.size());
  Node& node = nodes_.emplace_back();  // no reallocation: reserved for every node
  node.first = first;
  node.segments = segments;
  node.r0 = r0;
  node.r1 = r1;
  node.s0 = s0;
  node.s1 = s1;
  node.count = (r1 - r0) * (s1 - s0);
  for (int r = r0; r < r1; ++r)
    for (int s = s0; s < s1; ++s) node.centre += wake_->panels[first + r * segments + s].centroid;
  node.centre /= node.count;
  for (int r = r0; r < r1; ++r)
    for (int s = s0; s < s1; ++s) {
      const int k = first + r * segments + s;
      const PanelData& p = wake_->panels[k];
      const Vector3 d = p.centroid - node.centre;
      node.radius = std::max(node.radius, d.norm() + 0.5 * p.diameter);
      const Vector3 mn = wake_->strength[k] * p.normal;
      node.P += p.area * mn;
      node.Q.noalias() += (p.area * mn) * d.transpose();
      const Eigen::Matrix3d second = p.second_moment + p.area * d * d.transpose();
      for (int a = 0; a < 3; ++a) node.M[a] += mn[a] * second;
    }
  finish(node);
  return id;
}

// The node of rows [r0, r1) x segments [s0, s1) of the grid starting at `first` (`segments`
// columns): a leaf, or two or three children whose moments are shifted to its centre.
int DoubletTree::build(int first, int segments, int r0, int r1, int s0, int s1) {
  const int rows = r1 - r0, segs = s1 - s0;
  if (rows * segs <= kLeafPanels) return leaf(first, segments, r0, r1, s0, s1);
  std::array<int, 3> child{-1, -1, -1};
  if (rows >= segs) {
    const int mid = r0 + rows / 2;
    child[0] = build(first, segments, r0, mid, s0, s1);
    child[1] = build(first, segments, mid, r1, s0, s1);
  } else {
    // Symmetric about the span's middle (see the header): twice the range's centre against
    // the grid's width.
    const int twice_centre = s0 + s1;
    const int half = (segs + 1) / 2;  // the larger part
    if (twice_centre < segments) {
      child[0] = build(first, segments, r0, r1, s0, s1 - half);
      child[1] = build(first, segments, r0, r1, s1 - half, s1);
    } else if (twice_centre > segments) {
      child[0] = build(first, segments, r0, r1, s0, s0 + half);
      child[1] = build(first, segments, r0, r1, s0 + half, s1);
    } else if (segs % 2 == 0) {
      child[0] = build(first, segments, r0, r1, s0, s0 + segs / 2);
      child[1] = build(first, segments, r0, r1, s0 + segs / 2, s1);
    } else {
      const int m = s0 + segs / 2;  // the middle segment
      child[0] = build(first, segments, r0, r1, s0, m);
      child[1] = build(first, segments, r0, r1, m, m + 1);
      child[2] = build(first, segments, r0, r1, m + 1, s1);
    }
  }
  const int id = static_cast<int>(nodes_.size());
  Node& node = nodes_.emplace_back();
  node.child = child;
  for (int c : child)
    if (c >= 0) {
      node.count += nodes_[c].count;
      node.centre += nodes_[c].count * nodes_[c].centre;
    }
  node.centre /= node.count;
  for (int c : child) {
    if (c < 0) continue;
    const Node& ch = nodes_[c];
    // Shift the child's moments to the parent's centre: s' = s + delta.
    const Vector3 delta = ch.centre - node.centre;
    node.radius = std::max(node.radius, delta.norm() + ch.radius);
    node.P += ch.P;
    node.Q += ch.Q + ch.P * delta.transpose();
    for (int i = 0; i < 3; ++i) {
      const Vector3 q = ch.Q.row(i).transpose();
      node.M[i] += ch.M[i] + q * delta.transpose() + delta * q.transpose() +
                   ch.P[i] * delta * delta.transpose();
    }
  }
  finish(node);
  return id;
}

void DoubletTree::finish(Node& node) const {
  node.q0 = node.Q.trace();
  const Eigen::Matrix3d Qs = 0.5 * (node.Q + node.Q.transpose());
  node.q = {3.0 * Qs(0, 0), 3.0 * Qs(1, 1), 3.0 * Qs(2, 2),
            6.0 * Qs(0, 1), 6.0 * Qs(0, 2), 6.0 * Qs(1, 2)};
  Vector3 m1 = Vector3::Zero(), m2 = Vector3::Zero();
  for (int a = 0; a < 3; ++a) {
    m1 += node.M[a].row(a).transpose();
    m2[a] = node.M[a].trace();
  }
  node.l = 1.5 * (2.0 * m1 + m2);
  node.c.fill(0.0);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 3; ++c) node.c[cubic_index(a, b, c)] += 7.5 * node.M[a](b, c);
}

namespace {

// 4 pi phi of a node at R (see the header), scalar.
struct Expansion {
  double cx, cy, cz, px, py, pz, q0, qxx, qyy, qzz, qxy, qxz, qyz, lx, ly, lz;
  std::array<double, 10> c;
};

inline double expand(const Expansion& e, double X, double Y, double Z) {
  const double r2 = X * X + Y * Y + Z * Z;
  const double inv_r = 1.0 / std::sqrt(r2);
  const double inv_r2 = inv_r * inv_r, inv_r3 = inv_r2 * inv_r, inv_r5 = inv_r3 * inv_r2,
               inv_r7 = inv_r5 * inv_r2;
  const double t3 = e.px * X + e.py * Y + e.pz * Z - e.q0;
  const double t5 = e.qxx * X * X + e.qyy * Y * Y + e.qzz * Z * Z + e.qxy * X * Y + e.qxz * X * Z +
                    e.qyz * Y * Z - (e.lx * X + e.ly * Y + e.lz * Z);
  const auto& c = e.c;
  const double t7 = X * (c[0] * X * X + c[3] * X * Y + c[4] * X * Z + c[5] * Y * Y + c[9] * Y * Z +
                         c[7] * Z * Z) +
                    Y * (c[1] * Y * Y + c[6] * Y * Z + c[8] * Z * Z) + c[2] * Z * Z * Z;
  return kInv4Pi * (t3 * inv_r3 + t5 * inv_r5 + t7 * inv_r7);
}

#ifdef VORTEXD_TREE_AVX2
using V = __m256d;
inline V set1(double a) { return _mm256_set1_pd(a); }
inline V fmadd(V a, V b, V c) { return _mm256_fmadd_pd(a, b, c); }

inline V expand4(const Expansion& e, V X, V Y, V Z) {
  const V r2 = fmadd(X, X, fmadd(Y, Y, Z * Z));
  const V inv_r = set1(1.0) / _mm256_sqrt_pd(r2);
  const V inv_r2 = inv_r * inv_r, inv_r3 = inv_r2 * inv_r, inv_r5 = inv_r3 * inv_r2,
          inv_r7 = inv_r5 * inv_r2;
  const V t3 = fmadd(set1(e.px), X, fmadd(set1(e.py), Y, fmadd(set1(e.pz), Z, set1(-e.q0))));
  V t5 = set1(e.qxx) * X * X;
  t5 = fmadd(set1(e.qyy) * Y, Y, t5);
  t5 = fmadd(set1(e.qzz) * Z, Z, t5);
  t5 = fmadd(set1(e.qxy) * X, Y, t5);
  t5 = fmadd(set1(e.qxz) * X, Z, t5);
  t5 = fmadd(set1(e.qyz) * Y, Z, t5);
  t5 = t5 - fmadd(set1(e.lx), X, fmadd(set1(e.ly), Y, set1(e.lz) * Z));
  const auto& c = e.c;
  V tx = set1(c[0]) * X * X;
  tx = fmadd(set1(c[3]) * X, Y, tx);
  tx = fmadd(set1(c[4]) * X, Z, tx);
  tx = fmadd(set1(c[5]) * Y, Y, tx);
  tx = fmadd(set1(c[9]) * Y, Z, tx);
  tx = fmadd(set1(c[7]) * Z, Z, tx);
  V ty = set1(c[1]) * Y * Y;
  ty = fmadd(set1(c[6]) * Y, Z, ty);
  ty = fmadd(set1(c[8]) * Z, Z, ty);
  const V t7 = fmadd(X, tx, fmadd(Y, ty, set1(c[2]) * Z * Z * Z));
  return set1(kInv4Pi) * fmadd(t3, inv_r3, fmadd(t5, inv_r5, t7 * inv_r7));
}
#endif

// The expansion at the points of [begin, end) whose bit is set in `lanes` (bit i - begin), added
// to out. Always in batches of four (the PointSet is padded), so that a point's value does not
// depend on its place in the group.
void add_expansion(const Expansion& e, const PointSet& points, int begin, int end,
                   std::uint64_t lanes, double* out) {
  for (int i = begin; i < end; i += 4) {
    const unsigned batch = static_cast<unsigned>((lanes >> (i - begin)) & 0xFu);
    if (batch == 0) continue;
    alignas(32) double phi[4];
#ifdef VORTEXD_TREE_AVX2
    const V cx = set1(e.cx), cy = set1(e.cy), cz = set1(e.cz);
    _mm256_store_pd(
        phi, expand4(e, _mm256_loadu_pd(points.x() + i) - cx, _mm256_loadu_pd(points.y() + i) - cy,
                     _mm256_loadu_pd(points.z() + i) - cz));
#else
    for (int k = 0; k < 4; ++k)
      phi[k] =
          expand(e, points.x()[i + k] - e.cx, points.y()[i + k] - e.cy, points.z()[i + k] - e.cz);
#endif
    for (int k = 0; k < 4 && i + k < end; ++k)
      if (batch & (1u << k)) out[i + k - begin] += phi[k];
  }
}

}  // namespace

DoubletTree::Counts DoubletTree::add_potentials(const PointSet& points, int begin, int end,
                                                double* out) const {
  Counts counts;
  if (roots_.empty() || end <= begin) return counts;
  if (end - begin > kMaxGroup)
    throw std::invalid_argument("DoubletTree::add_potentials: more than kMaxGroup points");
  const int n = end - begin;
  const std::uint64_t all = n == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n) - 1;
  // The group's bounding sphere: a fast path for nodes that are far from every point, or from
  // none; the others are decided point by point. Either way each point's decisions are its own,
  // so its value does not depend on the group (and mirrored points get mirrored values).
  Vector3 centre = Vector3::Zero();
  for (int i = begin; i < end; ++i) centre += Vector3(points.x()[i], points.y()[i], points.z()[i]);
  centre /= n;
  double reach = 0.0;
  for (int i = begin; i < end; ++i)
    reach = std::max(reach, (Vector3(points.x()[i], points.y()[i], points.z()[i]) - centre).norm());
  std::vector<double> d(static_cast<std::size_t>(n));
  struct Item {
    int node;
    std::uint64_t lanes;
  };
  std::vector<Item> stack;
  for (auto it = roots_.rbegin(); it != roots_.rend(); ++it) stack.push_back({*it, all});
  while (!stack.empty()) {
    const Item item = stack.back();
    stack.pop_back();
    const Node& node = nodes_[item.node];
    std::uint64_t far = 0;
    if (ratio_ > 0) {
      const double limit = ratio_ * 2.0 * node.radius;  // the far field starts beyond it
      const double gap = (node.centre - centre).norm();
      if (gap - reach > limit) {
        far = item.lanes;
      } else if (gap + reach > limit) {
        for (int i = begin; i < end; ++i) {
          const std::uint64_t bit = std::uint64_t{1} << (i - begin);
          if (!(item.lanes & bit)) continue;
          const Vector3 R = Vector3(points.x()[i], points.y()[i], points.z()[i]) - node.centre;
          if (R.squaredNorm() > limit * limit) far |= bit;
        }
      }
    }
    if (far) {
      ++counts.expansions;
      const Expansion e{node.centre.x(), node.centre.y(), node.centre.z(), node.P.x(), node.P.y(),
                        node.P.z(),      node.q0,         node.q[0],       node.q[1],  node.q[2],
                        node.q[3],       node.q[4],       node.q[5],       node.l.x(), node.l.y(),
                        node.l.z(),      node.c};
      add_expansion(e, points, begin, end, far, out);
    }
    const std::uint64_t near = item.lanes & ~far;
    if (!near) continue;
    if (node.child[0] < 0) {
      for (int r = node.r0; r < node.r1; ++r)
        for (int s = node.s0; s < node.s1; ++s) {
          const int k = node.first + r * node.segments + s;
          ++counts.panels;
          const double mu = wake_->strength[k];
          panel_doublet_potentials(wake_->panels[k], points, begin, end, ratio_, near, d.data());
          for (int i = 0; i < n; ++i)
            if (near & (std::uint64_t{1} << i)) out[i] += mu * d[i];
        }
      continue;
    }
    for (int c = 2; c >= 0; --c)
      if (node.child[c] >= 0) stack.push_back({node.child[c], near});
  }
  return counts;
}

}  // namespace vortexd::panel::detail
