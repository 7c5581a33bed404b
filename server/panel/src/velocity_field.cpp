#include "velocity_field.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>

namespace vortexd::panel::detail {

namespace {
constexpr int kLeafSize = 12;
constexpr double kInv4Pi = 0.25 / std::numbers::pi;
}  // namespace

VelocityField::VelocityField(std::vector<FieldElement> elements, double far_field_ratio)
    : elements_(std::move(elements)), ratio_(far_field_ratio) {
  // Elements without strength contribute nothing.
  elements_.erase(std::remove_if(elements_.begin(), elements_.end(),
                                 [](const FieldElement& e) { return e.source == 0.0 && e.doublet == 0.0; }),
                  elements_.end());
  if (!elements_.empty()) {
    nodes_.reserve(4 * elements_.size() / kLeafSize + 4);
    build(0, static_cast<int>(elements_.size()));
  }
}

int VelocityField::build(int begin, int end) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  // Centre and split direction from the centroids' mean and principal axis: both rotate and
  // mirror with the scene, so the tree (and hence every approximation) does too.
  Node node;
  node.begin = begin;
  node.end = end;
  for (int i = begin; i < end; ++i) node.centre += elements_[i].panel->centroid;
  node.centre /= (end - begin);
  for (int i = begin; i < end; ++i) {
    const FieldElement& e = elements_[i];
    const PanelData& p = *e.panel;
    node.radius = std::max(node.radius, (p.centroid - node.centre).norm() + 0.5 * p.diameter);
    node.monopole += e.source * p.area;
    // Doublet moment mu A n; the sources' first moment about the centre enters the dipole with
    // a minus sign (phi_s = -sigma A / (4 pi r) expands to -(Q/r + p.R/r^3)/(4 pi)).
    node.dipole += e.doublet * p.area * p.normal - e.source * p.area * (p.centroid - node.centre);
  }
  if (end - begin > kLeafSize) {
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i = begin; i < end; ++i) {
      const Vector3 d = elements_[i].panel->centroid - node.centre;
      scatter += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    Vector3 axis = eig.eigenvectors().col(2);  // largest eigenvalue
    // The eigenvector's sign is arbitrary; fix it by the skewness of the projections, a
    // property of the point set, so that an odd median lands on the same side in any frame.
    double skew = 0.0;
    for (int i = begin; i < end; ++i) skew += std::pow((elements_[i].panel->centroid - node.centre).dot(axis), 3);
    if (skew < 0) axis = -axis;
    const int mid = (begin + end) / 2;
    std::nth_element(elements_.begin() + begin, elements_.begin() + mid, elements_.begin() + end,
                     [&](const FieldElement& a, const FieldElement& b) {
                       return a.panel->centroid.dot(axis) < b.panel->centroid.dot(axis);
                     });
    node.left = build(begin, mid);
    node.right = build(mid, end);
  }
  nodes_[id] = node;
  return id;
}

void VelocityField::accumulate(int id, const Vector3& x, Vector3* v) const {
  const Node& node = nodes_[id];
  const Vector3 R = x - node.centre;
  const double r2 = R.squaredNorm();
  const double reach = ratio_ * 2.0 * node.radius;
  if (ratio_ > 0 && r2 > reach * reach) {
    const double r = std::sqrt(r2);
    const double inv3 = 1.0 / (r2 * r), inv5 = inv3 / r2;
    *v += kInv4Pi * (node.monopole * inv3 * R + node.dipole * inv3 -
                     3.0 * node.dipole.dot(R) * inv5 * R);
    return;
  }
  if (node.left < 0) {
    for (int i = node.begin; i < node.end; ++i) {
      const FieldElement& e = elements_[i];
      if (e.source != 0.0) *v += e.source * source_velocity(*e.panel, x, ratio_, e.core);
      if (e.doublet != 0.0) *v += e.doublet * doublet_velocity(*e.panel, x, ratio_, e.core);
    }
    return;
  }
  accumulate(node.left, x, v);
  accumulate(node.right, x, v);
}

Vector3 VelocityField::operator()(const Vector3& x) const {
  Vector3 v = Vector3::Zero();
  if (!nodes_.empty()) accumulate(0, x, &v);
  return v;
}

}  // namespace vortexd::panel::detail
