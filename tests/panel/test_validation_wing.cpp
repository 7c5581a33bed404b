// The paper's validation wing (NACA 0012, span 6 m, chord 1 m, 32 x 40 panels, 30 m/s,
// 1.2 kg/m^3) against lifting-surface theory and the Trefftz plane (issue acceptance 2).
#include <gtest/gtest.h>

#include <cstdio>

#include "fixtures.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

struct Polar {
  std::vector<double> alpha = {0, 2, 4, 6, 8, 10};
  std::vector<BodyLoads> loads;
};

const Polar& polar() {
  static const Polar p = [] {
    Polar out;
    Options options;
    options.density = 1.2;
    Solver solver(model_of(validation_wing()), options);
    out.loads = steady_polar(solver, out.alpha, 30.0);
    for (std::size_t i = 0; i < out.alpha.size(); ++i) {
      const auto& L = out.loads[i];
      std::printf("alpha %4.1f  CL %.5f  CD %+.6f  CDi_trefftz %.6f  CL_trefftz %.5f  Cm %+.5f\n",
                  out.alpha[i], L.CL(), L.CD(), L.CDi_trefftz, L.CL_trefftz, L.Cm());
    }
    return out;
  }();
  return p;
}

}  // namespace

TEST(ValidationWing, ZeroLiftAtZeroIncidenceBySymmetry) {
  const auto& L = polar().loads[0];
  EXPECT_NEAR(L.CL(), 0.0, 1e-10);
  EXPECT_NEAR(L.CY(), 0.0, 1e-10);
  EXPECT_NEAR(L.Cl(), 0.0, 1e-10);
  EXPECT_NEAR(L.Cn(), 0.0, 1e-10);
}

TEST(ValidationWing, PressureDragVanishesAtZeroIncidence) {
  // d'Alembert: a closed body in steady potential flow with no lift has no drag.
  EXPECT_LT(std::abs(polar().loads[0].CD()), 0.001);
}

TEST(ValidationWing, LiftIsLinearInAlpha) {
  const auto& p = polar();
  const double slope = p.loads.back().CL() / (p.alpha.back() * kDeg);
  for (std::size_t i = 1; i < p.alpha.size(); ++i) {
    const double cl_linear = slope * p.alpha[i] * kDeg;
    EXPECT_NEAR(p.loads[i].CL(), cl_linear, 0.01 * cl_linear) << "alpha " << p.alpha[i];
  }
}

TEST(ValidationWing, LiftAtTenDegreesMatchesLiftingSurfaceTheory) {
  const double cl = polar().loads.back().CL();
  EXPECT_GE(cl, 0.74);
  EXPECT_LE(cl, 0.79);
}

TEST(ValidationWing, SpanEfficiencyFromTrefftzDrag) {
  const double aspect = 6.0;
  for (std::size_t i = 1; i < polar().alpha.size(); ++i) {
    const auto& L = polar().loads[i];
    const double e = L.CL() * L.CL() / (std::numbers::pi * aspect * L.CDi_trefftz);
    EXPECT_GE(e, 0.85) << "alpha " << polar().alpha[i];
    EXPECT_LE(e, 1.0) << "alpha " << polar().alpha[i];
  }
}

TEST(ValidationWing, PressureAndTrefftzInducedDragAgreeFromSixDegrees) {
  for (std::size_t i = 0; i < polar().alpha.size(); ++i) {
    if (polar().alpha[i] < 6) continue;
    const auto& L = polar().loads[i];
    EXPECT_NEAR(L.CD(), L.CDi_trefftz, 0.10 * L.CDi_trefftz) << "alpha " << polar().alpha[i];
    EXPECT_NEAR(L.CL(), L.CL_trefftz, 0.03 * L.CL_trefftz) << "alpha " << polar().alpha[i];
  }
}

TEST(ValidationWing, FarFieldApproximationDoesNotChangeTheLoads) {
  Options exact;
  exact.density = 1.2;
  exact.solver.far_field_ratio = 0.0;
  Solver solver(model_of(validation_wing()), exact);
  const auto L = steady_polar(solver, {10.0}, 30.0)[0];
  EXPECT_NEAR(polar().loads.back().CL(), L.CL(), 1e-4 * L.CL());
  EXPECT_NEAR(polar().loads.back().CD(), L.CD(), 1e-3 * L.CD());
}

TEST(ValidationWing, DirectAndIterativeSolversAgree) {
  Options lu;
  lu.density = 1.2;
  lu.solver.linear_solver = LinearSolver::kDenseLU;
  Solver solver(model_of(validation_wing()), lu);
  const auto L = steady_polar(solver, {10.0}, 30.0)[0];
  EXPECT_NEAR(polar().loads.back().CL(), L.CL(), 1e-8);
}
