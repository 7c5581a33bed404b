// The tethered-kite co-simulation: see vortexd/kite/cosimulation.h.
#include "vortexd/kite/cosimulation.h"

#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <numbers>
#include <stdexcept>

#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"

namespace vortexd::kite {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

tether::TetherParams tether_params(const CosimOptions& o) {
  tether::TetherParams p = o.tether;
  p.air_density = o.density;
  return p;
}

tether::KiteParams kite_params(const CosimOptions& o, const KiteMesh& mesh) {
  tether::KiteParams k = o.kite;
  k.reference_area = mesh.reference.area;
  return k;
}

v1::CreateSessionRequest session_request(const CosimOptions& o, const KiteMesh& mesh) {
  v1::CreateSessionRequest r;
  *r.add_bodies() = to_body_spec(mesh, "kite");
  r.set_density(o.density);
  r.set_label("vortexd-kite");
  r.mutable_wake()->set_mode(o.free_wake ? v1::WakeOptions::WAKE_FREE : v1::WakeOptions::WAKE_PRESCRIBED);
  r.mutable_wake()->set_row_length(o.wake_row_length);
  r.mutable_wake()->set_max_rows(static_cast<std::uint32_t>(o.wake_max_rows));
  if (o.solver_threads > 0) r.mutable_solver()->set_threads(static_cast<std::uint32_t>(o.solver_threads));
  return r;
}

}  // namespace

// ---- the three simulators of the master ---------------------------------------------------

struct Cosimulation::Parts {
  Cosimulation& cs;
  client::Session session;
  tether::Integrator integrator;
  Controller controller;
  std::unique_ptr<cosim::Master> master;

  // Coupling variables.
  double u = 0;          // steering amplitude the session gets for the current step: u(t + h)
  double actuator = 0;   // actuator state u(t) (advanced by the steering simulator)
  double u_rate = 0;     // (u(t + h) - u(t)) / h, handed to the session with u (steering_rate)
  double command = 0;    // u_cmd of the last step
  Controller::Output control;
  client::Loads loads;          // of the last aero step
  std::uint32_t iterations = 0;
  // Added mass B (tether/kite.h: generalised q = (v_{N-1}, v_N, r) -> (F, M_y)), with force rows
  // and velocity columns in the body frame, and the generalised acceleration the last aero step
  // saw: (q_n - q_{n-1}) / h_n of the kinematic states handed to the session.
  using Vector7 = Eigen::Matrix<double, 7, 1>;
  std::vector<tether::KiteSystem::AddedMass> added_table;  // at u = -1 .. 1, evenly
  bool added_ready = false;
  double next_estimate = 0;
  Vector7 lag = Vector7::Zero();
  Vector7 set_prev = Vector7::Zero();  // q of the last aero step
  // Checkpoints.
  tether::Integrator::State saved_ode;
  Eigen::Vector3d saved_force = Eigen::Vector3d::Zero();
  double saved_moment = 0;
  std::string saved_session;
  double saved_u = 0, saved_actuator = 0, saved_command = 0, saved_u_rate = 0;
  Controller::Output saved_control;
  client::Loads saved_loads;
  Vector7 saved_lag = Vector7::Zero(), saved_set_prev = Vector7::Zero();
  tether::KiteSystem::AddedMass saved_added_world = tether::KiteSystem::AddedMass::Zero();

  /// The generalised velocity q = (v_{N-1}, v_N, r) of state y (v_0 = 0 for N = 1).
  Vector7 generalised_velocity(const Eigen::VectorXd& y) const {
    const tether::KiteSystem& sys = *cs.system_;
    const int n = sys.tether().segments();
    Vector7 q;
    q.head<3>() = sys.tether().velocity(y, n - 1);
    q.segment<3>(3) = sys.tether().velocity(y, n);
    q(6) = y(sys.yaw_rate_index());
    return q;
  }

  /// The kinematics handed to the session at state y, with q perturbed by dq (tether/kite.h).
  client::BodyKinematics kinematics(const Eigen::VectorXd& y0, const Vector7& dq = Vector7::Zero()) const {
    Eigen::VectorXd y = y0;
    const tether::KiteSystem& sys = *cs.system_;
    const int n = sys.tether().segments();
    if (n >= 2) y.segment<3>(3 * n + 3 * (n - 2)) += dq.head<3>();
    y.segment<3>(3 * n + 3 * (n - 1)) += dq.segment<3>(3);
    y(sys.yaw_rate_index()) += dq(6);
    const tether::KiteFrame f = sys.frame(y);
    client::BodyKinematics k;
    k.position = sys.position(y);
    k.velocity = sys.velocity(y);
    k.angular_velocity = f.omega;
    k.attitude = Eigen::Quaterniond(f.R).normalized();
    k.mode_amplitudes["steering"] = u;
    if (cs.options_.steering_rate) k.mode_rates["steering"] = u_rate;
    return k;
  }

  /// Generalised loads (F in W, M . y_b) of one probe step of length h from the current session
  /// state with the kinematics k; the session is restored to `checkpoint` afterwards.
  Eigen::Vector4d probe(const client::BodyKinematics& k, const Eigen::Vector3d& y_b, double h,
                        const std::string& checkpoint) {
    session.set_body("kite", k);
    const client::StepResult r = session.step(h);
    session.restore(checkpoint);
    Eigen::Vector4d g;
    g.head<3>() = r.loads.at(0).force;
    g(3) = r.loads.at(0).moment.dot(y_b);
    return g;
  }

  /// The added-mass matrix of the panel method at the current state and steering amplitude
  /// u_probe: the load response to a change of q over one short step, B e_k = -h dLoad / delta,
  /// with q perturbed along the body axes (v_{N-1}, v_N: 1 cm/s) and in r (0.01 rad/s); rows
  /// are then expressed in B too. Every probe starts from the same checkpoint with the same
  /// shape, so the shape change to u_probe cancels in the differences.
  tether::KiteSystem::AddedMass measure_added_mass(double u_probe) {
    const Eigen::VectorXd& y = integrator.y();
    const tether::KiteFrame f = cs.system_->frame(y);
    constexpr double h = 1e-3, dv = 1e-2, dr = 1e-2;
    const double u_now = u, u_rate_now = u_rate;
    u = u_probe;
    u_rate = 0.0;  // B at a still shape
    const std::string c = session.save();
    const Eigen::Vector4d base = probe(kinematics(y), f.y_b, h, c);
    tether::KiteSystem::AddedMass B = tether::KiteSystem::AddedMass::Zero();
    const int first = cs.system_->tether().segments() >= 2 ? 0 : 3;
    for (int k = first; k < 7; ++k) {
      Vector7 dq = Vector7::Zero();
      const double d = k == 6 ? dr : dv;
      if (k < 3) dq.head<3>() = d * f.R.col(k);
      else if (k < 6) dq.segment<3>(3) = d * f.R.col(k - 3);
      else dq(6) = d;
      B.col(k) = -(probe(kinematics(y, dq), f.y_b, h, c) - base) * h / d;
    }
    u = u_now;
    u_rate = u_rate_now;
    session.restore(c, /*discard=*/true);  // back to where we were; drop the probes' checkpoint
    B.topRows<3>() = f.R.transpose() * B.topRows<3>().eval();
    if (std::getenv("VORTEXD_KITE_DEBUG")) {
      Eigen::IOFormat f6(4, 0, " ", "\n");
      std::fprintf(stderr, "added mass at t = %.4f, u = %.3f:\n", integrator.t(), u_probe);
      std::cerr << B.format(f6) << "\n";
    }
    return B;
  }

  /// The table of B over the steering amplitude (the shape is what B depends on most).
  void estimate_added_mass() {
    const int n = std::max(2, cs.options_.added_mass_samples);
    added_table.clear();
    for (int i = 0; i < n; ++i) {
      const double uk = -1.0 + 2.0 * i / (n - 1);
      added_table.push_back(measure_added_mass(uk));
    }
    added_ready = true;
  }

  /// B (body frame) at steering amplitude u, interpolated linearly in the table.
  tether::KiteSystem::AddedMass added_body(double u_now) const {
    const int n = static_cast<int>(added_table.size());
    if (n == 0) return tether::KiteSystem::AddedMass::Zero();
    const double x = (std::clamp(u_now, -1.0, 1.0) + 1.0) / 2.0 * (n - 1);
    const int i = std::min(n - 2, static_cast<int>(std::floor(x)));
    const double w = x - i;
    return (1 - w) * added_table[i] + w * added_table[i + 1];
  }

  /// B in the world frame at the current attitude.
  tether::KiteSystem::AddedMass added_world() const {
    const tether::KiteFrame f = cs.system_->frame(integrator.y());
    tether::KiteSystem::AddedMass B = added_body(u);
    B.topRows<3>() = f.R * B.topRows<3>().eval();
    B.leftCols<3>() = B.leftCols<3>().eval() * f.R.transpose();
    B.middleCols<3>(3) = B.middleCols<3>(3).eval() * f.R.transpose();
    return B;
  }

  bool held(double t) const { return t < cs.options_.hold_time - 1e-12; }

  struct SteeringSim final : cosim::Simulator {
    Parts& p;
    explicit SteeringSim(Parts& parts) : p(parts) {}
    void save() override {
      p.controller.save();
      p.saved_u = p.u;
      p.saved_actuator = p.actuator;
      p.saved_command = p.command;
      p.saved_u_rate = p.u_rate;
      p.saved_control = p.control;
    }
    void restore() override {
      p.controller.restore();
      p.u = p.saved_u;
      p.actuator = p.saved_actuator;
      p.command = p.saved_command;
      p.u_rate = p.saved_u_rate;
      p.control = p.saved_control;
    }
    void step(double t, double h) override {
      const CosimOptions& o = p.cs.options_;
      const Eigen::VectorXd& y = p.integrator.y();
      const tether::KiteFrame f = p.cs.system_->frame(y);
      const double r = y(p.cs.system_->yaw_rate_index());
      p.control = p.controller.update(p.cs.system_->position(y), f.x_b, r);
      switch (o.steering) {
        case Steering::kParked: p.command = 0; break;
        case Steering::kConstant: p.command = std::clamp(o.constant_u, -1.0, 1.0); break;
        case Steering::kPath: p.command = t >= o.controller_start ? p.control.u : 0.0; break;
      }
      if (p.held(t)) p.command = 0.0;  // no steering while the kite is held
      // The actuator moves towards the command, du/dt = clamp((u_cmd - u) / tau, -rate, rate)
      // (explicit Euler; h <= tau / 10 in use), and the session gets the shape at t + h, where
      // it evaluates the loads: its -rho dmu/dt then sees (u(t+h) - u(t)) / h, the true rate,
      // whatever the previous step's length was.
      const double rate = std::clamp((p.command - p.actuator) / o.actuator_time_constant,
                                     -o.actuator_max_rate, o.actuator_max_rate);
      const double before = p.actuator;
      p.actuator = std::clamp(p.actuator + h * rate, -1.0, 1.0);
      p.u = p.actuator;
      // The shape's mean rate over the step, (u(t + h) - u(t)) / h: the panels move with the
      // velocity that takes them from their last solved position to this one.
      p.u_rate = (p.actuator - before) / h;
    }
    Eigen::VectorXd state() const override { return {}; }
    Eigen::VectorXd derivative() const override { return {}; }
  } steering{*this};

  struct AeroSim final : cosim::Simulator {
    Parts& p;
    explicit AeroSim(Parts& parts) : p(parts) {}
    void save() override {
      const auto t0 = Clock::now();
      p.saved_session = p.session.save();
      p.saved_loads = p.loads;
      p.saved_lag = p.lag;
      p.saved_set_prev = p.set_prev;
      p.cs.timing_.aero_rpc += seconds_since(t0);
    }
    void restore() override {
      const auto t0 = Clock::now();
      p.session.restore(p.saved_session);
      p.loads = p.saved_loads;
      p.lag = p.saved_lag;
      p.set_prev = p.saved_set_prev;
      p.cs.timing_.aero_rpc += seconds_since(t0);
    }
    void step(double t, double h) override {
      const auto t0 = Clock::now();
      const Eigen::VectorXd& y = p.integrator.y();
      // The session's first solve has no previous one, so no dmu/dt and no added-mass reaction:
      // measure B from the second step on, and hand no lag to the first.
      const bool first = p.session.step_index() == 0;
      if (p.cs.options_.implicit_added_mass && !p.held(t) && !first &&
          (!p.added_ready || (p.cs.options_.added_mass_update > 0 && t >= p.next_estimate))) {
        p.estimate_added_mass();
        p.next_estimate = t + p.cs.options_.added_mass_update;
      }
      const client::BodyKinematics k = p.kinematics(y);
      const Vector7 set = p.generalised_velocity(y);
      p.lag = first ? Vector7::Zero() : Vector7((set - p.set_prev) / h);
      p.set_prev = set;
      p.session.set_body("kite", k);
      const client::StepResult r = p.session.step(h);
      p.loads = r.loads.at(0);
      p.iterations = r.iterations;
      p.cs.timing_.aero_solver += r.wall_time;
      p.cs.timing_.aero_rpc += seconds_since(t0);
      ++p.cs.timing_.steps_attempted;
    }
    Eigen::VectorXd state() const override { return {}; }
    Eigen::VectorXd derivative() const override { return {}; }
  } aero{*this};

  struct KiteSim final : cosim::Simulator {
    Parts& p;
    explicit KiteSim(Parts& parts) : p(parts) {}
    tether::KiteSystem& sys() { return *p.cs.system_; }
    void save() override {
      const auto t0 = Clock::now();
      p.saved_ode = p.integrator.checkpoint();
      p.saved_force = sys().aerodynamic_force();
      p.saved_moment = sys().aerodynamic_yaw_moment();
      p.saved_added_world = sys().added_mass();
      p.cs.timing_.cvode += seconds_since(t0);
    }
    void restore() override {
      const auto t0 = Clock::now();
      p.integrator.restore(p.saved_ode);
      sys().set_aerodynamic_load(p.saved_force, p.saved_moment);
      sys().set_added_mass(p.saved_added_world);
      p.cs.timing_.cvode += seconds_since(t0);
    }
    void step(double t, double h) override {
      const auto t0 = Clock::now();
      const tether::KiteFrame f = sys().frame(p.integrator.y());
      // The session's load contains the added-mass reaction -A lag to the velocity change it saw;
      // put it back and carry A on the left-hand side of the ODE instead (kite.h), so that the
      // added mass is implicit and the coupling stable for any ratio of added to kite mass.
      const tether::KiteSystem::AddedMass A = p.added_world();
      const Eigen::Vector4d back = A * p.lag;
      sys().set_added_mass(A);
      sys().set_aerodynamic_load(p.loads.force + back.head<3>(), p.loads.moment.dot(f.y_b) + back(3));
      if (p.held(t)) {
        // Held still: the state does not change; the integrator's clock moves on.
        p.integrator.reset(t + h, p.integrator.y());
      } else {
        p.integrator.advance(t + h);
      }
      const Eigen::VectorXd& y = p.integrator.y();
      const double speed = sys().velocity(y).norm();
      if (!y.allFinite() || speed > p.cs.options_.max_speed)
        throw std::runtime_error("co-simulation diverged at t = " + std::to_string(t + h) +
                                 " s: kite speed " + std::to_string(speed) + " m/s exceeds max_speed");
      p.cs.timing_.cvode += seconds_since(t0);
    }
    Eigen::VectorXd state() const override { return p.integrator.y(); }
    Eigen::VectorXd derivative() const override {
      if (p.held(p.integrator.t())) return Eigen::VectorXd::Zero(p.integrator.y().size());
      Eigen::VectorXd ydot;
      p.cs.system_->rhs(p.integrator.t(), p.integrator.y(), ydot);
      return ydot;
    }
  } kite{*this};

  Parts(Cosimulation& c, client::Session s, const Eigen::VectorXd& y0)
      : cs(c),
        session(std::move(s)),
        integrator(c.system_->state_size(), c.system_->make_rhs(), c.options_.cvode),
        controller(c.options_.path, c.options_.gains) {
    integrator.reset(0.0, y0);
    master = std::make_unique<cosim::Master>(std::vector<cosim::Simulator*>{&steering, &aero, &kite},
                                             c.options_.master);
  }
};

// ---- equilibrium ----------------------------------------------------------------------------

Cosimulation::Equilibrium Cosimulation::parked_equilibrium(const CosimOptions& o, const KiteMesh& mesh,
                                                           const tether::KiteSystem& sys) {
  panel::Body body{"kite", {mesh.surface}, mesh.reference};
  auto model = std::make_shared<const panel::Model>(std::vector<panel::Body>{std::move(body)});
  panel::Options po;
  po.density = o.density;
  const panel::Solver solver(model, po);
  panel::Workspace workspace = solver.make_workspace();
  const tether::Tether& line = sys.tether();

  Equilibrium eq;
  eq.state = sys.straight_state(o.initial_elevation_deg * kDeg, o.initial_azimuth_deg * kDeg,
                                line.params().length, o.initial_yaw_deg * kDeg);
  const int n = line.state_size();
  for (eq.iterations = 1; eq.iterations <= 40; ++eq.iterations) {
    const tether::KiteFrame f = sys.frame(eq.state);
    panel::State s = solver.initial_state();
    s.wind = line.params().wind;
    s.bodies[0].pose.position = sys.position(eq.state);
    s.bodies[0].pose.attitude = Eigen::Quaterniond(f.R).normalized();
    solver.solve_steady(workspace, s);
    eq.aero_force = panel::compute_loads(*model, s, o.density).at(0).force;
    // The kite at rest: the node sees the aerodynamic force, the parasitic drag and (inside the
    // tether model) gravity on the node mass.
    tether::Tether t(line.params());
    t.set_external_force(eq.aero_force + sys.parasitic_drag(eq.state));
    const Eigen::VectorXd before = eq.state.head(n);
    eq.state.head(n) = t.static_equilibrium(before);
    const double moved = (eq.state.head(n) - before).cwiseAbs().maxCoeff();
    if (moved < 1e-6) break;
  }
  return eq;
}

// ---- Cosimulation ---------------------------------------------------------------------------

Cosimulation::Cosimulation(client::Client& client, CosimOptions options)
    : options_(std::move(options)), mesh_(build_kite(options_.geometry)) {
  if (!(options_.hold_time >= 0)) throw std::invalid_argument("hold_time: must be >= 0");
  if (!(options_.wake_max_rows >= 1)) throw std::invalid_argument("wake_max_rows: must be >= 1");
  if (!(options_.actuator_time_constant > 0) || !(options_.actuator_max_rate > 0))
    throw std::invalid_argument("actuator_time_constant and actuator_max_rate: must be > 0");
  system_ = std::make_unique<tether::KiteSystem>(tether_params(options_), kite_params(options_, mesh_));
  Eigen::VectorXd y0;
  Eigen::Vector3d f0 = Eigen::Vector3d::Zero();
  if (options_.start_at_equilibrium) {
    const Equilibrium eq = parked_equilibrium(options_, mesh_, *system_);
    y0 = eq.state;
    f0 = eq.aero_force;
  } else {
    y0 = system_->straight_state(options_.initial_elevation_deg * kDeg, options_.initial_azimuth_deg * kDeg,
                                 options_.tether.length, options_.initial_yaw_deg * kDeg);
  }
  system_->set_aerodynamic_load(f0, 0.0);
  client::Session session = client.create_session(session_request(options_, mesh_));
  session.set_wind(options_.tether.wind);
  parts_ = std::make_unique<Parts>(*this, std::move(session), y0);
  parts_->loads.force = f0;
}

Cosimulation::~Cosimulation() = default;

const Eigen::VectorXd& Cosimulation::state() const { return parts_->integrator.y(); }
double Cosimulation::time() const { return parts_->master->time(); }
const cosim::Master& Cosimulation::master() const { return *parts_->master; }
const std::string& Cosimulation::session_id() const { return parts_->session.id(); }

Sample Cosimulation::sample() const {
  const Eigen::VectorXd& y = state();
  const tether::KiteSystem& sys = *system_;
  const tether::KiteFrame f = sys.frame(y);
  Sample s;
  s.t = time();
  s.position = sys.position(y);
  s.velocity = sys.velocity(y);
  s.yaw = y(sys.yaw_index());
  s.yaw_rate = y(sys.yaw_rate_index());
  s.u = parts_->u;
  s.u_command = parts_->command;
  const SpherePoint sp = sphere_point(s.position);
  s.elevation = sp.elevation;
  s.azimuth = sp.azimuth;
  s.heading = heading(s.position, f.x_b);
  s.path_s = parts_->control.s;
  s.cross_track = parts_->control.cross_track;
  s.aero_force = parts_->loads.force;
  s.aero_moment = parts_->loads.moment;
  s.parasitic_drag = sys.parasitic_drag(y);
  s.tension_kite = sys.kite_tension(y);
  s.tension_anchor = sys.anchor_tension(y);
  const Eigen::Vector3d va = sys.tether().params().wind - s.velocity;
  s.apparent_speed = va.norm();
  s.angle_of_attack = std::atan2(va.dot(f.y_b), va.dot(f.x_b));
  s.solver_iterations = parts_->iterations;
  return s;
}

Sample Cosimulation::advance() {
  const auto t0 = Clock::now();
  const cosim::StepRecord rec = parts_->master->advance();
  timing_.total += seconds_since(t0);
  Sample s = sample();
  s.h = rec.h;
  s.rejections = rec.rejections;
  return s;
}

void Cosimulation::run_until(double t_end, const std::function<void(const Sample&)>& on_sample) {
  const auto t0 = Clock::now();
  parts_->master->run_until(t_end, [&](const cosim::StepRecord& rec) {
    if (!on_sample) return;
    Sample s = sample();
    s.h = rec.h;
    s.rejections = rec.rejections;
    on_sample(s);
  });
  timing_.total += seconds_since(t0);
}

}  // namespace vortexd::kite
