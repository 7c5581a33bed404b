// Surface (topology, derived geometry, validation) and the cube-sphere mesh.
#include "vortexd/panel/surface.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>

#include "vortexd/panel/sphere.h"

namespace vp = vortexd::panel;
using vp::Vector3;

namespace {

constexpr double kPi = std::numbers::pi;

/// Unit cube [0,1]^3 with one outward quad per face. Nodes: bit 0 = x, bit 1 = y, bit 2 = z.
vp::Surface unit_cube() {
  std::vector<Vector3> nodes;
  for (int i = 0; i < 8; ++i) nodes.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  std::vector<vp::Surface::Panel> panels = {
      {0, 2, 3, 1},  // z = 0, normal -z
      {4, 5, 7, 6},  // z = 1, +z
      {0, 1, 5, 4},  // y = 0, -y
      {2, 6, 7, 3},  // y = 1, +y
      {0, 4, 6, 2},  // x = 0, -x
      {1, 3, 7, 5},  // x = 1, +x
  };
  return vp::Surface("cube", vp::SurfaceKind::kNonLifting, std::move(nodes), std::move(panels));
}

double volume(const vp::Surface& s) {
  const auto& p = s.nodes();
  double v = 0.0;
  for (std::size_t i = 0; i < s.panel_count(); ++i) {
    const auto& q = s.panels()[i];
    v += p[q[0]].dot(p[q[1]].cross(p[q[2]]));
    if (s.corner_count(i) == 4) v += p[q[0]].dot(p[q[2]].cross(p[q[3]]));
  }
  return v / 6.0;
}

double total_area(const vp::Surface& s) {
  double a = 0.0;
  for (const auto& g : s.geometry()) a += g.area;
  return a;
}

/// Every edge of every panel is also an edge of its neighbour, run the other way.
void expect_consistent_neighbours(const vp::Surface& s) {
  for (std::size_t i = 0; i < s.panel_count(); ++i) {
    const int c = s.corner_count(i);
    for (int k = 0; k < c; ++k) {
      const int a = s.panels()[i][k], b = s.panels()[i][(k + 1) % c];
      const int j = s.neighbour(i, k);
      ASSERT_GE(j, 0) << "panel " << i << " edge " << k;
      bool found = false;
      for (int kj = 0; kj < s.corner_count(j); ++kj) {
        const int x = s.panels()[j][kj], y = s.panels()[j][(kj + 1) % s.corner_count(j)];
        if (x == b && y == a) {
          found = true;
          EXPECT_EQ(s.neighbour(j, kj), static_cast<int>(i));
        }
      }
      EXPECT_TRUE(found) << "panel " << i << " edge " << a << "-" << b << " not reversed in " << j;
    }
  }
}

}  // namespace

TEST(Surface, UnitCubeGeometryAndTopology) {
  const vp::Surface cube = unit_cube();
  EXPECT_NO_THROW(cube.validate(true));
  EXPECT_TRUE(cube.is_closed());
  EXPECT_EQ(cube.panel_count(), 6u);
  const Vector3 expected_normals[6] = {-Vector3::UnitZ(), Vector3::UnitZ(), -Vector3::UnitY(),
                                       Vector3::UnitY(),  -Vector3::UnitX(), Vector3::UnitX()};
  for (int i = 0; i < 6; ++i) {
    const auto& g = cube.geometry()[i];
    EXPECT_TRUE(g.normal.isApprox(expected_normals[i], 1e-15)) << i;
    EXPECT_NEAR(g.area, 1.0, 1e-15);
    EXPECT_NEAR(g.diameter, std::sqrt(2.0), 1e-15);
    EXPECT_TRUE(g.centroid.isApprox(Vector3::Constant(0.5) + 0.5 * expected_normals[i], 1e-15));
    EXPECT_NEAR(g.l.dot(g.normal), 0.0, 1e-15);
    EXPECT_TRUE(g.m.isApprox(g.normal.cross(g.l), 1e-15));
    EXPECT_EQ(cube.corner_count(i), 4);
  }
  expect_consistent_neighbours(cube);
  // The bottom face (z = 0) touches the four side faces, never the top.
  std::set<int> around;
  for (int k = 0; k < 4; ++k) around.insert(cube.neighbour(0, k));
  EXPECT_EQ(around, (std::set<int>{2, 3, 4, 5}));
  // Edge 0 of the bottom face runs 0 -> 2 (x = 0, z = 0): shared with the x = 0 face.
  EXPECT_EQ(cube.neighbour(0, 0), 4);
  EXPECT_EQ(cube.neighbour(5, 0), 0);  // edge 1 -> 3 of the x = 1 face
  EXPECT_NEAR(volume(cube), 1.0, 1e-15);
  EXPECT_FALSE(cube.is_trailing_edge_pair(0, 4));
}

TEST(Surface, OpenBoxAndBadGeometryAreReported) {
  vp::Surface cube = unit_cube();
  std::vector<vp::Surface::Panel> five(cube.panels().begin(), cube.panels().end() - 1);
  const vp::Surface box("box", vp::SurfaceKind::kNonLifting, cube.nodes(), five);
  EXPECT_FALSE(box.is_closed());
  EXPECT_NO_THROW(box.validate(false));
  EXPECT_THROW(box.validate(true), vp::GeometryError);

  EXPECT_THROW(vp::Surface("bad", vp::SurfaceKind::kNonLifting, cube.nodes(), {{0, 1, 9, -1}}),
               vp::GeometryError);
  auto nodes = cube.nodes();
  nodes[7] = Vector3(std::nan(""), 0, 0);
  EXPECT_THROW(cube.set_nodes({Vector3::Zero()}), vp::GeometryError);
  cube.set_nodes(nodes);
  EXPECT_THROW(cube.validate(true), vp::GeometryError);
  // A lifting surface needs trailing-edge segments.
  const vp::Surface lifting("l", vp::SurfaceKind::kLifting, unit_cube().nodes(),
                            unit_cube().panels());
  EXPECT_THROW(lifting.validate(true), vp::GeometryError);
}

TEST(Surface, SetNodesRecomputesGeometry) {
  vp::Surface cube = unit_cube();
  auto nodes = cube.nodes();
  for (auto& p : nodes) p *= 2.0;
  cube.set_nodes(nodes);
  EXPECT_NEAR(cube.geometry()[1].area, 4.0, 1e-14);
  EXPECT_NEAR(volume(cube), 8.0, 1e-14);
}

TEST(Sphere, ClosedOutwardAndConverging) {
  const double r = 1.5;
  const Vector3 centre(0.3, -2.0, 1.0);
  const int n = 16;
  const vp::Surface s = vp::make_sphere(r, n, centre);
  EXPECT_EQ(s.name(), "sphere");
  EXPECT_EQ(s.kind(), vp::SurfaceKind::kNonLifting);
  EXPECT_EQ(s.panel_count(), static_cast<std::size_t>(6 * n * n));
  EXPECT_EQ(s.node_count(), static_cast<std::size_t>(6 * n * n + 2));  // shared edges, corners
  EXPECT_NO_THROW(s.validate(true));
  EXPECT_TRUE(s.is_closed());
  expect_consistent_neighbours(s);
  for (const auto& p : s.nodes()) EXPECT_NEAR((p - centre).norm(), r, 1e-14);
  for (std::size_t i = 0; i < s.panel_count(); ++i) {
    const auto& g = s.geometry()[i];
    EXPECT_GT(g.normal.dot((g.centroid - centre).normalized()), 0.99) << i;
  }
  const double area = total_area(s), sphere_area = 4 * kPi * r * r;
  EXPECT_NEAR(area / sphere_area, 1.0, 0.01);
  EXPECT_LT(area, sphere_area);  // flat panels inscribed in the sphere
  // Volume relative to the centre (the divergence theorem gives the same from any origin).
  std::vector<Vector3> shifted = s.nodes();
  for (auto& p : shifted) p -= centre;
  vp::Surface at_origin = s;
  at_origin.set_nodes(shifted);
  const double sphere_volume = 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_NEAR(volume(s) / sphere_volume, 1.0, 0.01);
  EXPECT_NEAR(volume(s), volume(at_origin), 1e-12);
  Vector3 sum = Vector3::Zero();
  for (const auto& g : s.geometry()) sum += g.normal * g.area;
  EXPECT_LT(sum.norm(), 1e-12 * area);

  // Second-order convergence of the area deficit under refinement.
  const double e8 = sphere_area - total_area(vp::make_sphere(r, 8));
  const double e16 = sphere_area - area;
  EXPECT_GT(e8 / e16, 3.5);
  EXPECT_LT(e8 / e16, 4.5);
}

TEST(Sphere, EquiangularPanelsAreNearlyUniform) {
  const vp::Surface s = vp::make_sphere(1.0, 12);
  double lo = 1e300, hi = 0.0;
  for (const auto& g : s.geometry()) {
    lo = std::min(lo, g.area);
    hi = std::max(hi, g.area);
  }
  // The gnomonic (tan) mapping keeps the area ratio near 1.3 (an equidistant cube would reach
  // about 5); corners of the cube carry the smallest panels.
  EXPECT_LT(hi / lo, 1.5);
}

TEST(Sphere, CoarsestIsACube) {
  const vp::Surface s = vp::make_sphere(1.0, 1);
  EXPECT_EQ(s.panel_count(), 6u);
  EXPECT_EQ(s.node_count(), 8u);
  EXPECT_NO_THROW(s.validate(true));
  EXPECT_NEAR(volume(s), std::pow(2.0 / std::sqrt(3.0), 3), 1e-14);
  EXPECT_THROW(vp::make_sphere(0.0, 4), std::invalid_argument);
  EXPECT_THROW(vp::make_sphere(1.0, 0), std::invalid_argument);
  EXPECT_THROW(vp::make_sphere(std::nan(""), 4), std::invalid_argument);
}
