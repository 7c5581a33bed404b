// Tests of the Gmsh .msh importer (gmsh.h): MSH 2.2 and 4.1, grouping, compaction, trailing
// edges and every error path.
#include "vortexd/panel/gmsh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace vp = vortexd::panel;
using vp::GmshError;
using vp::GmshOptions;
using vp::Surface;
using vp::SurfaceKind;
using vp::Vector3;

namespace {

// Unit cube, 6 outward quadrangles, one physical surface "hull"; a point and a line element that
// must be ignored.
const std::string kCubeQuadsV2 = R"msh($MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
1
2 1 "hull"
$EndPhysicalNames
$Nodes
8
1 0 0 0
2 1 0 0
3 1 1 0
4 0 1 0
5 0 0 1
6 1 0 1
7 1 1 1
8 0 1 1
$EndNodes
$Elements
8
1 15 2 0 1 1
2 1 2 0 1 1 2
3 3 2 1 1 1 4 3 2
4 3 2 1 1 5 6 7 8
5 3 2 1 1 1 2 6 5
6 3 2 1 1 4 8 7 3
7 3 2 1 1 1 5 8 4
8 3 2 1 1 2 3 7 6
$EndElements
)msh";

// Unit cube, 12 outward triangles, no physical groups (so the surface is named after the file),
// Windows line endings and a $Comments section to skip.
std::string cube_triangles_v2() {
  std::string text = R"msh($MeshFormat
2.2 0 8
$EndMeshFormat
$Comments
anything at all, even $Nodes-like words
$EndComments
$Nodes
8
1 0 0 0
2 1.0 0.0 0.0
3 1 1 0
4 0 1 0
5 0 0 1e0
6 1 0 1
7 1 1 1
8 0 1 1
$EndNodes
$Elements
12
1 2 2 0 1 1 4 3
2 2 2 0 1 1 3 2
3 2 2 0 1 5 6 7
4 2 2 0 1 5 7 8
5 2 2 0 1 1 2 6
6 2 2 0 1 1 6 5
7 2 2 0 1 4 8 7
8 2 2 0 1 4 7 3
9 2 2 0 1 1 5 8
10 2 2 0 1 1 8 4
11 2 2 0 1 2 3 7
12 2 2 0 1 2 7 6
$EndElements
)msh";
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  return crlf;
}

// The same 12-triangle cube in MSH 4.1 with sparse, unsorted node tags
// (1->101, 2->7, 3->55, 4->3, 5->999, 6->12, 7->40, 8->8), two node blocks (the second
// parametric, with u v after x y z), and one physical surface "skin" (tag 7) from $Entities.
const std::string kCubeTrianglesV4 = R"msh($MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
1
2 7 "skin"
$EndPhysicalNames
$Entities
1 1 1 0
1 0 0 0 0
1 0 0 0 1 0 0 0 2 1 -1
1 0 0 0 1 1 1 1 7 1 1
$EndEntities
$Nodes
2 8 3 999
0 1 0 2
101
7
0 0 0
1 0 0
2 1 1 6
55
3
999
12
40
8
1 1 0 0.5 0.5
0 1 0 0.5 0.5
0 0 1 0.5 0.5
1 0 1 0.5 0.5
1 1 1 0.5 0.5
0 1 1 0.5 0.5
$EndNodes
$Elements
3 14 1 14
0 1 15 1
1 101
1 1 1 1
2 101 7
2 1 2 12
3 101 3 55
4 101 55 7
5 999 12 40
6 999 40 8
7 101 7 12
8 101 12 999
9 3 8 40
10 3 40 55
11 101 999 8
12 101 8 3
13 7 55 40
14 7 40 12
$EndElements
)msh";

// Unit cube in MSH 4.1, quadrangles, two physical surfaces: "caps" (entity 1: bottom, top) and
// "sides" (entity 2). Entity 3 has no physical group: its stray triangle is ignored.
const std::string kCubeTwoGroupsV4 = R"msh($MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
2 1 "caps"
2 2 "sides"
$EndPhysicalNames
$Entities
0 0 3 0
1 0 0 0 1 1 1 1 1 0
2 0 0 0 1 1 1 1 2 0
3 5 5 5 6 6 6 0 0
$EndEntities
$Nodes
1 11 1 11
2 1 0 11
1
2
3
4
5
6
7
8
9
10
11
0 0 0
1 0 0
1 1 0
0 1 0
0 0 1
1 0 1
1 1 1
0 1 1
5 5 5
6 5 5
5 6 5
$EndNodes
$Elements
3 7 1 7
2 1 3 2
1 1 4 3 2
2 5 6 7 8
2 2 3 4
3 1 2 6 5
4 4 8 7 3
5 1 5 8 4
6 2 3 7 6
2 3 2 1
7 9 10 11
$EndElements
)msh";

// Cube split into three physical groups in MSH 2.2: "bottom" (1 quad), "rest" (4 quads) and an
// unnamed group 5 (1 quad).
const std::string kCubeThreeGroupsV2 = R"msh($MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
2
2 1 "bottom"
2 2 "rest"
$EndPhysicalNames
$Nodes
8
1 0 0 0
2 1 0 0
3 1 1 0
4 0 1 0
5 0 0 1
6 1 0 1
7 1 1 1
8 0 1 1
$EndNodes
$Elements
6
1 3 2 1 1 1 4 3 2
2 3 2 2 1 5 6 7 8
3 3 2 2 1 1 2 6 5
4 3 2 2 1 4 8 7 3
5 3 2 2 1 1 5 8 4
6 3 3 5 1 9 2 3 7 6
$EndElements
)msh";

// A two-panel wedge: upper quad A D C B (normal +z-ish), lower quad E F C D (normal -z-ish),
// sharing the trailing edge D-C at x = 1; the physical line group "te" marks it.
const std::string kWedgeV2 = R"msh($MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
2
1 10 "te"
2 1 "wing"
$EndPhysicalNames
$Nodes
6
1 0 0 0.1
2 0 1 0.1
3 1 1 0
4 1 0 0
5 0 0 -0.1
6 0 1 -0.1
$EndNodes
$Elements
3
1 3 2 1 1 1 4 3 2
2 3 2 1 1 5 6 3 4
3 1 2 10 2 3 4
$EndElements
)msh";

// The same wedge in MSH 4.1: the trailing-edge curve entity 4 carries physical group 10.
const std::string kWedgeV4 = R"msh($MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
2
1 10 "te"
2 1 "wing"
$EndPhysicalNames
$Entities
0 2 1 0
3 0 0 0 0 1 0 0 0
4 1 0 0 1 1 0 1 10 0
1 0 0 -0.1 1 1 0.1 1 1 2 3 4
$EndEntities
$Nodes
1 6 1 6
2 1 0 6
1
2
3
4
5
6
0 0 0.1
0 1 0.1
1 1 0
1 0 0
0 0 -0.1
0 1 -0.1
$EndNodes
$Elements
3 4 1 4
2 1 3 2
1 1 4 3 2
2 5 6 3 4
1 4 1 1
3 4 3
1 3 1 1
4 1 2
$EndElements
)msh";

std::vector<Surface> parse(const std::string& text, const GmshOptions& options = {},
                           const std::string& name = "test.msh") {
  std::istringstream in(text);
  return vp::parse_gmsh(in, name, options);
}

// 1-based number of the first line of text containing needle (after `after` lines containing it).
int line_of(const std::string& text, const std::string& needle, int skip = 0) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.find(needle) != std::string::npos && skip-- == 0) return n;
  }
  ADD_FAILURE() << "needle '" << needle << "' not found";
  return -1;
}

std::string replace_once(std::string text, const std::string& from, const std::string& to) {
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "'" << from << "' not in the text";
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  return text;
}

struct Caught {
  std::string what;
  int line = -1;
};

// Parses text, expecting a GmshError; returns its message and line.
Caught expect_gmsh_error(const std::string& text, const GmshOptions& options = {}) {
  try {
    parse(text, options);
  } catch (const GmshError& e) {
    if (std::getenv("VORTEXD_TEST_VERBOSE")) std::printf("  message: %s\n", e.what());
    return {e.what(), e.line()};
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected GmshError, got another exception: " << e.what();
    return {e.what(), -1};
  }
  ADD_FAILURE() << "expected GmshError, nothing thrown";
  return {};
}

Vector3 vector_area(const Surface& s) {
  Vector3 sum = Vector3::Zero();
  for (const auto& g : s.geometry()) sum += g.area * g.normal;
  return sum;
}

// Enclosed volume by the divergence theorem (exact for flat panels): V = 1/3 sum A (c . n).
double volume(const Surface& s) {
  double v = 0.0;
  for (const auto& g : s.geometry()) v += g.area * g.centroid.dot(g.normal) / 3.0;
  return v;
}

double total_area(const Surface& s) {
  double a = 0.0;
  for (const auto& g : s.geometry()) a += g.area;
  return a;
}

void expect_unit_cube(const Surface& s, std::size_t panels) {
  EXPECT_EQ(s.node_count(), 8u);
  EXPECT_EQ(s.panel_count(), panels);
  EXPECT_TRUE(s.is_closed());
  EXPECT_NO_THROW(s.validate(true));
  EXPECT_EQ(s.kind(), SurfaceKind::kNonLifting);
  EXPECT_TRUE(s.trailing_edges().empty());
  EXPECT_LT(vector_area(s).norm(), 1e-12);
  EXPECT_NEAR(volume(s), 1.0, 1e-12);
  EXPECT_NEAR(total_area(s), 6.0, 1e-12);
  // Outward: every normal points away from the cube centre.
  const Vector3 centre(0.5, 0.5, 0.5);
  for (const auto& g : s.geometry()) EXPECT_GT((g.centroid - centre).dot(g.normal), 0.0);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Valid files

TEST(GmshV2, CubeOfQuads) {
  const auto surfaces = parse(kCubeQuadsV2);
  ASSERT_EQ(surfaces.size(), 1u);
  EXPECT_EQ(surfaces[0].name(), "hull");
  expect_unit_cube(surfaces[0], 6);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(surfaces[0].corner_count(i), 4);
  // File order is kept: first panel is "1 4 3 2".
  EXPECT_EQ(surfaces[0].panels()[0], (Surface::Panel{0, 3, 2, 1}));
  EXPECT_TRUE(surfaces[0].nodes()[6].isApprox(Vector3(1, 1, 1)));
}

TEST(GmshV2, CubeOfTrianglesWithoutGroupsIsNamedAfterTheFile) {
  const auto surfaces = parse(cube_triangles_v2(), {}, "meshes/cube_tri.msh");
  ASSERT_EQ(surfaces.size(), 1u);
  EXPECT_EQ(surfaces[0].name(), "cube_tri");
  expect_unit_cube(surfaces[0], 12);
  for (std::size_t i = 0; i < 12; ++i) {
    EXPECT_EQ(surfaces[0].corner_count(i), 3);
    EXPECT_EQ(surfaces[0].panels()[i][3], -1);
  }
}

TEST(GmshV4, CubeOfTrianglesWithSparseNodeTags) {
  const auto surfaces = parse(kCubeTrianglesV4);
  ASSERT_EQ(surfaces.size(), 1u);
  const Surface& s = surfaces[0];
  EXPECT_EQ(s.name(), "skin");
  expect_unit_cube(s, 12);
  // Nodes keep file order: tag 101 (0,0,0), 7 (1,0,0), 55 (1,1,0), 3 (0,1,0), 999 (0,0,1), ...
  EXPECT_TRUE(s.nodes()[0].isApprox(Vector3(0, 0, 0)));
  EXPECT_TRUE(s.nodes()[1].isApprox(Vector3(1, 0, 0)));
  EXPECT_TRUE(s.nodes()[4].isApprox(Vector3(0, 0, 1)));
  EXPECT_TRUE(s.nodes()[7].isApprox(Vector3(0, 1, 1)));
  // First triangle "101 3 55" -> local 0 3 2.
  EXPECT_EQ(s.panels()[0], (Surface::Panel{0, 3, 2, -1}));
}

TEST(GmshV4, TwoPhysicalGroupsGiveTwoCompactedSurfaces) {
  const auto surfaces = parse(kCubeTwoGroupsV4);
  ASSERT_EQ(surfaces.size(), 2u);  // the entity without a physical group is ignored
  EXPECT_EQ(surfaces[0].name(), "caps");
  EXPECT_EQ(surfaces[1].name(), "sides");
  EXPECT_EQ(surfaces[0].panel_count(), 2u);
  EXPECT_EQ(surfaces[1].panel_count(), 4u);
  EXPECT_EQ(surfaces[0].node_count(), 8u);
  EXPECT_EQ(surfaces[1].node_count(), 8u);  // the stray nodes 9-11 are not used by either
  EXPECT_FALSE(surfaces[0].is_closed());
  EXPECT_FALSE(surfaces[1].is_closed());
  EXPECT_NO_THROW(surfaces[0].validate(false));
  EXPECT_NO_THROW(surfaces[1].validate(false));
  // Together they close the cube.
  EXPECT_LT((vector_area(surfaces[0]) + vector_area(surfaces[1])).norm(), 1e-12);
  EXPECT_NEAR(volume(surfaces[0]) + volume(surfaces[1]), 1.0, 1e-12);
}

TEST(GmshV2, PhysicalGroupsCompactNodesAndNameUnnamedGroups) {
  const auto surfaces = parse(kCubeThreeGroupsV2);
  ASSERT_EQ(surfaces.size(), 3u);
  EXPECT_EQ(surfaces[0].name(), "bottom");
  EXPECT_EQ(surfaces[1].name(), "rest");
  EXPECT_EQ(surfaces[2].name(), "physical_5");
  // "bottom": the quad 1 4 3 2 over nodes 1..4 only, re-indexed in file order.
  EXPECT_EQ(surfaces[0].node_count(), 4u);
  EXPECT_EQ(surfaces[0].panel_count(), 1u);
  EXPECT_EQ(surfaces[0].panels()[0], (Surface::Panel{0, 3, 2, 1}));
  EXPECT_TRUE(surfaces[0].nodes()[2].isApprox(Vector3(1, 1, 0)));
  EXPECT_EQ(surfaces[1].node_count(), 8u);
  EXPECT_EQ(surfaces[1].panel_count(), 4u);
  // "physical_5": quad 2 3 7 6 -> nodes 2, 3, 6, 7 in file order -> panel 0 1 3 2.
  EXPECT_EQ(surfaces[2].node_count(), 4u);
  EXPECT_EQ(surfaces[2].panels()[0], (Surface::Panel{0, 1, 3, 2}));
  Vector3 sum = Vector3::Zero();
  double vol = 0.0;
  for (const auto& s : surfaces) {
    sum += vector_area(s);
    vol += volume(s);
    EXPECT_NO_THROW(s.validate(false));
  }
  EXPECT_LT(sum.norm(), 1e-12);
  EXPECT_NEAR(vol, 1.0, 1e-12);
}

TEST(GmshOptionsTest, ScaleMultipliesCoordinates) {
  GmshOptions options;
  options.scale = 1e-3;
  const auto surfaces = parse(kCubeQuadsV2, options);
  ASSERT_EQ(surfaces.size(), 1u);
  EXPECT_NEAR(volume(surfaces[0]), 1e-9, 1e-20);
  EXPECT_TRUE(surfaces[0].nodes()[6].isApprox(Vector3(1e-3, 1e-3, 1e-3)));
}

TEST(GmshOptionsTest, FlipNormalsReversesEveryPanel) {
  GmshOptions options;
  options.flip_normals = true;
  for (const std::string& text : {kCubeQuadsV2, kCubeTrianglesV4}) {
    const auto surfaces = parse(text, options);
    ASSERT_EQ(surfaces.size(), 1u);
    EXPECT_TRUE(surfaces[0].is_closed());
    // Consistent, but now facing inward: validate refuses it (a body meshed inside out).
    try {
      surfaces[0].validate(true);
      ADD_FAILURE() << "an inward-facing closed surface was accepted";
    } catch (const vortexd::panel::GeometryError& e) {
      EXPECT_NE(std::string(e.what()).find("closed, but its panels face inward (signed volume -"),
                std::string::npos)
          << e.what();
    }
    EXPECT_NEAR(volume(surfaces[0]), -1.0, 1e-12);
  }
  const auto quads = parse(kCubeQuadsV2, options);
  EXPECT_EQ(quads[0].panels()[0], (Surface::Panel{0, 1, 2, 3}));  // 1 4 3 2 -> 1 2 3 4
}

TEST(GmshOptionsTest, InvalidOptionsThrowInvalidArgument) {
  GmshOptions options;
  options.scale = 0.0;
  EXPECT_THROW(parse(kCubeQuadsV2, options), std::invalid_argument);
  options.scale = std::nan("");
  EXPECT_THROW(parse(kCubeQuadsV2, options), std::invalid_argument);
  options = {};
  options.upper_direction = Vector3::Zero();
  EXPECT_THROW(parse(kCubeQuadsV2, options), std::invalid_argument);
}

TEST(GmshFile, ReadsFromDiskAndNamesAfterTheFile) {
  const auto dir = std::filesystem::temp_directory_path() / "vortexd_test_gmsh";
  std::filesystem::create_directories(dir);
  const auto path = dir / "little_cube.msh";
  {
    std::ofstream out(path);
    out << cube_triangles_v2();
  }
  const auto surfaces = vp::read_gmsh(path.string());
  ASSERT_EQ(surfaces.size(), 1u);
  EXPECT_EQ(surfaces[0].name(), "little_cube");
  expect_unit_cube(surfaces[0], 12);
  std::filesystem::remove_all(dir);
}

TEST(GmshFile, MissingFileThrowsNamingThePath) {
  try {
    vp::read_gmsh("/nonexistent/dir/wing.msh");
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/wing.msh"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------------
// Trailing edges

TEST(GmshTrailingEdge, WedgeBecomesLiftingV2AndV4) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  for (const std::string& text : {kWedgeV2, kWedgeV4}) {
    const auto surfaces = parse(text, options);
    ASSERT_EQ(surfaces.size(), 1u);
    const Surface& s = surfaces[0];
    EXPECT_EQ(s.name(), "wing");
    EXPECT_EQ(s.kind(), SurfaceKind::kLifting);
    EXPECT_EQ(s.node_count(), 6u);
    EXPECT_EQ(s.panel_count(), 2u);
    ASSERT_EQ(s.trailing_edges().size(), 1u);
    const auto& te = s.trailing_edges()[0];
    EXPECT_EQ(te.upper_panel, 0);
    EXPECT_EQ(te.lower_panel, 1);
    EXPECT_EQ(te.node_a, 3);  // D = (1,0,0): the upper panel lists D -> C
    EXPECT_EQ(te.node_b, 2);  // C = (1,1,0)
    EXPECT_GT(s.geometry()[te.upper_panel].normal.z(), 0.0);
    EXPECT_TRUE(s.is_trailing_edge_pair(0, 1));
    EXPECT_NO_THROW(s.validate(false));
  }
}

TEST(GmshTrailingEdge, WithoutTheOptionTheWedgeIsNonLifting) {
  const auto surfaces = parse(kWedgeV2);
  ASSERT_EQ(surfaces.size(), 1u);
  EXPECT_EQ(surfaces[0].kind(), SurfaceKind::kNonLifting);
  EXPECT_TRUE(surfaces[0].trailing_edges().empty());
}

TEST(GmshTrailingEdge, UpperDirectionChoosesTheUpperPanel) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  options.upper_direction = -Vector3::UnitZ();
  const auto surfaces = parse(kWedgeV2, options);
  ASSERT_EQ(surfaces.size(), 1u);
  const auto& te = surfaces[0].trailing_edges().at(0);
  EXPECT_EQ(te.upper_panel, 1);
  EXPECT_EQ(te.lower_panel, 0);
  EXPECT_EQ(te.node_a, 2);  // the lower wedge panel lists C -> D
  EXPECT_EQ(te.node_b, 3);
  EXPECT_NO_THROW(surfaces[0].validate(false));
}

TEST(GmshTrailingEdge, FlippedNormalsSwapUpperAndLower) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  options.flip_normals = true;
  const auto surfaces = parse(kWedgeV4, options);
  const auto& te = surfaces.at(0).trailing_edges().at(0);
  EXPECT_EQ(te.upper_panel, 1);
  EXPECT_EQ(te.node_a, 3);  // flipped lower panel E D C F lists D -> C
  EXPECT_EQ(te.node_b, 2);
  EXPECT_NO_THROW(surfaces[0].validate(false));
}

TEST(GmshTrailingEdge, UnnamedGroupMatchesPhysicalTagName) {
  GmshOptions options;
  options.trailing_edge_group = "physical_10";
  const std::string text = replace_once(kWedgeV2, "1 10 \"te\"\n", "");
  const auto surfaces = parse(replace_once(text, "$PhysicalNames\n2\n", "$PhysicalNames\n1\n"),
                              options);
  EXPECT_EQ(surfaces.at(0).kind(), SurfaceKind::kLifting);
}

TEST(GmshTrailingEdge, EdgeOnOnePanelIsAnError) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  // Mark A-B, the leading edge of the upper panel only.
  const std::string text = replace_once(kWedgeV2, "3 1 2 10 2 3 4", "3 1 2 10 2 1 2");
  const Caught c = expect_gmsh_error(text, options);
  EXPECT_EQ(c.line, line_of(text, "3 1 2 10 2 1 2"));
  EXPECT_NE(c.what.find("shared by 1 panel"), std::string::npos) << c.what;
  EXPECT_NE(c.what.find("exactly two"), std::string::npos) << c.what;
  EXPECT_NE(c.what.find("test.msh:" + std::to_string(c.line) + ":"), std::string::npos) << c.what;
}

TEST(GmshTrailingEdge, EdgeOnNoPanelIsAnError) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  const std::string text = replace_once(kWedgeV2, "3 1 2 10 2 3 4", "3 1 2 10 2 1 6");
  const Caught c = expect_gmsh_error(text, options);
  EXPECT_EQ(c.line, line_of(text, "3 1 2 10 2 1 6"));
  EXPECT_NE(c.what.find("shared by 0 panels"), std::string::npos) << c.what;
}

TEST(GmshTrailingEdge, EdgeOnThreePanelsIsAnError) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  std::string text = replace_once(kWedgeV2, "3\n1 3 2 1 1 1 4 3 2", "4\n1 3 2 1 1 1 4 3 2");
  text = replace_once(text, "3 1 2 10 2 3 4\n", "3 1 2 10 2 3 4\n4 2 2 1 1 1 4 3\n");
  const Caught c = expect_gmsh_error(text, options);
  EXPECT_EQ(c.line, line_of(text, "3 1 2 10 2 3 4"));
  EXPECT_NE(c.what.find("shared by 3 panel"), std::string::npos) << c.what;
}

TEST(GmshTrailingEdge, InconsistentOrientationIsAnError) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  const std::string text = replace_once(kWedgeV2, "2 3 2 1 1 5 6 3 4", "2 3 2 1 1 5 4 3 6");
  const Caught c = expect_gmsh_error(text, options);
  EXPECT_NE(c.what.find("inconsistent orientation"), std::string::npos) << c.what;
}

TEST(GmshTrailingEdge, UndecidableUpperPanelIsAnError) {
  GmshOptions options;
  options.trailing_edge_group = "te";
  options.upper_direction = Vector3::UnitY();  // both normals are perpendicular to it
  const Caught c = expect_gmsh_error(kWedgeV2, options);
  EXPECT_NE(c.what.find("upper panel"), std::string::npos) << c.what;
}

TEST(GmshTrailingEdge, MissingOrEmptyGroupIsAnError) {
  GmshOptions options;
  options.trailing_edge_group = "trailing_edge";
  Caught c = expect_gmsh_error(kWedgeV2, options);
  EXPECT_NE(c.what.find("no physical curve group named 'trailing_edge'"), std::string::npos)
      << c.what;
  options.trailing_edge_group = "te";
  const std::string no_lines = replace_once(
      replace_once(kWedgeV2, "3 1 2 10 2 3 4\n", ""), "$Elements\n3\n", "$Elements\n2\n");
  c = expect_gmsh_error(no_lines, options);
  EXPECT_NE(c.what.find("holds no 2-node line"), std::string::npos) << c.what;
}

// ---------------------------------------------------------------------------------------------
// Errors

TEST(GmshErrors, UnknownFormatVersion) {
  for (const std::string v : {"3.0", "4.0", "1.0", "x"}) {
    const std::string text = replace_once(kCubeQuadsV2, "2.2 0 8", v + " 0 8");
    const Caught c = expect_gmsh_error(text);
    EXPECT_EQ(c.line, 2);
    if (v != "x") {
      EXPECT_NE(c.what.find("unsupported .msh format version " + v), std::string::npos) << c.what;
    }
  }
}

TEST(GmshErrors, BinaryIsNotSupported) {
  const std::string text = replace_once(kCubeTrianglesV4, "4.1 0 8", "4.1 1 8");
  const Caught c = expect_gmsh_error(text);
  EXPECT_EQ(c.line, 2);
  EXPECT_NE(c.what.find("binary"), std::string::npos) << c.what;
  EXPECT_NE(c.what.find("not supported"), std::string::npos) << c.what;
}

TEST(GmshErrors, MissingMeshFormatAndEmptyFile) {
  Caught c = expect_gmsh_error("");
  EXPECT_NE(c.what.find("empty file"), std::string::npos) << c.what;
  c = expect_gmsh_error(kCubeQuadsV2.substr(kCubeQuadsV2.find("$PhysicalNames")));
  EXPECT_EQ(c.line, 1);
  EXPECT_NE(c.what.find("missing $MeshFormat"), std::string::npos) << c.what;
  c = expect_gmsh_error("$NOD\n1\n1 0 0 0\n$ENDNOD\n");
  EXPECT_NE(c.what.find("version 1"), std::string::npos) << c.what;
}

TEST(GmshErrors, TruncatedFileInsideNodes) {
  const std::string text = kCubeQuadsV2.substr(0, kCubeQuadsV2.find("6 1 0 1"));
  const Caught c = expect_gmsh_error(text);
  EXPECT_NE(c.what.find("truncated"), std::string::npos) << c.what;
  EXPECT_NE(c.what.find("$Nodes"), std::string::npos) << c.what;
  EXPECT_EQ(c.line, line_of(text, "5 0 0 1"));  // the last line read
}

TEST(GmshErrors, SectionShorterThanItsCount) {
  const std::string text = replace_once(kCubeQuadsV2, "$Nodes\n8\n", "$Nodes\n9\n");
  const Caught c = expect_gmsh_error(text);
  EXPECT_EQ(c.line, line_of(text, "$EndNodes"));
  EXPECT_NE(c.what.find("truncated"), std::string::npos) << c.what;
}

TEST(GmshErrors, SectionLongerThanItsCount) {
  const std::string text = replace_once(kCubeQuadsV2, "$Elements\n8\n", "$Elements\n7\n");
  const Caught c = expect_gmsh_error(text);
  EXPECT_EQ(c.line, line_of(text, "8 3 2 1 1 2 3 7 6"));
  EXPECT_NE(c.what.find("expected $EndElements"), std::string::npos) << c.what;
}

TEST(GmshErrors, UnclosedSection) {
  const std::string text = kCubeQuadsV2.substr(0, kCubeQuadsV2.find("$EndElements"));
  const Caught c = expect_gmsh_error(text);
  EXPECT_NE(c.what.find("truncated"), std::string::npos) << c.what;
  const std::string comments = replace_once(kCubeQuadsV2, "$Nodes", "$Comments\nhello\n$Nodes");
  const Caught c2 = expect_gmsh_error(comments.substr(0, comments.find("$EndNodes")));
  EXPECT_NE(c2.what.find("$Comments"), std::string::npos) << c2.what;
}

TEST(GmshErrors, V4NodeBlocksTruncated) {
  const std::string text = replace_once(kCubeTrianglesV4, "2 1 1 6\n", "2 1 1 7\n");
  const Caught c = expect_gmsh_error(text);
  EXPECT_NE(c.what.find("truncated"), std::string::npos) << c.what;
  const std::string total = replace_once(kCubeTrianglesV4, "2 8 3 999", "2 9 3 999");
  const Caught c2 = expect_gmsh_error(total);
  EXPECT_NE(c2.what.find("announces 9 nodes"), std::string::npos) << c2.what;
}

TEST(GmshErrors, ElementReferringToMissingNodeV2) {
  const std::string text = replace_once(kCubeQuadsV2, "6 3 2 1 1 4 8 7 3", "6 3 2 1 1 4 8 17 3");
  const Caught c = expect_gmsh_error(text);
  EXPECT_EQ(c.line, line_of(text, "6 3 2 1 1 4 8 17 3"));
  EXPECT_NE(c.what.find("refers to node 17"), std::string::npos) << c.what;
  EXPECT_NE(c.what.find("test.msh:" + std::to_string(c.line) + ":"), std::string::npos) << c.what;
}

TEST(GmshErrors, ElementReferringToMissingNodeV4) {
  // Tag 1 is not a node of the sparse-tag cube (its tags are 3, 7, 8, 12, 40, 55, 101, 999).
  const std::string text = replace_once(kCubeTrianglesV4, "9 3 8 40", "9 3 8 1");
  const Caught c = expect_gmsh_error(text);
  EXPECT_EQ(c.line, line_of(text, "9 3 8 1"));
  EXPECT_NE(c.what.find("refers to node 1,"), std::string::npos) << c.what;
}

TEST(GmshErrors, NonFiniteCoordinates) {
  for (const std::string bad : {"nan", "inf", "-inf", "1e999"}) {
    const std::string text = replace_once(kCubeQuadsV2, "7 1 1 1", "7 1 " + bad + " 1");
    const Caught c = expect_gmsh_error(text);
    EXPECT_EQ(c.line, line_of(text, "7 1 " + bad + " 1"));
    EXPECT_NE(c.what.find("non-finite"), std::string::npos) << c.what;
  }
  const std::string v4 = replace_once(kCubeTrianglesV4, "1 0 1 0.5 0.5", "1 0 NaN 0.5 0.5");
  const Caught c = expect_gmsh_error(v4);
  EXPECT_EQ(c.line, line_of(v4, "1 0 NaN 0.5 0.5"));
  EXPECT_NE(c.what.find("non-finite"), std::string::npos) << c.what;
}

TEST(GmshErrors, MalformedNumbers) {
  const std::string text = replace_once(kCubeQuadsV2, "3 1 1 0", "3 1 1x 0");
  Caught c = expect_gmsh_error(text);
  EXPECT_EQ(c.line, line_of(text, "3 1 1x 0"));
  EXPECT_NE(c.what.find("expected a number"), std::string::npos) << c.what;
  const std::string tag = replace_once(kCubeQuadsV2, "4 3 2 1 1 5 6 7 8", "4 3 2 1 1 5 6 7 eight");
  c = expect_gmsh_error(tag);
  EXPECT_EQ(c.line, line_of(tag, "eight"));
  EXPECT_NE(c.what.find("expected an integer"), std::string::npos) << c.what;
}

TEST(GmshErrors, WrongNodeCountDuplicateTagAndUnsupportedSurfaceElement) {
  const std::string short_quad = replace_once(kCubeQuadsV2, "5 3 2 1 1 1 2 6 5", "5 3 2 1 1 1 2 6");
  Caught c = expect_gmsh_error(short_quad);
  EXPECT_EQ(c.line, line_of(short_quad, "5 3 2 1 1 1 2 6"));
  EXPECT_NE(c.what.find("has 3 nodes, expected 4"), std::string::npos) << c.what;

  const std::string dup = replace_once(kCubeQuadsV2, "8 0 1 1", "7 0 1 1");
  c = expect_gmsh_error(dup);
  EXPECT_EQ(c.line, line_of(dup, "7 0 1 1"));
  EXPECT_NE(c.what.find("duplicate node tag 7"), std::string::npos) << c.what;

  // A second-order (6-node) triangle would leave a hole if skipped.
  const std::string tri6 = replace_once(kCubeQuadsV2, "8 3 2 1 1 2 3 7 6", "8 9 2 1 1 2 3 7 6 1 4");
  c = expect_gmsh_error(tri6);
  EXPECT_EQ(c.line, line_of(tri6, "8 9 2 1 1"));
  EXPECT_NE(c.what.find("unsupported surface element type 9"), std::string::npos) << c.what;
}

TEST(GmshErrors, NoSurfaceElements) {
  const std::string text = R"msh($MeshFormat
2.2 0 8
$EndMeshFormat
$Nodes
2
1 0 0 0
2 1 0 0
$EndNodes
$Elements
1
1 1 2 0 1 1 2
$EndElements
)msh";
  const Caught c = expect_gmsh_error(text);
  EXPECT_NE(c.what.find("no surface elements"), std::string::npos) << c.what;
}

TEST(GmshErrors, PartitionedMeshesAreRejected) {
  const std::string text =
      replace_once(kCubeTrianglesV4, "$Nodes\n", "$PartitionedEntities\n1\n$EndPartitionedEntities\n$Nodes\n");
  const Caught c = expect_gmsh_error(text);
  EXPECT_NE(c.what.find("partitioned"), std::string::npos) << c.what;
}
