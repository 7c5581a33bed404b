#include "convert.h"

#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <exception>
#include <optional>
#include <set>
#include <sstream>

#include "vortexd/panel/airfoil.h"
#include "vortexd/panel/body.h"
#include "vortexd/panel/format.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/surface.h"
#include "vortexd/panel/wing.h"

namespace vortexd::daemon {

namespace {

using panel::Vector3;
using session::Code;
using session::SessionError;

// ---- error helpers ---------------------------------------------------------------------------

/// The formatter of every number in a message (shortest round trip, panel/format.h).
std::string num(double v) { return panel::format_number(v); }

[[noreturn]] void invalid(const std::string& message);

// A name or label of the request within its bound (convert.h: kMaxTextLength, kMaxLabelLength);
// the message gives its length, never the text.
void check_text(const std::string& text, const std::string& field, std::size_t max) {
  if (text.size() > max)
    invalid(field + ": " + std::to_string(text.size()) + " characters, at most " +
            std::to_string(max));
}

[[noreturn]] void invalid(const std::string& message) {
  throw SessionError(Code::kInvalidArgument, message);
}

std::string item(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string key(const std::string& path, const std::string& k) { return path + "['" + k + "']"; }

double finite(double v, const std::string& path) {
  if (!std::isfinite(v)) invalid(path + " = " + num(v) + ": must be finite");
  return v;
}

double positive(double v, const std::string& path) {
  finite(v, path);
  if (!(v > 0.0)) invalid(path + " = " + num(v) + ": must be > 0");
  return v;
}

double non_negative(double v, const std::string& path, const char* zero_means) {
  finite(v, path);
  if (v < 0.0) invalid(path + " = " + num(v) + ": must be >= 0 (0 = " + zero_means + ")");
  return v;
}

Vector3 vec(const v1::Vec3& v, const std::string& path) {
  return {finite(v.x(), path + ".x"), finite(v.y(), path + ".y"), finite(v.z(), path + ".z")};
}

/// A uint32 count that must fit an int and be at most `max`.
int count(std::uint32_t v, const std::string& path, std::uint32_t max) {
  if (v > max) invalid(path + " = " + std::to_string(v) + ": must be <= " + std::to_string(max));
  return static_cast<int>(v);
}

// ---- enums -----------------------------------------------------------------------------------

panel::SpanSpacing spacing(v1::WingSpec::Spacing s, const std::string& path) {
  switch (s) {
    case v1::WingSpec::SPACING_AUTO: return panel::SpanSpacing::kAuto;
    case v1::WingSpec::SPACING_UNIFORM: return panel::SpanSpacing::kUniform;
    case v1::WingSpec::SPACING_COSINE: return panel::SpanSpacing::kCosine;
    default: invalid(path + " = " + std::to_string(static_cast<int>(s)) + ": unknown value");
  }
}

panel::Planform planform(v1::WingSpec::Planform p, const std::string& path) {
  switch (p) {
    case v1::WingSpec::PLANFORM_TAPER: return panel::Planform::kLinearTaper;
    case v1::WingSpec::PLANFORM_ELLIPTIC: return panel::Planform::kElliptic;
    default: invalid(path + " = " + std::to_string(static_cast<int>(p)) + ": unknown value");
  }
}

panel::ChordAlignment alignment(v1::WingSpec::Alignment a, const std::string& path) {
  switch (a) {
    case v1::WingSpec::ALIGN_LEADING_EDGE: return panel::ChordAlignment::kLeadingEdge;
    case v1::WingSpec::ALIGN_QUARTER_CHORD: return panel::ChordAlignment::kQuarterChord;
    case v1::WingSpec::ALIGN_TRAILING_EDGE: return panel::ChordAlignment::kTrailingEdge;
    default: invalid(path + " = " + std::to_string(static_cast<int>(a)) + ": unknown value");
  }
}

panel::LinearSolver linear_solver(v1::SolverOptions::LinearSolver s, const std::string& path) {
  switch (s) {
    case v1::SolverOptions::LINEAR_BICGSTAB: return panel::LinearSolver::kBiCGSTAB;
    case v1::SolverOptions::LINEAR_DENSE_LU: return panel::LinearSolver::kDenseLU;
    default: invalid(path + " = " + std::to_string(static_cast<int>(s)) + ": unknown value");
  }
}

panel::SurfaceVelocity surface_velocity(v1::SolverOptions::SurfaceVelocity v, const std::string& path) {
  switch (v) {
    case v1::SolverOptions::VELOCITY_MASKEW: return panel::SurfaceVelocity::kMaskew;
    case v1::SolverOptions::VELOCITY_MARCOV: return panel::SurfaceVelocity::kMarcov;
    default: invalid(path + " = " + std::to_string(static_cast<int>(v)) + ": unknown value");
  }
}

panel::WakeMode wake_mode(v1::WakeOptions::Mode m, const std::string& path) {
  switch (m) {
    case v1::WakeOptions::WAKE_FREE: return panel::WakeMode::kFree;
    case v1::WakeOptions::WAKE_PRESCRIBED: return panel::WakeMode::kPrescribed;
    default: invalid(path + " = " + std::to_string(static_cast<int>(m)) + ": unknown value");
  }
}

// ---- airfoils --------------------------------------------------------------------------------

/// Closes a Selig-order contour the way panel::parse_dat does: consecutive duplicates dropped,
/// the trailing edge (first and last point) closed at their mid-point and stored once, a
/// clockwise contour reversed.
panel::Airfoil close_contour(std::vector<Eigen::Vector2d> contour, const std::string& path) {
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(contour.size());
  for (const auto& p : contour)
    if (pts.empty() || (p - pts.back()).norm() > 1e-12) pts.push_back(p);
  if (pts.size() >= 2) {
    const Eigen::Vector2d mid = 0.5 * (pts.front() + pts.back());
    pts.pop_back();
    pts.front() = mid;
  }
  if (pts.size() < 4)
    invalid(path + ": only " + std::to_string(pts.size()) +
            " distinct points remain after closing the trailing edge: needs at least 4");
  panel::Airfoil a;
  a.name = "contour";
  a.points = std::move(pts);
  if (panel::airfoil_area(a) < 0.0) std::reverse(a.points.begin() + 1, a.points.end());
  return a;
}

/// The section in panel layout with exactly `panels` points.
panel::Airfoil airfoil(const v1::Airfoil& a, int panels, const std::string& path) {
  switch (a.source_case()) {
    case v1::Airfoil::SOURCE_NOT_SET:
      return panel::naca4("0012", panels);
    case v1::Airfoil::kNaca: {
      const std::string& d = a.naca();
      const std::string p = path + ".naca";
      bool digits = d.size() == 4;
      for (char c : d) digits = digits && c >= '0' && c <= '9';
      if (!digits) invalid(p + " = '" + d + "': must be four digits, e.g. 0012 or 2412");
      try {
        return panel::naca4(d, panels);
      } catch (const std::exception& e) {
        invalid(p + " = '" + d + "': " + e.what());
      }
    }
    case v1::Airfoil::kDatText: {
      try {
        std::istringstream in(a.dat_text());
        return panel::resample(panel::parse_dat(in, "dat_text"), panels);
      } catch (const std::exception& e) {
        invalid(path + ".dat_text: " + e.what());
      }
    }
    case v1::Airfoil::kContour: {
      const auto& c = a.contour();
      const std::string p = path + ".contour";
      if (c.x_size() != c.y_size())
        invalid(p + ": x has " + std::to_string(c.x_size()) + " values, y has " +
                std::to_string(c.y_size()) + ": must be the same");
      if (c.x_size() < 5)
        invalid(p + " has " + std::to_string(c.x_size()) + " points: needs at least 5");
      std::vector<Eigen::Vector2d> pts;
      pts.reserve(static_cast<std::size_t>(c.x_size()));
      for (int i = 0; i < c.x_size(); ++i)
        pts.emplace_back(finite(c.x(i), item(p + ".x", i)), finite(c.y(i), item(p + ".y", i)));
      panel::Airfoil raw = close_contour(std::move(pts), p);
      try {
        return panel::resample(raw, panels);
      } catch (const std::exception& e) {
        invalid(p + ": " + e.what());
      }
    }
  }
  invalid(path + ": unknown airfoil source");
}

// ---- surfaces --------------------------------------------------------------------------------

/// Running panel count of the request, checked before anything large is built.
struct PanelBudget {
  std::uint64_t used = 0;
  std::uint64_t max = 0;
  void take(std::uint64_t panels, const std::string& path) {
    used += panels;
    if (used > max)
      throw SessionError(Code::kResourceExhausted,
                         path + ": the session would have at least " + std::to_string(used) +
                             " panels: exceeds max_panels_per_session = " + std::to_string(max));
  }
};

struct Wing {
  panel::Surface surface;
  panel::WingReference reference;
  double root_chord = 0.0;
  int section_nodes = 0;  ///< airfoil points per section ring (= airfoil_panels)
};

Wing wing(const v1::WingSpec& w, const std::string& name, const std::string& path, PanelBudget& budget) {
  const int n = w.airfoil_panels() == 0 ? 32 : count(w.airfoil_panels(), path + ".airfoil_panels", 1 << 20);
  if (n < 8 || n % 2 != 0)
    invalid(path + ".airfoil_panels = " + std::to_string(n) + ": must be even and >= 8 (0 = 32)");
  const int spanwise =
      w.spanwise_panels() == 0 ? 40 : count(w.spanwise_panels(), path + ".spanwise_panels", 1 << 20);
  // Strips n * N plus two tip caps of n / 2 panels each.
  budget.take(static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(spanwise + 1), path);

  panel::WingSpec spec;
  spec.name = name;
  spec.span = positive(w.span(), path + ".span");
  spec.spanwise_panels = spanwise;
  spec.spacing = spacing(w.spacing(), path + ".spacing");
  spec.planform = planform(w.planform(), path + ".planform");
  spec.root_chord = positive(w.root_chord(), path + ".root_chord");
  const double tip = non_negative(w.tip_chord(), path + ".tip_chord", "root_chord");
  spec.tip_chord = tip == 0.0 ? spec.root_chord : tip;
  spec.alignment = alignment(w.alignment(), path + ".alignment");
  spec.root_twist_deg = finite(w.root_twist_deg(), path + ".root_twist_deg");
  spec.tip_twist_deg = finite(w.tip_twist_deg(), path + ".tip_twist_deg");
  spec.sweep_deg = finite(w.sweep_deg(), path + ".sweep_deg");
  spec.dihedral_deg = finite(w.dihedral_deg(), path + ".dihedral_deg");
  spec.arc_radius = finite(w.arc_radius(), path + ".arc_radius");
  spec.tip_caps = true;  // the Dirichlet formulation needs closed surfaces
  // Already in panel layout with n points: build_wing uses it unchanged.
  spec.airfoil = airfoil(w.airfoil(), n, path + ".airfoil");
  spec.airfoil_panels = 0;

  std::string why;
  if (!spec.is_valid(&why)) invalid(path + "." + why);
  Wing out;
  try {
    out.surface = panel::build_wing(spec);
    out.reference = panel::wing_reference(spec);
  } catch (const std::exception& e) {
    invalid(path + ": " + e.what());
  }
  out.root_chord = spec.root_chord;
  out.section_nodes = n;
  return out;
}

panel::Surface mesh(const v1::Mesh& m, const std::string& name, const std::string& path,
                    PanelBudget& budget) {
  const int nodes = m.nodes_size();
  if (nodes < 3) invalid(path + ".nodes has " + std::to_string(nodes) + " nodes: needs at least 3");
  if (m.corners_size() == 0 || m.corners_size() % 4 != 0)
    invalid(path + ".corners has " + std::to_string(m.corners_size()) +
            " entries: must be a non-zero multiple of 4 (4 per panel)");
  const int panels = m.corners_size() / 4;
  budget.take(static_cast<std::uint64_t>(panels), path);

  std::vector<Vector3> xyz;
  xyz.reserve(static_cast<std::size_t>(nodes));
  for (int i = 0; i < nodes; ++i) xyz.push_back(vec(m.nodes(i), item(path + ".nodes", i)));

  std::vector<panel::Surface::Panel> quads(static_cast<std::size_t>(panels));
  for (int p = 0; p < panels; ++p) {
    for (int k = 0; k < 4; ++k) {
      const int i = 4 * p + k;
      const int c = m.corners(i);
      const bool ok = (c >= 0 && c < nodes) || (k == 3 && c == -1);
      if (!ok)
        invalid(item(path + ".corners", i) + " = " + std::to_string(c) + ": must be a node index in [0, " +
                std::to_string(nodes) + ")" + (k == 3 ? " or -1 (triangle)" : ""));
      quads[p][k] = c;
    }
    if (m.flip_orientation()) {  // reverse, keeping the first corner: 0 1 2 3 -> 0 3 2 1
      if (quads[p][3] < 0) std::swap(quads[p][1], quads[p][2]);
      else std::swap(quads[p][1], quads[p][3]);
    }
  }

  std::vector<panel::TrailingEdgeSegment> edges;
  edges.reserve(static_cast<std::size_t>(m.trailing_edges_size()));
  for (int t = 0; t < m.trailing_edges_size(); ++t) {
    const auto& e = m.trailing_edges(t);
    const std::string p = item(path + ".trailing_edges", t);
    auto check = [&](int v, const char* field, int n, const char* what) {
      if (v < 0 || v >= n)
        invalid(p + "." + field + " = " + std::to_string(v) + ": must be a " + what + " index in [0, " +
                std::to_string(n) + ")");
      return v;
    };
    const int a = check(e.node_a(), "node_a", nodes, "node"),
              b = check(e.node_b(), "node_b", nodes, "node");
    edges.push_back({m.flip_orientation() ? b : a, m.flip_orientation() ? a : b,
                     check(e.upper_panel(), "upper_panel", panels, "panel"),
                     check(e.lower_panel(), "lower_panel", panels, "panel")});
  }
  if (m.patches_size() != 0 && m.patches_size() != panels)
    invalid(path + ".patches has " + std::to_string(m.patches_size()) + " values for " +
            std::to_string(panels) + " panels: give one per panel, or none (one patch)");
  const auto kind = edges.empty() ? panel::SurfaceKind::kNonLifting : panel::SurfaceKind::kLifting;
  try {
    panel::Surface s(name, kind, std::move(xyz), std::move(quads), std::move(edges));
    s.set_patches(std::vector<int>(m.patches().begin(), m.patches().end()));
    s.validate(/*require_closed=*/true);
    return s;
  } catch (const std::exception& e) {
    invalid(path + ": " + e.what());
  }
}

// ---- bodies ----------------------------------------------------------------------------------

Vector3 unit_axis(bool has, const v1::Vec3& v, const Vector3& fallback,
                  const std::string& path) {
  if (!has) return fallback;
  const Vector3 a = vec(v, path);
  if (!(a.norm() > 1e-9)) invalid(path + ": must be a non-zero vector");
  return a.normalized();
}

/// What the rest of a body's conversion needs to know about its surfaces.
struct SurfaceSummary {
  std::optional<Wing> first_wing;  ///< the body's first wing surface, if any
  std::vector<int> section_nodes;  ///< per surface: airfoil points of a wing, 0 for a mesh
  int total_nodes = 0;             ///< nodes of all surfaces
};

/// Builds the body's surfaces into `surfaces`, in request order.
SurfaceSummary body_surfaces(const v1::BodySpec& b, const std::string& path, PanelBudget& budget,
                             std::vector<panel::Surface>& surfaces) {
  if (b.surfaces_size() == 0)
    invalid(path + ".surfaces is empty: a body needs at least one surface");
  SurfaceSummary out;
  for (int j = 0; j < b.surfaces_size(); ++j) {
    const auto& s = b.surfaces(j);
    const std::string p = item(path + ".surfaces", j);
    check_text(s.name(), p + ".name", kMaxTextLength);
    const std::string name = s.name().empty() ? "surface" + std::to_string(j) : s.name();
    switch (s.shape_case()) {
      case v1::SurfaceSpec::kWing: {
        Wing w = wing(s.wing(), name, p + ".wing", budget);
        out.section_nodes.push_back(w.section_nodes);
        surfaces.push_back(w.surface);
        if (!out.first_wing) out.first_wing = std::move(w);
        break;
      }
      case v1::SurfaceSpec::kMesh:
        out.section_nodes.push_back(0);
        surfaces.push_back(mesh(s.mesh(), name, p + ".mesh", budget));
        break;
      default:
        invalid(p + ": needs a shape (wing or mesh)");
    }
    out.total_nodes += static_cast<int>(surfaces.back().node_count());
  }
  return out;
}

/// The reference values of a body: zero fields default to the first wing's (or to 1 m, except
/// the area, for a body without wings); the span axis is made exactly normal to the lift axis.
void reference_values(const v1::ReferenceValues& r, const std::string& rp,
                      const std::optional<Wing>& first_wing, panel::ReferenceValues& ref) {
  const double area = non_negative(r.area(), rp + ".area", "the first wing's planform area");
  const double chord = non_negative(r.chord(), rp + ".chord", "mean aerodynamic chord");
  const double span = non_negative(r.span(), rp + ".span", "the span");
  if (first_wing) {
    ref.area = area > 0 ? area : first_wing->reference.area;
    ref.chord = chord > 0 ? chord : first_wing->reference.mean_aerodynamic_chord;
    ref.span = span > 0 ? span : first_wing->reference.span;
    ref.moment_point = r.has_moment_point() ? vec(r.moment_point(), rp + ".moment_point")
                                            : Vector3(0.25 * first_wing->root_chord, 0.0, 0.0);
  } else {
    if (!(area > 0))
      invalid(rp + ".area = " + num(r.area()) + ": must be > 0 for a body without wings");
    ref.area = area;
    ref.chord = chord > 0 ? chord : 1.0;
    ref.span = span > 0 ? span : 1.0;
    ref.moment_point = r.has_moment_point() ? vec(r.moment_point(), rp + ".moment_point") : Vector3::Zero();
  }
  ref.lift_axis = unit_axis(r.has_lift_axis(), r.lift_axis(), Vector3::UnitZ(), rp + ".lift_axis");
  Vector3 span_axis = unit_axis(r.has_span_axis(), r.span_axis(), Vector3::UnitY(), rp + ".span_axis");
  const double dot = ref.lift_axis.dot(span_axis);
  if (std::abs(dot) > 1e-6)
    invalid(rp + ".span_axis: must be normal to lift_axis (their unit vectors' dot product is " +
            num(dot) + ")");
  ref.span_axis = (span_axis - dot * ref.lift_axis).normalized();
}

/// A mode given node by node: one displacement per node of the body, surface after surface.
std::vector<std::vector<Vector3>> node_displacements(const v1::Mode& m, const std::string& mp,
                                                     const std::vector<panel::Surface>& surfaces,
                                                     int total_nodes) {
  std::vector<std::vector<Vector3>> displacement(surfaces.size());
  if (m.displacement_size() != total_nodes)
    invalid(mp + ".displacement has " + std::to_string(m.displacement_size()) +
            " entries: must have " + std::to_string(total_nodes) + " (the body's node count)");
  int i = 0;
  for (std::size_t s = 0; s < surfaces.size(); ++s) {
    const std::size_t n = surfaces[s].node_count();
    displacement[s].reserve(n);
    for (std::size_t q = 0; q < n; ++q, ++i)
      displacement[s].push_back(vec(m.displacement(i), item(mp + ".displacement", i)));
  }
  return displacement;
}

/// A steering mode of a body made of wings: every node moves along y by steering_scale times
/// its chordwise fraction.
std::vector<std::vector<Vector3>> steering_displacements(
    const v1::Mode& m, const std::string& mp, const std::string& path,
    const std::vector<panel::Surface>& surfaces, const std::vector<int>& section_nodes) {
  std::vector<std::vector<Vector3>> displacement(surfaces.size());
  const double scale = finite(m.steering_scale(), mp + ".steering_scale");
  if (scale == 0.0)
    invalid(mp + ": needs a displacement (one per node) or a non-zero steering_scale");
  for (std::size_t s = 0; s < surfaces.size(); ++s) {
    if (section_nodes[s] == 0)
      invalid(mp + ".steering_scale: only for a body made of wings (" + path + ".surfaces[" +
              std::to_string(s) + "] is a mesh)");
    std::vector<double> xb;
    try {
      xb = panel::chordwise_fractions(surfaces[s], section_nodes[s]);
    } catch (const std::exception& e) {
      invalid(mp + ".steering_scale: " + e.what());
    }
    displacement[s].reserve(xb.size());
    for (double x : xb) displacement[s].emplace_back(0.0, scale * x, 0.0);
  }
  return displacement;
}

/// The body's modes, in request order; names must be non-empty and distinct.
std::vector<session::Mode> body_modes(const v1::BodySpec& b, const std::string& path,
                                      const std::vector<panel::Surface>& surfaces,
                                      const SurfaceSummary& summary) {
  std::vector<session::Mode> out;
  std::set<std::string> names;
  for (int k = 0; k < b.modes_size(); ++k) {
    const auto& m = b.modes(k);
    const std::string mp = item(path + ".modes", k);
    if (m.name().empty()) invalid(mp + ".name is empty: every mode needs a name");
    check_text(m.name(), mp + ".name", kMaxTextLength);
    if (!names.insert(m.name()).second) invalid(mp + ".name = '" + m.name() + "': duplicate mode name");
    session::Mode mode;
    mode.name = m.name();
    mode.displacement =
        m.displacement_size() > 0
            ? node_displacements(m, mp, surfaces, summary.total_nodes)
            : steering_displacements(m, mp, path, surfaces, summary.section_nodes);
    out.push_back(std::move(mode));
  }
  return out;
}

session::BodySetup body(const v1::BodySpec& b, const std::string& path, PanelBudget& budget) {
  session::BodySetup out;
  if (b.name().empty()) invalid(path + ".name is empty: every body needs a name");
  check_text(b.name(), path + ".name", kMaxTextLength);
  out.body.name = b.name();
  const SurfaceSummary summary = body_surfaces(b, path, budget, out.body.surfaces);
  reference_values(b.reference(), path + ".reference", summary.first_wing, out.body.reference);
  out.modes = body_modes(b, path, out.body.surfaces, summary);
  return out;
}

// Conversion only: proto defaults (0 = the engine's default) and types. The engine's rules are
// Options::validate()'s and the session limits (and the default thread count) the session's,
// both checked in Session's constructor.
panel::Options options(const v1::CreateSessionRequest& r) {
  panel::Options o;
  if (r.density() != 0.0) o.density = r.density();

  const auto& s = r.solver();
  o.solver.linear_solver = linear_solver(s.linear_solver(), "solver.linear_solver");
  if (s.tolerance() != 0.0) o.solver.tolerance = s.tolerance();
  if (s.max_iterations() != 0) o.solver.max_iterations = count(s.max_iterations(), "solver.max_iterations", INT_MAX);
  // Any negative value means 0 (exact): a non-finite one must be refused here, before it maps.
  const double far = finite(s.far_field_ratio(), "solver.far_field_ratio");
  o.solver.far_field_ratio = far == 0.0 ? 5.0 : far < 0.0 ? 0.0 : far;
  o.solver.surface_velocity = surface_velocity(s.surface_velocity(), "solver.surface_velocity");
  o.solver.threads = count(s.threads(), "solver.threads", INT_MAX);  // 0: the session's default
  o.solver.mode_table_step = s.mode_table_step();  // >= 0 and finite: Options::validate
  o.solver.wake_far_field_ratio = s.wake_far_field_ratio();  // likewise
  if (s.time_order() != 0) o.solver.time_order = count(s.time_order(), "solver.time_order", 1000);

  const auto& w = r.wake();
  o.wake.mode = wake_mode(w.mode(), "wake.mode");
  o.wake.row_length = w.row_length();
  if (w.max_rows() != 0) o.wake.max_rows = count(w.max_rows(), "wake.max_rows", INT_MAX);
  o.wake.core_radius = w.core_radius();
  return o;
}

}  // namespace

// ---- requests ----------------------------------------------------------------------------------

session::SessionSetup to_setup(const v1::CreateSessionRequest& request, const session::Limits& limits) {
  session::SessionSetup setup;
  check_text(request.label(), "label", kMaxLabelLength);
  setup.label = request.label();
  setup.options = options(request);
  if (request.bodies_size() == 0) invalid("bodies is empty: a session needs at least one body");
  PanelBudget budget;
  budget.max = static_cast<std::uint64_t>(std::max(limits.max_panels_per_session, 0));
  for (int i = 0; i < request.bodies_size(); ++i)
    setup.bodies.push_back(body(request.bodies(i), item("bodies", i), budget));
  return setup;
}

namespace {

/// The bodies and wind of a SetStateRequest or a StepRequest (the same fields in both).
session::StateUpdate state_update(const google::protobuf::RepeatedPtrField<v1::BodyState>& bodies,
                                  const v1::Vec3* wind) {
  session::StateUpdate u;
  for (int i = 0; i < bodies.size(); ++i) {
    const auto& b = bodies[i];
    const std::string p = item("bodies", i);
    session::BodyUpdate bu;
    if (b.body().empty()) invalid(p + ".body is empty: name the body to update");
    check_text(b.body(), p + ".body", kMaxTextLength);
    bu.body = b.body();
    if (b.has_position()) bu.position = vec(b.position(), p + ".position");
    if (b.has_attitude()) {
      const auto& q = b.attitude();
      const std::string ap = p + ".attitude";
      bu.attitude = Eigen::Quaterniond(finite(q.w(), ap + ".w"), finite(q.x(), ap + ".x"),
                                       finite(q.y(), ap + ".y"), finite(q.z(), ap + ".z"));
    }
    if (b.has_velocity()) bu.velocity = vec(b.velocity(), p + ".velocity");
    if (b.has_angular_velocity()) bu.angular_velocity = vec(b.angular_velocity(), p + ".angular_velocity");
    // The shape and its rate: by mode name or node by node, not both.
    auto by_mode = [&](const google::protobuf::Map<std::string, double>& values, const std::string& field) {
      std::map<std::string, double> out;
      for (const auto& [name, value] : values) {
        if (name.empty()) invalid(field + ": a key is empty");
        check_text(name, field + ": a key", kMaxTextLength);
        out[name] = finite(value, key(field, name));
      }
      return out;
    };
    auto by_node = [&](const google::protobuf::RepeatedPtrField<v1::Vec3>& values, const std::string& field) {
      std::vector<Vector3> out;
      out.reserve(static_cast<std::size_t>(values.size()));
      for (int k = 0; k < values.size(); ++k) out.push_back(vec(values[k], item(field, k)));
      return out;
    };
    bu.mode_amplitudes = by_mode(b.mode_amplitudes(), p + ".mode_amplitudes");
    bu.node_positions = by_node(b.node_positions(), p + ".node_positions");
    if (!bu.mode_amplitudes.empty() && !bu.node_positions.empty())
      invalid(p + ": mode_amplitudes and node_positions are exclusive: give one of them");
    bu.mode_rates = by_mode(b.mode_rates(), p + ".mode_rates");
    bu.node_velocities = by_node(b.node_velocities(), p + ".node_velocities");
    if (!bu.mode_rates.empty() && !bu.node_velocities.empty())
      invalid(p + ": mode_rates and node_velocities are exclusive: give one of them");
    u.bodies.push_back(std::move(bu));
  }
  if (wind) u.wind = vec(*wind, "wind");
  return u;
}

}  // namespace

session::StateUpdate to_update(const v1::SetStateRequest& request) {
  return state_update(request.bodies(), request.has_wind() ? &request.wind() : nullptr);
}

session::StateUpdate to_update(const v1::StepRequest& request) {
  return state_update(request.bodies(), request.has_wind() ? &request.wind() : nullptr);
}

std::map<std::string, Vector3> to_moment_points(const google::protobuf::Map<std::string, v1::Vec3>& points,
                                                const std::string& field) {
  std::map<std::string, Vector3> out;
  for (const auto& [name, v] : points) {
    if (name.empty()) invalid(field + ": a key is empty");
    out[name] = vec(v, key(field, name));
  }
  return out;
}

// ---- responses ---------------------------------------------------------------------------------

void to_proto(const Vector3& v, v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void to_proto(const session::Info& info, v1::SessionInfo* out) {
  out->set_session_id(info.id);
  out->set_label(info.label);
  out->set_time_s(info.time);
  out->set_step_index(info.step_index);
  out->set_panels(static_cast<std::uint32_t>(std::max(info.panels, 0)));
  out->set_wake_panels(static_cast<std::uint32_t>(std::max(info.wake_panels, 0)));
  out->set_saved_states(static_cast<std::uint32_t>(std::max(info.saved_states, 0)));
  for (const auto& b : info.bodies) out->add_bodies(b);
}

void to_proto(const std::string& body, const panel::BodyLoads& l, v1::BodyLoads* out) {
  out->set_body(body);
  to_proto(l.force, out->mutable_force());
  to_proto(l.moment, out->mutable_moment());
  to_proto(l.reference_point, out->mutable_reference_point());
  out->set_dynamic_pressure(l.dynamic_pressure);
  auto* c = out->mutable_coefficients();
  c->set_cd(l.wind.force[0]);
  c->set_cy(l.wind.force[1]);
  c->set_cl(l.wind.force[2]);
  c->set_cl_roll(l.wind.moment[0]);
  c->set_cm(l.wind.moment[1]);
  c->set_cn(l.wind.moment[2]);
  c->set_cx(l.body.force[0]);
  c->set_cy_body(l.body.force[1]);
  c->set_cz(l.body.force[2]);
  c->set_cl_roll_body(l.body.moment[0]);
  c->set_cm_body(l.body.moment[1]);
  c->set_cn_body(l.body.moment[2]);
  c->set_cl_trefftz(l.CL_trefftz);
  c->set_cdi_trefftz(l.CDi_trefftz);
}

void to_proto(const panel::SolveSummary& s, v1::SolverSummary* out) {
  out->set_iterations(static_cast<std::uint32_t>(std::max(s.iterations, 0)));
  out->set_residual(s.residual);
  out->set_converged(s.converged);
  out->set_wall_time_s(s.total_seconds);
  out->set_assembly_time_s(s.assembly_seconds);
  out->set_solve_time_s(s.solve_seconds);
  out->set_wake_time_s(s.wake_seconds);
  out->set_wake_panels(static_cast<std::uint32_t>(std::max(s.wake_panels, 0)));
}

namespace {
template <class Response>
void add_loads(const session::LoadsResult& r, Response* out) {
  out->set_time_s(r.time);
  out->set_step_index(r.step_index);
  for (std::size_t b = 0; b < r.loads.size(); ++b)
    to_proto(b < r.bodies.size() ? r.bodies[b] : std::string(), r.loads[b], out->add_loads());
}
}  // namespace

void to_proto(const session::StepResult& r, v1::StepResponse* out) {
  add_loads(r, out);
  to_proto(r.summary, out->mutable_summary());
  out->set_replayed(r.replayed);
}

void to_proto(const session::LoadsResult& r, v1::GetLoadsResponse* out) { add_loads(r, out); }

void to_proto(const session::BodyFields& f, v1::PanelFields* out) {
  out->set_body(f.body);
  out->mutable_nodes()->Reserve(static_cast<int>(f.nodes.size()));
  for (const auto& n : f.nodes) to_proto(n, out->add_nodes());
  out->mutable_corners()->Reserve(static_cast<int>(4 * f.panels.size()));
  for (const auto& p : f.panels)
    for (int c : p) out->add_corners(c);
  out->mutable_cp()->Add(f.cp.begin(), f.cp.end());
  out->mutable_pressure()->Add(f.pressure.begin(), f.pressure.end());
  out->mutable_velocity()->Reserve(static_cast<int>(f.velocity.size()));
  for (const auto& v : f.velocity) to_proto(v, out->add_velocity());
  out->mutable_doublet()->Add(f.doublet.begin(), f.doublet.end());
  out->mutable_source()->Add(f.source.begin(), f.source.end());
}

void to_proto(const std::string& body, const panel::WakeState& wake, const panel::WakeTopology* topology,
              v1::WakeGeometry* out) {
  out->set_body(body);
  out->set_slots(static_cast<std::uint32_t>(std::max(wake.slots, 0)));
  out->mutable_nodes()->Reserve(static_cast<int>(wake.nodes.size()));
  for (const auto& n : wake.nodes) to_proto(n, out->add_nodes());
  out->mutable_strength()->Add(wake.strength.begin(), wake.strength.end());
  if (topology) {
    out->mutable_segment_slots()->Reserve(static_cast<int>(2 * topology->segment_slots.size()));
    for (const auto& s : topology->segment_slots) {
      out->add_segment_slots(s[0]);
      out->add_segment_slots(s[1]);
    }
  }
}

}  // namespace vortexd::daemon
