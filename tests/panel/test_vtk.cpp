// Tests of the legacy-VTK writer (vtk.h): header, geometry, cell data, round trip, errors.
#include "vortexd/panel/vtk.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Geometry>

namespace fs = std::filesystem;
namespace vp = vortexd::panel;
using vp::VtkField;
using Eigen::Vector3d;

namespace {

class VtkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("vortexd_test_vtk_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// A unit quad and a triangle sharing the edge 1-2: five points, two polygons.
const std::vector<Vector3d> kPoints = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0.5, 0.25}};
const std::vector<std::array<int, 4>> kPolygons = {{0, 1, 2, 3}, {1, 4, 2, -1}};

std::vector<std::string> read_lines(const std::string& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

std::vector<double> numbers(const std::string& line) {
  std::istringstream s(line);
  std::vector<double> v;
  double x;
  while (s >> x) v.push_back(x);
  return v;
}

// Index of the first line starting with prefix, or -1.
int find_line(const std::vector<std::string>& lines, const std::string& prefix) {
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (lines[i].rfind(prefix, 0) == 0) return static_cast<int>(i);
  return -1;
}

}  // namespace

TEST_F(VtkTest, WritesHeaderGeometryAndCellData) {
  const double pi = std::numbers::pi;
  std::vector<VtkField> fields = {
      {"cp", {-0.123456789012, 1.0e-7 * pi}, 1},
      {"velocity", {1.0, 2.0, 3.0, -4.5, 1e20 / 3.0, 0.0}, 3},
  };
  const std::string p = path("two.vtk");
  const std::size_t replaced = vp::write_vtk(p, kPoints, kPolygons, fields, "two panels\nof test");
  EXPECT_EQ(replaced, 0u);
  EXPECT_FALSE(fs::exists(p + ".tmp"));

  const auto lines = read_lines(p);
  ASSERT_GE(lines.size(), 5u);
  EXPECT_EQ(lines[0], "# vtk DataFile Version 3.0");
  EXPECT_EQ(lines[1], "two panels of test");  // one line
  EXPECT_EQ(lines[2], "ASCII");
  EXPECT_EQ(lines[3], "DATASET POLYDATA");
  EXPECT_EQ(lines[4], "POINTS 5 double");
  for (int i = 0; i < 5; ++i) {
    const auto v = numbers(lines[5 + i]);
    ASSERT_EQ(v.size(), 3u);
    for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(v[k], kPoints[i][k]);
  }
  EXPECT_EQ(lines[10], "POLYGONS 2 9");  // (1 + 4) + (1 + 3)
  EXPECT_EQ(lines[11], "4 0 1 2 3");
  EXPECT_EQ(lines[12], "3 1 4 2");
  EXPECT_EQ(lines[13], "CELL_DATA 2");
  EXPECT_EQ(lines[14], "SCALARS cp double 1");
  EXPECT_EQ(lines[15], "LOOKUP_TABLE default");
  for (int i = 0; i < 2; ++i) {
    const auto v = numbers(lines[16 + i]);
    ASSERT_EQ(v.size(), 1u);
    EXPECT_NEAR(v[0], fields[0].values[i], 1e-8 * std::abs(fields[0].values[i]));  // 9 digits
  }
  EXPECT_EQ(lines[18], "VECTORS velocity double");
  for (int i = 0; i < 2; ++i) {
    const auto v = numbers(lines[19 + i]);
    ASSERT_EQ(v.size(), 3u);
    for (int k = 0; k < 3; ++k) {
      const double expected = fields[1].values[3 * i + k];
      EXPECT_NEAR(v[k], expected, 1e-8 * std::abs(expected));
    }
  }
  EXPECT_EQ(lines.size(), 21u);
  EXPECT_EQ(lines[16], "-0.123456789");  // %.9g
}

TEST_F(VtkTest, WithoutFieldsThereIsNoCellData) {
  const std::string p = path("plain.vtk");
  vp::write_vtk(p, kPoints, kPolygons, {}, "plain");
  const auto lines = read_lines(p);
  EXPECT_EQ(find_line(lines, "CELL_DATA"), -1);
  EXPECT_EQ(lines.back(), "3 1 4 2");
}

TEST_F(VtkTest, ReplacesAnExistingFile) {
  const std::string p = path("again.vtk");
  {
    std::ofstream out(p);
    out << "old content\n";
  }
  vp::write_vtk(p, kPoints, kPolygons, {}, "new");
  EXPECT_EQ(read_lines(p)[1], "new");
}

TEST_F(VtkTest, NonFiniteValuesAreWrittenAsZeroAndCounted) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<VtkField> fields = {{"cp", {nan, 0.5}, 1}, {"v", {1, -inf, 3, 4, 5, 6}, 3}};
  const std::string p = path("nan.vtk");
  EXPECT_EQ(vp::write_vtk(p, kPoints, kPolygons, fields, "run"), 2u);
  const auto lines = read_lines(p);
  EXPECT_EQ(lines[1], "run [2 non-finite values written as 0]");
  const int s = find_line(lines, "SCALARS cp");
  ASSERT_GE(s, 0);
  EXPECT_EQ(lines[s + 2], "0");
  EXPECT_EQ(lines[s + 3], "0.5");
  const int v = find_line(lines, "VECTORS v");
  ASSERT_GE(v, 0);
  EXPECT_EQ(lines[v + 1], "1 0 3");
  for (const auto& line : lines) {
    EXPECT_EQ(line.find("nan"), std::string::npos) << line;
    EXPECT_EQ(line.find("inf"), std::string::npos) << line;
  }
}

TEST_F(VtkTest, WrongFieldSizesThrowNamingTheField) {
  const std::string p = path("bad.vtk");
  const std::vector<std::vector<VtkField>> bad = {
      {{"pressure", {1.0}, 1}},                // 1 value for 2 cells
      {{"velocity", {1, 2, 3, 4, 5}, 3}},      // 5 values for 2 vectors
      {{"velocity", {1.0, 2.0}, 3}},           // scalar-sized vector
      {{"tensor", std::vector<double>(18), 9}}, // unsupported component count
  };
  for (const auto& fields : bad) {
    try {
      vp::write_vtk(p, kPoints, kPolygons, fields, "bad");
      ADD_FAILURE() << "expected std::invalid_argument for field " << fields[0].name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("'" + fields[0].name + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_THROW(vp::write_vtk(p, kPoints, kPolygons, {{"two words", {1, 2}, 1}}, "t"),
               std::invalid_argument);
  EXPECT_THROW(vp::write_vtk(p, kPoints, kPolygons, {{"", {1, 2}, 1}}, "t"), std::invalid_argument);
  EXPECT_THROW(vp::write_vtk(p, kPoints, kPolygons, {{"a", {1, 2}, 1}, {"a", {1, 2}, 1}}, "t"),
               std::invalid_argument);
  EXPECT_THROW(vp::write_vtk(p, kPoints, {{0, 1, 5, -1}}, {}, "t"), std::invalid_argument);
  EXPECT_THROW(vp::write_vtk(p, kPoints, {{0, 1, 2, -2}}, {}, "t"), std::invalid_argument);
  EXPECT_FALSE(fs::exists(p));
  EXPECT_FALSE(fs::exists(p + ".tmp"));
}

TEST_F(VtkTest, UnwritablePathThrowsNamingIt) {
  const std::string missing_dir = path("no_such_dir/out.vtk");
  try {
    vp::write_vtk(missing_dir, kPoints, kPolygons, {}, "t");
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  // A regular file used as a directory fails even for root.
  const std::string file = path("regular_file");
  { std::ofstream(file) << "x"; }
  EXPECT_THROW(vp::write_vtk(file + "/out.vtk", kPoints, kPolygons, {}, "t"), std::runtime_error);
  // The destination is an existing directory: the rename fails and the temporary is removed.
  const std::string d = path("a_directory");
  fs::create_directories(fs::path(d) / "child");
  EXPECT_THROW(vp::write_vtk(d, kPoints, kPolygons, {}, "t"), std::runtime_error);
  EXPECT_FALSE(fs::exists(d + ".tmp"));
  EXPECT_TRUE(fs::is_directory(d));
}

TEST_F(VtkTest, SurfaceIsWrittenInTheWorldFrame) {
  std::vector<vp::Vector3> nodes(kPoints.begin(), kPoints.end());
  std::vector<vp::Surface::Panel> panels(kPolygons.begin(), kPolygons.end());
  const vp::Surface surface("plate", vp::SurfaceKind::kNonLifting, nodes, panels);
  Eigen::Isometry3d body_to_world = Eigen::Isometry3d::Identity();
  body_to_world.translate(Vector3d(10, -2, 3));
  body_to_world.rotate(Eigen::AngleAxisd(0.5 * std::numbers::pi, Vector3d::UnitZ()));
  const std::string p = path("surface.vtk");
  vp::write_surface_vtk(p, surface, body_to_world, {{"id", {0, 1}, 1}});
  const auto lines = read_lines(p);
  EXPECT_EQ(lines[1], "vortexd surface 'plate'");
  EXPECT_EQ(lines[4], "POINTS 5 double");
  for (int i = 0; i < 5; ++i) {
    const Vector3d expected = body_to_world * kPoints[i];
    const auto v = numbers(lines[5 + i]);
    ASSERT_EQ(v.size(), 3u);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(v[k], expected[k], 1e-8) << "point " << i;
  }
  // (x, y) -> (10 - y, -2 + x): point 4 (2, 0.5, 0.25) -> (9.5, 0, 3.25).
  const auto v4 = numbers(lines[9]);
  EXPECT_NEAR(v4[0], 9.5, 1e-8);
  EXPECT_NEAR(v4[1], 0.0, 1e-8);
  EXPECT_NEAR(v4[2], 3.25, 1e-8);
  EXPECT_EQ(lines[10], "POLYGONS 2 9");
  EXPECT_NE(find_line(lines, "SCALARS id double 1"), -1);
  EXPECT_THROW(vp::write_surface_vtk(p, surface, body_to_world, {{"id", {0, 1, 2}, 1}}),
               std::invalid_argument);
}
