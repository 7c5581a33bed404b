// Cube-sphere: a closed, non-lifting panel mesh of a sphere (for validation against potential
// flow theory and as a generic bluff body).
//
// Contract
// - Units: metres; the sphere is built in the frame of the body that will own it, centred at
//   `centre`.
// - Topology: each of the 6 faces of the cube [-1, 1]^3 is divided into n x n quadrilaterals by
//   the equiangular (gnomonic) mapping, u = tan(a) with a uniform in [-pi/4, pi/4], and the cube
//   points are projected radially onto the sphere. Nodes on cube edges and corners are shared,
//   so the mesh is closed: 6 n^2 panels and 6 n^2 + 2 nodes, all nodes exactly on the sphere.
// - Orientation: counter-clockwise seen from outside, normals point outward (into the fluid).
// - Errors: std::invalid_argument if radius is not positive and finite or n < 1.
#pragma once

#include <Eigen/Core>

#include "vortexd/panel/surface.h"

namespace vortexd::panel {

/// Cube-sphere of the given radius (m) with n x n panels per cube face, named "sphere",
/// SurfaceKind::kNonLifting. Passes validate(true).
Surface make_sphere(double radius, int n, const Eigen::Vector3d& centre = Eigen::Vector3d::Zero());

}  // namespace vortexd::panel
