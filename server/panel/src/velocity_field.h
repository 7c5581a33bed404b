// VelocityField (internal): fast evaluation of the velocity induced by many source/doublet
// panels at many points, for wake convection.
//
// A Barnes-Hut tree over the panels: every cluster holds the monopole (total source) and dipole
// (doublet moments plus the first moment of the sources) about its centre. A point at more than
// far_field_ratio cluster diameters from a cluster takes the cluster's multipole; nearer clusters
// are opened down to leaves, whose panels are evaluated by the exact kernels of influence.h
// (with their own per-panel far field and vortex core). With ratio 5 the far clusters' relative
// error is about (d/r)^2 = 4% of contributions that are themselves small; the near field, which
// dominates the velocity of a wake node, is exact. Evaluation order is fixed by the tree, so
// results are deterministic and independent of the thread count.
#pragma once

#include <vector>

#include "vortexd/panel/influence.h"

namespace vortexd::panel::detail {

struct FieldElement {
  const PanelData* panel = nullptr;
  double source = 0.0;   ///< sigma
  double doublet = 0.0;  ///< mu
  double core = 0.0;     ///< vortex core for this panel's ring and source edges
};

class VelocityField {
 public:
  VelocityField(std::vector<FieldElement> elements, double far_field_ratio);
  /// Induced velocity at x (no freestream).
  Vector3 operator()(const Vector3& x) const;

 private:
  struct Node {
    Vector3 centre = Vector3::Zero();
    double radius = 0.0;     // bounding radius including panel extents
    double monopole = 0.0;   // sum sigma A
    Vector3 dipole = Vector3::Zero();
    int begin = 0, end = 0;  // element range (leaves)
    int left = -1, right = -1;
  };
  int build(int begin, int end);
  void accumulate(int node, const Vector3& x, Vector3* v) const;

  std::vector<FieldElement> elements_;
  std::vector<Node> nodes_;
  double ratio_;
};

}  // namespace vortexd::panel::detail
