// Session: see session.h for the contract. Every mutating call works on a copy of the session's
// Snapshot (or of its panel State) and commits with a move only once nothing can fail any more.
#include "vortexd/session/session.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "vortexd/panel/format.h"
#include "vortexd/panel/surface.h"
#include "vortexd/session/record.h"
#include "vortexd/session/store.h"

namespace vortexd::session {

namespace {

[[noreturn]] void fail(Code code, const std::string& message) { throw SessionError(code, message); }
[[noreturn]] void invalid(const std::string& message) { fail(Code::kInvalidArgument, message); }

// The formatter of every number in a message (shortest round trip, format.h).
std::string num(double v) { return panel::format_number(v); }

// (built by appending: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string&&)
std::string vec(const Vector3& v) {
  std::string out = "(";
  out.append(num(v.x())).append(", ").append(num(v.y())).append(", ").append(num(v.z()));
  return out.append(")");
}

std::string quat(const Eigen::Quaterniond& q) {
  std::string out = "(w ";
  out.append(num(q.w())).append(", x ").append(num(q.x())).append(", y ").append(num(q.y()));
  return out.append(", z ").append(num(q.z())).append(")");
}

std::string field_of(std::size_t i) { return "bodies[" + std::to_string(i) + "]"; }

// B -> W of a body state, with the attitude normalised exactly as the engine does.
Eigen::Isometry3d transform_of(const panel::BodyState& bs) {
  panel::Pose p = bs.pose;
  p.attitude.normalize();
  return p.transform();
}

int find_body(const panel::Model& model, const std::string& name) {
  const auto& bodies = model.bodies();
  for (std::size_t b = 0; b < bodies.size(); ++b)
    if (bodies[b].name == name) return static_cast<int>(b);
  return -1;
}

std::size_t total_nodes(const panel::Body& body) {
  std::size_t n = 0;
  for (const auto& s : body.surfaces) n += s.node_count();
  return n;
}

// Checks that a deformed shape is still a valid mesh: finite nodes and non-degenerate panels,
// with Surface::validate's criterion (area > 1e-10 diameter^2, the area of make_panel). The
// topology (closed, manifold) was checked with the model and does not change with the nodes,
// so the surface is not rebuilt: this runs at every steered step.
void check_deformed(const panel::Body& body, const std::vector<std::vector<Vector3>>& nodes,
                    const std::string& field) {
  for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
    const panel::Surface& surface = body.surfaces[s];
    const auto bad = [&](const std::string& what) {
      std::string message = field;
      message += ": the deformed surface '" + surface.name() + "' of body '" + body.name;
      message += "' is invalid: surface '" + surface.name() + "': ";
      message += what;
      invalid(message);
    };
    const auto& x = nodes[s];
    for (std::size_t v = 0; v < x.size(); ++v)
      if (!x[v].allFinite()) bad("node " + std::to_string(v) + " is not finite");
    for (std::size_t i = 0; i < surface.panel_count(); ++i) {
      const auto& p = surface.panels()[i];
      const int c = surface.corner_count(i);
      const Vector3 normal_area = c == 3
                                      ? Vector3(0.5 * (x[p[1]] - x[p[0]]).cross(x[p[2]] - x[p[0]]))
                                      : Vector3(0.5 * (x[p[2]] - x[p[0]]).cross(x[p[3]] - x[p[1]]));
      double d = 0.0;
      for (int a = 0; a < c; ++a)
        for (int b = a + 1; b < c; ++b) d = std::max(d, (x[p[a]] - x[p[b]]).norm());
      const double area = normal_area.norm();
      if (!(area > 1e-10 * d * d) || !(d > 0))
        bad("panel " + std::to_string(i) + " is degenerate (area " + num(area) + " m^2, diameter " +
            num(d) + " m)");
    }
  }
}

// sum_k weight_k * displacement_k per node, on top of the rest shape (at_rest) or of zero; empty
// when every weight is zero (so that a body at its rest shape uses its cache, bit for bit, and
// a still shape has no deformation velocity).
std::vector<std::vector<Vector3>> mode_sum(const panel::Body& body, const std::vector<Mode>& modes,
                                           const std::vector<double>& weights, bool at_rest) {
  const bool any = std::any_of(weights.begin(), weights.end(), [](double w) { return w != 0.0; });
  std::vector<std::vector<Vector3>> out;
  if (!any) return out;
  out.resize(body.surfaces.size());
  for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
    if (at_rest) out[s] = body.surfaces[s].nodes();
    else out[s].assign(body.surfaces[s].node_count(), Vector3::Zero());
    for (std::size_t k = 0; k < modes.size(); ++k) {
      const double w = weights[k];
      if (w == 0.0) continue;
      const auto& d = modes[k].displacement[s];
      for (std::size_t v = 0; v < out[s].size(); ++v) out[s][v] += w * d[v];
    }
  }
  return out;
}

// Values by mode name (amplitudes or rates) into `into` (one per mode); unknown names and
// non-finite values are kInvalidArgument naming `field`.
void set_by_mode(const std::map<std::string, double>& values, const std::vector<Mode>& modes,
                 const panel::Body& body, const std::string& field, std::vector<double>& into) {
  for (const auto& [name, value] : values) {
    const std::string& wanted = name;  // (clang 14 cannot capture a structured binding)
    const auto it = std::find_if(modes.begin(), modes.end(),
                                 [&](const Mode& mode) { return mode.name == wanted; });
    if (it == modes.end()) invalid("unknown mode '" + name + "' of body '" + body.name + "'");
    if (!std::isfinite(value))
      invalid(field + "['" + name + "'] = " + num(value) + ": must be finite");
    into[static_cast<std::size_t>(it - modes.begin())] = value;
  }
}

// All nodes' vectors of a body (positions or velocities, surfaces concatenated), checked for
// count and finiteness (kInvalidArgument naming `field`) and split by surface.
std::vector<std::vector<Vector3>> per_surface(const std::vector<Vector3>& all,
                                              const panel::Body& body, const std::string& field) {
  const std::size_t expected = total_nodes(body);
  if (all.size() != expected)
    invalid(field + ": expected " + std::to_string(expected) + ", got " + std::to_string(all.size()) +
            " (all nodes of body '" + body.name + "', surfaces concatenated)");
  for (std::size_t v = 0; v < all.size(); ++v)
    if (!all[v].allFinite())
      invalid(field + "[" + std::to_string(v) + "] = " + vec(all[v]) + ": must be finite");
  std::vector<std::vector<Vector3>> out(body.surfaces.size());
  std::size_t offset = 0;
  for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
    const std::size_t n = body.surfaces[s].node_count();
    out[s].assign(all.begin() + static_cast<std::ptrdiff_t>(offset),
                  all.begin() + static_cast<std::ptrdiff_t>(offset + n));
    offset += n;
  }
  return out;
}

// Moment points are validated before anything is computed or changed.
void check_moment_points(const panel::Model& model, const std::map<std::string, Vector3>& points) {
  for (const auto& [name, p] : points) {
    if (find_body(model, name) < 0) invalid("moment_points: unknown body '" + name + "'");
    if (!p.allFinite()) invalid("moment_points['" + name + "'] = " + vec(p) + ": must be finite");
  }
}

LoadsResult make_loads(const panel::Model& model, const panel::State& state, double density,
                       const std::map<std::string, Vector3>& points) {
  LoadsResult out;
  out.time = state.time;
  out.step_index = static_cast<std::uint64_t>(state.step_index);
  const auto& bodies = model.bodies();
  try {
    // The engine's default reference points for every body, then the given ones for the bodies
    // named (loads are O(panels), negligible next to a solve). Bodies not named get exactly the
    // engine's default bits.
    out.loads = panel::compute_loads(model, state, density);
    if (!points.empty()) {
      std::vector<Vector3> reference;
      reference.reserve(bodies.size());
      for (std::size_t b = 0; b < bodies.size(); ++b) {
        const auto it = points.find(bodies[b].name);
        reference.push_back(it != points.end() ? it->second : out.loads[b].reference_point);
      }
      std::vector<panel::BodyLoads> custom = panel::compute_loads(model, state, density, reference);
      for (std::size_t b = 0; b < bodies.size(); ++b)
        if (points.count(bodies[b].name) != 0) out.loads[b] = std::move(custom[b]);
    }
  } catch (const std::invalid_argument& e) {
    fail(Code::kInternal, std::string("loads: ") + e.what());
  }
  for (const auto& body : bodies) out.bodies.push_back(body.name);
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

namespace {

// Admission by memory, before anything is allocated: a 20,000-panel session needs about 13 GB
// of dense blocks and once got the daemon OOM-killed with every session.
void check_memory(const panel::Solver& solver, const panel::Model& model, long long wake_panels,
                  const Limits& limits) {
  const std::size_t peak = solver.estimated_peak_bytes();
  if (limits.max_session_bytes == 0 || peak <= limits.max_session_bytes) return;
  const std::string n = std::to_string(model.panel_count());
  fail(Code::kResourceExhausted,
       "the session would need about " + std::to_string(peak >> 20) + " MiB at its largest (" + n +
           " panels: dense influence blocks of " + n + "^2 doubles; " +
           std::to_string(wake_panels) + " wake panels), more than the daemon's budget of " +
           std::to_string(limits.max_session_bytes >> 20) +
           " MiB per session (--max-session-memory-mb): use fewer panels");
}

}  // namespace

Session::Session(std::string id, SessionSetup setup, const Limits& limits)
    : id_(std::move(id)), label_(std::move(setup.label)), limits_(limits) {
  // 1. The setup itself: bodies, names, modes.
  if (setup.bodies.empty()) invalid("bodies: at least one body is required");
  std::set<std::string> names;
  for (std::size_t b = 0; b < setup.bodies.size(); ++b) {
    const BodySetup& bsu = setup.bodies[b];
    const panel::Body& body = bsu.body;
    const std::string field = field_of(b);
    if (body.name.empty()) invalid(field + ".name: must not be empty");
    if (!names.insert(body.name).second)
      invalid(field + ".name = '" + body.name + "': duplicate body name");
    std::set<std::string> mode_names;
    for (std::size_t k = 0; k < bsu.modes.size(); ++k) {
      const Mode& mode = bsu.modes[k];
      const std::string mf = field + ".modes[" + std::to_string(k) + "]";
      if (mode.name.empty()) invalid(mf + ".name: must not be empty");
      if (!mode_names.insert(mode.name).second)
        invalid(mf + ".name = '" + mode.name + "': duplicate mode name of body '" + body.name +
                "'");
      if (mode.displacement.size() != body.surfaces.size())
        invalid(mf + ".displacement: expected " + std::to_string(body.surfaces.size()) +
                " surfaces, got " + std::to_string(mode.displacement.size()));
      for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
        const auto& d = mode.displacement[s];
        const std::string sf = mf + ".displacement[" + std::to_string(s) + "]";
        if (d.size() != body.surfaces[s].node_count())
          invalid(sf + ": expected " + std::to_string(body.surfaces[s].node_count()) +
                  " nodes, got " + std::to_string(d.size()));
        for (std::size_t v = 0; v < d.size(); ++v)
          if (!d[v].allFinite())
            invalid(sf + "[" + std::to_string(v) + "] = " + vec(d[v]) + ": must be finite");
      }
    }
  }

  // 2. Options: the daemon's default thread count (here only), the session's limit on it, then
  // the engine's rules.
  panel::Options options = std::move(setup.options);
  if (options.solver.threads == 0 && limits.solver_threads > 0)
    options.solver.threads = limits.solver_threads;
  if (options.solver.threads > limits.max_solver_threads)
    invalid("options: solver.threads = " + std::to_string(options.solver.threads) +
            ": must be <= max_solver_threads = " + std::to_string(limits.max_solver_threads) +
            " (the daemon's --max-solver-threads; by default the machine's cores)");
  try {
    options.validate();
  } catch (const std::invalid_argument& e) {
    invalid(std::string("options: ") + e.what());
  }

  // 3. The model (validates every surface).
  std::vector<panel::Body> bodies;
  bodies.reserve(setup.bodies.size());
  for (auto& bsu : setup.bodies) {
    bsu.body.modes = bsu.modes;  // the engine's hint for its mode table (mode_table.h)
    bodies.push_back(std::move(bsu.body));
  }
  std::shared_ptr<const panel::Model> model;
  try {
    model = std::make_shared<const panel::Model>(std::move(bodies));
  } catch (const panel::GeometryError& e) {
    invalid(e.what());
  } catch (const std::invalid_argument& e) {
    invalid(e.what());
  }

  // 4. Limits.
  if (model->panel_count() > limits.max_panels_per_session)
    fail(Code::kResourceExhausted,
         "max_panels_per_session = " + std::to_string(limits.max_panels_per_session) +
             ": the session has " + std::to_string(model->panel_count()) + " panels");
  long long segments = 0;
  for (const auto& w : model->wakes()) segments += static_cast<long long>(w.segment_slots.size());
  const long long wake_panels = segments * static_cast<long long>(options.wake.max_rows);
  if (wake_panels > limits.max_wake_panels)
    fail(Code::kResourceExhausted,
         "max_wake_panels = " + std::to_string(limits.max_wake_panels) + ": wake.max_rows = " +
             std::to_string(options.wake.max_rows) + " times " + std::to_string(segments) +
             " trailing-edge segments allows " + std::to_string(wake_panels) + " wake panels");

  // 5. Solver and initial state.
  try {
    solver_ = std::make_unique<panel::Solver>(model, std::move(options));
  } catch (const std::invalid_argument& e) {
    invalid(std::string("options: ") + e.what());
  }
  check_memory(*solver_, *model, wake_panels, limits);
  reserved_bytes_ = solver_->estimated_peak_bytes();
  workspace_.emplace(solver_->make_workspace());
  now_.state = solver_->initial_state();
  setups_ = std::move(setup.bodies);  // the bodies were moved into the model; modes stay here
  now_.amplitudes.resize(setups_.size());
  for (std::size_t b = 0; b < setups_.size(); ++b)
    now_.amplitudes[b].assign(setups_[b].modes.size(), 0.0);
  now_.rates = now_.amplitudes;
  publish();
}

Info Session::info() const { return info_of(now_, saved_states()); }

Info Session::info_of(const Snapshot& s, int saved_states) const {
  Info out;
  out.id = id_;
  out.label = label_;
  out.time = s.state.time;
  out.step_index = static_cast<std::uint64_t>(s.state.step_index);
  out.panels = model().panel_count();
  const auto& topos = model().wakes();
  for (std::size_t w = 0; w < topos.size() && w < s.state.wakes.size(); ++w)
    out.wake_panels += s.state.wakes[w].rows() * static_cast<int>(topos[w].segment_slots.size());
  out.saved_states = saved_states;
  for (const auto& body : model().bodies()) out.bodies.push_back(body.name);
  return out;
}

void Session::persist(const Snapshot* now, const Snapshot* now_after, const std::string* add_id,
                      std::vector<std::string> drop, std::uint64_t counter, int saved_after) {
  if (!store_) return;
  Store::Change change;
  std::string now_record, checkpoint_record;
  if (now) {
    now_record = record::encode_snapshot(*now);
    change.now = &now_record;
  }
  if (add_id) {
    checkpoint_record = record::encode_snapshot(now_);
    change.add_checkpoint_id = *add_id;
    change.add_checkpoint = &checkpoint_record;
  }
  change.drop_checkpoints = std::move(drop);
  change.checkpoint_counter = counter;
  change.info = record::encode_info(owner_, info_of(now_after ? *now_after : now_, saved_after));
  store_->commit(id_, change);
}

void Session::check_snapshot(const Snapshot& s, const std::string& what) const {
  const panel::Model& m = model();
  auto lost = [&](const std::string& message) {
    fail(Code::kDataLoss, "session '" + id_ + "': the stored " + what + " does not fit the model: " + message);
  };
  // The engine checks everything of the panel State it reads (bodies, wakes, results); the rest
  // is the session's.
  try {
    solver_->check(s.state);
  } catch (const std::invalid_argument& e) {
    lost(e.what());
  }
  if (s.state.step_index < 0) lost("negative step index");
  if (s.amplitudes.size() != setups_.size()) lost("mode amplitudes for the wrong number of bodies");
  for (std::size_t b = 0; b < setups_.size(); ++b)
    if (s.amplitudes[b].size() != setups_[b].modes.size())
      lost("mode amplitudes of body '" + m.bodies()[b].name + "'");
  if (s.rates.size() != setups_.size()) lost("mode rates for the wrong number of bodies");
  for (std::size_t b = 0; b < setups_.size(); ++b)
    if (s.rates[b].size() != setups_[b].modes.size())
      lost("mode rates of body '" + m.bodies()[b].name + "'");
  if (s.last_step) {
    if (s.last_step->loads.size() != m.bodies().size() || s.last_step->bodies.size() != m.bodies().size())
      lost("the last step's loads");
    if (!(s.last_dt > 0)) lost("the last step's dt");
  }
}

void Session::recover(Snapshot now, std::deque<std::pair<std::string, Snapshot>> checkpoints,
                      std::uint64_t checkpoint_counter) {
  check_snapshot(now, "state");
  for (const auto& [cp, snapshot] : checkpoints) check_snapshot(snapshot, "checkpoint '" + cp + "'");
  while (checkpoints.size() > static_cast<std::size_t>(std::max(limits_.max_saved_states, 0)))
    checkpoints.pop_front();
  now_ = std::move(now);
  previous_.reset();
  checkpoints_ = std::move(checkpoints);
  checkpoint_counter_ = checkpoint_counter;
  publish();
}

// Updates are applied in order to a copy of the snapshot; it is committed only when every one of
// them (and the engine's check of the whole state) has passed. node_positions replace the shape
// but keep the stored mode amplitudes; a later mode_amplitudes update rebuilds the shape from
// the rest shape and all amplitudes; node_velocities and mode_rates work the same way for the
// deformation velocity. The stored last step is kept, so that a client retrying a
// whole "SetState + Step" exchange still gets its replay.
void Session::set_state(const StateUpdate& update) {
  Snapshot next = updated(update);
  persist(&next, &next, nullptr, {}, checkpoint_counter_, saved_states());
  now_ = std::move(next);
  publish();
}

Session::Snapshot Session::updated(const StateUpdate& update) const {
  const panel::Model& m = model();
  Snapshot next = now_;

  // Finite and within the engine's range (solver.h: kMaxPosition, kMaxSpeed,
  // kMaxAngularVelocity), named as the request names it.
  auto bounded = [](const Vector3& v, double limit, const std::string& name, const char* unit,
                    const std::string& where) {
    if (!v.allFinite()) invalid(name + " = " + vec(v) + ": must be finite" + where);
    if (!(v.norm() <= limit))
      invalid(name + " = " + vec(v) + ": magnitude " + num(v.norm()) + " " + unit +
              " is beyond the engine's range of " + num(limit) + " " + unit + where);
  };
  if (update.wind) {
    bounded(*update.wind, panel::kMaxSpeed, "wind", "m/s", "");
    next.state.wind = *update.wind;
  }

  for (std::size_t i = 0; i < update.bodies.size(); ++i) {
    const BodyUpdate& u = update.bodies[i];
    const std::string field = field_of(i);
    const int b = find_body(m, u.body);
    if (b < 0) invalid("unknown body '" + u.body + "'");
    const panel::Body& body = m.bodies()[b];
    const std::vector<Mode>& modes = setups_[b].modes;
    panel::BodyState& bs = next.state.bodies[b];

    const std::string where = " (body '" + body.name + "')";
    auto check = [&](const std::optional<Vector3>& v, const char* name, double limit,
                     const char* unit) {
      if (v) bounded(*v, limit, field + "." + name, unit, where);
    };
    check(u.position, "position", panel::kMaxPosition, "m");
    check(u.velocity, "velocity", panel::kMaxSpeed, "m/s");
    check(u.angular_velocity, "angular_velocity", panel::kMaxAngularVelocity, "rad/s");
    // Node velocities, given or from mode rates: the largest, named by the request's field.
    auto check_nodes = [&](const std::vector<std::vector<Vector3>>& nodes, const std::string& name,
                           double limit, const char* unit) {
      for (std::size_t s = 0; s < nodes.size(); ++s)
        for (std::size_t v = 0; v < nodes[s].size(); ++v)
          if (!(nodes[s][v].norm() <= limit))
            bounded(nodes[s][v], limit,
                    name + " (surface " + std::to_string(s) + ", node " + std::to_string(v) + ")",
                    unit, where);
    };
    if (u.position) bs.pose.position = *u.position;
    if (u.velocity) bs.velocity = *u.velocity;
    if (u.angular_velocity) bs.angular_velocity = *u.angular_velocity;
    if (u.attitude) {
      const auto& c = u.attitude->coeffs();
      const double norm = c.norm();
      if (!c.allFinite() || !(norm >= 1e-6))
        invalid(field + ".attitude = " + quat(*u.attitude) +
                ": must be a finite quaternion of norm >= 1e-6 (body '" + body.name + "')");
      bs.pose.attitude = u.attitude->normalized();
    }

    if (!u.mode_amplitudes.empty() && !u.node_positions.empty())
      invalid(field + ": mode_amplitudes and node_positions are mutually exclusive (body '" +
              body.name + "')");

    if (!u.mode_amplitudes.empty()) {
      set_by_mode(u.mode_amplitudes, modes, body, field + ".mode_amplitudes", next.amplitudes[b]);
      bs.surface_nodes = mode_sum(body, modes, next.amplitudes[b], /*at_rest=*/true);
      if (!bs.surface_nodes.empty()) {
        check_nodes(bs.surface_nodes, field + ".mode_amplitudes: the node position",
                    panel::kMaxPosition, "m");
        check_deformed(body, bs.surface_nodes, field + ".mode_amplitudes");
      }
    }

    if (!u.mode_rates.empty() && !u.node_velocities.empty())
      invalid(field + ": mode_rates and node_velocities are mutually exclusive (body '" +
              body.name + "')");
    if (!u.mode_rates.empty()) {
      set_by_mode(u.mode_rates, modes, body, field + ".mode_rates", next.rates[b]);
      bs.surface_node_velocities = mode_sum(body, modes, next.rates[b], /*at_rest=*/false);
      check_nodes(bs.surface_node_velocities, field + ".mode_rates: the node velocity",
                  panel::kMaxSpeed, "m/s");
    }
    if (!u.node_velocities.empty()) {
      bs.surface_node_velocities = per_surface(u.node_velocities, body, field + ".node_velocities");
      check_nodes(bs.surface_node_velocities, field + ".node_velocities", panel::kMaxSpeed, "m/s");
    }

    if (!u.node_positions.empty()) {
      std::vector<std::vector<Vector3>> nodes = per_surface(u.node_positions, body, field + ".node_positions");
      check_nodes(nodes, field + ".node_positions", panel::kMaxPosition, "m");
      check_deformed(body, nodes, field + ".node_positions");
      bs.surface_nodes = std::move(nodes);
    }
  }

  try {
    solver_->check(next.state);
  } catch (const std::invalid_argument& e) {
    invalid(e.what());
  }
  return next;
}

StepResult Session::step(double dt, std::uint64_t expected_index,
                         const std::map<std::string, Vector3>& moment_points,
                         const CancelCheck& cancel) {
  return step(StateUpdate{}, dt, expected_index, moment_points, cancel);
}

// The update goes to a copy of now_ (set_state()'s own code, updated()); without one only what
// the step changes is copied. The previous state is now_ itself, moved once the step commits.
// Only the "now" record is written per step: storing the previous state too would write a
// second snapshot per step (a row's blobs are rewritten whole), so it stays in memory.
StepResult Session::step(const StateUpdate& update, double dt, std::uint64_t expected_index,
                         const std::map<std::string, Vector3>& moment_points,
                         const CancelCheck& cancel) {
  if (!(dt > 0) || !std::isfinite(dt)) invalid("dt = " + num(dt) + ": must be > 0 and finite");
  return advance(update, dt, false, expected_index, moment_points, cancel);
}

StepResult Session::steady(const StateUpdate& update, std::uint64_t expected_index,
                           const std::map<std::string, Vector3>& moment_points,
                           const CancelCheck& cancel) {
  return advance(update, 0.0, true, expected_index, moment_points, cancel);
}

StepResult Session::advance(const StateUpdate& update, double dt, bool steady,
                            std::uint64_t expected_index,
                            const std::map<std::string, Vector3>& moment_points,
                            const CancelCheck& cancel) {
  check_moment_points(model(), moment_points);

  const auto index = static_cast<std::uint64_t>(now_.state.step_index);
  if (expected_index != index) {
    const bool retry = index >= 1 && expected_index == index - 1;
    // The retry of the last step: its stored answer (the retry's moment points are ignored).
    // A steady step is the one with dt = 0 (an unsteady dt is > 0), so last_dt says which.
    const bool last_steady = now_.last_dt == 0.0;
    if (retry && now_.last_step && dt == now_.last_dt && steady == last_steady) {
      StepResult out = *now_.last_step;
      out.replayed = true;
      return out;
    }
    std::string message = "step_index " + std::to_string(expected_index) +
                          " does not match the session's step index " + std::to_string(index);
    if (retry && now_.last_step && steady != last_steady)
      message += std::string(" (a retry of the last step must repeat it: it was ") +
                 (last_steady ? "a steady step" : "an unsteady step") + ")";
    else if (retry && now_.last_step)
      message += " (a retry of the last step must repeat its dt = " + num(now_.last_dt) +
                 " exactly, got " + num(dt) + ")";
    fail(Code::kAborted, message);
  }

  const bool updates = !update.bodies.empty() || update.wind.has_value();
  Snapshot next =
      updates ? updated(update) : Snapshot{now_.state, now_.amplitudes, now_.rates, {}, 0.0};

  double max_step = 0.0;
  try {
    max_step = steady ? 0.0 : solver_->max_step(next.state);
  } catch (const std::invalid_argument& e) {
    fail(Code::kInternal, std::string("the session's state: ") + e.what());
  }
  if (!steady && !(dt <= max_step))
    invalid("dt = " + num(dt) + ": more than the engine's max_step = " + num(max_step) +
            " s from the session's state (the wake would travel more than " +
            num(panel::kMaxStepTravelRows) + " wake rows in one step): take smaller steps");

  if (cancel && cancel()) fail(Code::kCancelled, "step cancelled before it started");
  panel::SolveSummary summary;
  try {
    if (steady) {
      summary = solver_->solve_steady(*workspace_, next.state);
      ++next.state.step_index;  // a step of the session, at the same time
    } else {
      summary = solver_->step(*workspace_, next.state, dt, cancel);
    }
  } catch (const panel::Cancelled& e) {
    fail(Code::kCancelled, e.what());
  } catch (const std::invalid_argument& e) {
    invalid(e.what());
  } catch (const std::runtime_error& e) {
    fail(Code::kInternal, std::string("solver failed: ") + e.what());
  }

  StepResult result;
  static_cast<LoadsResult&>(result) =
      make_loads(model(), next.state, solver_->options().density, moment_points);
  result.summary = std::move(summary);
  result.replayed = false;
  if (cancel && cancel()) fail(Code::kCancelled, "step cancelled before it committed");

  // Write ahead, then commit.
  next.last_step = result;
  next.last_dt = dt;  // 0 for a steady step
  persist(&next, &next, nullptr, {}, checkpoint_counter_, saved_states());
  previous_ = std::move(now_);
  now_ = std::move(next);
  publish();
  return result;
}

std::optional<std::uint64_t> Session::previous_step() const {
  if (!previous_) return std::nullopt;
  return static_cast<std::uint64_t>(previous_->state.step_index);
}

void Session::restore_before_step(std::uint64_t index) {
  const std::optional<std::uint64_t> held = previous_step();
  if (!held)
    fail(Code::kFailedPrecondition,
         "before_step = " + std::to_string(index) +
             ": no previous state is held (none before the first step, nor after the daemon "
             "restarted or evicted the session until its next Step)");
  if (*held != index)
    fail(Code::kFailedPrecondition,
         "before_step = " + std::to_string(index) +
             ": only the state before the last step is held, before_step = " +
             std::to_string(*held));
  persist(&*previous_, &*previous_, nullptr, {}, checkpoint_counter_, saved_states());
  now_ = *previous_;
  publish();
}

LoadsResult Session::loads(const std::map<std::string, Vector3>& moment_points) const {
  if (!now_.state.solved) fail(Code::kFailedPrecondition, "no loads yet: call Step first");
  check_moment_points(model(), moment_points);
  return make_loads(model(), now_.state, solver_->options().density, moment_points);
}

std::vector<BodyFields> Session::fields() const {
  const panel::Model& m = model();
  const panel::State& state = now_.state;
  if (!state.solved || state.pressure.size() != m.panel_count())
    fail(Code::kFailedPrecondition, "no fields yet: call Step first");
  Eigen::VectorXd cp;
  try {
    cp = panel::pressure_coefficients(m, state, solver_->options().density);
  } catch (const std::invalid_argument& e) {
    fail(Code::kInternal, std::string("fields: ") + e.what());
  }
  const bool has_velocity =
      state.surface_velocity.size() == static_cast<std::size_t>(m.panel_count());
  const bool has_doublet = state.doublet.size() == m.panel_count();
  const bool has_source = state.source.size() == m.panel_count();

  std::vector<BodyFields> out;
  out.reserve(m.bodies().size());
  for (std::size_t b = 0; b < m.bodies().size(); ++b) {
    const panel::Body& body = m.bodies()[b];
    const panel::BodyState& bs = state.bodies[b];
    const Eigen::Isometry3d t = transform_of(bs);
    BodyFields f;
    f.body = body.name;
    for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
      const panel::Surface& surface = body.surfaces[s];
      const auto& nodes = bs.surface_nodes.empty() ? surface.nodes() : bs.surface_nodes[s];
      const int base = static_cast<int>(f.nodes.size());
      for (const auto& x : nodes) f.nodes.push_back(t * x);
      for (const auto& p : surface.panels()) {
        std::array<int, 4> q = p;
        for (int& k : q)
          if (k >= 0) k += base;
        f.panels.push_back(q);
      }
    }
    const int begin = m.body_begin(static_cast<int>(b)), end = m.body_end(static_cast<int>(b));
    const auto n = static_cast<std::size_t>(end - begin);
    f.cp.reserve(n);
    f.pressure.reserve(n);
    f.doublet.reserve(n);
    f.source.reserve(n);
    f.velocity.reserve(n);
    for (int g = begin; g < end; ++g) {
      f.cp.push_back(cp[g]);
      f.pressure.push_back(state.pressure[g]);
      f.doublet.push_back(has_doublet ? state.doublet[g] : 0.0);
      f.source.push_back(has_source ? state.source[g] : 0.0);
      f.velocity.push_back(has_velocity ? state.surface_velocity[static_cast<std::size_t>(g)]
                                        : Vector3::Zero());
    }
    out.push_back(std::move(f));
  }
  return out;
}

std::vector<std::pair<std::string, panel::WakeState>> Session::wakes() const {
  const panel::Model& m = model();
  std::vector<std::pair<std::string, panel::WakeState>> out;
  const auto& topos = m.wakes();
  for (std::size_t w = 0; w < topos.size() && w < now_.state.wakes.size(); ++w) {
    if (now_.state.wakes[w].rows() < 1) continue;
    out.emplace_back(m.bodies()[topos[w].body].name, now_.state.wakes[w]);
  }
  return out;
}

std::string Session::save() {
  if (limits_.max_saved_states < 1)
    fail(Code::kResourceExhausted,
         "max_saved_states = " + std::to_string(limits_.max_saved_states) +
             ": checkpoints are disabled");
  std::string checkpoint_id = "cp-" + std::to_string(checkpoint_counter_ + 1);
  const auto keep = static_cast<std::size_t>(limits_.max_saved_states);
  std::vector<std::string> evicted;
  for (std::size_t i = 0; checkpoints_.size() + 1 > keep + i; ++i) evicted.push_back(checkpoints_[i].first);
  persist(nullptr, nullptr, &checkpoint_id, evicted, checkpoint_counter_ + 1,
          static_cast<int>(std::min(checkpoints_.size() + 1, keep)));
  checkpoints_.emplace_back(checkpoint_id, now_);
  ++checkpoint_counter_;
  while (checkpoints_.size() > static_cast<std::size_t>(limits_.max_saved_states))
    checkpoints_.pop_front();
  publish();
  return checkpoint_id;
}

void Session::restore(const std::string& checkpoint_id, bool discard) {
  const auto it = std::find_if(checkpoints_.begin(), checkpoints_.end(),
                               [&](const auto& c) { return c.first == checkpoint_id; });
  if (it == checkpoints_.end()) fail(Code::kNotFound, "unknown checkpoint '" + checkpoint_id + "'");
  std::vector<std::string> dropped;
  if (discard) dropped.push_back(checkpoint_id);
  persist(&it->second, &it->second, nullptr, std::move(dropped), checkpoint_counter_,
          saved_states() - (discard ? 1 : 0));
  if (discard) {
    now_ = std::move(it->second);
    checkpoints_.erase(it);
  } else {
    now_ = it->second;
  }
  publish();
}

namespace {

std::size_t state_bytes(const panel::State& s) {
  std::size_t n = sizeof(panel::State);
  for (const auto& b : s.bodies)
    for (const auto& nodes : b.surface_nodes) n += nodes.size() * sizeof(Vector3);
  for (const auto& b : s.bodies)
    for (const auto& v : b.surface_node_velocities) n += v.size() * sizeof(Vector3);
  for (const auto& w : s.wakes) n += w.nodes.size() * sizeof(Vector3) + w.strength.size() * sizeof(double);
  n += static_cast<std::size_t>(s.doublet.size() + s.source.size() + s.dphi_dt.size() +
                                s.pressure.size() + s.previous_doublet.size()) *
       sizeof(double);
  return n + s.surface_velocity.size() * sizeof(Vector3);
}

}  // namespace

void Session::publish() {
  // The estimate: the workspace's caches (influence blocks, LU factors, mode tables, the system
  // matrix: Workspace::memory_bytes), the state and every checkpoint's state.
  std::size_t bytes = state_bytes(now_.state);
  for (const auto& [cp, s] : checkpoints_) bytes += state_bytes(s.state);
  if (previous_) bytes += state_bytes(previous_->state);
  // Before the first solve, what it will need: 3 n_b^2 doubles per body.
  std::size_t expected = 0;
  const panel::Model& m = model();
  for (std::size_t b = 0; b < m.bodies().size(); ++b) {
    const auto nb = static_cast<std::size_t>(m.body_end(static_cast<int>(b)) - m.body_begin(static_cast<int>(b)));
    expected += 3 * nb * nb * sizeof(double);
  }
  bytes += std::max(expected, workspace_ ? workspace_->memory_bytes() : std::size_t{0});
  memory_bytes_.store(bytes);
  Info snapshot = info();
  std::lock_guard lock(published_mutex_);
  published_ = std::move(snapshot);
}

Info Session::published() const {
  std::lock_guard lock(published_mutex_);
  return published_;
}

}  // namespace vortexd::session
