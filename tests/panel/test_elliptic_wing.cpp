// Elliptic planform, aspect ratio 6 (issue acceptance 3): induced drag CL^2/(pi AR) (Prandtl's
// optimum) and a lift slope between Helmbold's and Prandtl's lifting-line estimates.
#include <gtest/gtest.h>

#include <cstdio>

#include "fixtures.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

TEST(EllipticWing, InducedDragAndLiftSlope) {
  const double aspect = 6.0;
  Options options;
  options.density = 1.2;
  Solver solver(model_of(elliptic_wing(aspect)), options);
  const auto polar = steady_polar(solver, {0.0, 5.0, 10.0}, 30.0);
  for (std::size_t i = 1; i < polar.size(); ++i) {
    const auto& L = polar[i];
    // The Trefftz plane gives lift and induced drag of the same wake circulation: for an
    // elliptic loading CDi = CL^2 / (pi AR) exactly (span efficiency 1).
    const double cdi_theory = L.CL_trefftz * L.CL_trefftz / (std::numbers::pi * aspect);
    std::printf("CL %.5f CL_trefftz %.5f CD %.6f CDi_trefftz %.6f CL^2/(pi AR) %.6f ratio %.4f\n",
                L.CL(), L.CL_trefftz, L.CD(), L.CDi_trefftz, cdi_theory,
                L.CDi_trefftz / cdi_theory);
    EXPECT_NEAR(L.CDi_trefftz, cdi_theory, 0.03 * cdi_theory);
    // Pressure-integrated lift and drag are the near-field cross-check of the same quantities.
    EXPECT_NEAR(L.CL(), L.CL_trefftz, 0.03 * L.CL_trefftz);
    EXPECT_NEAR(L.CD(), L.CDi_trefftz, 0.10 * L.CDi_trefftz);
  }
  const double slope = (polar[2].CL() - polar[0].CL()) / (10.0 * kDeg);
  std::printf("lift slope %.4f /rad\n", slope);
  // Thin-airfoil section slope 2 pi: Prandtl 2 pi/(1 + 2/AR) = 4.71, Helmbold 4.41; thickness
  // raises the slope a little.
  EXPECT_GE(slope, 4.4);
  EXPECT_LE(slope, 5.0);
}
