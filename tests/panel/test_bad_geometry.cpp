// Bad geometry and bad parameters are rejected with a message that names the culprit
// (issue acceptance 6).
#include <gtest/gtest.h>

#include <limits>

#include "fixtures.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

// The message of the exception thrown by f, or "" if none.
template <class E, class F>
std::string message_of(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

// A closed unit cube, outward normals.
Surface cube(std::vector<Vector3> nodes = {}) {
  if (nodes.empty())
    nodes = {Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(1, 1, 0), Vector3(0, 1, 0),
             Vector3(0, 0, 1), Vector3(1, 0, 1), Vector3(1, 1, 1), Vector3(0, 1, 1)};
  return Surface("cube", SurfaceKind::kNonLifting, nodes,
                 {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}});
}

}  // namespace

TEST(BadGeometry, NaNNodeIsNamed) {
  std::vector<Vector3> nodes = cube().nodes();
  nodes[6].y() = std::numeric_limits<double>::quiet_NaN();
  const std::string m = message_of<GeometryError>([&] { cube(nodes).validate(true); });
  EXPECT_NE(m.find("node 6"), std::string::npos) << m;
  EXPECT_NE(m.find("not finite"), std::string::npos) << m;
  // The Model refuses it too, naming the body.
  Body body{"box", {cube(nodes)}, {}};
  const std::string mm = message_of<GeometryError>([&] { Model model({body}); });
  EXPECT_NE(mm.find("body 'box'"), std::string::npos) << mm;
  EXPECT_NE(mm.find("node 6"), std::string::npos) << mm;
}

TEST(BadGeometry, ZeroAreaPanelIsNamed) {
  std::vector<Vector3> nodes = cube().nodes();
  // Collapse the top face (panel 1: nodes 4 5 6 7) onto a line.
  nodes[6] = nodes[5];
  nodes[7] = nodes[4];
  const std::string m = message_of<GeometryError>([&] { cube(nodes).validate(false); });
  EXPECT_NE(m.find("panel 1"), std::string::npos) << m;
  EXPECT_NE(m.find("degenerate"), std::string::npos) << m;
}

TEST(BadGeometry, OpenMeshIsRejectedWhereClosedIsRequired) {
  const Surface full = cube();
  std::vector<Surface::Panel> panels(full.panels().begin(), full.panels().end() - 1);
  const Surface open("open_box", SurfaceKind::kNonLifting, full.nodes(), panels);
  EXPECT_NO_THROW(open.validate(false));
  const std::string m = message_of<GeometryError>([&] { open.validate(true); });
  EXPECT_NE(m.find("open"), std::string::npos) << m;
  EXPECT_NE(m.find("panel"), std::string::npos) << m;
  const std::string mm = message_of<GeometryError>([&] { Model model({Body{"b", {open}, {}}}); });
  EXPECT_NE(mm.find("closed"), std::string::npos) << mm;
}

TEST(BadGeometry, MismatchedTrailingEdgeMarkingIsNamed) {
  const Surface wing = validation_wing(8, 4).surfaces[0];
  std::vector<TrailingEdgeSegment> te = wing.trailing_edges();
  std::swap(te[2].upper_panel, te[3].upper_panel);  // upper panels of the wrong strips
  const Surface bad(wing.name(), SurfaceKind::kLifting, wing.nodes(), wing.panels(), te);
  const std::string m = message_of<GeometryError>([&] { bad.validate(true); });
  EXPECT_NE(m.find("trailing-edge segment 2"), std::string::npos) << m;
  EXPECT_NE(m.find("upper panel"), std::string::npos) << m;
  // Lower panel that does not hold the edge.
  te = wing.trailing_edges();
  te[1].lower_panel = te[1].upper_panel + 1;
  const Surface bad_lower(wing.name(), SurfaceKind::kLifting, wing.nodes(), wing.panels(), te);
  const std::string ml = message_of<GeometryError>([&] { bad_lower.validate(true); });
  EXPECT_NE(ml.find("trailing-edge segment 1"), std::string::npos) << ml;
  EXPECT_NE(ml.find("lower panel"), std::string::npos) << ml;
  // A lifting surface without any trailing edge, and a non-lifting one with one.
  const Surface none(wing.name(), SurfaceKind::kLifting, wing.nodes(), wing.panels(), {});
  EXPECT_NE(message_of<GeometryError>([&] { none.validate(true); }).find("no trailing edge"),
            std::string::npos);
  const Surface stray(wing.name(), SurfaceKind::kNonLifting, wing.nodes(), wing.panels(),
                      wing.trailing_edges());
  EXPECT_NE(message_of<GeometryError>([&] { stray.validate(true); }).find("non-lifting"),
            std::string::npos);
}

TEST(BadGeometry, IndicesOutOfRangeAreNamed) {
  const Surface c = cube();
  std::vector<Surface::Panel> panels = c.panels();
  panels[4][2] = 99;
  const std::string m = message_of<GeometryError>(
      [&] { Surface("cube", SurfaceKind::kNonLifting, c.nodes(), panels); });
  EXPECT_NE(m.find("panel 4"), std::string::npos) << m;
  EXPECT_NE(m.find("99"), std::string::npos) << m;
  panels = c.panels();
  panels[2] = {0, 1, 1, 4};
  const std::string r = message_of<GeometryError>(
      [&] { Surface("cube", SurfaceKind::kNonLifting, c.nodes(), panels).validate(false); });
  EXPECT_NE(r.find("repeated"), std::string::npos) << r;
}

TEST(BadGeometry, DeformedNodesAreCheckedByTheSolver) {
  Solver solver(model_of(validation_wing(8, 4)), Options{});
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(10, 0.05);
  s.bodies[0].surface_nodes = {solver.model().bodies()[0].surfaces[0].nodes()};
  s.bodies[0].surface_nodes[0][17].z() = std::numeric_limits<double>::infinity();
  const std::string m = message_of<std::invalid_argument>([&] { solver.solve_steady(ws, s); });
  EXPECT_NE(m.find("surface_nodes[0][17]"), std::string::npos) << m;
  s.bodies[0].surface_nodes[0].pop_back();
  const std::string n = message_of<std::invalid_argument>([&] { solver.step(ws, s, 0.01); });
  EXPECT_NE(n.find("expected"), std::string::npos) << n;
}

TEST(BadOptions, EachFieldIsNamedWithTheValueGiven) {
  auto msg = [](auto mutate) {
    Options o;
    mutate(o);
    return message_of<std::invalid_argument>([&] { o.validate(); });
  };
  EXPECT_EQ(msg([](Options& o) { o.density = -1; }), "density = -1: must be > 0 and finite");
  // The value given, all of its digits (format.h), not 6 significant ones.
  EXPECT_EQ(msg([](Options& o) { o.density = -0.1234567891; }),
            "density = -0.1234567891: must be > 0 and finite");
  EXPECT_EQ(msg([](Options& o) { o.wake.row_length = -1e-300; }),
            "wake.row_length = -1e-300: must be >= 0 and finite (0 = 0.1 x mean chord)");
  EXPECT_EQ(msg([](Options& o) { o.density = std::numeric_limits<double>::infinity(); }),
            "density = inf: must be > 0 and finite");
  EXPECT_NE(msg([](Options& o) { o.wake.row_length = -2; }).find("wake.row_length = -2"),
            std::string::npos);
  EXPECT_NE(msg([](Options& o) { o.wake.max_rows = 1; }).find("wake.max_rows = 1"),
            std::string::npos);
  EXPECT_NE(msg([](Options& o) { o.solver.tolerance = 0; }).find("solver.tolerance"),
            std::string::npos);
  EXPECT_NE(msg([](Options& o) { o.solver.far_field_ratio = std::nan(""); }).find("far_field_ratio"),
            std::string::npos);
  EXPECT_EQ(msg([](Options&) {}), "");
  EXPECT_THROW(Solver(model_of(validation_wing(8, 4)), [] {
                 Options o;
                 o.solver.max_iterations = 0;
                 return o;
               }()),
               std::invalid_argument);
}
