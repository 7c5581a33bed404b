// The kite of ../shared/KITE.md as a panel mesh in its body frame B, with its steering mode and
// reference values, and the CreateSession body that uploads it.
//
// Contract
// - Frame B (KITE.md): x_b chordwise from the leading to the trailing edge, y_b along the
//   tether away from the ground (the suction side of the section faces +y_b), z_b spanwise;
//   origin at the tether attachment point, on the root chord `attachment_x` behind the leading
//   edge. The C-shape opens towards -y_b (the tips bend towards the ground).
// - Construction: panel::build_wing() in the wing builder's frame (x chord, y span, z up) with
//   a linear taper from root_chord to tip_ratio * root_chord, trailing edges aligned, span
//   b = aspect_ratio * (root_chord + tip_chord) / 2 (so b^2 / S = aspect_ratio), uniform
//   spanwise sections, tip caps, bent onto the circular arc whose radius gives the projected
//   aspect ratio (panel::arc_radius_for_projected_aspect_ratio); then mapped to B by
//   (x, y, z)_wing -> (x - attachment_x, z, -y), and pitched nose-up by trim_pitch_deg about
//   z_b through the attachment point (a rotation by -trim about z_b).
// - Steering mode (KITE.md): node displacement (0, 0, steering_scale * x_frac) in B per unit u,
//   x_frac the node's chordwise fraction on the undeformed wing (panel::chordwise_fractions).
// - Reference values: S_ref = projected area S_p, c_ref = mean aerodynamic chord, b_ref =
//   projected span b_p, moment point the origin of B, lift axis y_b, span axis z_b.
// - build_kite throws std::invalid_argument for invalid parameters (the wing builder's messages).
#pragma once

#include <string>
#include <vector>

#include "vortexd/panel/body.h"
#include "vortexd/panel/surface.h"
#include "vortexd/panel/wing.h"
#include "vortexd/v1/vortexd.pb.h"

namespace vortexd::kite {

using panel::Vector3;

struct KiteGeometry {
  double root_chord = 3.0;              ///< c_r, m
  double tip_ratio = 0.25;              ///< c_t / c_r
  double aspect_ratio = 6.0;            ///< b^2 / S of the flat planform
  double projected_aspect_ratio = 4.5;  ///< b_p^2 / S_p of the arc
  int airfoil_panels = 18;              ///< around the section (cosine spacing)
  int spanwise_panels = 18;
  double attachment_x = 0.75;           ///< tether attachment behind the root leading edge, m
  double trim_pitch_deg = 0.0;          ///< nose-up pitch of the chord from the tether normal
  double steering_scale = 1.0;          ///< m of z_b displacement per unit u at the trailing edge
  std::string airfoil_dat;              ///< .dat text; empty: the Clark-Y of server/panel/data
};

struct KiteMesh {
  panel::Surface surface;           ///< closed, lifting, in B
  std::vector<Vector3> steering;    ///< displacement per node per unit u, B, m
  panel::WingSpec wing;             ///< the spec that was lofted (wing builder frame)
  panel::WingReference flat;        ///< flat and projected planform values of the spec
  panel::ReferenceValues reference; ///< see the header comment
  double arc_radius = 0.0;          ///< R, m
};

/// The Clark-Y coordinates shipped with vortexd (server/panel/data/clark-y.dat, Lednicer).
const std::string& clark_y_dat();

KiteMesh build_kite(const KiteGeometry& geometry);

/// A BodySpec named `name` with the mesh (nodes, panels, trailing edges), the mode "steering"
/// and the reference values.
v1::BodySpec to_body_spec(const KiteMesh& kite, const std::string& name = "kite");

}  // namespace vortexd::kite
