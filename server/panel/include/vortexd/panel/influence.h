// Influence of constant-strength source and doublet panels, and of vortex segments.
//
// Contract
// - Sign conventions (unit strength, point x, panel with outward unit normal n):
//     source   phi_s(x) = -1/(4 pi) * integral 1/|x - y| dS_y         (outflow sigma per area)
//     doublet  phi_d(x) = +1/(4 pi) * integral n.(x - y)/|x - y|^3 dS_y = Omega_n(x) / (4 pi)
//   where Omega_n is the solid angle of the panel seen from x, positive on the side n points to.
//   Hence phi_d -> +1/2 just outside the panel and -1/2 just inside, and the potential jumps
//   by the doublet strength mu across the sheet (mu = phi_outside - phi_inside); the normal
//   velocity of a source sheet jumps by sigma. For a closed surface the doublet influences at
//   an interior point sum to -1.
// - A doublet panel of strength mu induces the velocity of a vortex ring of circulation mu run
//   clockwise seen from the side n points to (Katz and Plotkin, Low-Speed Aerodynamics, 10.4).
// - Exact near field: the doublet is the solid angle of the true corners, split into two
//   triangles (Van Oosterom and Strackee 1983), so non-planar quadrilaterals stay watertight;
//   the source uses the panel projected onto its mean plane (Hess and Smith 1967).
// - Far field: beyond far_field_ratio * panel diameter d from the centroid the potentials use the
//   multipole expansion about the centroid up to the quadrupole (second area moments of the
//   panel). The first term left out is the octupole, so the error falls as (d/r)^3, and as
//   (d/r)^4 for a centrally symmetric panel (parallelogram, rectangle), whose octupole vanishes.
//   Measured at ratio 5 over 4000 directions, the source relative to its exact value and the
//   doublet relative to A / (4 pi r^2) (its size on the normal axis; it vanishes in the panel's
//   plane): below 1e-4 for centrally symmetric panels (at most 6.5e-5, long rectangles) and
//   below 3e-4 for any convex panel (at most 2.3e-4, triangles and near-triangular quads, over
//   a few thousand random shapes). A plain point source/doublet (Katz and Plotkin 10.4) errs by
//   ~0.5% there and shifted the validation wing's CL by 0.9%. Velocities use the point source /
//   point doublet: relative error below 0.3 (d/r)^2 (source) and 0.6 (d/r)^2 (doublet), at most
//   0.25 and 0.55 (d/r)^2 measured (long rectangles), about 1% and 2% at ratio 5.
// - Vortex desingularisation: a vortex segment of length l at perpendicular distance h induces
//   Biot-Savart velocity with h^2 replaced by h^2 + core^2 (a Rosenhead-Moore-type core), so
//   velocities stay finite on and near filaments; core = 0 gives the singular law, with points
//   on a filament returning zero. Source-panel velocities are regularised the same way on edges.
// - Everything here is a pure function; thread-safe.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vortexd::panel {

using Vector3 = Eigen::Vector3d;

/// A panel in world coordinates with everything the kernels need precomputed.
struct PanelData {
  std::array<Vector3, 4> corner;   ///< true corners, counter-clockwise seen from outside
  int corners = 4;                 ///< 3 or 4
  Vector3 centroid = Vector3::Zero();
  Vector3 normal = Vector3::Zero();  ///< unit, outward
  double area = 0.0;
  double diameter = 0.0;
  // Projection onto the mean plane through the centroid, for the source kernel.
  std::array<Vector3, 4> flat;       ///< projected corners
  std::array<Vector3, 4> edge_normal;///< in-plane unit normal of edge k, pointing out of the panel
  std::array<double, 4> edge_length{};
  /// Second area moment about the centroid, integral of (y - c)(y - c)^T dA (flat panel), m^4.
  Eigen::Matrix3d second_moment = Eigen::Matrix3d::Zero();
  double second_moment_trace = 0.0;
  bool planar = false;  ///< corners within 1e-12 diameters of the mean plane: flat == corner
};

/// Builds PanelData from up to four corners (corners == 3 ignores c[3]). A non-planar
/// quadrilateral is split into two triangles (the doublet's true surface, the centroid) along
/// the diagonal `diagonal`: 0 = corners 0-2, 1 = corners 1-3, -1 = the shorter one
/// (shorter_diagonal). Body panels pass their surface's split (Surface::diagonal), fixed by the
/// rest shape, so that a deforming panel's influence stays a smooth function of its corners.
PanelData make_panel(const std::array<Vector3, 4>& c, int corners, int diagonal = -1);

/// The diagonal along which make_panel splits a quadrilateral by default: 1 (corners 1-3) when
/// it is shorter than 0-2 by more than a relative 1e-9, else 0 (near-ties keep the given order,
/// so that rounding, e.g. of a rigid motion, cannot flip the split of a panel whose diagonals
/// are equal). A property of the shape, not of the numbering: a mirrored panel splits the same.
int shorter_diagonal(const std::array<Vector3, 4>& c);

/// Unit-strength potentials at x. far_field_ratio <= 0 disables the far-field approximation.
double source_potential(const PanelData& p, const Vector3& x, double far_field_ratio);
double doublet_potential(const PanelData& p, const Vector3& x, double far_field_ratio);
/// Both at once, sharing distances (the assembly kernel).
void source_doublet_potential(const PanelData& p, const Vector3& x, double far_field_ratio,
                              double* source, double* doublet);

/// Unit-strength velocities at x. On the panel itself these are principal values.
Vector3 source_velocity(const PanelData& p, const Vector3& x, double far_field_ratio, double core);
Vector3 doublet_velocity(const PanelData& p, const Vector3& x, double far_field_ratio, double core);

/// Velocity at x of a straight vortex segment a -> b of unit circulation (right-hand rule about
/// a -> b), desingularised with the given core radius (m).
Vector3 vortex_segment_velocity(const Vector3& a, const Vector3& b, const Vector3& x, double core);

/// Signed solid angle of triangle (a, b, c) seen from x, positive on the side of the normal
/// (b - a) x (c - a). Range (-2 pi, 2 pi].
double triangle_solid_angle(const Vector3& a, const Vector3& b, const Vector3& c, const Vector3& x);

}  // namespace vortexd::panel
