// The kite co-simulation over localhost (client/kite): geometry of KITE.md, the parked force
// balance, mirror symmetry under u -> -u, step-size convergence, rollback identity.
//
// Every case runs a real vortexd (tests/service/daemon_fixture) with the co-simulation's
// defaults (prescribed wake, 0.5 m rows, at most 40).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include "daemon_fixture.h"
#include "vortexd/client/client.h"
#include "vortexd/kite/controller.h"
#include "vortexd/kite/cosimulation.h"
#include "vortexd/kite/geometry.h"

namespace vk = vortexd::kite;
using vortexd::testing::Daemon;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

vortexd::client::ClientOptions client_options(const Daemon& d) {
  vortexd::client::ClientOptions o;
  o.address = d.address();
  o.deadline = std::chrono::milliseconds(120000);
  return o;
}

vk::CosimOptions test_options() {
  vk::CosimOptions o;
  o.hold_time = 0.5;
  return o;
}

std::vector<vk::Sample> run(const Daemon& d, const vk::CosimOptions& o, double t_end) {
  vortexd::client::Client client(client_options(d));
  vk::Cosimulation sim(client, o);
  std::vector<vk::Sample> out;
  sim.run_until(t_end, [&](const vk::Sample& s) { out.push_back(s); });
  return out;
}

/// Time-weighted mean of f over the samples with t > from.
template <typename F>
double mean_after(const std::vector<vk::Sample>& v, double from, F f) {
  double sum = 0, w = 0;
  for (const auto& s : v)
    if (s.t > from) {
      sum += s.h * f(s);
      w += s.h;
    }
  return sum / w;
}

}  // namespace

// KITE.md "Kite geometry": the derived values, verified from the formulas.
TEST(KiteGeometry, DerivedValuesOfKiteMd) {
  const vk::KiteMesh k = vk::build_kite(vk::KiteGeometry{});
  EXPECT_NEAR(k.flat.span, 11.25, 1e-12);
  EXPECT_NEAR(k.flat.area, 21.094, 5e-4);
  EXPECT_NEAR(k.flat.aspect_ratio, 6.0, 1e-9);
  EXPECT_NEAR(k.flat.projected_aspect_ratio, 4.5, 1e-6);
  const double half_angle = k.flat.span / (2 * k.arc_radius);
  EXPECT_NEAR(half_angle / kDeg, 64.15, 0.01);
  EXPECT_NEAR(k.arc_radius, 5.024, 5e-4);
  EXPECT_NEAR(k.flat.projected_span, 2 * k.arc_radius * std::sin(half_angle), 1e-9);
  EXPECT_NEAR(k.flat.projected_span, 9.042, 5e-4);
  EXPECT_NEAR(k.flat.projected_area, 18.17, 5e-3);
  EXPECT_NEAR(k.flat.mean_aerodynamic_chord, 2.10, 5e-3);
  EXPECT_EQ(k.surface.panel_count(), 18u * 18u + 2u * 9u);  // strips + two tip caps
  EXPECT_DOUBLE_EQ(k.reference.area, k.flat.projected_area);
}

// Frame B: origin at the attachment 0.75 m behind the root leading edge, chord along +x_b,
// suction side towards +y_b, tips bent towards -y_b, steering along z_b by u x_b.
TEST(KiteGeometry, BodyFrameAndSteeringMode) {
  const vk::KiteMesh k = vk::build_kite(vk::KiteGeometry{});
  const int n = 18, N = 18;
  const auto& nodes = k.surface.nodes();
  const int root = (N / 2) * n;  // section 9 is the root
  const vk::Vector3 te = nodes[root], le = nodes[root + n / 2];
  EXPECT_NEAR(le.x(), -0.75, 1e-9);
  EXPECT_NEAR(te.x(), 2.25, 1e-9);
  EXPECT_NEAR(te.z(), 0.0, 1e-9);
  // The tips (sections 0 and N) hang towards the ground, symmetric in z_b.
  const vk::Vector3 tip_a = nodes[0], tip_b = nodes[N * n];
  EXPECT_LT(tip_a.y(), -2.0);
  EXPECT_NEAR(tip_a.y(), tip_b.y(), 1e-9);
  EXPECT_NEAR(tip_a.z(), -tip_b.z(), 1e-9);
  // Upper surface (airfoil points 1..n/2-1) above the lower one at the root.
  EXPECT_GT(nodes[root + n / 4].y(), nodes[root + 3 * n / 4].y());
  // Steering: zero at the leading edge, 1 m per unit u at the trailing edge, along z_b.
  EXPECT_NEAR(k.steering[root + n / 2].norm(), 0.0, 1e-12);
  EXPECT_NEAR(k.steering[root].z(), 1.0, 1e-12);
  EXPECT_EQ(k.steering[root].x(), 0.0);
}

TEST(KiteController, HeadingAndPathGeometry) {
  const vk::Controller c(vk::PathSpec{}, vk::ControllerGains{});
  // The path's centre crossing (s = 0) is at the centre of the figure-eight.
  const Eigen::Vector3d p0 = c.path_direction(0.0);
  EXPECT_NEAR(std::asin(p0.z()) / kDeg, 30.0, 1e-9);
  // Heading: a nose towards +z at azimuth 0 is chi = 0; towards +y is +90 deg.
  const Eigen::Vector3d pos(50, 0, 50);
  EXPECT_NEAR(vk::heading(pos, Eigen::Vector3d(1, 0, -1).normalized()), 0.0, 1e-12);
  EXPECT_NEAR(vk::heading(pos, Eigen::Vector3d(0, -1, 0)) / kDeg, 90.0, 1e-9);
}

class KiteCosim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { daemon_ = std::make_unique<Daemon>(); }
  static void TearDownTestSuite() { daemon_.reset(); }
  static std::unique_ptr<Daemon> daemon_;
};
std::unique_ptr<Daemon> KiteCosim::daemon_;

// KITE.md: the parked kite (u = 0) settles where tan(beta) = (L - m g) / D, L and D the
// vertical and horizontal aerodynamic force (pressure plus parasitic drag), with the tension
// |F - m g| (README: elevation 77.08 deg against 77.92, 1.1% below it, tension 351.0 N against
// 351.6 N). The elevation difference is the tether's sag: the top segment, which the kite's
// force pulls on, lies along the balance of the top node (kite plus half a segment) to 0.05%.
TEST_F(KiteCosim, ParkedKiteMatchesTheForceBalance) {
  vk::CosimOptions o = test_options();
  o.steering = vk::Steering::kParked;
  o.initial_elevation_deg = 65.0;
  o.start_at_equilibrium = false;  // start away from it, released at once
  o.hold_time = 0.0;
  vortexd::client::Client client(client_options(*daemon_));
  vk::Cosimulation sim(client, o);
  sim.run_until(12.0);
  const vk::Sample s = sim.sample();
  const double g = 9.81, m = 6.0;
  const Eigen::Vector3d F = s.aero_force + s.parasitic_drag;
  const double L = F.z(), D = F.x();
  const double beta_balance = std::atan((L - m * g) / D);
  const double tension_balance = std::hypot(L - m * g, D);
  // The top segment and the balance of its node (mass node_mass(N): the kite and half a
  // segment of line).
  const vortexd::tether::Tether& line = sim.system().tether();
  const int N = line.segments();
  const Eigen::Vector3d top = line.position(sim.state(), N) - line.position(sim.state(), N - 1);
  const double beta_top = std::atan2(top.z(), std::hypot(top.x(), top.y()));
  const double beta_node = std::atan((L - line.node_mass(N) * g) / D);
  std::printf("parked: elevation %.3f deg (balance %.3f, %.3f%%), tension %.1f N (balance %.1f, "
              "%.3f%%), top segment %.4f deg (node balance %.4f, %.4f%%), speed %.3f m/s\n",
              s.elevation / kDeg, beta_balance / kDeg,
              100 * (s.elevation - beta_balance) / beta_balance, s.tension_kite, tension_balance,
              100 * (s.tension_kite - tension_balance) / tension_balance, beta_top / kDeg,
              beta_node / kDeg, 100 * (beta_top - beta_node) / beta_node, s.velocity.norm());
  EXPECT_LT(s.velocity.norm(), 0.1);  // settled (0.06 m/s)
  // Measured: -1.058%, -0.224%, -0.036% (the order before ode_before_aero: -1.073%, -0.148%,
  // -0.051%). The kite still moves at 0.06 m/s: its force carries the added-mass reaction
  // (B_zz ~ 50 kg) to that slow swing, which the static balance leaves out.
  EXPECT_LT(s.elevation, beta_balance);  // the sag lowers the kite
  EXPECT_NEAR(s.elevation, beta_balance, 0.012 * beta_balance);
  EXPECT_NEAR(s.tension_kite, tension_balance, 0.003 * tension_balance);
  EXPECT_NEAR(beta_top, beta_node, 0.001 * beta_node);
  EXPECT_GT(s.elevation, 65.0 * kDeg + 0.05);  // it did move to the balance (about 77 deg)
  EXPECT_LT(std::abs(s.position.y()), 1e-8);   // symmetric (measured 2e-10 m)
}

// u -> -u gives the mirror image (y -> -y, yaw -> -yaw), step for step (README: over 3 s,
// positions and yaw to 1e-6 of the final excursion, the kite tension to 2e-6). The two runs
// differ by rounding only: the mesh is mirror symmetric, the sums are not taken in mirror
// order.
TEST_F(KiteCosim, OppositeSteeringMirrorsTheTrajectory) {
  vk::CosimOptions o = test_options();
  o.steering = vk::Steering::kConstant;
  o.constant_u = 0.4;
  const auto a = run(*daemon_, o, 3.0);
  o.constant_u = -0.4;
  const auto b = run(*daemon_, o, 3.0);
  ASSERT_EQ(a.size(), b.size());
  const vk::Sample &sa = a.back(), &sb = b.back();
  EXPECT_GT(std::abs(sa.position.y()), 2.0);  // it did turn away (9.4 m)
  const double y_scale = std::abs(sa.position.y()), yaw_scale = std::abs(sa.yaw);
  double position = 0, yaw = 0, tension = 0;  // the largest relative deviations
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].t, b[i].t) << i;
    const Eigen::Vector3d mirrored(b[i].position.x(), -b[i].position.y(), b[i].position.z());
    position = std::max(position, (a[i].position - mirrored).cwiseAbs().maxCoeff() / y_scale);
    yaw = std::max(yaw, std::abs(a[i].yaw + b[i].yaw) / yaw_scale);
    tension = std::max(tension, std::abs(a[i].tension_kite - b[i].tension_kite) / a[i].tension_kite);
  }
  std::printf("mirror: end y %.6f / %.6f m, yaw %.6f / %.6f rad, %zu steps; largest deviation: "
              "position %.2e |y|, yaw %.2e |yaw|, tension %.2e\n",
              sa.position.y(), sb.position.y(), sa.yaw, sb.yaw, a.size(), position, yaw, tension);
  // Measured: 9.8e-7, 7.8e-7, 1.6e-6 (1.9e-7, 2.1e-7, 3.7e-6 before the wake's joins behind the
  // young rows, wake.h: their dphi/dt correction is one more iterative solve per step, converged
  // to the solver's tolerance, not to rounding).
  EXPECT_LT(position, 2e-6);
  EXPECT_LT(yaw, 2e-6);
  EXPECT_LT(tension, 5e-6);
}

// Halving h1 changes the mean tension and speed by less than 0.25 % (README: 0.04 % and
// 0.19 %).
TEST_F(KiteCosim, HalvingTheLargestStepChangesMeansByLessThanAQuarterPercent) {
  vk::CosimOptions o = test_options();
  o.steering = vk::Steering::kConstant;
  o.constant_u = 0.4;
  const auto a = run(*daemon_, o, 3.0);
  o.master.h1 = 2.5e-3;
  const auto b = run(*daemon_, o, 3.0);
  auto tension = [](const vk::Sample& s) { return s.tension_kite; };
  auto speed = [](const vk::Sample& s) { return s.velocity.norm(); };
  const double ta = mean_after(a, 0.5, tension), tb = mean_after(b, 0.5, tension);
  const double va = mean_after(a, 0.5, speed), vb = mean_after(b, 0.5, speed);
  std::printf("h1 5e-3 / 2.5e-3: mean tension %.2f / %.2f N (%.3f%%), mean speed %.4f / %.4f m/s (%.3f%%)\n",
              ta, tb, 100 * (tb - ta) / ta, va, vb, 100 * (vb - va) / va);
  EXPECT_GT(va, 3.0);  // it flies
  // Measured: -0.042 %, -0.189 % (the order before ode_before_aero: -0.132 %, -0.170 %).
  EXPECT_LT(std::abs(tb - ta) / ta, 0.0025);
  EXPECT_LT(std::abs(vb - va) / va, 0.0025);
}

// The session's clock and its kinematics agree (cosimulation.h, "Coupling order"): a rejected
// step's halved retries hand the session proportionally smaller motions, so no step goes down
// to h0, and the session's raw pressure force stays of the flight's size. The order before
// forced 38 steps to h0 in the first 20 s of this flight (raw forces up to 2e6 N there).
TEST_F(KiteCosim, RejectedStepsDoNotFallToH0AndTheRawLoadsStayBounded) {
  vk::CosimOptions o = test_options();
  o.steering = vk::Steering::kPath;
  vortexd::client::Client client(client_options(*daemon_));
  vk::Cosimulation sim(client, o);
  double largest = 0.0;
  long forced = 0;
  sim.run_until(14.0, [&](const vk::Sample& s) {
    largest = std::max(largest, s.aero_force.norm());
    if (s.t > 1e-3 && s.h <= o.master.h0 && s.rejections > 0) ++forced;
  });
  const auto& stats = sim.master().stats();
  std::printf(
      "14 s flight: %ld accepted, %ld rejected, %ld forced at h0, largest raw force %.0f N\n",
      stats.accepted, stats.rejected, stats.forced_at_h0, largest);
  EXPECT_EQ(stats.forced_at_h0, 0);
  EXPECT_EQ(forced, 0);
  EXPECT_LT(largest, 2e4);       // the flight's forces are 2-7 kN
  EXPECT_GT(stats.rejected, 0);  // the linearity test did reject steps: the halvings happened
}

// A run in which every step is first rejected once (all three simulators restored) gives the
// same trajectory, bit for bit, as one without rejections.
TEST_F(KiteCosim, ForcedRejectionsGiveTheSameTrajectoryBitForBit) {
  vk::CosimOptions o = test_options();
  o.steering = vk::Steering::kPath;
  o.hold_time = 0.1;
  const auto a = run(*daemon_, o, 0.4);
  o.master.force_reject = [](int, int attempt) { return attempt == 0; };
  const auto b = run(*daemon_, o, 0.4);
  ASSERT_EQ(a.size(), b.size());
  int rejected = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].t, b[i].t) << i;
    ASSERT_EQ(a[i].position, b[i].position) << i;
    ASSERT_EQ(a[i].velocity, b[i].velocity) << i;
    ASSERT_EQ(a[i].yaw_rate, b[i].yaw_rate) << i;
    ASSERT_EQ(a[i].u, b[i].u) << i;
    ASSERT_EQ(a[i].aero_force, b[i].aero_force) << i;
    rejected += b[i].rejections - a[i].rejections;
  }
  EXPECT_GE(rejected, static_cast<int>(a.size()));
  EXPECT_NE(a.back().u, 0.0);  // the controller was steering
}
