// Wing lofting: a closed lifting Surface from one airfoil section, a planform and a shape.
//
// Contract
// - Units: metres and degrees (angles in WingSpec are degrees; everything else SI).
// - Frame of the wing (its body frame): x chordwise, from the leading edge to the trailing edge
//   (downstream at zero incidence); y spanwise, from -b/2 (section 0) to +b/2 (section N);
//   z up, towards the suction side of a positively cambered section.
// - Shape. A flat spanwise coordinate s in [-b/2, b/2] locates each section. Its chord is c(s)
//   (Planform), its leading edge is at x_le(s) = offset(s) + |s| tan(sweep) (ChordAlignment),
//   it is twisted by theta(s) = root + (tip - root) |2s/b| about its quarter-chord point
//   (positive = nose up), and it is placed on the spanwise line P(s) = (y(s), z(s)) with local
//   slope angle psi(s) = sign(s) dihedral - s/R, P' = (cos psi, sin psi), P(0) = 0, the section
//   being rotated by psi about the local chordwise axis so that it stays normal to that line.
//   With R = 0 (no arc) the line is straight with dihedral; with an arc radius R > 0 the flat
//   span is bent onto a circle whose local dihedral grows as s/R with the tips bending towards
//   -z (the C shape of a kite: y = R sin(s/R), z = R cos(s/R) - R); R < 0 bends them up.
// - Mesh. The airfoil is used in panel layout (airfoil.h) with n = airfoil_panels points; every
//   section j = 0..N is a ring of n nodes of its own (node j*n + k is airfoil point k), so the
//   node count is (N+1) n. Panels: strip j (between rings j and j+1) holds panels j*n + k,
//   k = 0..n-1, the quad (j,k) (j+1,k) (j+1,k+1) (j,k+1) over airfoil edge k -> k+1; panel j*n
//   is on the upper surface at the trailing edge and j*n + n-1 on the lower one. With tip caps,
//   each end section is closed by n/2 panels (after the strips: left tip, then right tip): the
//   triangle (TE, upper 1, lower n-1), quads pairing upper node k with lower node n-k, and the
//   triangle (m-1, m, m+1) at the leading edge. Normals point outward (into the fluid).
// - Trailing edge: one segment per strip j, node_a = TE node of ring j, node_b = TE node of ring
//   j+1 (the order in which the upper panel lists them), upper_panel = j*n, lower_panel =
//   j*n + n-1.
// - build_wing validates the spec (std::invalid_argument, naming the field and value) and the
//   resulting surface (GeometryError); with tip caps the surface is closed.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "vortexd/panel/airfoil.h"
#include "vortexd/panel/surface.h"

namespace vortexd::panel {

enum class Planform {
  kLinearTaper,  ///< c(s) = root_chord + (tip_chord - root_chord) |2s/b| (rectangular if equal)
  /// c(s) = root_chord * max(sqrt(1 - (2s/b)^2), elliptic_tip_fraction): an ellipse, except
  /// that the chord never drops below elliptic_tip_fraction * root_chord, so the tip section is
  /// a real (small) airfoil. With the default 0.05 only the outermost few thousandths of the
  /// span are affected (area and mean chord differ from the ellipse's by about 3e-5 relative).
  kElliptic,
  kCustom,  ///< c(s) = chord_function(s)
};

enum class SpanSpacing {
  kAuto,     ///< cosine for an elliptic planform, uniform otherwise
  kUniform,  ///< s_j = -b/2 + j b / N
  kCosine,   ///< s_j = -(b/2) cos(pi j / N): sections cluster at the tips
};

/// Where the leading edge of each section sits in x before sweep; c0 = chord at s = 0.
enum class ChordAlignment {
  kLeadingEdge,   ///< offset = 0: straight leading edge (sweep is then the leading-edge sweep)
  kQuarterChord,  ///< offset = (c0 - c(s)) / 4: straight quarter-chord line
  kTrailingEdge,  ///< offset = c0 - c(s): straight trailing edge (the kite of KITE.md)
  kCustom,        ///< offset = leading_edge_function(s)
};

/// Everything that defines a lofted wing. Defaults: a rectangular NACA 0012 wing of span 8 m and
/// chord 1 m, 24 x 16 panels, no twist, sweep, dihedral or arc, tip caps on.
struct WingSpec {
  std::string name = "wing";
  Airfoil airfoil = naca4("0012", 24);  ///< the section at every station (any contour)
  /// Panels around the section (even, >= 8): the airfoil is re-panelled with resample(). 0 uses
  /// airfoil.points unchanged; they must then already be in panel layout (airfoil.h).
  int airfoil_panels = 24;

  double span = 8.0;  ///< flat span b, m (along the arc when bent)
  int spanwise_panels = 16;
  SpanSpacing spacing = SpanSpacing::kAuto;

  Planform planform = Planform::kLinearTaper;
  double root_chord = 1.0;  ///< m; for kElliptic the centre chord c0
  double tip_chord = 1.0;   ///< m; kLinearTaper only
  double elliptic_tip_fraction = 0.05;  ///< kElliptic minimum chord / root_chord, in (0, 1]
  std::function<double(double)> chord_function;  ///< kCustom: chord(s) in m, must be > 0

  ChordAlignment alignment = ChordAlignment::kLeadingEdge;
  std::function<double(double)> leading_edge_function;  ///< kCustom: x offset(s) in m

  double root_twist_deg = 0.0;  ///< nose-up incidence of the root section about its quarter chord
  double tip_twist_deg = 0.0;   ///< same at the tips; linear in |s| in between
  double sweep_deg = 0.0;       ///< adds |s| tan(sweep) to the leading-edge x; |sweep| < 90
  double dihedral_deg = 0.0;    ///< tips up for > 0; |dihedral| < 90
  double arc_radius = 0.0;      ///< R in m; 0 = no arc. Requires |b / (2R)| < pi.
  bool tip_caps = true;

  /// Ceres-style check; on failure writes "field = value: requirement" to *why (if not null).
  bool is_valid(std::string* why = nullptr) const;
  /// Chord c(s), m, for s in [-b/2, b/2].
  double chord_at(double s) const;
  /// Leading-edge x of the section at s, m (alignment offset plus sweep).
  double leading_edge_x_at(double s) const;
  /// The N+1 spanwise stations s_j, increasing from -b/2 to b/2.
  std::vector<double> stations() const;
};

/// Reference values of the wing described by a spec, integrated from c(s) (not from the mesh).
struct WingReference {
  double span = 0.0;                    ///< flat span b, m
  double area = 0.0;                    ///< S = integral of c(s) ds over the flat span, m^2
  double projected_span = 0.0;          ///< b_p = y(b/2) - y(-b/2), m (2 R sin(b/2R) on an arc)
  double projected_area = 0.0;          ///< S_p = integral of c(s) cos psi(s) ds, m^2
  double mean_aerodynamic_chord = 0.0;  ///< (1/S) integral of c(s)^2 ds, m
  double aspect_ratio = 0.0;            ///< b^2 / S
  double projected_aspect_ratio = 0.0;  ///< b_p^2 / S_p
};

/// Lofts the wing. Throws std::invalid_argument for an invalid spec (or a custom chord <= 0 at
/// a station) and GeometryError if the result fails Surface::validate(spec.tip_caps).
Surface build_wing(const WingSpec& spec);

/// Reference values by quadrature (Simpson in t with s = -(b/2) cos t, 4096 intervals).
/// Throws std::invalid_argument for an invalid spec.
WingReference wing_reference(const WingSpec& spec);

/// Arc radius R > 0 for which spec (with its arc_radius replaced) has the given projected
/// aspect ratio b_p^2 / S_p, found by bisection on the half arc angle b/(2R) in (0, pi/2].
/// Throws std::invalid_argument if the target is not between the values at those two ends.
double arc_radius_for_projected_aspect_ratio(const WingSpec& spec, double projected_aspect_ratio);

/// Chordwise fraction x_b in [0, 1] of every node of a wing built by build_wing: the projection
/// of the node onto its section's chord line, 0 at the leading-edge node (airfoil point n/2),
/// 1 at the trailing-edge node (point 0). `section_nodes` is n (the airfoil point count). Used
/// for the kite steering deformation Delta z_b = u x_b (KITE.md); compute it on the undeformed
/// wing. Throws std::invalid_argument if the node count is not a multiple of section_nodes.
std::vector<double> chordwise_fractions(const Surface& wing, int section_nodes);

}  // namespace vortexd::panel
