// bench_kite: one panel-method step of the kite of KITE.md (342 panels) in process, as the
// co-simulation takes it (see tests/bench/README.md, section "bench_kite").
//
// The kite flies at 20 m/s apparent wind and 8 deg angle of attack; prescribed wake with
// 0.5 m rows, at most 40 (the co-simulation's defaults), or a free wake with the same rows;
// dt = 5 ms (the master's h1). Setup (untimed): 220 steps, so the wake has reached its 40 rows.
// Cases, BM_KiteStep/<wake>/<shape>/threads:N:
//   shape rigid:     the steering amplitude stays at 0.3: the body-on-body blocks are cached
//   shape deforming: the amplitude changes at every step (as under the controller, 0.3 +-
//                    0.02): the blocks are rebuilt at every step
//   shape table:     the same steering, the blocks interpolated from the mode table
//                    (SolverOptions::mode_table_step 0.05, as vortexd-kite flies)
// Counters: iterations (BiCGSTAB, median), assembly_ms, solve_ms, wake_ms (medians).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "vortexd/kite/cosimulation.h"
#include "vortexd/kite/geometry.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/state.h"
#include "vortexd/tether/cvode.h"
#include "vortexd/tether/kite.h"

namespace vp = vortexd::panel;
namespace vk = vortexd::kite;

namespace {

constexpr double kDt = 5e-3;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

const vk::KiteMesh& kite() {
  static const vk::KiteMesh k = vk::build_kite(vk::KiteGeometry{});
  return k;
}

std::vector<vp::Vector3> deformed(double u) {
  const vk::KiteMesh& k = kite();
  std::vector<vp::Vector3> nodes = k.surface.nodes();
  for (std::size_t i = 0; i < nodes.size(); ++i) nodes[i] += u * k.steering[i];
  return nodes;
}

void BM_KiteStep(benchmark::State& st) {
  const bool free_wake = st.range(0) != 0, deforming = st.range(1) != 0;
  const bool table = st.range(1) == 2;
  const int threads = static_cast<int>(st.range(2));
  vp::Body body{"kite", {kite().surface}, kite().reference, {{"steering", {kite().steering}}}};
  auto model = std::make_shared<const vp::Model>(std::vector<vp::Body>{std::move(body)});
  vp::Options o;
  o.solver.threads = threads;
  o.solver.mode_table_step = table ? 0.05 : 0.0;
  o.wake.mode = free_wake ? vp::WakeMode::kFree : vp::WakeMode::kPrescribed;
  o.wake.row_length = 0.5;
  o.wake.max_rows = 40;
  const vp::Solver solver(model, o);
  vp::Workspace ws = solver.make_workspace();
  vp::State s = solver.initial_state();
  const double a = 8.0 * M_PI / 180.0;
  s.wind = vp::Vector3(20.0, 0.0, 0.0);
  Eigen::Matrix3d R;
  R.col(0) = vp::Vector3(std::cos(a), 0, -std::sin(a));
  R.col(1) = vp::Vector3(std::sin(a), 0, std::cos(a));
  R.col(2) = R.col(0).cross(R.col(1));
  s.bodies[0].pose.attitude = Eigen::Quaterniond(R);
  s.bodies[0].surface_nodes = {deformed(0.3)};
  long k = 0;
  for (; k < 220; ++k) solver.step(ws, s, kDt);
  std::vector<double> iters, asm_ms, solve_ms, wake_ms;
  for (auto _ : st) {
    if (deforming) s.bodies[0].surface_nodes = {deformed(0.3 + 0.02 * std::sin(0.7 * double(k)))};
    const vp::SolveSummary r = solver.step(ws, s, kDt);
    ++k;
    if (!r.converged) st.SkipWithError(("not converged: " + r.message).c_str());
    iters.push_back(r.iterations);
    asm_ms.push_back(1e3 * r.assembly_seconds);
    solve_ms.push_back(1e3 * r.solve_seconds);
    wake_ms.push_back(1e3 * r.wake_seconds);
  }
  st.counters["iterations"] = median(iters);
  st.counters["assembly_ms"] = median(asm_ms);
  st.counters["solve_ms"] = median(solve_ms);
  st.counters["wake_ms"] = median(wake_ms);
  st.counters["wake_panels"] = static_cast<double>(s.wakes[0].strength.size());
}

// One master step of the kite-tether ODE under CVODE as the co-simulation takes it
// (client/kite/src/kite_tether_simulator.cpp): checkpoint (which re-initialises CVODE, so that a
// restore is exact), then advance by h1 = 5 ms with a constant aerodynamic load, crosswind
// flight at 20 m/s. Counters per master step: CVODE steps, rhs evaluations (with those of the
// difference-quotient Jacobian), Jacobian evaluations.
void BM_TetherMasterStep(benchmark::State& st) {
  const vk::CosimOptions o;
  vortexd::tether::TetherParams tp = o.tether;
  vortexd::tether::KiteParams kp = o.kite;
  vortexd::tether::KiteSystem system(tp, kp);
  const Eigen::Vector3d force(300.0, 0.0, 4000.0);
  system.set_aerodynamic_load(force, 0.0);
  vortexd::tether::Integrator ode(system.state_size(), system.make_rhs(), o.cvode);
  Eigen::VectorXd y = system.straight_state(30.0 * M_PI / 180.0, 0.0, tp.length, 0.0);
  ode.reset(0.0, y);
  double t = 0.0;
  for (int k = 0; k < 200; ++k) {  // settle (untimed)
    ode.checkpoint();
    ode.advance(t += kDt);
  }
  long steps = 0, cvode_steps = 0, rhs = 0, jacobians = 0;  // stats() restart at checkpoint()
  for (auto _ : st) {
    ode.checkpoint();
    ode.advance(t += kDt);
    const auto s = ode.stats();
    cvode_steps += s.steps;
    rhs += s.rhs_evals + s.jac_rhs_evals;
    jacobians += s.jac_evals;
    ++steps;
  }
  const auto per_step = [&](long v) { return static_cast<double>(v) / static_cast<double>(steps); };
  st.counters["cvode_steps"] = per_step(cvode_steps);
  st.counters["rhs"] = per_step(rhs);
  st.counters["jacobians"] = per_step(jacobians);
}

}  // namespace

BENCHMARK(BM_TetherMasterStep)->Unit(benchmark::kMicrosecond)->MinTime(1.0)->UseRealTime();
BENCHMARK(BM_KiteStep)
    ->ArgNames({"free", "deforming", "threads"})
    ->ArgsProduct({{0, 1}, {0, 1, 2}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->UseRealTime();
BENCHMARK_MAIN();
