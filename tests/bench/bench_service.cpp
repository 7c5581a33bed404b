// bench_service: the round-trip cost of one Step through vortexd over localhost gRPC against the
// same step in process (see tests/bench/README.md, section "bench_service").
//
// Cases (both with a free wake, max_rows = 50, default row length and core radius):
//   kite  the kite of KITE.md as a parametric wing: Clark-Y (server/panel/data/clark-y.dat,
//         re-panelled to 18), root chord 3 m, tip chord 0.75 m, trailing edges aligned, span
//         11.25 m on an arc of radius 5.0237 m, 18 spanwise strips, tip caps: 342 panels;
//         wind 10 m/s at 8 deg, rho 1.225.
//   wing  the paper's validation wing: NACA 0012 (32 panels around), span 6 m, chord 1 m,
//         40 uniform strips, tip caps: 1312 panels; wind 30 m/s at 10 deg, rho 1.2.
// One benchmark per case and thread count N, BM_Step/<case>/threads:N, runs both sides in
// lockstep:
//   in-process  panel::Solver::step + panel::compute_loads (what the RPC answers) on a Solver
//               with Options::solver.threads = N;
//   gRPC        one Aerodynamics/Step RPC to a session on a vortexd started with
//               --solver-threads N, timed on the client from the call to the decoded response.
// Setup (untimed): 60 warm-up steps on each side so that the wake reaches max_rows (kite:
// dt = 0.025 s, since at 10 m/s smaller steps would need more than 60 steps to shed 50 rows;
// wing: dt = 0.005 s). Each iteration then takes one step of dt = 0.005 s on each side, both
// continuing from their last state, so the two sides step through identical states (checked
// bitwise at the end: same_bits). Pairing the samples in one loop makes the comparison robust
// against a busy machine: both sides of a pair see the same load. The benchmark's own time is
// the gRPC round trip (manual timing); the counters give, as medians over the iterations:
//   inprocess_ms, grpc_ms          the two step times
//   overhead_ms, ratio             of the per-pair difference grpc - in-process and quotient
//   daemon_solver_ms               Solver::step inside the daemon (StepResponse.summary.wall_time_s)
//   outside_solver_ms              grpc minus that, per step: session layer (state copy, loads,
//                                  conversion) plus serialisation and transport
// and after the run a table prints them per case.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "daemon_fixture.h"
#include "kite_wing_request.h"
#include "vortexd/panel/airfoil.h"
#include "vortexd/panel/body.h"
#include "vortexd/panel/loads.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/state.h"
#include "vortexd/panel/wing.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

#ifndef VORTEXD_SOURCE_DIR
#error "VORTEXD_SOURCE_DIR must be defined (tests/bench/CMakeLists.txt)"
#endif

namespace {

namespace v1 = vortexd::v1;
namespace vp = vortexd::panel;
using Clock = std::chrono::steady_clock;
using vp::Vector3;

constexpr int kWarmupSteps = 60;
constexpr int kMaxRows = 50;
constexpr double kDt = 0.005;

struct Case {
  std::string name;
  double speed, alpha_deg, density, warmup_dt;
  int iterations;
};
const Case kKite{"kite", 10.0, 8.0, 1.225, 0.025, 100};
const Case kWing{"wing", 30.0, 10.0, 1.2, 0.005, 30};

Vector3 wind_of(const Case& c) {
  const double a = c.alpha_deg * std::numbers::pi / 180.0;
  return c.speed * Vector3(std::cos(a), 0.0, std::sin(a));
}

std::string clark_y_text() { return vortexd::testing::clark_y_text(VORTEXD_SOURCE_DIR); }

// ---- the request and the engine Body, built as the daemon converts it (convert.cpp) ----------

v1::CreateSessionRequest request_of(const Case& c) {
  if (c.name == "kite") {
    v1::CreateSessionRequest r =
        vortexd::testing::kite_wing_request(VORTEXD_SOURCE_DIR, kMaxRows, "bench_service kite");
    r.set_density(c.density);
    return r;
  }
  v1::CreateSessionRequest r;
  r.set_density(c.density);
  r.set_label("bench_service " + c.name);
  r.mutable_wake()->set_max_rows(kMaxRows);
  auto* body = r.add_bodies();
  body->set_name(c.name);
  auto* w = body->add_surfaces()->mutable_wing();
  w->mutable_airfoil()->set_naca("0012");
  w->set_airfoil_panels(32);
  w->set_span(6.0);
  w->set_spanwise_panels(40);
  w->set_spacing(v1::WingSpec::SPACING_UNIFORM);
  w->set_root_chord(1.0);
  w->set_tip_chord(1.0);
  return r;
}

std::shared_ptr<const vp::Model> model_of(const Case& c) {
  vp::WingSpec spec;
  spec.name = c.name;
  spec.airfoil_panels = 0;  // the section is already in panel layout, as in the daemon
  if (c.name == "kite") {
    std::istringstream in(clark_y_text());
    spec.airfoil = vp::resample(vp::parse_dat(in, "dat_text"), 18);
    spec.span = 11.25;
    spec.spanwise_panels = 18;
    spec.root_chord = 3.0;
    spec.tip_chord = 0.75;
    spec.alignment = vp::ChordAlignment::kTrailingEdge;
    spec.arc_radius = 5.0237;
  } else {
    spec.airfoil = vp::naca4("0012", 32);
    spec.span = 6.0;
    spec.spanwise_panels = 40;
    spec.spacing = vp::SpanSpacing::kUniform;
    spec.root_chord = spec.tip_chord = 1.0;
  }
  vp::Body body{c.name, {vp::build_wing(spec)}, {}};
  const vp::WingReference ref = vp::wing_reference(spec);
  body.reference.area = ref.area;
  body.reference.chord = ref.mean_aerodynamic_chord;
  body.reference.span = ref.span;
  body.reference.moment_point = Vector3(0.25 * spec.root_chord, 0.0, 0.0);
  return std::make_shared<const vp::Model>(std::vector<vp::Body>{std::move(body)});
}

// ---- results shared with the summary -----------------------------------------------------------

struct Result {
  int samples = 0, panels = 0, wake_panels = 0;
  double inprocess_s = 0.0, grpc_s = 0.0, overhead_s = 0.0, ratio = 0.0;
  double daemon_solver_s = 0.0, outside_solver_s = 0.0;
  bool same_bits = false;
};
std::map<std::pair<std::string, int>, Result> g_results;  // (case, threads)

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// ---- one daemon per thread count, restarted when the count changes ---------------------------

std::unique_ptr<vortexd::testing::Daemon> g_daemon;
int g_daemon_threads = -1;

vortexd::testing::Daemon& daemon_for(int threads) {
  if (!g_daemon || g_daemon_threads != threads) {
    if (g_daemon) g_daemon->stop();
    g_daemon.reset();
    g_daemon = std::make_unique<vortexd::testing::Daemon>(
        std::vector<std::string>{"--solver-threads", std::to_string(threads)});
    g_daemon_threads = threads;
  }
  return *g_daemon;
}

// ---- the benchmark --------------------------------------------------------------------------------

void BM_Step(benchmark::State& st, const Case& c) {
  const int threads = static_cast<int>(st.range(0));
  using vortexd::testing::context;

  // In process.
  vp::Options options;
  options.density = c.density;
  options.solver.threads = threads;
  options.wake.max_rows = kMaxRows;
  const auto model = model_of(c);
  vp::Solver solver(model, options);
  vp::Workspace ws = solver.make_workspace();
  vp::State state = solver.initial_state();
  state.wind = wind_of(c);
  for (int k = 0; k < kWarmupSteps; ++k) solver.step(ws, state, c.warmup_dt);
  if (state.wakes.at(0).rows() < kMaxRows) {
    st.SkipWithError("the warm-up did not reach max_rows");
    return;
  }

  // Through the daemon.
  auto& daemon = daemon_for(threads);
  auto stub = daemon.stub();
  auto fail = [&](const char* what, const grpc::Status& s) {
    st.SkipWithError((std::string(what) + ": " + s.error_message()).c_str());
  };
  v1::CreateSessionResponse created;
  grpc::Status status = stub->CreateSession(context().get(), request_of(c), &created);
  if (!status.ok()) return fail("CreateSession", status);
  const std::string id = created.session().session_id();
  v1::SetStateRequest set;
  set.set_session_id(id);
  set.mutable_wind()->set_x(state.wind.x());
  set.mutable_wind()->set_y(state.wind.y());
  set.mutable_wind()->set_z(state.wind.z());
  v1::SetStateResponse set_response;
  status = stub->SetState(context().get(), set, &set_response);
  if (!status.ok()) return fail("SetState", status);
  std::uint64_t index = 0;
  v1::StepRequest request;
  request.set_session_id(id);
  v1::StepResponse response;
  request.set_dt(c.warmup_dt);
  for (int k = 0; k < kWarmupSteps; ++k, ++index) {
    request.set_step_index(index);
    status = stub->Step(context().get(), request, &response);
    if (!status.ok()) return fail("warm-up Step", status);
  }

  std::vector<double> inprocess, grpc_rt, overhead, ratio, daemon_solver, outside;
  std::vector<vp::BodyLoads> loads;
  int wake_panels = 0;
  request.set_dt(kDt);
  for (auto _ : st) {
    const auto t0 = Clock::now();
    const vp::SolveSummary summary = solver.step(ws, state, kDt);
    loads = vp::compute_loads(*model, state, options.density);
    const auto t1 = Clock::now();
    request.set_step_index(index);
    status = stub->Step(context().get(), request, &response);
    const auto t2 = Clock::now();
    if (!status.ok()) {
      fail("Step", status);
      break;
    }
    if (!summary.converged) {
      st.SkipWithError(("solve did not converge: " + summary.message).c_str());
      break;
    }
    ++index;
    const double a = std::chrono::duration<double>(t1 - t0).count();
    const double b = std::chrono::duration<double>(t2 - t1).count();
    st.SetIterationTime(b);
    inprocess.push_back(a);
    grpc_rt.push_back(b);
    overhead.push_back(b - a);
    ratio.push_back(b / a);
    daemon_solver.push_back(response.summary().wall_time_s());
    outside.push_back(b - response.summary().wall_time_s());
    wake_panels = summary.wake_panels;
  }
  v1::CloseSessionRequest close;
  close.set_session_id(id);
  v1::CloseSessionResponse closed;
  stub->CloseSession(context().get(), close, &closed);
  if (grpc_rt.empty() || loads.empty() || response.loads_size() != 1) return;

  Result r;
  r.samples = static_cast<int>(grpc_rt.size());
  r.panels = model->panel_count();
  r.wake_panels = wake_panels;
  r.inprocess_s = median(inprocess);
  r.grpc_s = median(grpc_rt);
  r.overhead_s = median(overhead);
  r.ratio = median(ratio);
  r.daemon_solver_s = median(daemon_solver);
  r.outside_solver_s = median(outside);
  const auto& l = loads[0];
  const auto& g = response.loads(0);
  r.same_bits = response.step_index() == static_cast<std::uint64_t>(state.step_index) &&
                g.force().x() == l.force.x() && g.force().y() == l.force.y() &&
                g.force().z() == l.force.z() && g.moment().x() == l.moment.x() &&
                g.moment().y() == l.moment.y() && g.moment().z() == l.moment.z() &&
                response.summary().wake_panels() == static_cast<std::uint32_t>(wake_panels);
  g_results[{c.name, threads}] = r;

  st.counters["inprocess_ms"] = r.inprocess_s * 1e3;
  st.counters["grpc_ms"] = r.grpc_s * 1e3;
  st.counters["overhead_ms"] = r.overhead_s * 1e3;
  st.counters["ratio"] = r.ratio;
  st.counters["daemon_solver_ms"] = r.daemon_solver_s * 1e3;
  st.counters["outside_solver_ms"] = r.outside_solver_s * 1e3;
  st.counters["panels"] = r.panels;
  st.counters["wake_panels"] = r.wake_panels;
  st.counters["solver_threads"] = threads;
  st.counters["same_bits"] = r.same_bits ? 1 : 0;
}

void register_all() {
  for (const int threads : {1, 2})
    for (const Case* c : {&kKite, &kWing})
      benchmark::RegisterBenchmark(("BM_Step/" + c->name).c_str(),
                                   [c](benchmark::State& st) { BM_Step(st, *c); })
          ->ArgName("threads")
          ->Arg(threads)
          ->Iterations(c->iterations)
          ->UseManualTime()
          ->Unit(benchmark::kMillisecond);
}

void print_summary() {
  if (g_results.empty()) return;
  std::printf("\nbench_service: medians over the timed steps (dt = %.3g s) after %d warm-up steps,"
              " free wake at %d rows\n",
              kDt, kWarmupSteps, kMaxRows);
  std::printf("%-5s %6s %11s %7s %6s %13s %9s %12s %7s %16s %17s %9s\n", "case", "panels",
              "wake_panels", "threads", "steps", "in-process ms", "gRPC ms", "overhead ms", "ratio",
              "daemon solver ms", "outside solver ms", "same bits");
  for (const Case* c : {&kKite, &kWing})
    for (const int threads : {1, 2}) {
      const auto it = g_results.find({c->name, threads});
      if (it == g_results.end()) continue;
      const Result& r = it->second;
      std::printf("%-5s %6d %11d %7d %6d %13.3f %9.3f %12.3f %7.3f %16.3f %17.3f %9s\n",
                  c->name.c_str(), r.panels, r.wake_panels, threads, r.samples, r.inprocess_s * 1e3,
                  r.grpc_s * 1e3, r.overhead_s * 1e3, r.ratio, r.daemon_solver_s * 1e3,
                  r.outside_solver_s * 1e3, r.same_bits ? "yes" : "NO");
    }
  std::printf("overhead and ratio: medians of the per-step gRPC - in-process and gRPC / in-process;"
              " outside solver: median of gRPC minus the daemon's own Solver::step time.\n");
}

}  // namespace

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  print_summary();
  if (g_daemon) {
    const int status = g_daemon->stop();
    if (status != 0) std::fprintf(stderr, "bench_service: vortexd exited with status %d\n", status);
    g_daemon.reset();
  }
  return 0;
}
