// Solver: the checks at the engine's boundary and the order of the phases (engine.h lists the
// files of the phases).
#include "vortexd/panel/solver.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "assembly.h"
#include "body_cache.h"
#include "engine.h"
#include "linear_solve.h"
#include "parallel_for.h"
#include "surface_pressure.h"
#include "vortexd/panel/format.h"
#include "vortexd/panel/wake.h"
#include "workspace_impl.h"

namespace vortexd::panel {

namespace {

using detail::Clock;
using detail::Context;
using detail::seconds_since;

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

template <class T>
std::string num(T v) {
  return format_number(v);
}

// ---- checks ---------------------------------------------------------------------------------

// |v| <= limit (finite), else std::invalid_argument naming the field.
void check_bound(const Vector3& v, double limit, const std::string& field, const char* unit) {
  if (!v.allFinite()) bad(field + " is not finite");
  if (!(v.norm() <= limit))
    bad(field + ": magnitude " + num(v.norm()) + " " + unit + " is beyond the engine's range of " +
        num(limit) + " " + unit + " (solver.h)");
}

// Per-node arrays (shape, deformation velocity): empty, or one finite vector per node, each
// within `limit`.
void check_per_node(const Body& body, const std::vector<std::vector<Vector3>>& per_surface,
                    const std::string& field, double limit, const char* unit) {
  if (per_surface.empty()) return;
  if (per_surface.size() != body.surfaces.size())
    bad(field + ": expected " + num(body.surfaces.size()) + " surfaces, got " +
        num(per_surface.size()));
  for (std::size_t s = 0; s < per_surface.size(); ++s) {
    if (per_surface[s].size() != body.surfaces[s].node_count())
      bad(field + "[" + num(s) + "]: expected " + num(body.surfaces[s].node_count()) +
          " nodes, got " + num(per_surface[s].size()));
    for (std::size_t v = 0; v < per_surface[s].size(); ++v) {
      // The field's name only for a bad node: this runs on every node at every step.
      const Vector3& x = per_surface[s][v];
      if (x.allFinite() && x.norm() <= limit) continue;
      check_bound(x, limit, field + "[" + num(s) + "][" + num(v) + "]", unit);
    }
  }
}

void check_body(const Body& body, const BodyState& bs, std::size_t b) {
  const std::string name = "state.bodies[" + num(b) + "] ('" + body.name + "')";
  check_bound(bs.pose.position, kMaxPosition, name + ".pose.position", "m");
  const double qn = bs.pose.attitude.coeffs().norm();
  if (!bs.pose.attitude.coeffs().allFinite() || !(qn > 1e-6))
    bad(name + ".pose.attitude is not a normalisable quaternion (norm " + num(qn) + ")");
  check_bound(bs.velocity, kMaxSpeed, name + ".velocity", "m/s");
  check_bound(bs.angular_velocity, kMaxAngularVelocity, name + ".angular_velocity", "rad/s");
  check_per_node(body, bs.surface_nodes, name + ".surface_nodes", kMaxPosition, "m");
  check_per_node(body, bs.surface_node_velocities, name + ".surface_node_velocities", kMaxSpeed,
                 "m/s");
}

// The layout the engine indexes (wake.h, state.h): (rows + 1) x slots nodes, rows x segments
// strengths, rows within what this solver keeps (and an int can count).
void check_wake(const Model& model, const WakeState& wk, std::size_t w, int max_rows) {
  const WakeTopology& topo = model.wakes()[w];
  const std::string name =
      "state.wakes[" + num(w) + "] (body '" + model.bodies()[topo.body].name + "')";
  if (wk.slots == 0 && wk.nodes.empty() && wk.strength.empty()) return;  // not started
  const std::size_t slots = topo.slot_node.size();
  if (slots == 0 || wk.slots < 0 || static_cast<std::size_t>(wk.slots) != slots)
    bad(name + ".slots = " + num(wk.slots) + ": expected " + num(slots) +
        " (the trailing edge's nodes), or 0 with no nodes and no strengths (no wake yet)");
  const std::size_t n = wk.nodes.size();
  if (n < slots || n % slots != 0 || n > static_cast<std::size_t>(INT_MAX))
    bad(name + ".nodes: " + num(n) + " nodes: expected (rows + 1) * slots with slots = " +
        num(slots));
  const std::size_t rows = n / slots - 1;
  if (rows > static_cast<std::size_t>(max_rows))
    bad(name + ": " + num(rows) + " rows, more than wake.max_rows = " + num(max_rows));
  const std::size_t strengths = rows * topo.segment_slots.size();
  if (wk.strength.size() != strengths)
    bad(name + ".strength: expected rows * segments = " + num(rows) + " * " +
        num(topo.segment_slots.size()) + " = " + num(strengths) + " values, got " +
        num(wk.strength.size()));
  for (std::size_t k = 0; k < n; ++k)
    if (!wk.nodes[k].allFinite()) bad(name + ".nodes[" + num(k) + "] is not finite");
  for (std::size_t k = 0; k < strengths; ++k)
    if (!std::isfinite(wk.strength[k])) bad(name + ".strength[" + num(k) + "] is not finite");
}

// The results of the latest solve, which the next one reads (warm start, dmu/dt, induced field).
void check_results(const Model& model, const State& state) {
  const auto n = static_cast<Eigen::Index>(model.panel_count());
  const auto sized = [&](Eigen::Index size, const char* field) {
    if (size != 0 && size != n)
      bad(std::string("state.") + field + ": " + num(size) +
          " values, expected 0 or one per panel (" + num(n) + ")");
  };
  sized(state.doublet.size(), "doublet");
  sized(state.source.size(), "source");
  sized(state.dphi_dt.size(), "dphi_dt");
  sized(state.previous_doublet.size(), "previous_doublet");
  if (!(state.previous_dt >= 0) || !std::isfinite(state.previous_dt))
    bad("state.previous_dt = " + num(state.previous_dt) + ": must be >= 0 and finite");
  for (Eigen::Index i = 0; i < state.previous_doublet.size(); ++i)
    if (!std::isfinite(state.previous_doublet[i]))
      bad("state.previous_doublet[" + num(i) + "] is not finite");
  sized(state.pressure.size(), "pressure");
  sized(static_cast<Eigen::Index>(state.surface_velocity.size()), "surface_velocity");
  if (!state.solved) return;
  for (const auto& [v, field] : {std::pair{&state.doublet, "doublet"},
                                 std::pair{&state.source, "source"},
                                 std::pair{&state.pressure, "pressure"}})
    if (v->size() != n) bad(std::string("state.solved is set but state.") + field + " is empty");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(state.doublet[i])) bad("state.doublet[" + num(i) + "] is not finite");
    if (!std::isfinite(state.source[i])) bad("state.source[" + num(i) + "] is not finite");
  }
}

// ---- the kinematic step bound (Solver::max_step) ----------------------------------------------

struct TravelBound {
  double speed = 0.0;  // fastest flow relative to a body point, m/s
  double row = std::numeric_limits<double>::infinity();  // shortest row length, m
  double max_dt = std::numeric_limits<double>::infinity();
};

TravelBound travel_bound(const Model& m, const Options& options, const State& st) {
  TravelBound t;
  if (m.wakes().empty()) return t;
  double speed = st.wind.norm();
  for (std::size_t b = 0; b < m.bodies().size(); ++b) {
    const BodyState& bs = st.bodies[b];
    double radius = 0.0;
    for (std::size_t s = 0; s < m.bodies()[b].surfaces.size(); ++s)
      for (const auto& x : detail::surface_nodes(m.bodies()[b], bs, static_cast<int>(s)))
        radius = std::max(radius, x.norm());
    speed = std::max(speed,
                     st.wind.norm() + bs.velocity.norm() + bs.angular_velocity.norm() * radius);
  }
  for (const auto& topo : m.wakes()) t.row = std::min(t.row, detail::row_length(options, topo));
  t.speed = speed;
  t.max_dt = kMaxStepTravelRows * t.row / (2.0 * speed);  // +inf at rest
  return t;
}

// ---- one solve: the phases in order ------------------------------------------------------------

// The Kutta rows' strengths from mu, and this solve's share of the rows the step shed.
void set_kutta_strengths(const Model& model, const Eigen::VectorXd& mu,
                         const std::vector<int>* shed_rows, State& state) {
  for (std::size_t w = 0; w < state.wakes.size(); ++w) {
    const WakeTopology& topo = model.wakes()[w];
    WakeState& ws = state.wakes[w];
    if (ws.rows() < 1) continue;
    const std::size_t nseg = topo.segment_slots.size();
    const int shed = shed_rows && w < shed_rows->size() ? (*shed_rows)[w] : 0;
    for (std::size_t s = 0; s < nseg; ++s) {
      const double kutta = mu[topo.upper_panel[s]] - mu[topo.lower_panel[s]];
      ws.strength[s] = kutta;
      for (int r = 1; r <= std::min(shed, ws.rows() - 1); ++r)
        ws.strength[r * nseg + s] += detail::shed_weight(r, shed) * kutta;
    }
  }
}

// Solves the Dirichlet problem at the state's current geometry and kinematics; fills
// state.doublet, source, surface_velocity, pressure and the Kutta strengths; dphi_dt from
// previous (body-fixed) doublets when given. remesh: wake panels removed / added since
// `previous` was computed, whose effect is taken out of dphi/dt.
SolveSummary solve(const Context& ctx, State& state, const Eigen::VectorXd* previous, double dt,
                   const WakeChange* remesh, const std::vector<int>* shed_rows = nullptr) {
  const auto t0 = Clock::now();
  const int n = ctx.model.panel_count();
  detail::update_caches(ctx, state);
  const detail::World world = detail::build_world(ctx, state);
  const detail::WakePanels wake = detail::collect_wake(ctx, state, shed_rows);
  detail::Sources sources = detail::panel_sources(ctx, world, state);
  const detail::System system = detail::assemble(ctx, world, wake, sources.sigma);
  const double assembly_seconds = seconds_since(t0);

  const auto t1 = Clock::now();
  Eigen::VectorXd remesh_rhs;
  if (remesh && !remesh->empty() && previous) remesh_rhs = detail::remesh_rhs(ctx, world, *remesh);
  const bool warm = state.solved && state.doublet.size() == n;
  detail::LinearSolution x;
  SolveSummary summary =
      detail::solve_linear(ctx, *ctx.work, system.rhs, remesh_rhs, warm ? &state.doublet : nullptr,
                           &x, {&system.kutta_columns, &system.kutta_pairs});
  summary.wake_panels = static_cast<int>(wake.panels.size());
  summary.assembly_seconds = assembly_seconds;
  summary.solve_seconds = seconds_since(t1);
  if (!summary.converged) {
    if (summary.message.empty()) summary.message = "linear solve produced non-finite values";
    summary.total_seconds = seconds_since(t0);
    return summary;
  }

  set_kutta_strengths(ctx.model, x.mu, shed_rows, state);
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const std::vector<Vector3> w_t =
      marcov ? detail::marcov_tangential_velocity(ctx, world, wake, system, sources.sigma, x.mu)
             : std::vector<Vector3>();
  detail::DoubletRate rate =
      detail::doublet_rate(x.mu, previous, x.correction, dt, state.previous_doublet,
                           state.previous_dt, ctx.options.solver.time_order);
  detail::surface_pressure(ctx, world, sources, x.mu, w_t, std::move(rate.rate), state);
  state.previous_doublet = std::move(rate.carried);
  state.previous_dt = rate.dt;
  state.doublet = std::move(x.mu);
  state.source = std::move(sources.sigma);
  state.solved = true;
  summary.total_seconds = seconds_since(t0);
  return summary;
}

void throw_if_failed(const SolveSummary& s) {
  if (!s.converged) throw std::runtime_error("panel solve failed: " + s.message);
}

// ---- the phases of a step before its solve -----------------------------------------------------

// 0. Wakes: start empty ones at the current trailing edge; cut a steady wake into rows.
void start_wakes(const Context& ctx, State& next) {
  const auto& topos = ctx.model.wakes();
  for (std::size_t w = 0; w < topos.size(); ++w) {
    WakeState& ws = next.wakes[w];
    if (ws.rows() < 1)
      start_wake(ws, topos[w], detail::trailing_edge_positions(ctx, next, topos[w]));
    else
      unfreeze_steady_wake(ws, topos[w], detail::row_length(ctx.options, topos[w]),
                           ctx.options.wake.max_rows);
  }
}

// 1. Move the free wake nodes with the flow at time t.
void convect_wakes(const Context& ctx, State& next, double dt) {
  std::vector<Vector3*> free_nodes;
  for (auto& ws : next.wakes)
    for (int r = 1; r <= ws.rows(); ++r)
      for (int k = 0; k < ws.slots; ++k) free_nodes.push_back(&ws.node(r, k));
  std::vector<Vector3> u(free_nodes.size(), next.wind);
  if (ctx.options.wake.mode == WakeMode::kFree) {
    detail::update_caches(ctx, next);
    const detail::World world = detail::build_world(ctx, next);
    const detail::WakePanels wake = detail::collect_wake(ctx, next);
    const double ffr = ctx.options.solver.far_field_ratio;
    const detail::VelocityField field =
        detail::induced_field(world, next, wake, ffr, detail::default_core(ctx));
    detail::parallel_for(static_cast<int>(free_nodes.size()), ctx.threads,
                         detail::Schedule::dynamic_chunks(16),
                         [&](int k) { u[k] += field(*free_nodes[k]); });
  }
  for (std::size_t k = 0; k < free_nodes.size(); ++k) *free_nodes[k] += dt * u[k];
}

// 3. Trailing-edge rows follow the bodies; shed and coarsen. What the merging changed goes to
// *change. Returns, per wake, the rows shed by this step that the solve completes (trapezoidal
// shedding: the material a step sheds left the trailing edge over the whole step, so a shed
// row's strength is shed_weight x the new Kutta strength + the rest x the last one, which the
// rows hold until the solve).
std::vector<int> shed_wakes(const Context& ctx, State& next, double dt, WakeChange* change) {
  const auto& topos = ctx.model.wakes();
  std::vector<int> shed(topos.size(), 0);
  for (std::size_t w = 0; w < topos.size(); ++w) {
    WakeState& ws = next.wakes[w];
    const std::vector<Vector3> te = detail::trailing_edge_positions(ctx, next, topos[w]);
    for (int k = 0; k < ws.slots; ++k) ws.node(0, k) = te[k];
    const double row = detail::row_length(ctx.options, topos[w]);
    // Refuse a dt whose travel would cut the Kutta row into more than kMaxKuttaCutRows rows
    // (tests/fuzz: dt = 1e189 overflowed the int row count); next is a copy, state unchanged.
    const double rows = kutta_cut_rows(ws, row);
    if (!(rows <= kMaxKuttaCutRows))
      bad("dt = " + num(dt) + ": the wake of body '" + ctx.model.bodies()[topos[w].body].name +
          "' would shed " + num(rows) + " rows of " + num(row) + " m in one step, more than " +
          num(kMaxKuttaCutRows) + ": take smaller steps");
    const int added = shed_kutta_row(ws, topos[w], row, change);
    merge_far_wake(ws, topos[w], ctx.options.wake.max_rows, change);
    // Rows merged into the far wake by a tiny max_rows stay with the last Kutta strength.
    if (added > 0 && added <= ws.rows() - 2) {
      shed[w] = added;
      const std::size_t nseg = topos[w].segment_slots.size();
      for (int r = 1; r <= added; ++r)
        for (std::size_t s = 0; s < nseg; ++s)
          ws.strength[r * nseg + s] *= 1.0 - detail::shed_weight(r, added);
    }
  }
  return shed;
}

}  // namespace

// ---- Solver ------------------------------------------------------------------------------------

Solver::Solver(std::shared_ptr<const Model> model, Options options)
    : model_(std::move(model)), options_(std::move(options)) {
  if (!model_) bad("model is null");
  options_.validate();
}

Solver::~Solver() = default;
Solver::Solver(Solver&&) noexcept = default;
Solver& Solver::operator=(Solver&&) noexcept = default;

detail::WorkspaceImpl& Solver::open(Workspace& workspace) const {
  if (!workspace.impl_) bad("workspace: empty (moved from)");
  detail::WorkspaceImpl& w = *workspace.impl_;
  if (w.model.get() != model_.get())
    bad("workspace: built for another model (make it with this solver's make_workspace())");
  const bool same = w.far_field_ratio == options_.solver.far_field_ratio &&
                    w.surface_velocity == options_.solver.surface_velocity &&
                    w.mode_table_step == options_.solver.mode_table_step;
  if (w.built && !same) {
    w.cache.clear();
    w.cache.resize(model_->bodies().size());
  }
  w.far_field_ratio = options_.solver.far_field_ratio;
  w.surface_velocity = options_.solver.surface_velocity;
  w.mode_table_step = options_.solver.mode_table_step;
  w.built = true;
  return w;
}

State Solver::initial_state() const {
  State s;
  s.bodies.resize(model_->bodies().size());
  s.wakes.resize(model_->wakes().size());
  return s;
}

void Solver::check(const State& state) const {
  const auto& bodies = model_->bodies();
  if (state.bodies.size() != bodies.size())
    bad("state.bodies: expected " + num(bodies.size()) + " bodies, got " +
        num(state.bodies.size()));
  if (!state.wakes.empty() && state.wakes.size() != model_->wakes().size())
    bad("state.wakes: expected " + num(model_->wakes().size()) + " wakes, got " +
        num(state.wakes.size()));
  if (!std::isfinite(state.time)) bad("state.time is not finite");
  check_bound(state.wind, kMaxSpeed, "state.wind", "m/s");
  for (std::size_t b = 0; b < bodies.size(); ++b) check_body(bodies[b], state.bodies[b], b);
  for (std::size_t w = 0; w < state.wakes.size(); ++w)
    check_wake(*model_, state.wakes[w], w, options_.wake.max_rows);
  check_results(*model_, state);
}

double Solver::max_step(const State& state) const {
  check(state);
  return travel_bound(*model_, options_, state).max_dt;
}

std::size_t Solver::estimated_peak_bytes() const {
  const auto n = static_cast<std::size_t>(model_->panel_count());
  const bool marcov = options_.solver.surface_velocity == SurfaceVelocity::kMarcov;
  std::size_t doubles = n * n;  // the system matrix
  std::size_t table = 0;
  for (std::size_t b = 0; b < model_->bodies().size(); ++b) {
    const auto nb = static_cast<std::size_t>(model_->body_end(static_cast<int>(b)) -
                                             model_->body_begin(static_cast<int>(b)));
    const std::size_t block = nb * nb;
    const std::size_t factors =
        block * (nb <= static_cast<std::size_t>(detail::kInverseMaxSize) ? 2 : 1);
    doubles += 2 * block + factors;                              // D, S; LU (and inverse)
    if (marcov) doubles += 4 * block;                            // Vdl, Vdm, Vsl, Vsm
    if (!model_->bodies()[b].modes.empty()) doubles += factors;  // the rest shape's LU
    if (model_->bodies()[b].modes.size() == 1 && options_.solver.mode_table_step > 0 &&
        detail::mode_table_fits(nb, marcov))
      table += detail::kModeTableBytes;
  }
  std::size_t wake = 0;
  for (const auto& topo : model_->wakes()) wake += topo.segment_slots.size();
  wake *= static_cast<std::size_t>(options_.wake.max_rows);
  // Per wake panel: its PanelData twice (state copy of a step, flattened wake), nodes and
  // strengths; per Kutta segment a column of n doubles (assembly and preconditioner).
  std::size_t kutta = 0;
  for (const auto& topo : model_->wakes()) kutta += topo.segment_slots.size();
  return sizeof(double) * (doubles + 2 * n * kutta) + table + wake * (2 * sizeof(PanelData) + 64);
}

double Solver::row_length(int wake) const {
  if (wake < 0 || static_cast<std::size_t>(wake) >= model_->wakes().size())
    bad("row_length: wake = " + num(wake) + ": the model has " + num(model_->wakes().size()) +
        " wakes");
  return detail::row_length(options_, model_->wakes()[wake]);
}

SolveSummary Solver::solve_steady(Workspace& workspace, State& state) const {
  check(state);
  detail::WorkspaceImpl& ws = open(workspace);
  const Context ctx{*model_, options_, ws.cache, detail::thread_count(options_), &ws.work};
  const detail::ThreadLimit limit(ctx.threads);
  State next = state;
  next.wakes.resize(model_->wakes().size());
  for (std::size_t w = 0; w < model_->wakes().size(); ++w) {
    const WakeTopology& topo = model_->wakes()[w];
    const std::vector<Vector3> te = detail::trailing_edge_positions(ctx, next, topo);
    const BodyState& bs = next.bodies[topo.body];
    std::vector<Vector3> dir(te.size());
    for (std::size_t k = 0; k < te.size(); ++k) {
      const Vector3 v = next.wind - detail::body_point_velocity(bs, te[k]);
      if (!(v.norm() > 0)) bad("solve_steady: no relative wind at the trailing edge of body '" +
                               model_->bodies()[topo.body].name + "'");
      dir[k] = v.normalized();
    }
    const double length = options_.wake.steady_length * model_->bodies()[topo.body].reference.span;
    make_steady_wake(next.wakes[w], topo, te, dir, length);
  }
  const SolveSummary summary = solve(ctx, next, nullptr, 0.0, nullptr);
  throw_if_failed(summary);
  state = std::move(next);
  return summary;
}

SolveSummary Solver::step(Workspace& workspace, State& state, double dt,
                          const std::function<bool()>& cancel) const {
  auto poll = [&] {
    if (cancel && cancel()) throw Cancelled();
  };
  if (!(dt > 0) || !std::isfinite(dt)) bad("dt = " + num(dt) + ": must be > 0 and finite");
  check(state);
  const TravelBound bound = travel_bound(*model_, options_, state);
  if (!(dt <= bound.max_dt))
    bad("dt = " + num(dt) + ": the wake would travel about " + num(2.0 * bound.speed * dt) +
        " m in one step, more than " + num(kMaxStepTravelRows) + " wake rows of " +
        num(bound.row) + " m (max_step = " + num(bound.max_dt) + " s): take smaller steps");
  detail::WorkspaceImpl& ws = open(workspace);
  const Context ctx{*model_, options_, ws.cache, detail::thread_count(options_), &ws.work};
  const detail::ThreadLimit limit(ctx.threads);
  const auto t0 = Clock::now();
  State next = state;
  next.wakes.resize(model_->wakes().size());
  start_wakes(ctx, next);
  convect_wakes(ctx, next, dt);
  poll();
  // 2. Rigid motion of the bodies over dt with constant velocities. Written here, not in a
  // function of its own: GCC fuses the quaternion product's multiply-adds (FMA) differently
  // when it is out of line, and the attitude then differs from the unsplit engine's in the last
  // bit.
  for (auto& bs : next.bodies) {
    bs.pose.position += dt * bs.velocity;
    const double angle = bs.angular_velocity.norm() * dt;
    if (angle > 0) {
      const Eigen::Quaterniond dq(Eigen::AngleAxisd(angle, bs.angular_velocity.normalized()));
      bs.pose.attitude = (dq * bs.pose.attitude.normalized()).normalized();
    }
  }
  next.time += dt;
  next.step_index += 1;
  WakeChange change;
  const std::vector<int> shed = shed_wakes(ctx, next, dt, &change);
  const double wake_seconds = seconds_since(t0);
  poll();

  // 4. Solve at t + dt.
  const bool has_previous = state.solved && state.doublet.size() == model_->panel_count();
  const Eigen::VectorXd previous = has_previous ? state.doublet : Eigen::VectorXd();
  SolveSummary summary = solve(ctx, next, has_previous ? &previous : nullptr, dt, &change, &shed);
  throw_if_failed(summary);
  poll();
  summary.wake_seconds = wake_seconds;
  summary.total_seconds = seconds_since(t0);
  state = std::move(next);
  return summary;
}

std::vector<Vector3> Solver::flow_velocity(Workspace& workspace, const State& state,
                                           const std::vector<Vector3>& points) const {
  check(state);
  detail::WorkspaceImpl& ws = open(workspace);
  const Context ctx{*model_, options_, ws.cache, detail::thread_count(options_), &ws.work};
  const detail::ThreadLimit limit(ctx.threads);
  detail::update_caches(ctx, state);
  const detail::World world = detail::build_world(ctx, state);
  const detail::WakePanels wake = detail::collect_wake(ctx, state);
  std::vector<Vector3> out(points.size());
  const double ffr = options_.solver.far_field_ratio;
  const detail::VelocityField field = detail::induced_field(world, state, wake, ffr, 0.0);
  detail::parallel_for(static_cast<int>(points.size()), ctx.threads,
                       detail::Schedule::dynamic_chunks(16),
                       [&](int k) { out[k] = state.wind + field(points[k]); });
  return out;
}

}  // namespace vortexd::panel
