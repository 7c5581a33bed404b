// Batched influence kernels (internal header): the potentials of one panel at many points.
//
// Contract
// - panel_potentials computes, for every point i in [begin, end) of a PointSet, exactly what
//   source_doublet_potential (influence.h) computes for that panel and point: the same formulas,
//   the same near/far switch at far_field_ratio panel diameters, the same degenerate cases.
//   Only the rounding differs: with AVX2 four points are evaluated at once and atan2 and log
//   come from SLEEF's vector functions (1.0 ULP, Sleef_*_u10); the result of a point does not
//   depend on the other points of the batch, on begin/end or on the thread, so a caller that
//   splits the points over threads gets the same bits for any split.
// - Without AVX2 at compile time (VORTEXD_MARCH empty) it loops over the scalar kernel.
// - Results go to source[i - begin] and doublet[i - begin]; either pointer may be null.
// - Pure functions, thread-safe; a PointSet is immutable once built.
#pragma once

#include <cstdint>
#include <vector>

#include "vortexd/panel/influence.h"

namespace vortexd::panel::detail {

/// Points in structure-of-arrays layout, padded with three copies of the last point, so that a
/// batch of four may start at any index
/// (padding lanes are computed and never stored).
class PointSet {
 public:
  PointSet() = default;
  explicit PointSet(const std::vector<Vector3>& points);
  /// The centroids of the panels (the collocation points).
  static PointSet centroids(const std::vector<PanelData>& panels);

  int size() const { return n_; }
  const double* x() const { return x_.data(); }
  const double* y() const { return y_.data(); }
  const double* z() const { return z_.data(); }

 private:
  int n_ = 0;
  std::vector<double> x_, y_, z_;
};

/// Unit-strength source and doublet potentials of panel p at points [begin, end) of pts.
void panel_potentials(const PanelData& p, const PointSet& pts, int begin, int end,
                      double far_field_ratio, double* source, double* doublet);

/// As panel_potentials, the doublet only, for the points i of [begin, end) whose bit (i - begin)
/// is set in `lanes` (end - begin <= 64). Each such point gets the same bits as from
/// panel_potentials; the entries of the other points may be left as they were.
void panel_doublet_potentials(const PanelData& p, const PointSet& pts, int begin, int end,
                              double far_field_ratio, std::uint64_t lanes, double* doublet);

}  // namespace vortexd::panel::detail
