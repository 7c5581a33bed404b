// Tests of the kite-tether ODE (tether/include/vortexd/tether/kite.h): frame, angular velocity,
// parasitic drag, the added-mass system.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>
#include <random>

#include "vortexd/tether/kite.h"

namespace vt = vortexd::tether;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

vt::KiteSystem make_system(int segments = 10) {
  vt::TetherParams p;
  p.segments = segments;
  return vt::KiteSystem(p, vt::KiteParams{});
}

// A state off the straight line, with non-zero velocities and yaw rate.
Eigen::VectorXd moving_state(const vt::KiteSystem& s, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd y = s.straight_state(40 * kDeg, 15 * kDeg, 100.0, 0.3);
  const int N = s.tether().segments();
  for (int i = 0; i < 3 * N; ++i) y(i) += 0.5 * u(rng);
  for (int i = 3 * N; i < 6 * N; ++i) y(i) = 5.0 * u(rng);
  y(s.yaw_rate_index()) = 0.7;
  return y;
}

Eigen::Vector3d vee(const Eigen::Matrix3d& W) {
  return 0.5 * Eigen::Vector3d(W(2, 1) - W(1, 2), W(0, 2) - W(2, 0), W(1, 0) - W(0, 1));
}

}  // namespace

TEST(KiteSystem, KiteMassSitsOnTheTopNode) {
  vt::TetherParams p;
  p.end_mass = 99.0;  // replaced by the kite's mass
  const vt::KiteSystem s(p, vt::KiteParams{});
  EXPECT_DOUBLE_EQ(s.tether().node_mass(10), 0.5 * 0.011 * 10.0 + 6.0);
  EXPECT_EQ(s.state_size(), 62);
}

TEST(KiteSystem, ZeroYawIsNoseUpWithHorizontalSpan) {
  const vt::KiteSystem s = make_system();
  const double beta = 60 * kDeg;
  const Eigen::VectorXd y = s.straight_state(beta, 0.0, 100.0);
  const vt::KiteFrame f = s.frame(y);
  EXPECT_NEAR((f.y_b - Eigen::Vector3d(std::cos(beta), 0, std::sin(beta))).norm(), 0, 1e-12);
  // The nose (-x_b) points towards the zenith side: +z and upwind (-x).
  const Eigen::Vector3d nose = -f.x_b;
  EXPECT_NEAR((nose - Eigen::Vector3d(-std::sin(beta), 0, std::cos(beta))).norm(), 0, 1e-12);
  EXPECT_NEAR(f.z_b.z(), 0.0, 1e-12);  // span horizontal
  EXPECT_NEAR((f.R.transpose() * f.R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(f.R.determinant(), 1.0, 1e-12);
  // Positive yaw turns the nose to the right seen from the anchor (-y when looking downwind).
  Eigen::VectorXd yawed = y;
  yawed(s.yaw_index()) = 0.2;
  EXPECT_LT((-s.frame(yawed).x_b).y(), 0.0);
}

// omega = y_b x dy_b/dt + r y_b and d psi/dt = r - tau make the body axes rotate with exactly
// omega: the finite-difference rotation rate of R along the ODE's own direction field.
TEST(KiteSystem, AngularVelocityIsTheRotationRateOfTheFrame) {
  const vt::KiteSystem s = make_system();
  for (unsigned seed : {1u, 2u, 3u}) {
    const Eigen::VectorXd y = moving_state(s, seed);
    Eigen::VectorXd ydot;
    s.rhs(0.0, y, ydot);
    const double eps = 1e-6;
    const Eigen::Matrix3d Rp = s.frame(y + eps * ydot).R, Rm = s.frame(y - eps * ydot).R;
    const Eigen::Matrix3d Rdot = (Rp - Rm) / (2 * eps);
    const vt::KiteFrame f = s.frame(y);
    const Eigen::Vector3d omega_fd = vee(Rdot * f.R.transpose());
    EXPECT_NEAR((omega_fd - f.omega).norm(), 0.0, 1e-6 * (1 + f.omega.norm())) << "seed " << seed;
    EXPECT_NEAR(f.omega.dot(f.y_b), y(s.yaw_rate_index()), 1e-12);
  }
}

TEST(KiteSystem, ParasiticDragFollowsTheApparentWind) {
  const vt::KiteSystem s = make_system();
  Eigen::VectorXd y = s.straight_state(30 * kDeg, 0.0, 100.0);
  const int N = 10;
  y.segment<3>(3 * N + 3 * (N - 1)) = Eigen::Vector3d(0, 20, 0);  // kite flying crosswind
  const Eigen::Vector3d va(6, -20, 0);
  const Eigen::Vector3d expected = 0.5 * 1.225 * 0.1 * 18.17 * va.norm() * va;
  EXPECT_NEAR((s.parasitic_drag(y) - expected).norm(), 0.0, 1e-9 * expected.norm());
}

// With an added-mass matrix B the accelerations solve the 7 x 7 system of the header.
TEST(KiteSystem, AddedMassSystemIsSolved) {
  vt::KiteSystem s = make_system();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  vt::KiteSystem::AddedMass B;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 7; ++j) B(i, j) = 3.0 * u(rng);
  B(1, 4) += 50.0;  // the large normal added mass of the kite
  B(3, 6) += 30.0;  // and its yaw inertia
  s.set_added_mass(B);
  s.set_aerodynamic_load(Eigen::Vector3d(100, -50, 400), 12.0);
  const Eigen::VectorXd y = moving_state(s, 4);
  Eigen::VectorXd ydot, plain;
  s.rhs(0.0, y, ydot);
  vt::KiteSystem s0 = make_system();
  s0.set_aerodynamic_load(Eigen::Vector3d(100, -50, 400), 12.0);
  s0.rhs(0.0, y, plain);  // B = 0: the forces per node are mass * acceleration
  const int N = 10, top = 3 * N + 3 * (N - 1), below = top - 3;
  const double mb = s.tether().node_mass(N - 1), mt = s.tether().node_mass(N);
  Eigen::Matrix<double, 7, 1> qdot;
  qdot << ydot.segment<3>(below), ydot.segment<3>(top), ydot(s.yaw_rate_index());
  // Rows: m_{N-1} a_{N-1} = F_{N-1}; m_N a_N + B_F qdot = F_N; I r' + B_M qdot = M.
  EXPECT_NEAR((mb * qdot.head<3>() - mb * plain.segment<3>(below)).norm(), 0, 1e-9);
  const Eigen::Vector4d lhs =
      (Eigen::Vector4d() << mt * qdot.segment<3>(3), 5.0 * qdot(6)).finished() + B * qdot;
  const Eigen::Vector4d rhs =
      (Eigen::Vector4d() << mt * plain.segment<3>(top), 5.0 * plain(s.yaw_rate_index())).finished();
  EXPECT_NEAR((lhs - rhs).norm(), 0.0, 1e-9 * rhs.norm());
  // Every other component is the plain model's.
  Eigen::VectorXd diff = ydot - plain;
  diff.segment<3>(below).setZero();
  diff.segment<3>(top).setZero();
  diff(s.yaw_rate_index()) = 0;
  EXPECT_EQ(diff.cwiseAbs().maxCoeff(), 0.0);
}

TEST(KiteSystem, RefusesASingularEffectiveMass) {
  vt::KiteSystem s = make_system();
  vt::KiteSystem::AddedMass B = vt::KiteSystem::AddedMass::Zero();
  B(3, 6) = -5.0;  // cancels the yaw inertia
  EXPECT_THROW(s.set_added_mass(B), std::invalid_argument);
  B(3, 6) = std::nan("");
  EXPECT_THROW(s.set_added_mass(B), std::invalid_argument);
}

// The accessors of the state vector follow the layout of tether.h and kite.h: positions of
// nodes 1..N, their velocities, then psi and r.
TEST(KiteSystem, StateAccessorsFollowTheDocumentedLayout) {
  const vt::KiteSystem s = make_system();
  const vt::Tether& line = s.tether();
  const int N = 10;
  Eigen::VectorXd y = Eigen::VectorXd::LinSpaced(s.state_size(), 1.0, s.state_size());
  for (int i = 1; i <= N; ++i) {
    EXPECT_EQ(line.position_offset(i), 3 * (i - 1));
    EXPECT_EQ(line.velocity_offset(i), 3 * N + 3 * (i - 1));
    EXPECT_EQ(line.position(y, i), y.segment<3>(3 * (i - 1)));
    EXPECT_EQ(line.velocity(y, i), y.segment<3>(3 * N + 3 * (i - 1)));
  }
  EXPECT_EQ(s.yaw(y), y(6 * N));
  EXPECT_EQ(s.yaw_rate(y), y(6 * N + 1));
  line.mutable_velocity(y, N) = Eigen::Vector3d(-1, -2, -3);
  EXPECT_EQ(y.segment<3>(3 * N + 3 * (N - 1)), Eigen::Vector3d(-1, -2, -3));
  EXPECT_THROW(line.mutable_velocity(y, 0), std::out_of_range);
  EXPECT_THROW(line.mutable_velocity(y, N + 1), std::out_of_range);
}

// q = (v_{N-1}, v_N, r), and y changed by dq in exactly those components.
TEST(KiteSystem, GeneralisedVelocityOfTheAddedMass) {
  const vt::KiteSystem s = make_system();
  const Eigen::VectorXd y0 = moving_state(s, 3);
  const vt::KiteSystem::GeneralisedVelocity q = s.generalised_velocity(y0);
  EXPECT_EQ(q.head<3>(), s.tether().velocity(y0, 9));
  EXPECT_EQ(q.segment<3>(3), s.velocity(y0));
  EXPECT_EQ(q(6), 0.7);
  vt::KiteSystem::GeneralisedVelocity dq;
  dq << 1, 2, 3, 4, 5, 6, 7;
  Eigen::VectorXd y = y0;
  s.add_to_generalised_velocity(y, dq);
  EXPECT_NEAR((s.generalised_velocity(y) - q - dq).cwiseAbs().maxCoeff(), 0.0, 1e-14);
  Eigen::VectorXd changed = y - y0;
  changed.segment<6>(s.tether().velocity_offset(9)).setZero();
  changed(s.yaw_rate_index()) = 0;
  EXPECT_EQ(changed.cwiseAbs().maxCoeff(), 0.0);
  // N = 1: node 0 is the anchor (v = 0), and the v_{N-1} part of dq is ignored.
  const vt::KiteSystem one = make_system(1);
  Eigen::VectorXd y1 = one.straight_state(40 * kDeg, 0.0, 100.0);
  one.add_to_generalised_velocity(y1, dq);
  const vt::KiteSystem::GeneralisedVelocity q1 = one.generalised_velocity(y1);
  EXPECT_EQ(q1.head<3>(), Eigen::Vector3d::Zero());
  EXPECT_EQ(q1.segment<3>(3), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(q1(6), 7.0);
}
