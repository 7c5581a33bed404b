// Tests of the lumped-mass tether and of the CVODE wrapper. Every figure is derived here from the
// formulas of ../shared/KITE.md ("Tether", "Physical sanity figures for tests").
#include "vortexd/tether/cvode.h"
#include "vortexd/tether/tether.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

using vortexd::tether::CvodeError;
using vortexd::tether::Integrator;
using vortexd::tether::Tether;
using vortexd::tether::TetherParams;

namespace {

constexpr double kPi = std::numbers::pi;

// KITE.md values, restated so the tests do not depend on the library's defaults.
constexpr double kL = 100.0, kEA = 614.6e3, kRho = 0.011, kG = 9.81;

TetherParams kite_params(int N) {
  TetherParams p;
  p.segments = N;
  p.length = kL;
  p.EA = kEA;
  p.mass_per_length = kRho;
  p.g = kG;
  return p;
}

Integrator::Options tolerances(double tol) {
  Integrator::Options o;
  o.rtol = tol;
  o.atol = tol;
  return o;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The CVODE wrapper on its own.

TEST(Cvode, ExponentialDecayAndExactOutputTimes) {
  Integrator ode(2, [](double, const Eigen::VectorXd& y, Eigen::VectorXd& f) {
    f[0] = -y[0];
    f[1] = -1000.0 * (y[1] - std::cos(y[0]));  // stiff component
    return 0;
  }, tolerances(1e-8));
  ode.reset(0.0, Eigen::Vector2d(1.0, 1.0));
  for (double t : {0.1, 0.37, 1.0}) {
    const Eigen::VectorXd y = ode.advance(t);
    EXPECT_EQ(ode.t(), t);
    EXPECT_NEAR(y[0], std::exp(-t), 1e-7);
  }
  const auto s = ode.stats();
  EXPECT_GT(s.steps, 0);
  EXPECT_GT(s.rhs_evals, 0);
  EXPECT_EQ(ode.advance(1.0), ode.y());  // no-op
  EXPECT_THROW(ode.advance(0.5), std::invalid_argument);
}

TEST(Cvode, DefaultTolerancesArePaperTable3) {
  Integrator::Options o;
  EXPECT_EQ(o.rtol, 1e-6);
  EXPECT_EQ(o.atol, 1e-6);
}

TEST(Cvode, ThrowingRhsBecomesCvodeErrorNamingTheFunction) {
  int calls = 0;
  Integrator ode(1, [&](double t, const Eigen::VectorXd&, Eigen::VectorXd& f) -> int {
    if (++calls > 3) throw std::runtime_error("boom from the rhs");
    f[0] = 1.0;
    return 0;
  });
  ode.reset(0.0, Eigen::VectorXd::Zero(1));
  try {
    ode.advance(1.0);
    FAIL() << "expected CvodeError";
  } catch (const CvodeError& e) {
    EXPECT_EQ(e.function(), "CVode");
    EXPECT_LT(e.code(), 0);
    EXPECT_NE(std::string(e.what()).find("CVode"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("boom from the rhs"), std::string::npos) << e.what();
  }
}

TEST(Cvode, FatalRhsReturnCode) {
  Integrator ode(1, [](double, const Eigen::VectorXd&, Eigen::VectorXd&) { return -7; });
  ode.reset(0.0, Eigen::VectorXd::Zero(1));
  EXPECT_THROW(ode.advance(1.0), CvodeError);
  EXPECT_THROW(Integrator(0, [](double, const Eigen::VectorXd&, Eigen::VectorXd&) { return 0; }),
               std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Model details.

TEST(Tether, MassesStiffnessAndSmoothSwitch) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  const Tether tether(p);
  const double l0 = kL / 10;
  EXPECT_DOUBLE_EQ(tether.l0(), l0);
  EXPECT_DOUBLE_EQ(tether.stiffness(), kEA / l0);
  EXPECT_DOUBLE_EQ(tether.segment_damping(), 473.0 / l0);
  double m = 0.0;
  for (int i = 1; i <= 10; ++i) m += tether.node_mass(i);
  EXPECT_NEAR(m, kRho * kL / 2 * 2 - kRho * l0 / 2 + 6.0, 1e-12);  // the anchor's half is lost
  EXPECT_DOUBLE_EQ(tether.node_mass(10), kRho * l0 / 2 + 6.0);
  // smax(T) -> max(T, 0); the elastic energy is the integral of the elastic tension.
  const double eps = p.tension_smoothing;
  EXPECT_NEAR(Tether::smooth_max(100.0, eps), 100.0, 1e-6);
  EXPECT_NEAR(Tether::smooth_max(-100.0, eps), 0.0, 1e-6);
  EXPECT_DOUBLE_EQ(Tether::smooth_max(0.0, eps), eps / 2);
  const double k = tether.stiffness();
  for (double e : {-1e-3, -1e-7, 0.0, 1e-8, 2e-3}) {
    const double h = 1e-9;
    const double dV = (Tether::segment_elastic_energy(e + h, k, eps) -
                       Tether::segment_elastic_energy(e - h, k, eps)) / (2 * h);
    EXPECT_NEAR(dV, Tether::smooth_max(k * e, eps), 1e-4 * (1 + std::abs(k * e))) << e;
  }
  EXPECT_NEAR(Tether::segment_elastic_energy(2e-3, k, eps), 0.5 * k * 4e-6, 1e-7);
  // A slack line does not push: compressed segments carry (almost) nothing.
  Tether t2(p);
  const Eigen::VectorXd y = t2.straight_state(Eigen::Vector3d(1, 0, 0), 0.9 * kL);
  EXPECT_LT(t2.tensions(y).maxCoeff(), 1e-6);
}

// (a) Static stretch under an end load F, gravity off: Delta L = F L / EA. Integrated in time
// with damping on until it settles (and cross-checked against the static solve).
TEST(TetherSanity, StaticStretchUnderEndLoad) {
  auto p = kite_params(10);
  p.enable_gravity = false;
  p.enable_drag = false;
  Tether tether(p);
  const double F = 500.0;
  const double dL = F * kL / kEA;
  tether.set_external_force(Eigen::Vector3d(F, 0, 0));
  Integrator ode(tether.state_size(), tether.make_rhs());
  ode.reset(0.0, tether.straight_state(Eigen::Vector3d(1, 0, 0), kL));  // unstretched start
  const Eigen::VectorXd y = ode.advance(4.0);
  const double dL_dyn = tether.position(y, 10).x() - kL;
  EXPECT_NEAR(dL_dyn, dL, 1e-3 * dL);
  EXPECT_NEAR(tether.stretched_length(y) - kL, dL, 1e-3 * dL);
  EXPECT_NEAR(tether.tensions(y).mean(), F, 1e-3 * F);

  const Eigen::VectorXd ys = tether.static_equilibrium(tether.straight_state({1, 0, 0}, kL));
  EXPECT_NEAR(tether.position(ys, 10).x() - kL, dL, 1e-6 * dL);
  for (int j = 0; j < 10; ++j) EXPECT_NEAR(tether.tensions(ys)[j], F, 1e-6 * F);
  RecordProperty("steps", static_cast<int>(ode.stats().steps));
}

// (b) Hanging tether with a tip mass M: Delta L = g L (M + rho_l L / 2) / EA. Node 0 is the
// fixed top, gravity pulls the line along -z.
TEST(TetherSanity, HangingTetherWithTipMass) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  p.enable_drag = false;
  Tether tether(p);
  const double dL = kG * kL * (6.0 + kRho * kL / 2) / kEA;
  const Eigen::VectorXd ys = tether.static_equilibrium(tether.straight_state({0, 0, -1}, kL));
  const double dL_num = -tether.position(ys, 10).z() - kL;
  EXPECT_NEAR(dL_num, dL, 1e-2 * dL);
  EXPECT_NEAR(tether.stretched_length(ys) - kL, dL, 1e-2 * dL);
  EXPECT_NEAR(tether.tensions(ys)[0], kG * (6.0 + kRho * (kL - tether.l0() / 2)), 1e-6);
  // That equilibrium is a rest state of the dynamics: CVODE keeps it there.
  Integrator ode(tether.state_size(), tether.make_rhs());
  ode.reset(0.0, ys);
  const Eigen::VectorXd y = ode.advance(1.0);
  EXPECT_LT((tether.positions(y) - tether.positions(ys)).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LT(tether.velocities(y).cwiseAbs().maxCoeff(), 1e-4);
}

// (c) Elastic catenary (Irvine): anchor at the origin, top end loaded by (H, 0, V), gravity on.
// With s the unstretched arc length from the anchor, w = rho_l g and V(s) = V - w (L - s):
//   x(L) = H L / EA + (H / w) [asinh(V / H) - asinh((V - w L) / H)]
//   z(L) = (V L - w L^2 / 2) / EA + (1 / w) [sqrt(H^2 + V^2) - sqrt(H^2 + (V - w L)^2)]
// The lumped chain must converge to it as N grows.
TEST(TetherSanity, ConvergesToElasticCatenary) {
  const double H = 20.0, V = 15.0, w = kRho * kG;
  const double x_top = H * kL / kEA + H / w * (std::asinh(V / H) - std::asinh((V - w * kL) / H));
  const double z_top = (V * kL - w * kL * kL / 2) / kEA +
                       (std::hypot(H, V) - std::hypot(H, V - w * kL)) / w;
  const Eigen::Vector3d exact(x_top, 0, z_top);
  std::vector<double> err;
  for (int N : {5, 10, 20, 40}) {
    auto p = kite_params(N);
    p.enable_drag = false;
    Tether tether(p);
    tether.set_external_force(Eigen::Vector3d(H, 0, V));
    const Eigen::VectorXd ys = tether.static_equilibrium(tether.straight_state(exact, 1.001 * kL));
    err.push_back((tether.position(ys, N) - exact).norm());
    RecordProperty("error_N" + std::to_string(N), std::to_string(err.back()));
    std::printf("elastic catenary: N = %2d  |r_N - r_exact| = %.3e m\n", N, err.back());
  }
  for (size_t i = 1; i < err.size(); ++i) {
    EXPECT_LT(err[i], err[i - 1]);
    EXPECT_LT(err[i], 0.4 * err[i - 1]);  // second order: about a quarter per halving
  }
  EXPECT_LT(err.back(), 1e-3 * kL);
}

// (d) Axial modes. Straight line along x under a tension F, gravity, drag and damping off.
// Linearised axial dynamics: m u_i'' = k (u_{i+1} - 2 u_i + u_{i-1}).
// - Fixed-fixed discrete chain (nodes 0 and N held, interior masses m = rho_l l0):
//     omega_n = 2 sqrt(k / m) sin(n pi / (2 N)),  n = 1..N-1,
//   which tends to n pi c / L with the axial wave speed c = sqrt(EA / rho_l).
// - Fixed-free chain with the half mass m / 2 on node N (the actual tether, M = 0), the
//   symmetric half of a fixed-fixed chain of 2N segments:
//     omega_p = 2 sqrt(k / m) sin((2p - 1) pi / (4 N)),  p = 1..N.
TEST(TetherSanity, AxialModeFrequencies) {
  const int N = 20;
  auto p = kite_params(N);
  p.enable_gravity = p.enable_drag = p.enable_damping = false;
  Tether tether(p);
  const double F = 1000.0, l0 = kL / N, k = kEA / l0, m = kRho * l0;
  tether.set_external_force(Eigen::Vector3d(F, 0, 0));
  const Eigen::VectorXd y0 = tether.straight_state({1, 0, 0}, kL + F * kL / kEA);
  ASSERT_LT(tether.nodal_forces(y0).cwiseAbs().maxCoeff(), 1e-6);

  auto axial_frequencies = [&](int free_nodes) {
    Eigen::MatrixXd A(free_nodes, free_nodes);
    Eigen::VectorXd f0, f1;
    for (int j = 0; j < free_nodes; ++j) {
      const double h = 1e-5;
      Eigen::VectorXd yp = y0, ym = y0;
      yp[3 * j] += h;
      ym[3 * j] -= h;
      tether.rhs(0, yp, f1);
      tether.rhs(0, ym, f0);
      for (int i = 0; i < free_nodes; ++i) A(i, j) = (f1[3 * N + 3 * i] - f0[3 * N + 3 * i]) / (2 * h);
    }
    Eigen::EigenSolver<Eigen::MatrixXd> es(A);
    std::vector<double> w;
    for (auto lam : es.eigenvalues()) w.push_back(std::sqrt(-lam.real()));
    std::sort(w.begin(), w.end());
    return w;
  };
  const std::vector<double> ff = axial_frequencies(N - 1);  // node N held too
  for (int n = 1; n <= N - 1; ++n)
    EXPECT_NEAR(ff[n - 1], 2 * std::sqrt(k / m) * std::sin(n * kPi / (2 * N)), 1e-6 * ff[n - 1]);
  const double c = std::sqrt(kEA / kRho);
  EXPECT_NEAR(ff[0], kPi * c / kL, 2e-3 * ff[0]);
  const std::vector<double> fr = axial_frequencies(N);
  for (int q = 1; q <= N; ++q)
    EXPECT_NEAR(fr[q - 1], 2 * std::sqrt(k / m) * std::sin((2 * q - 1) * kPi / (4 * N)),
                1e-6 * fr[q - 1]);

  // The time integration shows the same first fixed-free mode: displace along the mode shape
  // u_i = a sin(pi i / (2N)); after half a period the top node is at -a.
  const double a = 1e-3, w1 = 2 * std::sqrt(k / m) * std::sin(kPi / (4 * N));
  Eigen::VectorXd y = y0;
  for (int i = 1; i <= N; ++i) y[3 * (i - 1)] += a * std::sin(kPi * i / (2 * N));
  Integrator ode(tether.state_size(), tether.make_rhs(), tolerances(1e-10));
  ode.reset(0.0, y);
  const double x_top0 = y0[3 * (N - 1)];
  EXPECT_NEAR(ode.advance(kPi / w1)[3 * (N - 1)] - x_top0, -a, 1e-3 * a);
  EXPECT_NEAR(ode.advance(2 * kPi / w1)[3 * (N - 1)] - x_top0, a, 1e-3 * a);
}

// (e) Energy. Hanging line with the kite's 6 kg, swinging and stretching.
namespace {
Eigen::VectorXd swinging_state(const Tether& tether) {
  const int N = tether.segments();
  const Eigen::VectorXd ys = tether.static_equilibrium(tether.straight_state({0, 0, -1}, kL));
  Eigen::Matrix3Xd v(3, N);
  for (int i = 1; i <= N; ++i) v.col(i - 1) = Eigen::Vector3d(2.0, 0.5, -0.1) * i / N;
  return Tether::make_state(tether.positions(ys), v);
}
}  // namespace

TEST(TetherSanity, EnergyConservedWithoutDampingAndDrag) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  p.enable_damping = p.enable_drag = false;
  Tether tether(p);
  const Eigen::VectorXd y0 = swinging_state(tether);
  const double E0 = tether.mechanical_energy(y0), K0 = tether.kinetic_energy(y0);
  Integrator ode(tether.state_size(), tether.make_rhs(), tolerances(1e-10));
  ode.reset(0.0, y0);
  double worst = 0.0;
  for (int s = 1; s <= 20; ++s) {
    const Eigen::VectorXd y = ode.advance(0.1 * s);
    ASSERT_GT(tether.tensions(y).minCoeff(), 1.0);  // stays taut: a genuine oscillation
    worst = std::max(worst, std::abs(tether.mechanical_energy(y) - E0));
  }
  std::printf("energy drift over 2 s: %.3e J (E0 = %.3f J, K0 = %.3f J), %ld steps\n", worst, E0,
              K0, ode.stats().steps);
  EXPECT_LT(worst / std::abs(E0), 1e-4);
  EXPECT_LT(worst / K0, 1e-4);  // also against the kinetic energy, which is much smaller
}

namespace {
// E(0) - E(t) = integral of (dissipated - external) power, the integral carried as an extra
// state of the ODE so that it is as accurate as the motion itself.
void check_energy_balance(const Tether& tether, double t_end, double* loss_out, double* q_out) {
  const int n = tether.state_size();
  Integrator ode(n + 1, [&](double t, const Eigen::VectorXd& z, Eigen::VectorXd& zdot) {
    Eigen::VectorXd y = z.head(n), ydot;
    tether.rhs(t, y, ydot);
    zdot.head(n) = ydot;
    zdot[n] = tether.dissipated_power(y) - tether.external_power(y);
    return 0;
  }, tolerances(1e-10));
  Eigen::VectorXd z0(n + 1);
  z0.head(n) = swinging_state(tether);
  z0[n] = 0.0;
  ode.reset(0.0, z0);
  const Eigen::VectorXd z = ode.advance(t_end);
  *loss_out = tether.mechanical_energy(z0.head(n)) - tether.mechanical_energy(z.head(n));
  *q_out = z[n];
}
}  // namespace

TEST(TetherSanity, EnergyLossEqualsDampingDissipation) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  p.enable_drag = false;
  Tether tether(p);
  double loss = 0, q = 0;
  check_energy_balance(tether, 2.0, &loss, &q);
  std::printf("damping only: E(0) - E(2 s) = %.6e J, integral of dissipated power = %.6e J\n",
              loss, q);
  EXPECT_GT(loss, 0.0);
  EXPECT_NEAR(loss, q, 1e-2 * q);
}

TEST(TetherSanity, EnergyBalanceWithDampingDragWindAndEndForce) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  Tether tether(p);  // damping, drag, wind (6, 0, 0) m/s, gravity all on
  tether.set_external_force(Eigen::Vector3d(5.0, 0.0, 0.0));
  double loss = 0, q = 0;
  check_energy_balance(tether, 2.0, &loss, &q);
  std::printf("damping + drag + F_ext: E(0) - E(2 s) = %.6e J, integral = %.6e J\n", loss, q);
  EXPECT_NEAR(loss, q, 1e-2 * std::abs(q));
}

// (f) Save / restore: the saved state is (t, y); restoring is a reset; a reset followed by the
// same advance calls is bit-identical.
TEST(TetherSanity, SaveRestoreIsBitIdentical) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  Tether tether(p);
  tether.set_external_force(Eigen::Vector3d(300.0, 0.0, 400.0));
  Integrator ode(tether.state_size(), tether.make_rhs());
  ode.reset(0.0, tether.straight_state({1, 0, 1}, kL));
  ode.advance(0.05);
  ode.advance(0.1);
  const Integrator::State saved = ode.checkpoint();
  EXPECT_EQ(saved.t, 0.1);
  const std::vector<double> outputs{0.15, 0.2, 0.35};
  std::vector<Eigen::VectorXd> first;
  for (double t : outputs) first.push_back(ode.advance(t));
  const auto stats_first = ode.stats();

  ode.restore(saved);
  EXPECT_EQ(ode.t(), saved.t);
  EXPECT_EQ(ode.y(), saved.y);
  for (size_t i = 0; i < outputs.size(); ++i) EXPECT_EQ(ode.advance(outputs[i]), first[i]);
  EXPECT_EQ(ode.stats().steps, stats_first.steps);
  EXPECT_EQ(ode.stats().rhs_evals, stats_first.rhs_evals);

  // A second integrator started from the saved state computes the same.
  Integrator other(tether.state_size(), tether.make_rhs());
  other.reset(saved.t, saved.y);
  for (size_t i = 0; i < outputs.size(); ++i) EXPECT_EQ(other.advance(outputs[i]), first[i]);

  // Moving an integrator keeps it working.
  Integrator moved = std::move(other);
  EXPECT_EQ(moved.t(), 0.35);
  EXPECT_NO_THROW(moved.advance(0.4));
}

// The tension-only switch: a line stretched by 0.1 % in zero gravity and released with no end
// force snaps back and goes slack; without damping and drag the energy is still conserved, both
// with the smooth switch and with the exact max(T, 0) left to CVODE's error control.
class TensionOnly : public ::testing::TestWithParam<double> {};

TEST_P(TensionOnly, ReleasedLineGoesSlackConservingEnergy) {
  auto p = kite_params(10);
  p.enable_gravity = p.enable_drag = p.enable_damping = false;
  p.tension_smoothing = GetParam();
  Tether tether(p);
  Eigen::VectorXd y0 = tether.straight_state({1, 0, 0}, 1.001 * kL);
  for (int i = 1; i <= 10; ++i) y0[30 + 3 * (i - 1) + 1] = 0.05 * std::sin(kPi * i / 10);
  const double E0 = tether.mechanical_energy(y0);
  Integrator ode(tether.state_size(), tether.make_rhs(), tolerances(1e-10));
  ode.reset(0.0, y0);
  double worst = 0.0, min_top_tension = 1e300;
  for (int s = 1; s <= 50; ++s) {
    const Eigen::VectorXd y = ode.advance(0.01 * s);
    worst = std::max(worst, std::abs(tether.mechanical_energy(y) - E0));
    min_top_tension = std::min(min_top_tension, tether.tensions(y)[9]);
  }
  std::printf("eps = %g N: energy drift %.3e J of %.3f J, smallest top tension %.3e N, %ld steps\n",
              GetParam(), worst, E0, min_top_tension, ode.stats().steps);
  EXPECT_LT(min_top_tension, 1e-2);  // it did go slack
  EXPECT_LT(worst / E0, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Switch, TensionOnly, ::testing::Values(1e-2, 0.0));

// The exact switch gives the same static stretch as the smooth one.
TEST(TetherSanity, StaticStretchWithExactSwitch) {
  auto p = kite_params(10);
  p.enable_gravity = p.enable_drag = false;
  p.tension_smoothing = 0.0;
  Tether tether(p);
  const double F = 500.0, dL = F * kL / kEA;
  tether.set_external_force(Eigen::Vector3d(F, 0, 0));
  Integrator ode(tether.state_size(), tether.make_rhs());
  ode.reset(0.0, tether.straight_state(Eigen::Vector3d(1, 0, 0), kL));
  EXPECT_NEAR(tether.position(ode.advance(4.0), 10).x() - kL, dL, 1e-3 * dL);
}

// (f) Statics under drag. The kite's line (6 kg on the top node, 6 m/s wind, drag on) under
// loads near the first one of the parked start, (190, 0, 753) N (the force on the kite at 60 deg
// with the line straight), and near the parked kite's, (32, 0, 397) N, each from the same
// straight guess at 60 deg. The static equilibrium is a smooth function of the load: every one
// must settle (residual below the tolerance) and neighbouring loads give neighbouring lines.
TEST(TetherStatics, EveryNearbyLoadSettlesAndTheLineIsSmoothInTheLoad) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  Tether tether(p);
  const Eigen::VectorXd guess =
      tether.straight_state({std::cos(kPi / 3), 0, std::sin(kPi / 3)}, kL);
  for (const Eigen::Vector3d& F0 : {Eigen::Vector3d(189.654418, 0.0, 752.857909),
                                    Eigen::Vector3d(31.9330754, 0.0, 397.159963)}) {
    tether.set_external_force(F0);
    const Eigen::VectorXd y0 = tether.static_equilibrium(guess);
    int failed = 0;
    for (int k = 1; k <= 40; ++k) {
      const Eigen::Vector3d delta = F0 * 1e-9 * k + Eigen::Vector3d(0, 1e-6 * std::sin(k), 0);
      tether.set_external_force(F0 + delta);
      Eigen::VectorXd y;
      try {
        y = tether.static_equilibrium(guess);
      } catch (const std::runtime_error&) {
        ++failed;
        continue;
      }
      EXPECT_LT(tether.nodal_forces(y).cwiseAbs().maxCoeff(), 1e-7) << "load " << k;
      // |dr| <~ |delta| L / T for the swing, far less for the stretch.
      EXPECT_LT((tether.positions(y) - tether.positions(y0)).cwiseAbs().maxCoeff(),
                10 * delta.norm() * kL / F0.norm())
          << "load " << k;
    }
    EXPECT_EQ(failed, 0) << "of 40 loads near " << F0.transpose();
  }
}

// The tensioned solution does not depend on the guess, in any direction of the load, with the
// wind across the line as well as along it. Newton alone, from a straight untensioned guess (no
// transverse stiffness), crawled and gave up on some of these: the parked start met such loads
// (a sideways force of 100 N) and CI machines differed in where it failed. A load that leaves
// the top segment without tension (the kite's weight held up exactly, drag off) still finds a
// rest state (the Newton fallback).
TEST(TetherStatics, TensionedLineIsIndependentOfTheGuessAndSlackTopFallsBackToNewton) {
  auto p = kite_params(10);
  p.end_mass = 6.0;
  p.wind = Eigen::Vector3d(6.0, 3.0, 0.0);
  Tether tether(p);
  const Eigen::VectorXd up = tether.straight_state({0.3, 0.1, 1.0}, kL);
  const Eigen::VectorXd across = tether.straight_state({1.0, -0.5, 0.2}, 0.99 * kL);
  for (const Eigen::Vector3d& F :
       {Eigen::Vector3d(30, 0, 400), Eigen::Vector3d(-200, 50, 20), Eigen::Vector3d(0, 1500, 300),
        Eigen::Vector3d(5, 0, 70), Eigen::Vector3d(169, 112, 535)}) {
    tether.set_external_force(F);
    const Eigen::VectorXd a = tether.static_equilibrium(up);
    const Eigen::VectorXd b = tether.static_equilibrium(across);
    EXPECT_LT(tether.nodal_forces(a).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((tether.positions(a) - tether.positions(b)).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_GT(tether.tensions(a).minCoeff(), 1.0);
  }
  p.enable_drag = false;
  Tether still(p);
  still.set_external_force({0, 0, still.node_mass(10) * kG});
  const Eigen::VectorXd y = still.static_equilibrium(still.straight_state({0, 0, -1}, kL));
  EXPECT_LT(still.nodal_forces(y).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(still.tensions(y)[9], 0.1);  // the top segment carries (almost) nothing
}
