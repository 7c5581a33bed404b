// End-to-end tests of the vortexd-solve command-line tool: the real binary is run through the
// shell and its CSV (stdout), diagnostics (stderr), exit status and VTK files are checked.
// The binary is built with the rest of the project before the tests run (VORTEXD_BIN_DIR).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

namespace fs = std::filesystem;

namespace {

const std::string kTool = VORTEXD_BIN_DIR "/vortexd-solve";
const std::string kClarkY = VORTEXD_SOURCE_DIR "/server/panel/data/clark-y.dat";
const std::string kHeader = "alpha_deg,CL,CD,CY,Cl,Cm,Cn,CDi_trefftz,CL_trefftz";
const std::string kSmallWing = "--chordwise 16 --spanwise 10";

struct ToolRun {
  int status = -1;  ///< exit status, or -1 if the process did not exit normally (signal)
  std::string out, err;
};

struct Row {
  double alpha, CL, CD, CY, Cl, Cm, Cn, CDi, CLt;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class SolveTool : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("vortexd_solve_tool_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ASSERT_TRUE(fs::exists(kTool)) << kTool << " is not built";
  }
  void TearDown() override {
    std::error_code ec;
    if (!HasFailure()) fs::remove_all(dir_, ec);  // kept for inspection on failure
  }

  /// Runs the tool with `args` (shell words) and captures both streams.
  ToolRun run(const std::string& args) const {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd = "'" + kTool + "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "'";
    const int raw = std::system(cmd.c_str());
    ToolRun r;
    r.status = (raw != -1 && WIFEXITED(raw)) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    return r;
  }

  /// Parses the CSV on stdout; checks the header and that every row has 9 finite numbers.
  static std::vector<Row> parse_csv(const ToolRun& r) {
    std::vector<Row> rows;
    const auto lines = lines_of(r.out);
    EXPECT_FALSE(lines.empty()) << "no output; stderr:\n" << r.err;
    if (lines.empty()) return rows;
    EXPECT_EQ(lines[0], kHeader);
    for (std::size_t i = 1; i < lines.size(); ++i) {
      std::vector<double> v;
      std::istringstream in(lines[i]);
      for (std::string cell; std::getline(in, cell, ',');) {
        char* end = nullptr;
        const double x = std::strtod(cell.c_str(), &end);
        EXPECT_TRUE(end != cell.c_str() && *end == '\0') << "bad number '" << cell << "' in " << lines[i];
        EXPECT_TRUE(std::isfinite(x)) << lines[i];
        v.push_back(x);
      }
      EXPECT_EQ(v.size(), 9u) << lines[i];
      if (v.size() != 9) continue;
      rows.push_back({v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]});
    }
    return rows;
  }

  /// A closed cube [-0.5, 0.5]^3 of n x n quadrangles per face, outward normals, as MSH 2.2
  /// ASCII with one physical surface "hull". skip_face >= 0 leaves that face out (open mesh).
  fs::path write_cube(int n, int skip_face = -1) const {
    std::map<std::tuple<int, int, int>, int> tag;  // lattice point -> node tag
    std::vector<std::array<int, 3>> lattice;
    std::vector<std::array<int, 4>> quads;
    auto node = [&](std::array<int, 3> p) {
      const auto key = std::make_tuple(p[0], p[1], p[2]);
      auto it = tag.find(key);
      if (it != tag.end()) return it->second;
      lattice.push_back(p);
      return tag[key] = static_cast<int>(lattice.size());
    };
    // Face: fixed axis at value 0 or n; (u, v) chosen so that u x v is the outward normal.
    struct Face { int axis, value, u, v; };
    const Face faces[6] = {{0, n, 1, 2}, {0, 0, 2, 1}, {1, n, 2, 0},
                           {1, 0, 0, 2}, {2, n, 0, 1}, {2, 0, 1, 0}};
    for (int f = 0; f < 6; ++f) {
      if (f == skip_face) continue;
      const Face& F = faces[f];
      auto at = [&](int a, int b) {
        std::array<int, 3> p{};
        p[F.axis] = F.value;
        p[F.u] = a;
        p[F.v] = b;
        return node(p);
      };
      for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) quads.push_back({at(a, b), at(a + 1, b), at(a + 1, b + 1), at(a, b + 1)});
    }
    const fs::path path = dir_ / (skip_face < 0 ? "cube.msh" : "open_cube.msh");
    std::ofstream out(path);
    out << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n2 1 \"hull\"\n$EndPhysicalNames\n";
    out << "$Nodes\n" << lattice.size() << "\n";
    for (std::size_t i = 0; i < lattice.size(); ++i)
      out << i + 1 << ' ' << lattice[i][0] / double(n) - 0.5 << ' ' << lattice[i][1] / double(n) - 0.5
          << ' ' << lattice[i][2] / double(n) - 0.5 << "\n";
    out << "$EndNodes\n$Elements\n" << quads.size() << "\n";
    for (std::size_t e = 0; e < quads.size(); ++e)
      out << e + 1 << " 3 2 1 1 " << quads[e][0] << ' ' << quads[e][1] << ' ' << quads[e][2] << ' '
          << quads[e][3] << "\n";
    out << "$EndElements\n";
    return path;
  }

  fs::path dir_;
};

TEST_F(SolveTool, SmallWingSweepGivesACleanCsvWithLiftGrowingFromZero) {
  const ToolRun r = run(kSmallWing + " --alpha 0:4:2");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = parse_csv(r);
  ASSERT_EQ(rows.size(), 3u) << r.out;
  EXPECT_DOUBLE_EQ(rows[0].alpha, 0.0);
  EXPECT_DOUBLE_EQ(rows[1].alpha, 2.0);
  EXPECT_DOUBLE_EQ(rows[2].alpha, 4.0);
  EXPECT_LT(std::abs(rows[0].CL), 1e-9);  // symmetric section at zero incidence
  EXPECT_GT(rows[1].CL, rows[0].CL);
  EXPECT_GT(rows[2].CL, rows[1].CL);
  // Linear range: CL(4) = 2 CL(2) to within a few per cent, and a finite-wing slope (AR 6):
  // below 2 pi, above half of it.
  EXPECT_NEAR(rows[2].CL / rows[1].CL, 2.0, 0.05);
  const double slope = rows[2].CL / (4.0 * M_PI / 180.0);
  EXPECT_GT(slope, M_PI);
  EXPECT_LT(slope, 2.0 * M_PI);
  // Induced drag positive and growing with lift; symmetric flow gives no lateral coefficients.
  EXPECT_GT(rows[2].CDi, rows[1].CDi);
  EXPECT_GT(rows[1].CDi, 0.0);
  // The Trefftz plane's lift: none at zero incidence, and within 5% of the pressure integral
  // on this coarse wing (their convergence is issue 16's).
  EXPECT_LT(std::abs(rows[0].CLt), 1e-9);
  EXPECT_NEAR(rows[2].CLt, rows[2].CL, 0.05 * rows[2].CL);
  for (const Row& row : rows) {
    EXPECT_LT(std::abs(row.CY), 1e-9);
    EXPECT_LT(std::abs(row.Cl), 1e-9);
    EXPECT_LT(std::abs(row.Cn), 1e-9);
  }
  // Diagnostics go to stderr, one line per angle (plus the setup line), none to stdout.
  int progress = 0;
  for (const auto& line : lines_of(r.err))
    if (line.find("alpha = ") != std::string::npos && line.find("panels") != std::string::npos) ++progress;
  EXPECT_EQ(progress, 3) << r.err;
}

// --tip-chord defaults to the root chord: --root-chord alone builds a rectangular wing (it
// silently built a tapered one with a 1 m tip), the same bits as both chords given.
TEST_F(SolveTool, TheTipChordDefaultsToTheRootChord) {
  const ToolRun alone = run(kSmallWing + " --root-chord 0.5 --alpha 4");
  const ToolRun both = run(kSmallWing + " --root-chord 0.5 --tip-chord 0.5 --alpha 4");
  const ToolRun tapered = run(kSmallWing + " --root-chord 0.5 --tip-chord 1 --alpha 4");
  ASSERT_EQ(alone.status, 0) << alone.err;
  ASSERT_EQ(both.status, 0) << both.err;
  ASSERT_EQ(tapered.status, 0) << tapered.err;
  EXPECT_EQ(alone.out, both.out);
  EXPECT_NE(alone.out, tapered.out);
}

TEST_F(SolveTool, SweepMatchesIndependentSingleAngleRunsAndTheDirectSolver) {
  // One Solver serves the whole sweep (cached influence, warm starts); every row must be what a
  // fresh run at that angle alone gives, and the dense LU solve must agree.
  const auto sweep = parse_csv(run(kSmallWing + " --alpha 0:4:2"));
  const auto single = parse_csv(run(kSmallWing + " --alpha 4"));
  const auto lu = parse_csv(run(kSmallWing + " --alpha 4 --solver lu"));
  ASSERT_EQ(sweep.size(), 3u);
  ASSERT_EQ(single.size(), 1u);
  ASSERT_EQ(lu.size(), 1u);
  EXPECT_NEAR(sweep[2].CL, single[0].CL, 1e-7);
  EXPECT_NEAR(sweep[2].Cm, single[0].Cm, 1e-7);
  EXPECT_NEAR(lu[0].CL, single[0].CL, 1e-7);
  EXPECT_NEAR(lu[0].CDi, single[0].CDi, 1e-7);
}

TEST_F(SolveTool, SideslipIsMirrorSymmetric) {
  const auto plus = parse_csv(run(kSmallWing + " --alpha 4 --beta 5"));
  const auto minus = parse_csv(run(kSmallWing + " --alpha 4 --beta -5"));
  ASSERT_EQ(plus.size(), 1u);
  ASSERT_EQ(minus.size(), 1u);
  EXPECT_GT(std::abs(plus[0].CY), 1e-6);  // sideslip does produce a side force
  EXPECT_NEAR(plus[0].CL, minus[0].CL, 1e-7);
  EXPECT_NEAR(plus[0].CD, minus[0].CD, 1e-7);
  EXPECT_NEAR(plus[0].CY, -minus[0].CY, 1e-7);
  EXPECT_NEAR(plus[0].Cl, -minus[0].Cl, 1e-7);
  EXPECT_NEAR(plus[0].Cn, -minus[0].Cn, 1e-7);
}

// VTK XML by default: a .vtp per angle and part, and the .pvd listing them with alpha as the time
// (ParaView opens it as a series: tests/vtk runs ParaView on it).
TEST_F(SolveTool, VtkXmlFilesAndAPolarCollectionAreWritten) {
  const fs::path out = dir_ / "vtkxml";
  const ToolRun r = run(kSmallWing + " --alpha 0:2:2 --vtk '" + out.string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const std::string a : {"0", "2"}) {
    for (const std::string stem : {"wing_alpha", "wing_wake_alpha"}) {
      const fs::path f = out / (stem + a + ".vtp");
      ASSERT_TRUE(fs::exists(f)) << f;
      const std::string x = slurp(f);
      EXPECT_EQ(x.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\"", 0), 0u) << f;
      EXPECT_NE(x.find(stem == "wing_alpha" ? "NumberOfPolys=\"176\"" : "NumberOfPolys=\"10\""),
                std::string::npos)
          << f;
      EXPECT_NE(x.find("<AppendedData encoding=\"raw\">"), std::string::npos);
    }
  }
  const std::string pvd = slurp(out / "wing.pvd");
  EXPECT_NE(pvd.find("<DataSet timestep=\"0\" part=\"0\" name=\"wing\" file=\"wing_alpha0.vtp\"/>"),
            std::string::npos)
      << pvd;
  EXPECT_NE(
      pvd.find(
          "<DataSet timestep=\"2\" part=\"1\" name=\"wing wake\" file=\"wing_wake_alpha2.vtp\"/>"),
      std::string::npos)
      << pvd;
}

TEST_F(SolveTool, VtkFilesAreWrittenPerAngleIntoANewDirectory) {
  const fs::path out = dir_ / "vtk" / "nested";
  const ToolRun r = run(kSmallWing + " --alpha 0:2:2 --vtk-legacy --vtk '" + out.string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_EQ(parse_csv(r).size(), 2u);
  for (const std::string a : {"0", "2"}) {
    const fs::path body = out / ("wing_alpha" + a + ".vtk");
    const fs::path wake = out / ("wing_wake_alpha" + a + ".vtk");
    ASSERT_TRUE(fs::exists(body)) << body;
    ASSERT_TRUE(fs::exists(wake)) << wake;
    const std::string b = slurp(body), w = slurp(wake);
    EXPECT_EQ(b.rfind("# vtk DataFile Version 3.0", 0), 0u);
    EXPECT_NE(b.find("DATASET POLYDATA"), std::string::npos);
    // 16 x 10 strip panels plus 2 x 8 tip-cap panels.
    EXPECT_NE(b.find("CELL_DATA 176"), std::string::npos);
    for (const char* field : {"SCALARS Cp", "VECTORS velocity", "SCALARS doublet", "SCALARS source",
                              "SCALARS pressure"})
      EXPECT_NE(b.find(field), std::string::npos) << field;
    EXPECT_NE(w.find("DATASET POLYDATA"), std::string::npos);
    EXPECT_NE(w.find("CELL_DATA 10"), std::string::npos);  // one steady wake panel per segment
    EXPECT_NE(w.find("SCALARS doublet"), std::string::npos);
  }
}

TEST_F(SolveTool, CamberedClarkYLiftsAtZeroIncidence) {
  ASSERT_TRUE(fs::exists(kClarkY)) << kClarkY;
  const ToolRun r = run(kSmallWing + " --dat '" + kClarkY + "' --alpha 0");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = parse_csv(r);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_GT(rows[0].CL, 0.1);  // zero-lift angle of the Clark Y is about -3.5 deg
  EXPECT_LT(rows[0].Cm, 0.0);  // and its positive camber pitches the nose down
}

TEST_F(SolveTool, ClosedGmshCubeIsNonLiftingAndSymmetric) {
  const fs::path cube = write_cube(4);
  const ToolRun r = run("--mesh '" + cube.string() + "' --alpha 0 --vtk '" + (dir_ / "vtk").string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto rows = parse_csv(r);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_LT(std::abs(rows[0].CL), 1e-6);
  EXPECT_LT(std::abs(rows[0].CY), 1e-6);
  EXPECT_EQ(rows[0].CDi, 0.0);  // nothing is shed
  // Missing reference values default to 1 with a warning; the body file (named after the
  // mesh) is written, and no wake file since there is no wake.
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "vtk" / "cube_alpha0.vtp"));
  EXPECT_FALSE(fs::exists(dir_ / "vtk" / "cube_wake_alpha0.vtp"));

  // With reference values given, no warning. At incidence too, a closed non-lifting body in
  // steady potential flow feels no force (d'Alembert), and the cube's symmetry leaves no moment.
  const ToolRun s = run("--mesh '" + cube.string() +
                        "' --ref-area 1 --ref-chord 1 --ref-span 1 --alpha -5,5 --beta 3 --solver lu");
  ASSERT_EQ(s.status, 0) << s.err;
  EXPECT_EQ(s.err.find("warning"), std::string::npos) << s.err;
  const auto tilted = parse_csv(s);
  ASSERT_EQ(tilted.size(), 2u);
  for (const Row& row : tilted) {
    EXPECT_LT(std::abs(row.CL), 1e-6);
    EXPECT_LT(std::abs(row.CD), 1e-6);
    EXPECT_LT(std::abs(row.CY), 1e-6);
    EXPECT_LT(std::abs(row.Cm), 1e-6);
  }
}

TEST_F(SolveTool, OpenMeshIsARuntimeError) {
  const ToolRun r = run("--mesh '" + write_cube(2, /*skip_face=*/4).string() +
                        "' --ref-area 1 --ref-chord 1 --ref-span 1 --alpha 0");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("vortexd-solve: error:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("closed"), std::string::npos) << r.err;  // the library's reason
  EXPECT_EQ(lines_of(r.err).size(), 1u) << r.err;              // one line, nothing else
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST_F(SolveTool, BadInputIsReportedOnStderrWithANonZeroStatus) {
  struct Case {
    std::string args;
    int status;
  };
  const Case cases[] = {
      {"--chordwise 7", 2},
      {"--alpha abc", 2},
      {"--alpha 0:10:-2", 2},
      {"--speed 0", 2},
      {"--naca 12x4", 2},
      {"--moment-point 1,2", 2},
      {"--no-such-flag", 2},
      {"--te-group te", 2},
      {"--dat '" + (dir_ / "missing.dat").string() + "'", 1},
      {"--mesh '" + (dir_ / "missing.msh").string() + "'", 1},
  };
  for (const Case& c : cases) {
    const bool mesh = c.args.rfind("--mesh", 0) == 0;  // wing flags are an error with --mesh
    const ToolRun r = run(mesh ? c.args : kSmallWing + " " + c.args);
    EXPECT_EQ(r.status, c.status) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find("error"), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find("vortexd-solve: error: "), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_EQ(r.out.find("alpha_deg"), std::string::npos) << c.args << ": no CSV on failure";
  }
}

TEST_F(SolveTool, HelpDocumentsEveryFlag) {
  const ToolRun r = run("--help");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* flag :
       {"--naca", "--dat", "--span", "--root-chord", "--tip-chord", "--chordwise", "--spanwise",
        "--spacing", "--planform", "--twist-root", "--twist-tip", "--sweep", "--dihedral",
        "--arc-radius", "--alpha", "--beta", "--speed", "--density", "--moment-point", "--solver",
        "--velocity", "--far-field", "--threads", "--mesh", "--te-group", "--scale", "--ref-area",
        "--ref-chord", "--ref-span", "--vtk"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  EXPECT_NE(r.out.find("V * (cos a cos b, -sin b, sin a cos b)"), std::string::npos);
  EXPECT_NE(r.out.find("m/s"), std::string::npos);
  EXPECT_NE(r.out.find("kg/m^3"), std::string::npos);
}

}  // namespace
