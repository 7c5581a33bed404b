// vortexd-solve: steady polars of a lofted wing or a Gmsh mesh with the panel engine.
//
// One Solver and one Workspace serve the whole angle-of-attack sweep, so the body-on-body
// influence matrix is assembled once; each angle only changes the wind (and the fixed wake).
//
// Streams: stdout carries nothing but the CSV (one header line, one row per angle); everything
// meant for a human (setup summary, one progress line per angle, warnings, errors) goes to stderr.
// Exit status: 0 on success, 2 for a usage error (bad flag or flag value, including values the
// library rejects with std::invalid_argument), 1 for a runtime failure (unreadable or malformed
// file, invalid geometry, a linear solve that does not converge, an output file that cannot be
// written).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "vortexd/panel/airfoil.h"
#include "vortexd/panel/body.h"
#include "vortexd/panel/format.h"
#include "vortexd/panel/gmsh.h"
#include "vortexd/panel/loads.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/state.h"
#include "vortexd/panel/vtk.h"
#include "vortexd/panel/vtk_xml.h"
#include "vortexd/panel/wake.h"
#include "vortexd/panel/wing.h"

namespace vp = vortexd::panel;
using vp::Vector3;

namespace {

constexpr const char* kProgram = "vortexd-solve";
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::size_t kMaxAngles = 100000;

/// A flag or flag value that cannot be used: exit status 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// printf-style formatting into a std::string (numbers in the "C" locale: the program never
/// calls setlocale).
template <typename... Args>
std::string format(const char* fmt, Args... args) {
  const int n = std::snprintf(nullptr, 0, fmt, args...);
  std::string s(static_cast<std::size_t>(std::max(n, 0)) + 1, '\0');
  std::snprintf(s.data(), s.size(), fmt, args...);
  s.resize(static_cast<std::size_t>(std::max(n, 0)));
  return s;
}

// Numbers in error messages: the shortest text that reads back to the value (panel/format.h).
std::string num(double v) { return vp::format_number(v); }
// Numbers in the setup line, for a human: 9 significant digits.
std::string shown(double v) { return format("%.9g", v); }

void warn(const std::string& what) { std::cerr << kProgram << ": warning: " << what << '\n'; }

// ---------------------------------------------------------------------------------------------
// Command line

struct Config {
  // Geometry source.
  std::string naca = "0012";
  std::string dat;
  std::string mesh;
  std::string name;

  // Wing.
  double span = 6.0;
  double root_chord = 1.0;
  std::optional<double> tip_chord;  ///< unset = the root chord
  int chordwise = 32;
  int spanwise = 40;
  std::string spacing = "auto";
  std::string planform = "taper";
  std::string alignment = "leading-edge";
  double twist_root = 0.0;
  double twist_tip = 0.0;
  double sweep = 0.0;
  double dihedral = 0.0;
  double arc_radius = 0.0;

  // Mesh.
  std::string te_group;
  double scale = 1.0;
  bool flip_normals = false;

  // Reference values (unset: from the wing, or 1 for a mesh).
  std::optional<double> ref_area, ref_chord, ref_span;
  std::string moment_point;

  // Flow.
  std::string alpha = "0:10:2";
  double beta = 0.0;
  double speed = 30.0;
  double density = 1.225;

  // Solver.
  std::string solver = "bicgstab";
  std::string velocity = "maskew";
  double far_field = vp::SolverOptions{}.far_field_ratio;
  double wake_far_field = vp::SolverOptions{}.wake_far_field_ratio;
  double tolerance = vp::SolverOptions{}.tolerance;
  int max_iterations = vp::SolverOptions{}.max_iterations;
  int threads = 0;
  double wake_length = vp::WakeOptions{}.steady_length;

  // Output.
  std::string vtk_dir;
  bool vtk_legacy = false;
  bool quiet = false;
};

double parse_number(const std::string& text, const std::string& flag) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  while (end && (*end == ' ' || *end == '\t')) ++end;
  if (text.empty() || end == begin || *end != '\0')
    throw UsageError(flag + " = '" + text + "': not a number");
  if (!std::isfinite(v)) throw UsageError(flag + " = '" + text + "': must be finite");
  return v;
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (;;) {
    const std::size_t p = text.find(sep, start);
    parts.push_back(text.substr(start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  return parts;
}

/// "A", "A,B,C" or "START:STOP:STEP" (inclusive) in degrees.
std::vector<double> parse_alpha(const std::string& text) {
  const std::string flag = "--alpha";
  if (text.find(':') != std::string::npos) {
    const auto parts = split(text, ':');
    if (parts.size() != 3)
      throw UsageError(flag + " = '" + text + "': expected A, A,B,... or START:STOP:STEP");
    const double start = parse_number(parts[0], flag + " START");
    const double stop = parse_number(parts[1], flag + " STOP");
    const double step = parse_number(parts[2], flag + " STEP");
    if (start == stop) return {start};
    if (step == 0.0 || (stop - start) / step < 0.0)
      throw UsageError(flag + " = '" + text + "': STEP = " + num(step) +
                       ": must be non-zero and have the sign of STOP - START");
    const double count = std::floor((stop - start) / step + 1e-9) + 1.0;
    if (!(count <= static_cast<double>(kMaxAngles)))
      throw UsageError(flag + " = '" + text + "': more than " + std::to_string(kMaxAngles) +
                       " angles");
    std::vector<double> angles;
    for (int i = 0; i < static_cast<int>(count); ++i) {
      double a = start + i * step;
      if (std::abs(a) < 1e-12 * std::abs(step)) a = 0.0;  // 0.1 * k sums that miss zero
      angles.push_back(a);
    }
    return angles;
  }
  std::vector<double> angles;
  for (const auto& part : split(text, ',')) angles.push_back(parse_number(part, flag));
  if (angles.size() > kMaxAngles)
    throw UsageError(flag + ": more than " + std::to_string(kMaxAngles) + " angles");
  return angles;
}

Vector3 parse_point(const std::string& text, const std::string& flag) {
  const auto parts = split(text, ',');
  if (parts.size() != 3) throw UsageError(flag + " = '" + text + "': expected x,y,z (three numbers)");
  return {parse_number(parts[0], flag + " x"), parse_number(parts[1], flag + " y"),
          parse_number(parts[2], flag + " z")};
}

void require_finite(double v, const std::string& flag) {
  if (!std::isfinite(v)) throw UsageError(flag + " = " + num(v) + ": must be finite");
}

void require_positive(double v, const std::string& flag) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw UsageError(flag + " = " + num(v) + ": must be > 0 and finite");
}

const char* kFooter = R"(Frames and conventions
  Body frame: x chordwise (downstream at zero incidence), y spanwise, z up. The body sits at
  the world origin with identity attitude, so body and world frames coincide.
  Wind for angle of attack a and sideslip b (relative wind seen by the body, m/s):
      V_wind = V * (cos a cos b, -sin b, sin a cos b)
  Lift axis z, span axis y. Coefficients are in wind axes: x_a along the wind (drag), z_a the
  lift axis made normal to it (lift), y_a = z_a x x_a (side force). Forces are divided by
  q S_ref, Cl and Cn by q S_ref b_ref, Cm by q S_ref c_ref, with q = rho V^2 / 2.
  CL, CD, CY, Cl, Cm, Cn come from the integrated panel pressures (no viscous drag);
  CDi_trefftz and CL_trefftz are the induced drag and the lift from the Trefftz plane (0 for a
  non-lifting body): span efficiency CL_trefftz^2 / (pi AR CDi_trefftz) compares one integral
  with itself.

Output
  stdout: CSV, header "alpha_deg,CL,CD,CY,Cl,Cm,Cn,CDi_trefftz,CL_trefftz", one row per angle.
  stderr: a setup line, then one progress line per angle (panels, iterations, residual,
  seconds), warnings and errors ("vortexd-solve: error: ...").
  --vtk DIR: DIR/<name>_alpha<A>.vtp (body panels, world frame, cell fields Cp, velocity [m/s],
  doublet [m^2/s], source [m/s], pressure [Pa, p - p_inf]) and, for a lifting body,
  DIR/<name>_wake_alpha<A>.vtp (wake panels, cell field doublet [m^2/s]): binary VTK XML
  PolyData; DIR/<name>.pvd lists them with alpha (deg) as ParaView's time. --vtk-legacy writes
  legacy ASCII .vtk files of the same content instead (no .pvd).

Exit status
  0 success, 2 usage error (bad flag or value), 1 runtime error (file, geometry, solver).

Examples
  vortexd-solve --naca 0012 --span 6 --chordwise 32 --spanwise 40 --alpha 0:10:2
  vortexd-solve --dat clark-y.dat --planform elliptic --alpha 4 --vtk out
  vortexd-solve --mesh body.msh --te-group trailing_edge --ref-area 2 --ref-chord 0.5 \
                --ref-span 4 --alpha -4:8:4)";

// ---------------------------------------------------------------------------------------------
// Setup: the body, the options and the angles, from a validated configuration.

struct Setup {
  vp::Body body;
  vp::Options options;
  std::vector<double> alphas;  ///< deg
  double beta = 0.0;           ///< deg
  double speed = 0.0;          ///< m/s
  std::string name;
  std::string vtk_dir;
  bool vtk_legacy = false;
  bool quiet = false;
};

vp::Airfoil wing_airfoil(const Config& c, int* airfoil_panels) {
  if (!c.dat.empty()) {
    *airfoil_panels = c.chordwise;  // re-panelled (and normalised) by build_wing
    return vp::read_dat(c.dat);
  }
  const std::string& d = c.naca;
  if (d.size() != 4 || !std::all_of(d.begin(), d.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    throw UsageError("--naca = '" + d + "': must be four digits (e.g. 0012, 2412)");
  if (d.substr(2) == "00") throw UsageError("--naca = '" + d + "': thickness must be > 0");
  *airfoil_panels = 0;  // naca4 already produces the panel layout at the requested count
  return vp::naca4(d, c.chordwise);
}

void make_wing(const Config& c, Setup& s) {
  if (c.chordwise < 8 || c.chordwise % 2 != 0)
    throw UsageError("--chordwise = " + std::to_string(c.chordwise) + ": must be even and >= 8");
  if (c.spanwise < 1)
    throw UsageError("--spanwise = " + std::to_string(c.spanwise) + ": must be >= 1");
  require_positive(c.span, "--span");
  require_positive(c.root_chord, "--root-chord");
  if (c.tip_chord) require_positive(*c.tip_chord, "--tip-chord");
  require_finite(c.twist_root, "--twist-root");
  require_finite(c.twist_tip, "--twist-tip");
  if (!(std::abs(c.sweep) < 90.0)) throw UsageError("--sweep = " + num(c.sweep) + ": must be in (-90, 90)");
  if (!(std::abs(c.dihedral) < 90.0))
    throw UsageError("--dihedral = " + num(c.dihedral) + ": must be in (-90, 90)");
  require_finite(c.arc_radius, "--arc-radius");
  if (c.arc_radius != 0.0 && !(std::abs(c.span / (2.0 * c.arc_radius)) < std::numbers::pi))
    throw UsageError("--arc-radius = " + num(c.arc_radius) + ": |span / (2 R)| must be < pi (|R| > " +
                     num(c.span / (2.0 * std::numbers::pi)) + " m for this span)");

  vp::WingSpec spec;
  spec.name = s.name;
  spec.airfoil = wing_airfoil(c, &spec.airfoil_panels);
  spec.span = c.span;
  spec.spanwise_panels = c.spanwise;
  spec.spacing = c.spacing == "uniform"  ? vp::SpanSpacing::kUniform
                 : c.spacing == "cosine" ? vp::SpanSpacing::kCosine
                                         : vp::SpanSpacing::kAuto;
  spec.planform = c.planform == "elliptic" ? vp::Planform::kElliptic : vp::Planform::kLinearTaper;
  spec.root_chord = c.root_chord;
  spec.tip_chord = c.tip_chord.value_or(c.root_chord);
  spec.alignment = c.alignment == "quarter-chord"   ? vp::ChordAlignment::kQuarterChord
                   : c.alignment == "trailing-edge" ? vp::ChordAlignment::kTrailingEdge
                                                    : vp::ChordAlignment::kLeadingEdge;
  spec.root_twist_deg = c.twist_root;
  spec.tip_twist_deg = c.twist_tip;
  spec.sweep_deg = c.sweep;
  spec.dihedral_deg = c.dihedral;
  spec.arc_radius = c.arc_radius;
  spec.tip_caps = true;  // a closed surface is required by the Dirichlet formulation
  std::string why;
  if (!spec.is_valid(&why)) throw UsageError("wing: " + why);

  const vp::WingReference ref = vp::wing_reference(spec);
  s.body.name = s.name;
  s.body.surfaces.push_back(vp::build_wing(spec));
  s.body.reference.area = c.ref_area.value_or(ref.area);
  s.body.reference.chord = c.ref_chord.value_or(ref.mean_aerodynamic_chord);
  s.body.reference.span = c.ref_span.value_or(ref.span);
  // The root quarter-chord point: the root leading edge is at the origin and twist turns the
  // root section about its quarter chord, so (c_root / 4, 0, 0) for every planform and shape.
  s.body.reference.moment_point =
      c.moment_point.empty() ? Vector3(0.25 * c.root_chord, 0.0, 0.0)
                             : parse_point(c.moment_point, "--moment-point");
}

void make_mesh(const Config& c, Setup& s) {
  require_positive(c.scale, "--scale");
  vp::GmshOptions gopt;
  gopt.scale = c.scale;
  gopt.flip_normals = c.flip_normals;
  gopt.trailing_edge_group = c.te_group;
  s.body.name = s.name;
  s.body.surfaces = vp::read_gmsh(c.mesh, gopt);
  std::vector<std::string> defaulted;
  auto reference = [&](const std::optional<double>& v, const char* flag, const char* unit) {
    if (v) return *v;
    defaulted.push_back(std::string(flag) + " 1 " + unit);
    return 1.0;
  };
  s.body.reference.area = reference(c.ref_area, "--ref-area", "m^2");
  s.body.reference.chord = reference(c.ref_chord, "--ref-chord", "m");
  s.body.reference.span = reference(c.ref_span, "--ref-span", "m");
  if (!defaulted.empty()) {
    std::string list;
    for (const auto& d : defaulted) list += (list.empty() ? "" : ", ") + d;
    warn("reference values not given for a mesh, using " + list);
  }
  s.body.reference.moment_point =
      c.moment_point.empty() ? Vector3::Zero() : parse_point(c.moment_point, "--moment-point");
}

std::string stem_of(const std::string& path) {
  const std::string stem = std::filesystem::path(path).stem().string();
  return stem.empty() ? "mesh" : stem;
}

Setup make_setup(const Config& c, bool is_mesh) {
  Setup s;
  s.name = !c.name.empty() ? c.name : is_mesh ? stem_of(c.mesh) : "wing";
  if (s.name.find('/') != std::string::npos)
    throw UsageError("--name = '" + s.name + "': must not contain '/'");
  s.alphas = parse_alpha(c.alpha);
  require_finite(c.beta, "--beta");
  if (!(std::abs(c.beta) < 90.0)) throw UsageError("--beta = " + num(c.beta) + ": must be in (-90, 90)");
  s.beta = c.beta;
  require_positive(c.speed, "--speed");
  s.speed = c.speed;
  require_positive(c.density, "--density");
  for (const auto& [v, flag] : {std::pair{c.ref_area, "--ref-area"}, std::pair{c.ref_chord, "--ref-chord"},
                                std::pair{c.ref_span, "--ref-span"}})
    if (v) require_positive(*v, flag);
  if (!c.moment_point.empty()) parse_point(c.moment_point, "--moment-point");
  if (!(c.far_field >= 0.0) || !std::isfinite(c.far_field))
    throw UsageError("--far-field = " + num(c.far_field) + ": must be >= 0 (0 = exact everywhere)");
  if (!(c.wake_far_field >= 0.0) || !std::isfinite(c.wake_far_field))
    throw UsageError("--wake-far-field = " + num(c.wake_far_field) +
                     ": must be >= 0 (0 = the --far-field ratio)");
  if (c.threads < 0) throw UsageError("--threads = " + std::to_string(c.threads) + ": must be >= 0");
  require_positive(c.tolerance, "--tolerance");
  if (c.max_iterations < 1)
    throw UsageError("--max-iterations = " + std::to_string(c.max_iterations) + ": must be >= 1");
  require_positive(c.wake_length, "--wake-length");

  s.options.density = c.density;
  s.options.solver.linear_solver = c.solver == "lu" ? vp::LinearSolver::kDenseLU : vp::LinearSolver::kBiCGSTAB;
  s.options.solver.surface_velocity =
      c.velocity == "marcov" ? vp::SurfaceVelocity::kMarcov : vp::SurfaceVelocity::kMaskew;
  s.options.solver.far_field_ratio = c.far_field;
  s.options.solver.wake_far_field_ratio = c.wake_far_field;
  s.options.solver.tolerance = c.tolerance;
  s.options.solver.max_iterations = c.max_iterations;
  s.options.solver.threads = c.threads;
  s.options.wake.steady_length = c.wake_length;
  s.options.validate();  // std::invalid_argument naming the field: a usage error
  s.vtk_dir = c.vtk_dir;
  s.vtk_legacy = c.vtk_legacy;
  s.quiet = c.quiet;

  // Geometry last: it is the expensive part and reads files.
  if (is_mesh) make_mesh(c, s);
  else make_wing(c, s);
  return s;
}

// ---------------------------------------------------------------------------------------------
// VTK output

std::vector<double> flatten(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

// The body panels (world frame) with their cell fields.
vp::PolyData body_polydata(const vp::Model& model, const vp::State& state,
                           const Eigen::VectorXd& cp) {
  vp::PolyData d;
  std::vector<Vector3>& points = d.points;
  std::vector<std::array<int, 4>>& polygons = d.polygons;
  polygons.reserve(static_cast<std::size_t>(model.panel_count()));
  for (std::size_t b = 0; b < model.bodies().size(); ++b) {
    const vp::Body& body = model.bodies()[b];
    const vp::BodyState& bs = state.bodies[b];
    const Eigen::Isometry3d to_world = bs.pose.transform();
    for (std::size_t k = 0; k < body.surfaces.size(); ++k) {
      const vp::Surface& surface = body.surfaces[k];
      const bool deformed = k < bs.surface_nodes.size() && !bs.surface_nodes[k].empty();
      const auto& nodes = deformed ? bs.surface_nodes[k] : surface.nodes();
      const int base = static_cast<int>(points.size());
      for (const auto& x : nodes) points.push_back(to_world * x);
      for (const auto& p : surface.panels())
        polygons.push_back({p[0] + base, p[1] + base, p[2] + base, p[3] < 0 ? -1 : p[3] + base});
    }
  }
  std::vector<double> velocity;
  velocity.reserve(3 * state.surface_velocity.size());
  for (const auto& v : state.surface_velocity) velocity.insert(velocity.end(), {v.x(), v.y(), v.z()});
  d.cell_fields = {
      {"Cp", flatten(cp), 1},
      {"velocity", std::move(velocity), 3},
      {"doublet", flatten(state.doublet), 1},
      {"source", flatten(state.source), 1},
      {"pressure", flatten(state.pressure), 1},
  };
  return d;
}

// The wake panels (no polygons when there is no wake panel).
vp::PolyData wake_polydata(const vp::Model& model, const vp::State& state) {
  vp::PolyData d;
  std::vector<Vector3>& points = d.points;
  std::vector<std::array<int, 4>>& polygons = d.polygons;
  std::vector<double> strength;
  const auto& topos = model.wakes();
  for (std::size_t w = 0; w < topos.size() && w < state.wakes.size(); ++w) {
    const vp::WakeState& wake = state.wakes[w];
    const vp::WakeTopology& topo = topos[w];
    const int segments = static_cast<int>(topo.segment_slots.size());
    const int base = static_cast<int>(points.size());
    points.insert(points.end(), wake.nodes.begin(), wake.nodes.end());
    for (int r = 0; r < wake.rows(); ++r) {
      for (int s = 0; s < segments; ++s) {
        const auto corners = vp::wake_panel_corners(wake, topo, r, s);
        // Share the wake's nodes: corner c is node (row, slot) of the documented panel layout;
        // a corner that is not where the layout says gets a point of its own.
        const auto [a, b] = topo.segment_slots[s];
        const std::array<int, 4> index = {r * wake.slots + b, r * wake.slots + a,
                                          (r + 1) * wake.slots + a, (r + 1) * wake.slots + b};
        std::array<int, 4> polygon{};
        for (int c = 0; c < 4; ++c) {
          if (wake.nodes[static_cast<std::size_t>(index[c])] == corners[c]) {
            polygon[c] = base + index[c];
          } else {
            polygon[c] = static_cast<int>(points.size());
            points.push_back(corners[c]);
          }
        }
        polygons.push_back(polygon);
        const std::size_t j = static_cast<std::size_t>(r) * segments + s;
        strength.push_back(j < wake.strength.size() ? wake.strength[j] : 0.0);
      }
    }
  }
  d.cell_fields = {{"doublet", std::move(strength), 1}};
  return d;
}

// One file: VTK XML (.vtp) or, with legacy, ASCII legacy VTK (.vtk) titled `title`.
void write_polydata(const std::filesystem::path& stem, const vp::PolyData& d, bool legacy,
                    const std::string& title) {
  if (legacy) vp::write_vtk(stem.string() + ".vtk", d.points, d.polygons, d.cell_fields, title);
  else vp::write_vtp(stem.string() + ".vtp", d);
}

// ---------------------------------------------------------------------------------------------
// The sweep

int run(const Setup& setup) {
  auto model = std::make_shared<const vp::Model>(std::vector<vp::Body>{setup.body});
  vp::Solver solver(model, setup.options);
  vp::Workspace workspace = solver.make_workspace();
  vp::State state = solver.initial_state();
  const vp::ReferenceValues& ref = model->bodies()[0].reference;

  int wake_segments = 0;
  for (const auto& t : model->wakes()) wake_segments += static_cast<int>(t.segment_slots.size());
  if (!setup.quiet) {
    std::cerr << kProgram << ": " << setup.name << ": " << model->panel_count() << " panels in "
              << model->bodies()[0].surfaces.size() << " surface(s), "
              << (wake_segments > 0 ? std::to_string(wake_segments) + " trailing-edge segments"
                                    : std::string("non-lifting"))
              << "; S_ref = " << shown(ref.area) << " m^2, c_ref = " << shown(ref.chord)
              << " m, b_ref = " << shown(ref.span) << " m, moment point ("
              << shown(ref.moment_point.x()) << ", " << shown(ref.moment_point.y()) << ", "
              << shown(ref.moment_point.z()) << ") m; V = " << shown(setup.speed)
              << " m/s, rho = " << shown(setup.options.density) << " kg/m^3, beta = "
              << shown(setup.beta) << " deg\n";
  }

  std::filesystem::path vtk_dir;
  std::vector<vp::PvdEntry> polar;  // the angles' files as a ParaView series
  if (!setup.vtk_dir.empty()) {
    vtk_dir = setup.vtk_dir;
    std::error_code ec;
    std::filesystem::create_directories(vtk_dir, ec);
    if (ec || !std::filesystem::is_directory(vtk_dir))
      throw std::runtime_error("--vtk: cannot create directory '" + setup.vtk_dir + "'" +
                               (ec ? ": " + ec.message() : std::string()));
  }

  std::printf("alpha_deg,CL,CD,CY,Cl,Cm,Cn,CDi_trefftz,CL_trefftz\n");
  std::fflush(stdout);
  const double b = setup.beta * kDeg;
  for (const double alpha : setup.alphas) {
    const auto t0 = std::chrono::steady_clock::now();
    const double a = alpha * kDeg;
    state.wind = setup.speed * Vector3(std::cos(a) * std::cos(b), -std::sin(b), std::sin(a) * std::cos(b));
    const vp::SolveSummary summary = solver.solve_steady(workspace, state);
    const vp::BodyLoads loads = vp::compute_loads(*model, state, setup.options.density).at(0);
    std::printf("%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", alpha, loads.CL(), loads.CD(),
                loads.CY(), loads.Cl(), loads.Cm(), loads.Cn(), loads.CDi_trefftz,
                loads.CL_trefftz);
    std::fflush(stdout);

    if (!vtk_dir.empty()) {
      const std::string tag = format("alpha%g", alpha);
      const Eigen::VectorXd cp = vp::pressure_coefficients(*model, state, setup.options.density);
      const std::string info = format(" at alpha = %g deg, beta = %g deg, V = %g m/s", alpha,
                                      setup.beta, setup.speed);
      const std::string body = setup.name + "_" + tag, wake = setup.name + "_wake_" + tag;
      write_polydata(vtk_dir / body, body_polydata(*model, state, cp), setup.vtk_legacy,
                     "vortexd-solve " + setup.name + info);
      const vp::PolyData w = wake_polydata(*model, state);
      if (!w.polygons.empty())
        write_polydata(vtk_dir / wake, w, setup.vtk_legacy,
                       "vortexd-solve " + setup.name + " wake" + info);
      if (!setup.vtk_legacy) {  // the angles as a series: ParaView's time is alpha, deg
        polar.push_back({alpha, 0, setup.name, body + ".vtp"});
        if (!w.polygons.empty()) polar.push_back({alpha, 1, setup.name + " wake", wake + ".vtp"});
        vp::write_pvd((vtk_dir / (setup.name + ".pvd")).string(), polar);
      }
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!setup.quiet) {
      std::cerr << format(
          "%s: alpha = %g deg: %d panels, %d wake panels, %s, residual %.3g, %.3f s "
          "(assembly %.3f s, linear solve %.3f s)\n",
          kProgram, alpha, model->panel_count(), summary.wake_panels,
          setup.options.solver.linear_solver == vp::LinearSolver::kDenseLU
              ? "dense LU"
              : format("%d BiCGSTAB iterations", summary.iterations).c_str(),
          summary.residual, seconds, summary.assembly_seconds, summary.solve_seconds);
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The command line: the flags, their combinations, and the exit status of the run

/// The flags whose presence the cross-flag checks look at.
struct Flags {
  CLI::Option* naca = nullptr;
  CLI::Option* dat = nullptr;
  CLI::Option* mesh = nullptr;
  std::vector<CLI::Option*> wing;       ///< every wing geometry flag (--naca and --dat included)
  std::vector<CLI::Option*> mesh_only;  ///< the flags that need --mesh
};

void add_wing_flags(CLI::App& app, Config& c, Flags& f) {
  const std::string g_geom = "Wing geometry (the default body; not with --mesh)";
  f.naca = app.add_option("--naca", c.naca, "NACA 4-digit section code")
               ->capture_default_str()->type_name("CODE")->group(g_geom);
  f.dat = app.add_option("--dat", c.dat, "Airfoil coordinate file (Selig or Lednicer .dat); "
                         "re-panelled with cosine spacing")
              ->type_name("FILE")->group(g_geom);
  f.wing = {f.naca, f.dat};
  auto wing_opt = [&](CLI::Option* o) { f.wing.push_back(o->group(g_geom)); return o; };
  wing_opt(app.add_option("--span", c.span, "Span b along the wing (flat span; arc length when bent), m")->type_name("M")
               ->capture_default_str());
  wing_opt(app.add_option("--root-chord", c.root_chord, "Root chord (centre chord for elliptic), m")->type_name("M")
               ->capture_default_str());
  wing_opt(app.add_option("--tip-chord", c.tip_chord,
                          "Tip chord (taper planform), m; default: the root chord")
               ->type_name("M"));
  wing_opt(app.add_option("--chordwise", c.chordwise, "Panels around the airfoil section (even, >= 8)")->type_name("N")
               ->capture_default_str());
  wing_opt(app.add_option("--spanwise", c.spanwise, "Panels along the span (>= 1)")->type_name("N")->capture_default_str());
  wing_opt(app.add_option("--spacing", c.spacing,
                          "Spanwise spacing: uniform, cosine (clustered at the tips) or auto "
                          "(cosine for elliptic, uniform otherwise)")->type_name("MODE")
               ->capture_default_str()->check(CLI::IsMember({"auto", "uniform", "cosine"})));
  wing_opt(app.add_option("--planform", c.planform,
                          "Planform: taper (linear from root to tip chord) or elliptic")->type_name("SHAPE")
               ->capture_default_str()->check(CLI::IsMember({"taper", "elliptic"})));
  wing_opt(app.add_option("--alignment", c.alignment,
                          "Straight line of the planform before sweep: leading-edge, quarter-chord "
                          "or trailing-edge")->type_name("LINE")
               ->capture_default_str()
               ->check(CLI::IsMember({"leading-edge", "quarter-chord", "trailing-edge"})));
  wing_opt(app.add_option("--twist-root", c.twist_root,
                          "Root incidence about the quarter chord, deg (nose up > 0)")->type_name("DEG")->capture_default_str());
  wing_opt(app.add_option("--twist-tip", c.twist_tip, "Tip incidence, deg (linear in |y| between)")->type_name("DEG")
               ->capture_default_str());
  wing_opt(app.add_option("--sweep", c.sweep, "Sweep of the planform line, deg (in (-90, 90))")->type_name("DEG")
               ->capture_default_str());
  wing_opt(app.add_option("--dihedral", c.dihedral, "Dihedral, deg (tips up > 0; in (-90, 90))")->type_name("DEG")
               ->capture_default_str());
  wing_opt(app.add_option("--arc-radius", c.arc_radius,
                          "Bend the span onto an arc of this radius, m (0 = flat; > 0 tips down, "
                          "< 0 tips up; |span / 2R| < pi)")->type_name("M")
               ->capture_default_str());
}

void add_mesh_flags(CLI::App& app, Config& c, Flags& f) {
  const std::string g_mesh = "Gmsh mesh (instead of the wing)";
  f.mesh = app.add_option("--mesh", c.mesh,
                          "Gmsh ASCII .msh file (MSH 2.2 or 4.1) of closed triangle/quad "
                          "surfaces, normals pointing into the fluid")
               ->type_name("FILE")->group(g_mesh);
  f.mesh_only = {
      app.add_option("--te-group", c.te_group,
                     "Physical line group marking the trailing edge (lifting body); without it "
                     "every surface is non-lifting")
          ->type_name("NAME")->group(g_mesh),
      app.add_option("--scale", c.scale, "Multiplies every mesh coordinate (file units -> m)")->type_name("FACTOR")
          ->capture_default_str()->group(g_mesh),
      app.add_flag("--flip-normals", c.flip_normals, "Reverse the orientation of every mesh panel")
          ->group(g_mesh),
  };
}

void add_reference_flags(CLI::App& app, Config& c) {
  const std::string g_ref = "Reference values";
  app.add_option("--ref-area", c.ref_area,
                 "Reference area S_ref, m^2 (wing default: planform area; mesh: 1, with a warning)")->type_name("M^2")
      ->group(g_ref);
  app.add_option("--ref-chord", c.ref_chord,
                 "Reference chord c_ref for Cm, m (wing default: mean aerodynamic chord; mesh: 1)")->type_name("M")
      ->group(g_ref);
  app.add_option("--ref-span", c.ref_span,
                 "Reference span b_ref for Cl and Cn, m (wing default: span; mesh: 1); also "
                 "scales the steady wake length")->type_name("M")
      ->group(g_ref);
  app.add_option("--moment-point", c.moment_point,
                 "Moment reference point x,y,z in the body frame, m (wing default: root quarter "
                 "chord 0.25*c_root,0,0; mesh: 0,0,0)")
      ->type_name("X,Y,Z")->group(g_ref);
}

void add_flow_flags(CLI::App& app, Config& c) {
  const std::string g_flow = "Flow";
  app.add_option("--alpha", c.alpha,
                 "Angle(s) of attack, deg: A, A,B,C or START:STOP:STEP (inclusive)")
      ->capture_default_str()->type_name("DEG|LIST|RANGE")->group(g_flow);
  app.add_option("--beta", c.beta, "Sideslip angle, deg (wind -V sin(beta) along y)")->type_name("DEG")
      ->capture_default_str()->group(g_flow);
  app.add_option("--speed", c.speed, "Freestream speed V, m/s")->type_name("M/S")->capture_default_str()->group(g_flow);
  app.add_option("--density", c.density, "Fluid density rho, kg/m^3")->type_name("KG/M^3")->capture_default_str()->group(g_flow);
}

void add_solver_flags(CLI::App& app, Config& c) {
  const std::string g_solver = "Solver";
  app.add_option("--solver", c.solver,
                 "Linear solver: bicgstab (iterative, warm-started between angles) or lu (dense "
                 "direct)")->type_name("NAME")
      ->capture_default_str()->check(CLI::IsMember({"bicgstab", "lu"}))->group(g_solver);
  app.add_option("--velocity", c.velocity,
                 "Surface velocity: maskew (v_kin + grad mu) or marcov (w + grad mu / 2)")->type_name("NAME")
      ->capture_default_str()->check(CLI::IsMember({"maskew", "marcov"}))->group(g_solver);
  app.add_option("--far-field", c.far_field,
                 "Multipole (up to quadrupole) approximation of a panel beyond this many panel diameters (0 = exact)")
      ->capture_default_str()->type_name("RATIO")->group(g_solver);
  app.add_option(
         "--wake-far-field", c.wake_far_field,
         "Far-field ratio of the wake rows' potential at the body: a multipole tree over the wake "
         "(0 = the --far-field ratio)")
      ->capture_default_str()
      ->type_name("RATIO")
      ->group(g_solver);
  app.add_option("--tolerance", c.tolerance, "BiCGSTAB relative residual tolerance")->type_name("TOL")
      ->capture_default_str()->group(g_solver);
  app.add_option("--max-iterations", c.max_iterations, "BiCGSTAB iteration limit")->type_name("N")
      ->capture_default_str()->group(g_solver);
  app.add_option("--threads", c.threads, "Worker threads (0 = all cores)")->type_name("N")
      ->capture_default_str()->group(g_solver);
  app.add_option("--wake-length", c.wake_length,
                 "Length of the flat steady wake, in multiples of the reference span")->type_name("SPANS")
      ->capture_default_str()->group(g_solver);
}

void add_output_flags(CLI::App& app, Config& c) {
  const std::string g_out = "Output";
  app.add_option("--vtk", c.vtk_dir,
                 "Write VTK XML files (.vtp) of every angle and <name>.pvd into DIR (created if "
                 "needed)")
      ->type_name("DIR")
      ->group(g_out);
  app.add_flag("--vtk-legacy", c.vtk_legacy, "With --vtk: legacy ASCII .vtk files instead")
      ->group(g_out);
  app.add_option("--name", c.name, "Name of the body and of the VTK files (default: wing, or "
                 "the mesh file's stem)")->type_name("NAME")
      ->group(g_out);
  app.add_flag("--quiet,-q", c.quiet, "No setup or progress lines on stderr (warnings and errors "
               "still appear)")
      ->group(g_out);
}

/// Declares every flag of the tool, bound to the fields of c, in the order --help lists them.
Flags add_flags(CLI::App& app, Config& c) {
  app.footer(kFooter);
  app.get_formatter()->column_width(34);
  Flags f;
  add_wing_flags(app, c, f);
  add_mesh_flags(app, c, f);
  add_reference_flags(app, c);
  add_flow_flags(app, c);
  add_solver_flags(app, c);
  add_output_flags(app, c);
  return f;
}

/// Parses the command line into the bound Config. Returns the exit status when the program is
/// done (help printed: 0; a parse error reported: 2), nothing when it should go on.
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << kProgram << ": error: " << e.what() << " (see --help)\n";
    return 2;
  }
  return std::nullopt;
}

/// The flag combinations CLI11 is not told about; throws UsageError.
void check_flag_combination(const Config& c, const Flags& f, bool is_mesh) {
  // Conflicts are checked here rather than with CLI11's excludes/needs, which would clutter
  // every line of --help.
  if (f.naca->count() > 0 && f.dat->count() > 0)
    throw UsageError("--naca and --dat exclude each other");
  for (auto* o : f.wing)
    if (is_mesh && o->count() > 0)
      throw UsageError(o->get_name() + " is a wing flag: not allowed with --mesh");
  for (auto* o : f.mesh_only)
    if (!is_mesh && o->count() > 0) throw UsageError(o->get_name() + " needs --mesh");
  if (is_mesh && c.mesh.empty()) throw UsageError("--mesh: empty file name");
}

/// Checks the flags, sets up and runs the sweep; returns the exit status, reporting any failure
/// on stderr (2 for a usage error, 1 for a runtime failure).
int check_and_run(const Config& c, const Flags& f) {
  const bool is_mesh = f.mesh->count() > 0;
  try {
    check_flag_combination(c, f, is_mesh);
    const Setup setup = make_setup(c, is_mesh);
    return run(setup);
  } catch (const UsageError& e) {
    std::cerr << kProgram << ": error: " << e.what() << " (see --help)\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    // The library's checks of values that came from the flags (options, wing spec).
    std::cerr << kProgram << ": error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << kProgram << ": error: " << e.what() << '\n';
    return 1;
  } catch (...) {
    std::cerr << kProgram << ": error: unknown failure\n";
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  Config c;
  CLI::App app{
      "vortexd-solve: steady source-doublet panel solutions of a lofted wing (default) or a Gmsh "
      "mesh over a sweep of angles of attack; coefficients as CSV on stdout.",
      kProgram};
  const Flags flags = add_flags(app, c);
  if (const std::optional<int> status = parse_command_line(app, argc, argv)) return *status;
  return check_and_run(c, flags);
}
