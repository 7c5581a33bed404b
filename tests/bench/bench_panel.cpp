// Google Benchmark suite for the vortexd panel method (see tests/bench/README.md).
//
// Cases
//   BM_UnsteadyFirst50Steps/threads  the first 50 free-wake steps from an impulsive start
//   BM_SteadyCold/threads            new Solver per iteration + one solve_steady (with assembly)
//   BM_SteadyWarm/threads            one Solver, solve_steady per iteration, alpha 8 <-> 10 deg
//   BM_UnsteadyStep/rows/threads     one free-wake step with a wake already at `rows` rows
//   BM_Kernel*                       influence kernels, near field and far field, calls per second
//
// The wing is the validation wing: NACA 0012 (32 panels around), span 6 m, chord 1 m,
// 40 uniform spanwise strips, tip caps; rho = 1.2 kg/m^3, 30 m/s, alpha = 10 deg.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <utility>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "vortexd/panel/airfoil.h"
#include "vortexd/panel/body.h"
#include "vortexd/panel/influence.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/state.h"
#include "vortexd/panel/wing.h"
// internal: the batched kernels (server/panel/src)
#include "influence_batch.h"

namespace vp = vortexd::panel;

namespace {

constexpr double kSpeed = 30.0;      // m/s
constexpr double kDensity = 1.2;     // kg/m^3
constexpr double kDt = 0.01;         // s, unsteady step
constexpr double kRowLength = 0.15;  // m, half the distance the wind covers in one step

vp::Vector3 wind_at(double alpha_deg) {
  const double a = alpha_deg * M_PI / 180.0;
  return kSpeed * vp::Vector3(std::cos(a), 0.0, std::sin(a));
}

// The validation wing as a one-body model, built once and shared by every case.
std::shared_ptr<const vp::Model> wing_model() {
  static const std::shared_ptr<const vp::Model> model = [] {
    vp::WingSpec spec;
    spec.name = "validation_wing";
    spec.airfoil = vp::naca4("0012", 32);
    spec.airfoil_panels = 32;
    spec.span = 6.0;
    spec.root_chord = 1.0;
    spec.tip_chord = 1.0;
    spec.spanwise_panels = 40;
    spec.spacing = vp::SpanSpacing::kUniform;
    const vp::WingReference ref = vp::wing_reference(spec);
    vp::Body body;
    body.name = "wing";
    body.surfaces.push_back(vp::build_wing(spec));
    body.reference.area = ref.area;
    body.reference.chord = ref.mean_aerodynamic_chord;
    body.reference.span = ref.span;
    body.reference.moment_point = vp::Vector3(0.25, 0.0, 0.0);
    return std::make_shared<const vp::Model>(std::vector<vp::Body>{std::move(body)});
  }();
  return model;
}

vp::Options steady_options(int threads) {
  vp::Options o;
  o.density = kDensity;
  o.solver.threads = threads;
  return o;
}

vp::Options unsteady_options(int rows, int threads) {
  vp::Options o = steady_options(threads);
  o.wake.mode = vp::WakeMode::kFree;
  o.wake.max_rows = rows;
  o.wake.row_length = kRowLength;
  return o;
}

void require_converged(benchmark::State& st, const vp::SolveSummary& s) {
  if (!s.converged) st.SkipWithError(("solve did not converge: " + s.message).c_str());
}

// ---------------------------------------------------------------------------------------------
// 0. Vortexje's own figure: the mean cost of the first 50 free-wake steps after an impulsive
//    start, one wake row shed per step (row_length = V dt = 0.3 m at dt = 0.01 s). One
//    iteration = 50 steps: the reported time is that of all 50; the counter seconds_per_step
//    is the iteration's wall-clock time divided by 50, the figure to compare with Vortexje's.

void BM_UnsteadyFirst50Steps(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  vp::Options options = steady_options(threads);
  options.wake.mode = vp::WakeMode::kFree;
  options.wake.row_length = 0.3;
  options.wake.max_rows = 100;
  vp::Solver solver(wing_model(), options);
  vp::Workspace ws = solver.make_workspace();
  double rows = 0;
  double seconds = 0.0;  // wall-clock time of the iterations
  for (auto _ : st) {
    const auto start = std::chrono::steady_clock::now();
    vp::State state = solver.initial_state();
    state.wind = wind_at(10.0);
    for (int k = 0; k < 50; ++k) require_converged(st, solver.step(ws, state, 0.01));
    rows = state.wakes[0].rows();
    benchmark::DoNotOptimize(state.pressure.data());
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  st.counters["seconds_per_step"] =
      benchmark::Counter(seconds / 50.0, benchmark::Counter::kAvgIterations);  // 50 steps each
  st.counters["wake_rows_at_end"] = rows;
  st.counters["solver_threads"] = threads;
}

// ---------------------------------------------------------------------------------------------
// 1. Cold steady solve: influence assembly (body-on-body cache build) + BiCGSTAB from zero.

void BM_SteadyCold(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const auto model = wing_model();
  const vp::Options options = steady_options(threads);
  double solver_iterations = 0;
  for (auto _ : st) {
    vp::Solver solver(model, options);  // empty caches: the assembly is part of every solve
    vp::State state = solver.initial_state();
    vp::Workspace ws = solver.make_workspace();
    state.wind = wind_at(10.0);
    const vp::SolveSummary s = solver.solve_steady(ws, state);
    require_converged(st, s);
    solver_iterations += s.iterations;
    benchmark::DoNotOptimize(state.pressure.data());
  }
  st.counters["panels"] = model->panel_count();
  st.counters["solver_iterations"] =
      benchmark::Counter(solver_iterations, benchmark::Counter::kAvgIterations);
  st.counters["solver_threads"] = threads;
}

// ---------------------------------------------------------------------------------------------
// 2. Warm steady solve: body-on-body blocks cached, one polar step (alpha 8 <-> 10 deg) per
//    iteration; BiCGSTAB warm-started from the other angle's solution.

void BM_SteadyWarm(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const auto model = wing_model();
  vp::Solver solver(model, steady_options(threads));
  vp::Workspace ws = solver.make_workspace();
  vp::State state = solver.initial_state();
  state.wind = wind_at(8.0);
  require_converged(st, solver.solve_steady(ws, state));  // warms the cache, outside the timing
  double solver_iterations = 0, assembly = 0, solve = 0;
  bool ten = true;
  for (auto _ : st) {
    state.wind = wind_at(ten ? 10.0 : 8.0);
    ten = !ten;
    const vp::SolveSummary s = solver.solve_steady(ws, state);
    require_converged(st, s);
    solver_iterations += s.iterations;
    assembly += s.assembly_seconds;
    solve += s.solve_seconds;
    benchmark::DoNotOptimize(state.pressure.data());
  }
  const auto avg = benchmark::Counter::kAvgIterations;
  st.counters["panels"] = model->panel_count();
  st.counters["solver_iterations"] = benchmark::Counter(solver_iterations, avg);
  st.counters["assembly_seconds"] = benchmark::Counter(assembly, avg);
  st.counters["solve_seconds"] = benchmark::Counter(solve, avg);
  st.counters["solver_threads"] = threads;
}

// ---------------------------------------------------------------------------------------------
// 3. One unsteady free-wake step with a wake already grown to `rows` rows (at max_rows, so every
//    step also merges the two oldest rows, as in a long run).

// Impulsive start, stepped with dt until the wake has `rows` rows. The result does not depend on
// the thread count (solver.h), so it is prepared once per row count with all cores and shared by
// the threads = 1 and threads = 2 cases and by every repetition.
struct Prepared {
  vp::State state;
  int steps = 0;  // steps taken from the impulsive start
};

const Prepared& prepared_state(int rows) {
  static std::mutex mutex;
  static std::map<int, Prepared> prepared;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = prepared.find(rows);
  if (it != prepared.end()) return it->second;
  vp::Solver solver(wing_model(), unsteady_options(rows, 0));
  vp::Workspace ws = solver.make_workspace();
  vp::State state = solver.initial_state();
  state.wind = wind_at(10.0);
  int k = 0;
  for (; state.wakes.empty() || state.wakes[0].rows() < rows; ++k) {
    if (k > 10 * rows) throw std::runtime_error("wake did not reach " + std::to_string(rows) + " rows");
    const vp::SolveSummary s = solver.step(ws, state, kDt);
    if (!s.converged) throw std::runtime_error("preparation step failed: " + s.message);
  }
  return prepared.emplace(rows, Prepared{std::move(state), k}).first->second;
}

// One Solver and Workspace per (rows, threads), kept across repetitions, the body cache warmed
// by one step on a copy of the prepared state (outside the timing).
struct Warm {
  vp::Solver solver;
  vp::Workspace ws;
};

Warm& warm_solver(int rows, int threads) {
  static std::mutex mutex;
  static std::map<std::pair<int, int>, Warm> solvers;
  std::lock_guard<std::mutex> lock(mutex);
  const auto key = std::make_pair(rows, threads);
  auto it = solvers.find(key);
  if (it != solvers.end()) return it->second;
  vp::Solver solver(wing_model(), unsteady_options(rows, threads));
  vp::Workspace ws = solver.make_workspace();
  vp::State warm = prepared_state(rows).state;
  const vp::SolveSummary s = solver.step(ws, warm, kDt);
  if (!s.converged) throw std::runtime_error("warm-up step failed: " + s.message);
  return solvers.emplace(key, Warm{std::move(solver), std::move(ws)}).first->second;
}

void BM_UnsteadyStep(benchmark::State& st) {
  const int rows = static_cast<int>(st.range(0));
  const int threads = static_cast<int>(st.range(1));
  const Prepared& prepared = prepared_state(rows);
  Warm& warm = warm_solver(rows, threads);
  const vp::Solver& solver = warm.solver;
  vp::Workspace& ws = warm.ws;
  double solver_iterations = 0, assembly = 0, solve = 0, wake = 0;
  int wake_rows = 0, wake_panels = 0;
  for (auto _ : st) {
    st.PauseTiming();
    vp::State state = prepared.state;  // every iteration takes the same step
    st.ResumeTiming();
    const vp::SolveSummary s = solver.step(ws, state, kDt);
    st.PauseTiming();
    require_converged(st, s);
    solver_iterations += s.iterations;
    assembly += s.assembly_seconds;
    solve += s.solve_seconds;
    wake += s.wake_seconds;
    wake_rows = state.wakes[0].rows();
    wake_panels = s.wake_panels;
    benchmark::DoNotOptimize(state.pressure.data());
    st.ResumeTiming();
  }
  const auto avg = benchmark::Counter::kAvgIterations;
  st.counters["panels"] = solver.model().panel_count();
  st.counters["wake_rows"] = wake_rows;
  st.counters["wake_panels"] = wake_panels;
  st.counters["setup_steps"] = prepared.steps;
  st.counters["solver_iterations"] = benchmark::Counter(solver_iterations, avg);
  st.counters["assembly_seconds"] = benchmark::Counter(assembly, avg);
  st.counters["solve_seconds"] = benchmark::Counter(solve, avg);
  st.counters["wake_seconds"] = benchmark::Counter(wake, avg);
  st.counters["solver_threads"] = threads;
}

// ---------------------------------------------------------------------------------------------
// 4. Kernels: one wing-sized, slightly non-planar quadrilateral evaluated at a fixed set of
//    points, either all inside (near field: exact Hess-Smith source and solid-angle doublet) or
//    all beyond (far field: point source / doublet) far_field_ratio = 5 panel diameters.

constexpr double kFarFieldRatio = 5.0;
constexpr int kPoints = 256;

const vp::PanelData& kernel_panel() {
  static const vp::PanelData p = vp::make_panel(
      {vp::Vector3(0.0, 0.0, 0.0), vp::Vector3(0.1, 0.0, 0.004), vp::Vector3(0.1, 0.15, 0.0),
       vp::Vector3(0.0, 0.15, 0.003)},
      4);
  return p;
}

// Points at distances in [lo, hi) panel diameters from the centroid, random directions.
std::vector<vp::Vector3> kernel_points(double lo, double hi) {
  const vp::PanelData& p = kernel_panel();
  std::mt19937 rng(12345);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> radius(lo, hi);
  std::vector<vp::Vector3> x(kPoints);
  for (auto& v : x) {
    vp::Vector3 d(normal(rng), normal(rng), normal(rng));
    v = p.centroid + radius(rng) * p.diameter * d.normalized();
  }
  return x;
}

const std::vector<vp::Vector3>& near_points() {
  static const std::vector<vp::Vector3> x = kernel_points(0.1, 0.95 * kFarFieldRatio);
  return x;
}
const std::vector<vp::Vector3>& far_points() {
  static const std::vector<vp::Vector3> x = kernel_points(1.05 * kFarFieldRatio, 20.0 * kFarFieldRatio);
  return x;
}

void kernel_source_doublet(benchmark::State& st, const std::vector<vp::Vector3>& points) {
  const vp::PanelData& p = kernel_panel();
  for (auto _ : st) {
    for (const vp::Vector3& x : points) {
      double s, d;
      vp::source_doublet_potential(p, x, kFarFieldRatio, &s, &d);
      benchmark::DoNotOptimize(s);
      benchmark::DoNotOptimize(d);
    }
  }
  st.SetItemsProcessed(st.iterations() * static_cast<int64_t>(points.size()));
}

void kernel_doublet_velocity(benchmark::State& st, const std::vector<vp::Vector3>& points) {
  const vp::PanelData& p = kernel_panel();
  for (auto _ : st) {
    for (const vp::Vector3& x : points) {
      vp::Vector3 v = vp::doublet_velocity(p, x, kFarFieldRatio, 0.0);
      benchmark::DoNotOptimize(v.data());
      benchmark::ClobberMemory();
    }
  }
  st.SetItemsProcessed(st.iterations() * static_cast<int64_t>(points.size()));
}

// The batched kernel (influence_batch.h: four points at once, SLEEF atan2/log) on the same points
// as the scalar cases above, so the two are compared in one run.
void kernel_batch(benchmark::State& st, const std::vector<vp::Vector3>& points, bool source) {
  const vp::PanelData& p = kernel_panel();
  const vp::detail::PointSet set(points);
  const int n = set.size();
  std::vector<double> s(n), d(n);
  for (auto _ : st) {
    vp::detail::panel_potentials(p, set, 0, n, kFarFieldRatio, source ? s.data() : nullptr,
                                 d.data());
    benchmark::DoNotOptimize(s.data());
    benchmark::DoNotOptimize(d.data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * static_cast<int64_t>(points.size()));
}

void BM_KernelBatchSourceDoubletNear(benchmark::State& st) {
  kernel_batch(st, near_points(), true);
}
void BM_KernelBatchSourceDoubletFar(benchmark::State& st) { kernel_batch(st, far_points(), true); }
void BM_KernelBatchDoubletNear(benchmark::State& st) { kernel_batch(st, near_points(), false); }

void BM_KernelDoubletNear(benchmark::State& st) {
  const vp::PanelData& p = kernel_panel();
  for (auto _ : st) {
    for (const vp::Vector3& x : near_points()) {
      double d = vp::doublet_potential(p, x, kFarFieldRatio);
      benchmark::DoNotOptimize(d);
    }
  }
  st.SetItemsProcessed(st.iterations() * static_cast<int64_t>(near_points().size()));
}

void BM_KernelSourceDoubletNear(benchmark::State& st) { kernel_source_doublet(st, near_points()); }
void BM_KernelSourceDoubletFar(benchmark::State& st) { kernel_source_doublet(st, far_points()); }
void BM_KernelDoubletVelocityNear(benchmark::State& st) { kernel_doublet_velocity(st, near_points()); }
void BM_KernelDoubletVelocityFar(benchmark::State& st) { kernel_doublet_velocity(st, far_points()); }

}  // namespace

// Iteration counts are fixed for the solver cases so that the whole suite, with
// --benchmark_repetitions=5, stays well under three minutes on two cores (README.md).
BENCHMARK(BM_UnsteadyFirst50Steps)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK(BM_SteadyCold)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(4);
BENCHMARK(BM_SteadyWarm)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(10);
BENCHMARK(BM_UnsteadyStep)
    ->ArgNames({"rows", "threads"})
    ->Args({50, 1})
    ->Args({50, 2})
    ->Args({150, 1})
    ->Args({150, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);
BENCHMARK(BM_KernelSourceDoubletNear)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelSourceDoubletFar)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelBatchSourceDoubletNear)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelBatchSourceDoubletFar)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelDoubletNear)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelBatchDoubletNear)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelDoubletVelocityNear)->Unit(benchmark::kNanosecond)->MinTime(0.2);
BENCHMARK(BM_KernelDoubletVelocityFar)->Unit(benchmark::kNanosecond)->MinTime(0.2);

BENCHMARK_MAIN();
