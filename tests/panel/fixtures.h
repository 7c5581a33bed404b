// Shared fixtures of the panel-engine tests: the paper's validation wing, an elliptic wing, and a
// steady-polar helper. Header-only; every test target includes what it needs.
#pragma once

#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/wing.h"

namespace vortexd::panel::testing {

inline constexpr double kDeg = std::numbers::pi / 180.0;

/// Freestream for angle of attack alpha (rad) past a body whose x axis is chordwise and z up.
inline Vector3 wind_at(double speed, double alpha) {
  return speed * Vector3(std::cos(alpha), 0.0, std::sin(alpha));
}

/// The paper's validation wing (Table 2): NACA 0012, span 6 m, chord 1 m, 32 airfoil panels,
/// 40 spanwise (uniform), closed tips. Reference: S = 6 m^2, c = 1 m, b = 6 m, quarter chord.
inline Body validation_wing(int chordwise = 32, int spanwise = 40) {
  WingSpec spec;
  spec.name = "validation_wing";
  spec.airfoil = naca4("0012", chordwise);
  spec.airfoil_panels = chordwise;
  spec.span = 6.0;
  spec.spanwise_panels = spanwise;
  spec.spacing = SpanSpacing::kUniform;
  spec.root_chord = spec.tip_chord = 1.0;
  Body body{"validation_wing", {build_wing(spec)}, {}};
  const WingReference ref = wing_reference(spec);
  body.reference.area = ref.area;
  body.reference.chord = ref.mean_aerodynamic_chord;
  body.reference.span = ref.span;
  body.reference.moment_point = Vector3(0.25, 0.0, 0.0);
  return body;
}

/// Elliptic planform of aspect ratio `aspect`, span 6 m, cosine spanwise spacing.
inline Body elliptic_wing(double aspect = 6.0, int chordwise = 32, int spanwise = 40) {
  WingSpec spec;
  spec.name = "elliptic_wing";
  spec.airfoil = naca4("0012", chordwise);
  spec.airfoil_panels = chordwise;
  spec.span = 6.0;
  spec.spanwise_panels = spanwise;
  spec.planform = Planform::kElliptic;
  spec.spacing = SpanSpacing::kCosine;
  spec.alignment = ChordAlignment::kQuarterChord;  // straight quarter-chord line
  spec.root_chord = 4.0 * spec.span / (std::numbers::pi * aspect);
  Body body{"elliptic_wing", {build_wing(spec)}, {}};
  const WingReference ref = wing_reference(spec);
  body.reference.area = ref.area;
  body.reference.chord = ref.mean_aerodynamic_chord;
  body.reference.span = ref.span;
  body.reference.moment_point = Vector3(0.25 * spec.root_chord, 0.0, 0.0);
  return body;
}

inline std::shared_ptr<const Model> model_of(Body body) {
  return std::make_shared<const Model>(std::vector<Body>{std::move(body)});
}

/// Steady loads of body 0 at each angle of attack (deg), with a workspace of its own.
inline std::vector<BodyLoads> steady_polar(const Solver& solver, const std::vector<double>& alpha_deg,
                                           double speed) {
  std::vector<BodyLoads> out;
  Workspace workspace = solver.make_workspace();
  State state = solver.initial_state();
  for (double a : alpha_deg) {
    state.wind = wind_at(speed, a * kDeg);
    solver.solve_steady(workspace, state);
    out.push_back(compute_loads(solver.model(), state, solver.options().density)[0]);
  }
  return out;
}

}  // namespace vortexd::panel::testing
