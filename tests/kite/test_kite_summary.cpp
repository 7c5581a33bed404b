// vortexd-kite's outputs without a daemon: the flight statistics and Loyd's figures of
// summary.txt (vortexd/kite/summary.h) on synthetic samples with hand-computed values, and the
// column table of kite.csv (vortexd/kite/kite_csv.h).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "vortexd/kite/kite_csv.h"
#include "vortexd/kite/summary.h"

namespace vk = vortexd::kite;

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
const Eigen::Vector3d kWind(6.0, 0.0, 0.0);

/// A kite flying crosswind at (0, -8, 0) m/s in a 6 m/s wind: apparent wind (6, 8, 0), 10 m/s,
/// e_a = (0.6, 0.8, 0). The total force F = D e_a + L z with D = 10 N (2 of them parasitic) and
/// L = 50 N.
vk::Sample crosswind(double t, double h) {
  vk::Sample s;
  s.t = t;
  s.h = h;
  s.velocity = Eigen::Vector3d(0, -8, 0);
  s.parasitic_drag = Eigen::Vector3d(1.2, 1.6, 0);  // 2 N along e_a
  s.aero_force = Eigen::Vector3d(6, 8, 50) - s.parasitic_drag;
  s.elevation = 60 * kDeg;
  s.tension_kite = 100;
  s.tension_anchor = 90;
  return s;
}

}  // namespace

TEST(FlightStatistics, MeansAreWeightedByTheStepOverTheSamplesAfterFrom) {
  vk::FlightStatistics st(1.0, kWind);
  vk::Sample s = crosswind(0.5, 0.5);
  s.tension_kite = 1000;  // before `from`: left out
  st.add(s);
  s = crosswind(1.0, 0.5);
  s.tension_kite = 1000;  // at `from`: left out too (t > from only)
  st.add(s);
  s = crosswind(1.5, 0.5);
  s.tension_kite = 100;
  s.tension_anchor = 60;
  st.add(s);
  s = crosswind(2.5, 1.0);
  s.tension_kite = 200;
  s.tension_anchor = 90;
  st.add(s);
  EXPECT_DOUBLE_EQ(st.duration(), 1.5);
  EXPECT_DOUBLE_EQ(st.mean_tension_kite(), (0.5 * 100 + 1.0 * 200) / 1.5);
  EXPECT_DOUBLE_EQ(st.mean_tension_anchor(), 80.0);
  EXPECT_DOUBLE_EQ(st.mean_speed(), 8.0);
  EXPECT_DOUBLE_EQ(st.mean_elevation(), 60 * kDeg);
  EXPECT_DOUBLE_EQ(st.from(), 1.0);
}

TEST(FlightStatistics, LiftAndDragAreTakenAgainstTheApparentWindWithTheParasiticDrag) {
  vk::FlightStatistics st(0.0, kWind);
  st.add(crosswind(0.1, 0.1));
  st.add(crosswind(0.2, 0.1));
  EXPECT_NEAR(st.mean_apparent_speed(), 10.0, 1e-12);
  EXPECT_NEAR(st.mean_drag(), 10.0, 1e-12);
  EXPECT_NEAR(st.mean_lift(), 50.0, 1e-12);
  EXPECT_NEAR(st.lift_over_drag(), 5.0, 1e-12);
  // Without the parasitic drag the drag would be 8 N: it is counted.
  vk::Sample s = crosswind(0.1, 0.1);
  s.parasitic_drag.setZero();
  vk::FlightStatistics pressure_only(0.0, kWind);
  pressure_only.add(s);
  EXPECT_NEAR(pressure_only.mean_drag(), 8.0, 1e-12);
}

TEST(FlightStatistics, LoydFiguresOfAKnownFlight) {
  vk::FlightStatistics st(0.0, kWind);
  for (int i = 1; i <= 10; ++i) st.add(crosswind(0.1 * i, 0.1));
  const double rho = 1.2, S = 10.0;
  const vk::LoydFigures l = vk::loyd_figures(st, 6.0, rho, S);
  EXPECT_NEAR(l.elevation, 60 * kDeg, 1e-12);
  EXPECT_NEAR(l.lift_over_drag, 5.0, 1e-12);
  // v_L = (L/D) v_w cos(beta) = 5 * 6 * 0.5.
  EXPECT_NEAR(l.speed, 15.0, 1e-12);
  EXPECT_NEAR(l.apparent_speed, 10.0, 1e-12);
  // C_R = hypot(50, 10) / (0.5 * 1.2 * 10 * 10^2) = sqrt(2600) / 600.
  EXPECT_NEAR(l.resultant_coefficient, std::sqrt(2600.0) / 600.0, 1e-14);
  // T_L = 0.5 rho S C_R (v_w cos(beta))^2 (1 + (L/D)^2) = 6 * C_R * 9 * 26 = 2.34 sqrt(2600).
  EXPECT_NEAR(l.tension, 2.34 * std::sqrt(2600.0), 1e-10);
}

TEST(FlightStatistics, EmptyStatisticsGiveNaNAndNoCrossTrack) {
  vk::FlightStatistics st(5.0, kWind);
  vk::Sample s = crosswind(1.0, 0.1);
  s.cross_track = 0.3;  // before `from`: not counted
  st.add(s);
  EXPECT_TRUE(std::isnan(st.mean_speed()));
  EXPECT_EQ(st.max_cross_track(), 0.0);
  const vk::LoydFigures l = vk::loyd_figures(st, 6.0, 1.2, 10.0);
  EXPECT_TRUE(std::isnan(l.speed));
  EXPECT_TRUE(std::isnan(l.tension));
}

TEST(FlightStatistics, LargestCrossTrackAfterFrom) {
  vk::FlightStatistics st(1.0, kWind);
  const double xt[] = {0.5, 0.02, 0.07, 0.03};  // the first one is before `from`
  for (int i = 0; i < 4; ++i) {
    vk::Sample s = crosswind(0.5 + 0.5 * i, 0.5);
    s.cross_track = xt[i];
    st.add(s);
  }
  EXPECT_EQ(st.max_cross_track(), 0.07);
}

TEST(FlightStatistics, LapsStartWhereThePathParameterPassesAMultipleOfTwoPi) {
  // s = 2 pi (t - 0.1) / 8: a lap of 8 s, passing 2 pi k at t = 8.1, 16.1, 24.1. Samples every
  // 0.25 s (exact in binary) from t = 0.25 to 30 s: laps start at the samples after those.
  vk::FlightStatistics st(20.0, kWind);  // laps count before `from` too
  for (int i = 1; i <= 120; ++i) {
    vk::Sample s = crosswind(0.25 * i, 0.25);
    s.path_s = 2 * kPi * (s.t - 0.1) / 8.0;
    st.add(s);
  }
  ASSERT_EQ(st.lap_times().size(), 3u);
  EXPECT_EQ(st.lap_times()[0], 8.25);
  EXPECT_EQ(st.lap_times()[1], 16.25);
  EXPECT_EQ(st.lap_times()[2], 24.25);
  EXPECT_EQ(vk::path_period(st.lap_times()), 8.0);
  // Going back along the path starts no lap.
  vk::Sample back = crosswind(30.25, 0.25);
  back.path_s = 0.0;
  st.add(back);
  EXPECT_EQ(st.lap_times().size(), 3u);
}

TEST(FlightStatistics, PathPeriodNeedsTwoLaps) {
  EXPECT_DOUBLE_EQ(vk::path_period({2.0, 5.0, 8.5, 11.0}), 3.0);
  EXPECT_TRUE(std::isnan(vk::path_period({4.0})));
  EXPECT_TRUE(std::isnan(vk::path_period({})));
}

TEST(Summary, TextOfAKnownFlight) {
  vk::FlightStatistics st(0.0, kWind);
  for (int i = 1; i <= 10; ++i) st.add(crosswind(0.1 * i, 0.1));
  vk::RunReport run;
  run.simulated_time = 1.0;
  run.wall_time = 4.0;
  run.setup_time = 0.5;
  run.master.accepted = 10;
  run.master.rejected = 2;
  run.master.h_min = 1e-6;
  run.master.h_max = 5e-3;
  run.timing.aero_solver = 1.0;
  run.timing.aero_rpc = 3.0;
  run.timing.cvode = 0.5;
  run.timing.steps_attempted = 12;
  const std::string text = vk::summary_text(st, vk::loyd_figures(st, 6.0, 1.2, 10.0), run);
  const std::string expected =
      "simulated time          1.000 s\n"
      "statistics over         t > 0.0 s\n"
      "mean kite speed         8.00 m/s\n"
      "Loyd speed (L/D) v_w cos(beta) 15.00 m/s  (L/D 5.00 incl. C_D0, mean elevation 60.0 deg)\n"
      "mean tension at kite    100.0 N\n"
      "mean tension at anchor  90.0 N\n"
      "Loyd tension            119.3 N  (C_R 0.085)\n"
      "mean apparent wind      10.00 m/s\n"
      "path period             nan s  (0 laps started)\n"
      "max cross-track error   0.00 deg\n"
      "accepted steps          10\n"
      "rejected attempts       2  (forced at h0: 0)\n"
      "step size range         1e-06 .. 0.005 s\n"
      "wall time               4.00 s  (4.000 s per simulated s; setup 0.50 s)\n"
      "  panel method (daemon) 1.00 s  (25.0%)\n"
      "  gRPC + session layer  2.00 s  (50.0%)\n"
      "  CVODE                 0.50 s  (12.5%)\n"
      "  rest (master, output) 0.50 s\n"
      "aero steps attempted    12\n";
  EXPECT_EQ(text, expected);
}

// The header of kite.csv as vortexd-kite has always written it (plot_kite.py reads it).
TEST(KiteCsv, HeaderNamesAndOrder) {
  std::ostringstream os;
  vk::write_csv_header(os);
  EXPECT_EQ(os.str(),
            "t,h,rejections,x,y,z,vx,vy,vz,speed,elevation_deg,azimuth_deg,yaw_deg,yaw_rate,"
            "heading_deg,u,u_command,Fx,Fy,Fz,Mx,My,Mz,Dpx,Dpy,Dpz,tension_kite,tension_anchor,"
            "apparent_speed,aoa_deg,cross_track_deg,iterations\n");
  for (const vk::CsvColumn& c : vk::csv_columns()) EXPECT_STRNE(c.unit, "") << c.name;
}

TEST(KiteCsv, RowOfAKnownSample) {
  vk::Sample s;
  s.t = 1.25;
  s.h = 1e-6;
  s.rejections = 3;
  s.position = Eigen::Vector3d(50, -1.5, 86.6025403784);
  s.velocity = Eigen::Vector3d(3, 4, 12);  // speed 13
  s.elevation = 60 * kDeg;
  s.azimuth = -30 * kDeg;
  s.yaw = 90 * kDeg;
  s.yaw_rate = -0.5;
  s.heading = 180 * kDeg;
  s.u = 0.25;
  s.u_command = -1;
  s.aero_force = Eigen::Vector3d(100, 200, 300);
  s.aero_moment = Eigen::Vector3d(-1, -2, -3);
  s.parasitic_drag = Eigen::Vector3d(0.5, 0, -0.5);
  s.tension_kite = 351.0123456789;
  s.tension_anchor = 350;
  s.apparent_speed = 10;
  s.angle_of_attack = 45 * kDeg;
  s.cross_track = 1 * kDeg;
  s.solver_iterations = 123456;
  std::ostringstream os;
  os.precision(vk::kCsvPrecision);
  vk::write_csv_row(os, s);
  EXPECT_EQ(os.str(),
            "1.25,1e-06,3,50,-1.5,86.6025404,3,4,12,13,60,-30,90,-0.5,180,0.25,-1,100,200,300,"
            "-1,-2,-3,0.5,0,-0.5,351.012346,350,10,45,1,123456\n");
  EXPECT_EQ(vk::csv_columns().size(), 32u);
}
