// Airfoil sections: NACA 4-digit geometry, .dat parsing (Selig, Lednicer), re-panelling.
#include "vortexd/panel/airfoil.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace vp = vortexd::panel;

namespace {

const std::string kClarkY = VORTEXD_SHARED_DIR "/data/clark-y.dat";

/// Thickness y_upper - y_lower at the paired points of a panel-layout section, and where.
struct Extremum {
  double value = -1e300, x = 0.0;
};

Extremum max_thickness(const vp::Airfoil& a) {
  const int n = static_cast<int>(a.points.size()), m = n / 2;
  Extremum e;
  for (int k = 1; k < m; ++k) {
    const double t = a.points[k].y() - a.points[n - k].y();
    if (t > e.value) e = {t, 0.5 * (a.points[k].x() + a.points[n - k].x())};
  }
  return e;
}

Extremum max_camber(const vp::Airfoil& a) {
  const int n = static_cast<int>(a.points.size()), m = n / 2;
  Extremum e;
  for (int k = 1; k < m; ++k) {
    const double c = 0.5 * (a.points[k].y() + a.points[n - k].y());
    if (c > e.value) e = {c, 0.5 * (a.points[k].x() + a.points[n - k].x())};
  }
  return e;
}

/// Runs f, expects std::runtime_error, returns its message.
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::runtime_error thrown";
  return {};
}

vp::Airfoil parse(const std::string& text, const std::string& source = "test.dat") {
  std::istringstream in(text);
  return vp::parse_dat(in, source);
}

}  // namespace

TEST(Naca4, Naca0012ThicknessSymmetryAndLayout) {
  const vp::Airfoil a = vp::naca4("0012", 200);
  ASSERT_EQ(a.points.size(), 200u);
  EXPECT_EQ(a.name, "NACA 0012");
  const int m = 100;
  EXPECT_EQ(a.points[0], Eigen::Vector2d(1.0, 0.0));  // closed trailing edge, stored once
  EXPECT_EQ(a.points[m], Eigen::Vector2d(0.0, 0.0));  // leading edge
  for (int k = 1; k < m; ++k) {
    EXPECT_DOUBLE_EQ(a.points[k].x(), a.points[200 - k].x()) << k;
    EXPECT_NEAR(a.points[k].y(), -a.points[200 - k].y(), 1e-15) << k;
    EXPECT_GT(a.points[k].y(), 0.0) << k;
    EXPECT_LT(a.points[k].x(), a.points[k - 1].x()) << "upper x decreases towards the LE, " << k;
    // Cosine stations.
    EXPECT_NEAR(a.points[k].x(), 0.5 * (1 - std::cos(std::numbers::pi * (m - k) / m)), 1e-15);
  }
  // The closed-TE thickness polynomial vanishes at x = 1.
  EXPECT_NEAR(a.points[1].y(), 0.0, 2e-4);
  const Extremum t = max_thickness(a);
  EXPECT_NEAR(t.value, 0.12, 1e-3);
  EXPECT_NEAR(t.x, 0.30, 0.02);
  // Counter-clockwise; area of NACA 00tt is 0.68488... t (closed-TE coefficients) up to the
  // polygon's inscribed-area error.
  EXPECT_NEAR(vp::airfoil_area(a), 10 * 0.12 * (0.2969 * 2 / 3 - 0.1260 / 2 - 0.3516 / 3 +
                                                0.2843 / 4 - 0.1036 / 5),
              2e-4);
}

TEST(Naca4, Naca2412Camber) {
  const vp::Airfoil a = vp::naca4("2412", 160);
  ASSERT_EQ(a.points.size(), 160u);
  // Thickness normal to the camber line: the mid-point of a pair is the camber-line point.
  const Extremum c = max_camber(a);
  EXPECT_NEAR(c.value, 0.02, 1e-4);
  EXPECT_NEAR(c.x, 0.4, 0.02);
  const Extremum t = max_thickness(a);
  EXPECT_NEAR(t.value, 0.12, 2e-3);
  // Camber lifts the upper surface more than it drops the lower one.
  EXPECT_GT(a.points[40].y(), -a.points[120].y());
  EXPECT_GT(vp::airfoil_area(a), 0.0);
  // Thickness laid off normal to the camber line: near the nose the upper surface reaches
  // slightly ahead of x = 0 (x_u = x - y_t sin(theta) < 0 for x below about 3e-4), seen once the
  // first station is that close.
  double min_x = 1.0;
  for (const auto& p : vp::naca4("2412", 400).points) min_x = std::min(min_x, p.x());
  EXPECT_LT(min_x, 0.0);
  EXPECT_GT(min_x, -1e-4);
}

TEST(Naca4, RejectsBadArguments) {
  EXPECT_THROW(vp::naca4("012", 24), std::invalid_argument);
  EXPECT_THROW(vp::naca4("00a2", 24), std::invalid_argument);
  EXPECT_THROW(vp::naca4("0000", 24), std::invalid_argument);
  EXPECT_THROW(vp::naca4("2012", 24), std::invalid_argument);  // camber without position
  EXPECT_THROW(vp::naca4("0012", 25), std::invalid_argument);
  EXPECT_THROW(vp::naca4("0012", 6), std::invalid_argument);
  EXPECT_NO_THROW(vp::naca4("0012", 8));
}

TEST(ParseDat, ClarkYLednicer) {
  const vp::Airfoil a = vp::read_dat(kClarkY);
  EXPECT_EQ(a.name, "CLARK Y AIRFOIL");
  // 61 upper + 61 lower points; the shared leading edge is kept once and the two trailing-edge
  // points (+-0.0006) are merged into their mid-point.
  ASSERT_EQ(a.points.size(), 61u + 61u - 2u);
  EXPECT_NEAR(a.points[0].x(), 1.0, 1e-12);
  EXPECT_NEAR(a.points[0].y(), 0.0, 1e-12);
  EXPECT_NEAR(a.points[1].x(), 0.99, 1e-12);  // upper surface, towards the LE
  EXPECT_NEAR(a.points[1].y(), 0.0029690, 1e-12);
  EXPECT_EQ(a.points[60], Eigen::Vector2d(0.0, 0.0));  // leading edge
  EXPECT_NEAR(a.points[61].y(), -0.0046700, 1e-12);  // lower surface, from the LE
  EXPECT_NEAR(a.points.back().x(), 0.99, 1e-12);
  EXPECT_GT(vp::airfoil_area(a), 0.0);
  // Upper point k and lower point 120 - k share their x station in this file.
  const Extremum t = max_thickness(a);
  EXPECT_NEAR(t.value, 0.117, 1.5e-3);
  EXPECT_GE(t.x, 0.26);
  EXPECT_LE(t.x, 0.32);
}

TEST(ParseDat, RepositoryCopyOfClarkYMatchesShared) {
  const vp::Airfoil a = vp::read_dat(kClarkY);
  const vp::Airfoil b = vp::read_dat(VORTEXD_SOURCE_DIR "/server/panel/data/clark-y.dat");
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) EXPECT_EQ(a.points[i], b.points[i]);
}

TEST(ParseDat, SeligFromStream) {
  // A diamond section, Selig order, with a finite trailing edge (closed at the mid-point).
  const vp::Airfoil a = parse(
      "  diamond test\n"
      "1.0  0.002\n"
      "0.5, 0.05\n"
      "0.0 0.0\r\n"
      "\n"
      "0.5 -0.05\n"
      "1.0 -0.002\n");
  EXPECT_EQ(a.name, "diamond test");
  ASSERT_EQ(a.points.size(), 4u);  // 5 given, the two TE points merged
  EXPECT_EQ(a.points[0], Eigen::Vector2d(1.0, 0.0));
  EXPECT_EQ(a.points[1], Eigen::Vector2d(0.5, 0.05));
  EXPECT_EQ(a.points[2], Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(a.points[3], Eigen::Vector2d(0.5, -0.05));
}

TEST(ParseDat, SeligOrderAndClosure) {
  const vp::Airfoil a = parse(
      "six points\n"
      "1.0 0.001\n0.6 0.06\n0.2 0.05\n0.0 0.0\n0.3 -0.04\n0.7 -0.02\n1.0 -0.001\n");
  ASSERT_EQ(a.points.size(), 6u);  // 7 given, TE merged
  EXPECT_EQ(a.points[0], Eigen::Vector2d(1.0, 0.0));
  EXPECT_EQ(a.points[1], Eigen::Vector2d(0.6, 0.06));
  EXPECT_EQ(a.points[3], Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(a.points[5], Eigen::Vector2d(0.7, -0.02));
  // Clockwise input (lower surface first) is turned round, keeping the TE first.
  const vp::Airfoil r = parse(
      "reversed\n"
      "1.0 -0.001\n0.7 -0.02\n0.3 -0.04\n0.0 0.0\n0.2 0.05\n0.6 0.06\n1.0 0.001\n");
  ASSERT_EQ(r.points.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(r.points[i], a.points[i]) << i;
}

TEST(ParseDat, MalformedInputNamesTheLine) {
  const std::string head = "name\n1.0 0.0\n0.5 0.05\n";
  std::string msg = error_of([&] { parse(head + "0.0 abc\n0.5 -0.05\n1 0\n", "bad.dat"); });
  EXPECT_NE(msg.find("bad.dat"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 4"), std::string::npos) << msg;
  EXPECT_NE(msg.find("non-numeric"), std::string::npos) << msg;

  msg = error_of([&] { parse(head + "0.0 0.0\nnan -0.05\n1 0\n"); });
  EXPECT_NE(msg.find("line 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("non-finite"), std::string::npos) << msg;

  msg = error_of([&] { parse(head + "0.0 0.0\n0.5 -0.05 7\n1 0\n"); });
  EXPECT_NE(msg.find("line 5"), std::string::npos) << msg;

  msg = error_of([&] { parse(head + "0.0 0.0\n"); });  // 3 points
  EXPECT_NE(msg.find("at least 5"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 4"), std::string::npos) << msg;

  msg = error_of([&] { parse(""); });
  EXPECT_FALSE(msg.empty());
}

TEST(ParseDat, LednicerCountMismatch) {
  const std::string body =
      "0.0 0.0\n0.5 0.05\n1.0 0.0\n"
      "\n"
      "0.0 0.0\n0.5 -0.05\n1.0 0.0\n";
  // Correct counts parse: 3 + 3 points, shared LE and TE -> 4 points.
  EXPECT_EQ(parse("led\n3. 3.\n\n" + body).points.size(), 4u);
  std::string msg = error_of([&] { parse("led\n3. 4.\n\n" + body, "led.dat"); });
  EXPECT_NE(msg.find("led.dat"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line 2"), std::string::npos) << msg;  // the header is named
  EXPECT_NE(msg.find("3 + 4"), std::string::npos) << msg;
  msg = error_of([&] { parse("led\n3. 2.\n\n" + body); });
  EXPECT_NE(msg.find("line 10"), std::string::npos) << msg;  // the first extra point
}

TEST(ReadDat, MissingFileNamesThePath) {
  const std::string msg = error_of([] { vp::read_dat("/nonexistent/foo.dat"); });
  EXPECT_NE(msg.find("/nonexistent/foo.dat"), std::string::npos) << msg;
}

TEST(Resample, ClarkYCosinePanels) {
  const vp::Airfoil raw = vp::read_dat(kClarkY);
  const vp::Airfoil a = vp::resample(raw, 18);
  ASSERT_EQ(a.points.size(), 18u);
  EXPECT_EQ(a.name, raw.name);
  const int m = 9;
  EXPECT_EQ(a.points[0], Eigen::Vector2d(1.0, 0.0));
  EXPECT_EQ(a.points[m], Eigen::Vector2d(0.0, 0.0));
  for (int k = 1; k < m; ++k) {
    const double x = 0.5 * (1 - std::cos(std::numbers::pi * (m - k) / m));
    EXPECT_NEAR(a.points[k].x(), x, 1e-15);
    EXPECT_NEAR(a.points[18 - k].x(), x, 1e-15);
    EXPECT_GT(a.points[k].y(), a.points[18 - k].y());
  }
  // A fine re-panelling keeps the table's thickness distribution and area.
  const vp::Airfoil fine = vp::resample(raw, 200);
  const Extremum t = max_thickness(fine);
  EXPECT_NEAR(t.value, 0.1171, 1e-3);
  EXPECT_GE(t.x, 0.26);
  EXPECT_LE(t.x, 0.32);
  // Area of the fine contour close to the raw table's.
  EXPECT_NEAR(vp::airfoil_area(fine), vp::airfoil_area(raw), 2e-4);
}

TEST(Resample, ReproducesDataPointsAndIsMonotone) {
  // Resampling a NACA 0012 contour to its own stations gives the same points back.
  const vp::Airfoil a = vp::naca4("0012", 40);
  const vp::Airfoil b = vp::resample(a, 40);
  ASSERT_EQ(b.points.size(), 40u);
  for (std::size_t i = 0; i < 40; ++i) EXPECT_NEAR((a.points[i] - b.points[i]).norm(), 0.0, 1e-14);
  // Monotone interpolation: no overshoot between data points of a coarse, kinked section.
  vp::Airfoil kinked;
  kinked.name = "kinked";
  kinked.points = {{1.0, 0.0}, {0.5, 0.1}, {0.45, 0.1}, {0.0, 0.0}, {0.5, -0.1}, {0.55, -0.1}};
  const vp::Airfoil k = vp::resample(kinked, 64);
  for (const auto& p : k.points) {
    EXPECT_LE(p.y(), 0.1 + 1e-15);
    EXPECT_GE(p.y(), -0.1 - 1e-15);
  }
}

TEST(Resample, NormalisesChordAndRejectsBadInput) {
  vp::Airfoil big = vp::naca4("0012", 24);
  for (auto& p : big.points) p = 2.0 * p + Eigen::Vector2d(3.0, 0.0);
  const vp::Airfoil a = vp::resample(big, 24);
  const vp::Airfoil ref = vp::naca4("0012", 24);
  for (std::size_t i = 0; i < 24; ++i) EXPECT_NEAR((a.points[i] - ref.points[i]).norm(), 0.0, 1e-14);

  EXPECT_THROW(vp::resample(ref, 23), std::invalid_argument);
  vp::Airfoil few{"few", {{1, 0}, {0, 0.1}, {0, -0.1}}};
  EXPECT_THROW(vp::resample(few, 24), std::runtime_error);
  vp::Airfoil loop{"loop", {{1, 0}, {0.5, 0.1}, {0.7, 0.12}, {0.2, 0.05}, {0, 0}, {0.5, -0.05}}};
  EXPECT_THROW(vp::resample(loop, 24), std::runtime_error);  // upper side not single-valued
}
