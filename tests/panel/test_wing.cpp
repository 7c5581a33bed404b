// Wing lofting: topology, orientation, closure, planform/shape parameters, the KITE.md kite.
#include "vortexd/panel/wing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace vp = vortexd::panel;
using vp::Vector3;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
const std::string kClarkY = VORTEXD_SHARED_DIR "/data/clark-y.dat";

Vector3 vector_area(const vp::Surface& s) {
  Vector3 sum = Vector3::Zero();
  for (const auto& g : s.geometry()) sum += g.normal * g.area;
  return sum;
}

double total_area(const vp::Surface& s) {
  double a = 0.0;
  for (const auto& g : s.geometry()) a += g.area;
  return a;
}

/// Enclosed volume by the divergence theorem over the triangles (0,1,2), (0,2,3) of each panel.
double volume(const vp::Surface& s) {
  const auto& p = s.nodes();
  double v = 0.0;
  for (std::size_t i = 0; i < s.panel_count(); ++i) {
    const auto& q = s.panels()[i];
    v += p[q[0]].dot(p[q[1]].cross(p[q[2]]));
    if (s.corner_count(i) == 4) v += p[q[0]].dot(p[q[2]].cross(p[q[3]]));
  }
  return v / 6.0;
}

/// Node k of section ring j.
const Vector3& ring_node(const vp::Surface& s, int n, int j, int k) { return s.nodes()[j * n + k]; }
double ring_chord(const vp::Surface& s, int n, int j) {
  return (ring_node(s, n, j, 0) - ring_node(s, n, j, n / 2)).norm();
}

vp::WingSpec rectangular() {
  vp::WingSpec w;
  w.name = "rect";
  w.airfoil = vp::naca4("0012", 24);
  w.airfoil_panels = 24;
  w.span = 4.0;
  w.root_chord = w.tip_chord = 1.0;
  w.spanwise_panels = 8;
  return w;
}

/// Projected area of the linearly tapered arc wing, closed form: 2 * integral over [0, b/2] of
/// (c_r + (c_t - c_r) 2s/b) cos(s/R) ds.
double projected_area_taper_arc(double b, double cr, double ct, double r) {
  const double l = 0.5 * b, k = (ct - cr) / l;
  return 2.0 * (cr * r * std::sin(l / r) + k * (r * l * std::sin(l / r) + r * r * (std::cos(l / r) - 1.0)));
}

/// Area and first moment about y = 0 of a closed polygon.
std::pair<double, double> polygon_area_moment(const vp::Airfoil& a) {
  double area = 0.0, my = 0.0;
  const auto& p = a.points;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& u = p[i];
    const auto& w = p[(i + 1) % p.size()];
    const double cross = u.x() * w.y() - w.x() * u.y();
    area += 0.5 * cross;
    my += (u.y() + w.y()) * cross / 6.0;
  }
  return {area, my};
}

}  // namespace

TEST(Wing, RectangularTopologyClosureAndOrientation) {
  const vp::WingSpec spec = rectangular();
  const vp::Surface w = vp::build_wing(spec);
  const int n = 24, m = 12, ns = 8;
  EXPECT_EQ(w.kind(), vp::SurfaceKind::kLifting);
  EXPECT_EQ(w.node_count(), static_cast<std::size_t>((ns + 1) * n));
  EXPECT_EQ(w.panel_count(), static_cast<std::size_t>(n * ns + 2 * (n / 2)));
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_TRUE(w.is_closed());

  const double area = total_area(w);
  EXPECT_LT(vector_area(w).norm(), 1e-12 * area);

  // A prism: volume = span * chord^2 * section area, exactly for the polygon used, and within
  // 1% of the analytic NACA 0012 area 0.68088 t.
  const vp::Airfoil section = vp::resample(spec.airfoil, 24);
  EXPECT_NEAR(volume(w), 4.0 * vp::airfoil_area(section), 1e-12);
  vp::WingSpec fine = spec;  // 24 inscribed panels lose 1.1% of the area, 48 lose 0.4%
  fine.airfoil_panels = 48;
  EXPECT_NEAR(volume(vp::build_wing(fine)) / (4.0 * 0.68088 * 0.12), 1.0, 0.01);

  // Upper-surface panels (airfoil edges 0..m-1) face +z, lower ones -z, caps face -y / +y.
  for (int j = 0; j < ns; ++j)
    for (int k = 0; k < n; ++k) {
      const Vector3& nrm = w.geometry()[j * n + k].normal;
      if (k < m) EXPECT_GT(nrm.z(), 0.0) << j << ' ' << k;
      else EXPECT_LT(nrm.z(), 0.0) << j << ' ' << k;
    }
  for (int c = 0; c < m; ++c) {
    EXPECT_NEAR(w.geometry()[ns * n + c].normal.y(), -1.0, 1e-12) << c;
    EXPECT_NEAR(w.geometry()[ns * n + m + c].normal.y(), 1.0, 1e-12) << c;
  }
  // Outward everywhere: the normal points away from the section's centroid line.
  for (std::size_t i = 0; i < ns * n; ++i) {
    const auto& g = w.geometry()[i];
    const Vector3 axis(0.42, g.centroid.y(), 0.0);
    EXPECT_GT(g.normal.dot(g.centroid - axis), 0.0) << i;
  }

  // Trailing edge: one segment per strip, consistent with the panels.
  const auto stations = spec.stations();
  ASSERT_EQ(w.trailing_edges().size(), static_cast<std::size_t>(ns));
  for (int j = 0; j < ns; ++j) {
    const auto& te = w.trailing_edges()[j];
    EXPECT_EQ(te.node_a, j * n);
    EXPECT_EQ(te.node_b, (j + 1) * n);
    EXPECT_EQ(te.upper_panel, j * n);
    EXPECT_EQ(te.lower_panel, j * n + n - 1);
    EXPECT_TRUE(w.nodes()[te.node_a].isApprox(Vector3(1.0, stations[j], 0.0), 1e-14));
    EXPECT_TRUE(w.nodes()[te.node_b].isApprox(Vector3(1.0, stations[j + 1], 0.0), 1e-14));
    EXPECT_GT(w.geometry()[te.upper_panel].normal.z(), 0.0);
    EXPECT_LT(w.geometry()[te.lower_panel].normal.z(), 0.0);
    EXPECT_TRUE(w.is_trailing_edge_pair(te.upper_panel, te.lower_panel));
  }
  // Uniform spacing by default for a tapered planform.
  for (int j = 0; j <= ns; ++j) EXPECT_NEAR(stations[j], -2.0 + 0.5 * j, 1e-15);

  const vp::WingReference ref = vp::wing_reference(spec);
  EXPECT_NEAR(ref.area, 4.0, 1e-12);
  EXPECT_NEAR(ref.projected_area, 4.0, 1e-12);
  EXPECT_NEAR(ref.projected_span, 4.0, 1e-12);
  EXPECT_NEAR(ref.mean_aerodynamic_chord, 1.0, 1e-12);
  EXPECT_NEAR(ref.aspect_ratio, 4.0, 1e-12);
}

TEST(Wing, AirfoilUsedAsGivenWithZeroPanels) {
  vp::WingSpec spec = rectangular();
  spec.airfoil = vp::naca4("2412", 16);
  spec.airfoil_panels = 0;
  const vp::Surface w = vp::build_wing(spec);
  EXPECT_EQ(w.node_count(), 9u * 16u);
  for (int k = 0; k < 16; ++k) {
    EXPECT_DOUBLE_EQ(w.nodes()[k].x(), spec.airfoil.points[k].x());
    EXPECT_DOUBLE_EQ(w.nodes()[k].z(), spec.airfoil.points[k].y());
  }
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_LT(vector_area(w).norm(), 1e-12 * total_area(w));
}

TEST(Wing, OpenWithoutTipCaps) {
  vp::WingSpec spec = rectangular();
  spec.tip_caps = false;
  const vp::Surface w = vp::build_wing(spec);
  EXPECT_EQ(w.panel_count(), 24u * 8u);
  EXPECT_FALSE(w.is_closed());
  EXPECT_NO_THROW(w.validate(false));
  EXPECT_THROW(w.validate(true), vp::GeometryError);
}

TEST(Wing, TaperChangesChordsAndReferenceValues) {
  vp::WingSpec spec = rectangular();
  spec.span = 6.0;
  spec.root_chord = 2.0;
  spec.tip_chord = 1.0;
  spec.spanwise_panels = 6;
  const vp::Surface w = vp::build_wing(spec);
  const int n = 24;
  EXPECT_NEAR(ring_chord(w, n, 0), 1.0, 1e-14);
  EXPECT_NEAR(ring_chord(w, n, 3), 2.0, 1e-14);  // root
  EXPECT_NEAR(ring_chord(w, n, 4), 2.0 - 1.0 / 3.0, 1e-14);
  EXPECT_NEAR(ring_chord(w, n, 6), 1.0, 1e-14);
  EXPECT_NO_THROW(w.validate(true));
  const vp::WingReference ref = vp::wing_reference(spec);
  EXPECT_NEAR(ref.area, 9.0, 1e-10);
  const double lambda = 0.5;
  EXPECT_NEAR(ref.mean_aerodynamic_chord,
              2.0 / 3.0 * 2.0 * (1 + lambda + lambda * lambda) / (1 + lambda), 1e-10);
  // Volume of a tapered prism: section area * integral of c^2.
  const double a = vp::airfoil_area(vp::resample(spec.airfoil, 24));
  EXPECT_NEAR(volume(w), a * 2.0 * 3.0 * (8.0 - 1.0) / 3.0, 1e-10);
}

TEST(Wing, TwistRotatesAboutQuarterChord) {
  vp::WingSpec spec = rectangular();
  spec.root_twist_deg = 2.0;
  spec.tip_twist_deg = -4.0;  // washout
  const vp::Surface w = vp::build_wing(spec);
  const int n = 24;
  for (int j : {0, 2, 4, 8}) {
    const Vector3 le = ring_node(w, n, j, 12), te = ring_node(w, n, j, 0);
    const double eta = std::abs(spec.stations()[j]) / 2.0;
    const double twist = 2.0 + (-4.0 - 2.0) * eta;
    EXPECT_NEAR(std::atan2(le.z() - te.z(), te.x() - le.x()) / kDeg, twist, 1e-12) << j;
    const Vector3 qc = le + 0.25 * (te - le);
    EXPECT_NEAR(qc.x(), 0.25, 1e-14);
    EXPECT_NEAR(qc.z(), 0.0, 1e-14);
    EXPECT_NEAR((te - le).norm(), 1.0, 1e-14);
  }
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_LT(vector_area(w).norm(), 1e-12 * total_area(w));
}

TEST(Wing, SweepShiftsLeadingEdge) {
  vp::WingSpec spec = rectangular();
  spec.sweep_deg = 30.0;
  const vp::Surface w = vp::build_wing(spec);
  const int n = 24;
  const double t = std::tan(30.0 * kDeg);
  for (int j = 0; j <= 8; ++j) {
    const double s = spec.stations()[j];
    EXPECT_NEAR(ring_node(w, n, j, 12).x(), std::abs(s) * t, 1e-14);
    EXPECT_NEAR(ring_node(w, n, j, 0).x(), std::abs(s) * t + 1.0, 1e-14);
    EXPECT_NEAR(ring_node(w, n, j, 0).y(), s, 1e-14);
  }
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_NEAR(vp::wing_reference(spec).area, 4.0, 1e-12);  // sweep shears, area unchanged
  EXPECT_NEAR(volume(w), 4.0 * vp::airfoil_area(vp::resample(spec.airfoil, 24)), 1e-12);
}

TEST(Wing, DihedralRaisesTips) {
  vp::WingSpec spec = rectangular();
  spec.dihedral_deg = 10.0;
  const vp::Surface w = vp::build_wing(spec);
  const int n = 24;
  const double g = 10.0 * kDeg;
  const Vector3 right = ring_node(w, n, 8, 0), left = ring_node(w, n, 0, 0), root = ring_node(w, n, 4, 0);
  EXPECT_TRUE(right.isApprox(Vector3(1.0, 2.0 * std::cos(g), 2.0 * std::sin(g)), 1e-14));
  EXPECT_TRUE(left.isApprox(Vector3(1.0, -2.0 * std::cos(g), 2.0 * std::sin(g)), 1e-14));
  EXPECT_NEAR(root.norm(), 1.0, 1e-15);
  // Upper panels of the right half lean inboard: normal ~ (0, -sin g, cos g).
  const Vector3 nr = w.geometry()[6 * n + 5].normal;
  EXPECT_LT(nr.y(), 0.0);
  EXPECT_GT(w.geometry()[1 * n + 5].normal.y(), 0.0);
  // Right tip cap faces outward along the rotated span axis.
  EXPECT_TRUE(w.geometry()[8 * n + 12 + 3].normal.isApprox(Vector3(0, std::cos(g), std::sin(g)), 1e-12));
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_LT(vector_area(w).norm(), 1e-12 * total_area(w));
  const vp::WingReference ref = vp::wing_reference(spec);
  EXPECT_NEAR(ref.projected_span, 4.0 * std::cos(g), 1e-12);
  EXPECT_NEAR(ref.projected_area, 4.0 * std::cos(g), 1e-10);
  EXPECT_NEAR(ref.area, 4.0, 1e-12);
}

TEST(Wing, ChordAlignment) {
  vp::WingSpec spec = rectangular();
  spec.root_chord = 3.0;
  spec.tip_chord = 1.0;
  spec.alignment = vp::ChordAlignment::kTrailingEdge;
  vp::Surface w = vp::build_wing(spec);
  for (int j = 0; j <= 8; ++j) EXPECT_NEAR(ring_node(w, 24, j, 0).x(), 3.0, 1e-14) << j;
  spec.alignment = vp::ChordAlignment::kQuarterChord;
  w = vp::build_wing(spec);
  for (int j = 0; j <= 8; ++j) {
    const Vector3 le = ring_node(w, 24, j, 12), te = ring_node(w, 24, j, 0);
    EXPECT_NEAR((le + 0.25 * (te - le)).x(), 0.75, 1e-14) << j;
  }
  spec.alignment = vp::ChordAlignment::kCustom;
  spec.leading_edge_function = [](double s) { return 0.1 * s * s; };
  w = vp::build_wing(spec);
  for (int j = 0; j <= 8; ++j) {
    const double s = spec.stations()[j];
    EXPECT_NEAR(ring_node(w, 24, j, 12).x(), 0.1 * s * s, 1e-14) << j;
  }
}

TEST(Wing, CustomChord) {
  vp::WingSpec spec = rectangular();
  spec.planform = vp::Planform::kCustom;
  spec.chord_function = [](double s) { return 1.0 + 0.05 * s * s; };
  const vp::Surface w = vp::build_wing(spec);
  for (int j = 0; j <= 8; ++j) {
    const double s = spec.stations()[j];
    EXPECT_NEAR(ring_chord(w, 24, j), 1.0 + 0.05 * s * s, 1e-14);
  }
  EXPECT_NEAR(vp::wing_reference(spec).area, 4.0 + 0.05 * 2.0 * 8.0 / 3.0, 1e-10);
  spec.chord_function = [](double s) { return s > 1.5 ? -1.0 : 1.0; };
  EXPECT_THROW(vp::build_wing(spec), std::invalid_argument);
}

TEST(Wing, EllipticPlanform) {
  vp::WingSpec spec;
  spec.name = "elliptic";
  spec.airfoil = vp::naca4("0012", 24);
  spec.planform = vp::Planform::kElliptic;
  spec.span = 10.0;
  spec.root_chord = 1.0;
  spec.spanwise_panels = 20;
  spec.alignment = vp::ChordAlignment::kQuarterChord;
  const vp::Surface w = vp::build_wing(spec);
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_LT(vector_area(w).norm(), 1e-12 * total_area(w));
  // Cosine spacing by default for the ellipse.
  const auto s = spec.stations();
  for (int j = 0; j <= 20; ++j) EXPECT_NEAR(s[j], -5.0 * std::cos(kPi * j / 20), 1e-14);
  EXPECT_EQ(s[10], 0.0);
  EXPECT_NEAR(ring_chord(w, 24, 10), 1.0, 1e-14);
  EXPECT_NEAR(ring_chord(w, 24, 0), 0.05, 1e-14);  // minimum tip chord
  EXPECT_NEAR(ring_chord(w, 24, 20), 0.05, 1e-14);
  EXPECT_NEAR(ring_chord(w, 24, 15), std::sqrt(1.0 - std::pow(std::cos(kPi * 15 / 20), 2)), 1e-14);
  // The minimum tip chord changes the ellipse's area and MAC only by ~3e-5.
  const vp::WingReference ref = vp::wing_reference(spec);
  EXPECT_NEAR(ref.area / (kPi * 10.0 / 4.0), 1.0, 1e-4);
  EXPECT_NEAR(ref.mean_aerodynamic_chord / (8.0 / (3.0 * kPi)), 1.0, 1e-4);
  EXPECT_GT(ref.area, kPi * 10.0 / 4.0);
}

TEST(Wing, KiteOfKiteMd) {
  // KITE.md: Clark-Y, c_r = 3 m, c_t = 0.75 m, straight trailing edge, b = 11.25 m (b^2/S = 6),
  // 18 x 18 panels, bent onto an arc with projected aspect ratio b_p^2 / S_p = 4.5.
  const double b = 11.25, cr = 3.0, ct = 0.75;
  const double area = 0.5 * b * (cr + ct);
  EXPECT_NEAR(b * b / area, 6.0, 1e-12);

  // Solve for R in the test from the closed-form S_p, by bisection on the half arc angle.
  auto projected_ar = [&](double alpha) {
    const double r = b / (2.0 * alpha);
    const double bp = 2.0 * r * std::sin(alpha);
    return bp * bp / projected_area_taper_arc(b, cr, ct, r);
  };
  double lo = 1e-3, hi = kPi / 2;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (projected_ar(mid) > 4.5 ? lo : hi) = mid;
  }
  const double alpha = 0.5 * (lo + hi), r = b / (2.0 * alpha);
  const double bp = 2.0 * r * std::sin(alpha), sp = projected_area_taper_arc(b, cr, ct, r);
  const double mac = 2.0 / 3.0 * cr * (1 + 0.25 + 0.0625) / 1.25;
  EXPECT_NEAR(r / 5.024, 1.0, 0.005);
  EXPECT_NEAR(alpha / kDeg / 64.15, 1.0, 0.005);
  EXPECT_NEAR(bp / 9.042, 1.0, 0.005);
  EXPECT_NEAR(sp / 18.17, 1.0, 0.005);
  EXPECT_NEAR(area / 21.094, 1.0, 0.005);
  EXPECT_NEAR(mac / 2.10, 1.0, 0.005);

  vp::WingSpec spec;
  spec.name = "kite";
  spec.airfoil = vp::read_dat(kClarkY);
  spec.airfoil_panels = 18;
  spec.span = b;
  spec.spanwise_panels = 18;
  spec.root_chord = cr;
  spec.tip_chord = ct;
  spec.alignment = vp::ChordAlignment::kTrailingEdge;
  // The library's own solver and quadrature agree with the closed forms.
  const double r_lib = vp::arc_radius_for_projected_aspect_ratio(spec, 4.5);
  EXPECT_NEAR(r_lib / r, 1.0, 1e-9);
  spec.arc_radius = r;
  const vp::WingReference ref = vp::wing_reference(spec);
  EXPECT_NEAR(ref.span, b, 1e-15);
  EXPECT_NEAR(ref.area / area, 1.0, 1e-12);
  EXPECT_NEAR(ref.projected_span / bp, 1.0, 1e-12);
  EXPECT_NEAR(ref.projected_area / sp, 1.0, 1e-10);
  EXPECT_NEAR(ref.mean_aerodynamic_chord / mac, 1.0, 1e-12);
  EXPECT_NEAR(ref.aspect_ratio, 6.0, 1e-10);
  EXPECT_NEAR(ref.projected_aspect_ratio, 4.5, 1e-9);

  const vp::Surface w = vp::build_wing(spec);
  const int n = 18, ns = 18;
  EXPECT_EQ(w.node_count(), 19u * 18u);
  EXPECT_EQ(w.panel_count(), static_cast<std::size_t>(n * ns + n));
  EXPECT_NO_THROW(w.validate(true));
  EXPECT_TRUE(w.is_closed());
  EXPECT_LT(vector_area(w).norm(), 1e-12 * total_area(w));
  EXPECT_EQ(w.trailing_edges().size(), 18u);

  // Sections at s_j = -b/2 + j b/18, on the arc; straight trailing edge at x = c_r.
  for (int j = 0; j <= ns; ++j) {
    const double s = -0.5 * b + j * b / ns;
    const Vector3& te = ring_node(w, n, j, 0);
    EXPECT_NEAR(te.x(), cr, 1e-12);
    EXPECT_NEAR(te.y(), r * std::sin(s / r), 1e-12) << j;
    EXPECT_NEAR(te.z(), r * std::cos(s / r) - r, 1e-12) << j;
    EXPECT_NEAR(ring_chord(w, n, j), cr + (ct - cr) * std::abs(2 * s / b), 1e-12);
    EXPECT_NEAR(ring_node(w, n, j, n / 2).x(), cr - ring_chord(w, n, j), 1e-12);
  }
  EXPECT_NEAR(ring_node(w, n, ns, 0).y() - ring_node(w, n, 0, 0).y(), bp, 1e-12);
  // Mirror symmetry about y = 0.
  for (int j = 0; j <= ns; ++j)
    for (int k = 0; k < n; ++k) {
      const Vector3& a = ring_node(w, n, j, k);
      const Vector3& c = ring_node(w, n, ns - j, k);
      EXPECT_NEAR(a.x(), c.x(), 1e-12);
      EXPECT_NEAR(a.y(), -c.y(), 1e-12);
      EXPECT_NEAR(a.z(), c.z(), 1e-12);
    }
  // Upper panels face away from the arc's centre (0, 0, -R): outward.
  for (int j = 0; j < ns; ++j)
    for (int k = 0; k < n / 2; ++k) {
      const auto& g = w.geometry()[j * n + k];
      EXPECT_GT(g.normal.dot((g.centroid - Vector3(g.centroid.x(), 0.0, -r)).normalized()), 0.3)
          << j << ' ' << k;
    }
  // Volume by Pappus: each section sweeps its area with the local stretch (1 + z/R) of the arc:
  // V = integral of (A c^2 + M c^3 / R) ds, A and M the unit section's area and first moment.
  const auto [a, moment] = polygon_area_moment(vp::resample(spec.airfoil, 18));
  auto power_integral = [&](int k) {  // integral over the span of c(s)^k
    return b * (std::pow(cr, k + 1) - std::pow(ct, k + 1)) / ((k + 1) * (cr - ct));
  };
  const double v_pappus = a * power_integral(2) + moment * power_integral(3) / r;
  const double e18 = volume(w) / v_pappus - 1.0;
  EXPECT_NEAR(e18, 0.0, 5e-3);
  // The straight strips cut the arc's corners: second-order convergence in the spanwise count.
  vp::WingSpec fine = spec;
  fine.spanwise_panels = 36;
  const double e36 = volume(vp::build_wing(fine)) / v_pappus - 1.0;
  EXPECT_GT(e18 / e36, 3.5);
  EXPECT_LT(e18 / e36, 4.5);

  // Chordwise fractions: 0 at the LE, 1 at the TE, the airfoil's x in between.
  const vp::Airfoil section = vp::resample(spec.airfoil, 18);
  const std::vector<double> xb = vp::chordwise_fractions(w, n);
  ASSERT_EQ(xb.size(), w.node_count());
  for (int j = 0; j <= ns; ++j)
    for (int k = 0; k < n; ++k) EXPECT_NEAR(xb[j * n + k], section.points[k].x(), 1e-12);
  EXPECT_EQ(xb[9], 0.0);
  EXPECT_DOUBLE_EQ(xb[0], 1.0);
}

TEST(Wing, ChordwiseFractionsWithTwist) {
  vp::WingSpec spec = rectangular();
  spec.tip_twist_deg = 8.0;
  spec.sweep_deg = 20.0;
  const vp::Surface w = vp::build_wing(spec);
  const auto xb = vp::chordwise_fractions(w, 24);
  const vp::Airfoil section = vp::resample(spec.airfoil, 24);
  for (int j = 0; j <= 8; ++j)
    for (int k = 0; k < 24; ++k) EXPECT_NEAR(xb[j * 24 + k], section.points[k].x(), 1e-12);
  EXPECT_THROW(vp::chordwise_fractions(w, 25), std::invalid_argument);
  EXPECT_THROW(vp::chordwise_fractions(w, 10), std::invalid_argument);  // 216 % 10 != 0
}

TEST(Wing, InvalidSpecsAreRejected) {
  auto rejects = [](const vp::WingSpec& s, const std::string& field) {
    std::string why;
    EXPECT_FALSE(s.is_valid(&why));
    EXPECT_NE(why.find(field), std::string::npos) << why;
    try {
      vp::build_wing(s);
      ADD_FAILURE() << "no throw for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  vp::WingSpec s = rectangular();
  EXPECT_TRUE(s.is_valid());
  s.airfoil_panels = 23;
  rejects(s, "airfoil_panels");
  s = rectangular();
  s.span = -1.0;
  rejects(s, "span");
  s = rectangular();
  s.spanwise_panels = 0;
  rejects(s, "spanwise_panels");
  s = rectangular();
  s.tip_chord = 0.0;
  rejects(s, "tip_chord");
  s = rectangular();
  s.planform = vp::Planform::kCustom;
  rejects(s, "chord_function");
  s = rectangular();
  s.alignment = vp::ChordAlignment::kCustom;
  rejects(s, "leading_edge_function");
  s = rectangular();
  s.arc_radius = 0.5;  // 4 m of span on a circle of circumference 3.1 m
  rejects(s, "arc_radius");
  s = rectangular();
  s.sweep_deg = 90.0;
  rejects(s, "sweep_deg");
  s = rectangular();
  s.planform = vp::Planform::kElliptic;
  s.elliptic_tip_fraction = 0.0;
  rejects(s, "elliptic_tip_fraction");

  // A projected aspect ratio above the flat one cannot be reached by bending.
  EXPECT_THROW(vp::arc_radius_for_projected_aspect_ratio(rectangular(), 5.0), std::invalid_argument);
}
