// The tethered-kite co-simulation: see vortexd/kite/cosimulation.h.
#include "vortexd/kite/cosimulation.h"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "aerodynamics_simulator.h"
#include "coupling.h"
#include "kite_tether_simulator.h"
#include "steering_simulator.h"
#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/workspace.h"

namespace vortexd::kite {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
using detail::Clock;
using detail::seconds_since;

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
  r.mutable_solver()->set_mode_table_step(o.mode_table_step);
  r.mutable_solver()->set_wake_far_field_ratio(o.wake_far_field_ratio);
  return r;
}

}  // namespace

// ---- the three simulators of the master ---------------------------------------------------

// The simulators (steering_simulator.h, aerodynamics_simulator.h, kite_tether_simulator.h), the
// coupling they hand each other (coupling.h), and the master that steps them in that order.
struct Cosimulation::Parts {
  detail::Coupling coupling;
  detail::KiteTetherSimulator kite;  // first: it publishes the initial state in the coupling
  detail::SteeringSimulator steering;
  detail::AerodynamicsSimulator aero;
  cosim::Master master;

  Parts(Cosimulation& c, client::Session s, const Eigen::VectorXd& y0, const Eigen::Vector3d& f0)
      : kite(c.options_, *c.system_, coupling, c.timing_, y0, initial_load(f0)),
        steering(c.options_, *c.system_, coupling),
        aero(std::move(s), c.options_, *c.system_, coupling, c.timing_, initial_aero(f0)),
        master(c.options_.ode_before_aero ? std::vector<cosim::Simulator*>{&kite, &steering, &aero}
                                          : std::vector<cosim::Simulator*>{&steering, &aero, &kite},
               c.options_.master) {}

  static detail::OdeLoad initial_load(const Eigen::Vector3d& f0) {
    detail::OdeLoad l;
    l.force = f0;
    return l;
  }
  static detail::AerodynamicsSimulator::State initial_aero(const Eigen::Vector3d& f0) {
    detail::AerodynamicsSimulator::State a;
    a.loads.force = f0;
    a.published = initial_load(f0);
    return a;
  }
};

// ---- equilibrium ----------------------------------------------------------------------------

namespace {

/// The steady pressure force (W, N) on the parked kite (u = 0, at rest) at kite state y: the
/// co-simulation's one in-process panel solve (cosimulation.h, "Start").
Eigen::Vector3d parked_force(const panel::Solver& solver, panel::Workspace& workspace,
                             const tether::KiteSystem& sys, const Eigen::VectorXd& y,
                             double density) {
  const tether::KiteFrame f = sys.frame(y);
  panel::State s = solver.initial_state();
  s.wind = sys.tether().params().wind;
  s.bodies[0].pose.position = sys.position(y);
  s.bodies[0].pose.attitude = Eigen::Quaterniond(f.R).normalized();
  solver.solve_steady(workspace, s);
  return panel::compute_loads(solver.model(), s, density).at(0).force;
}

}  // namespace

Cosimulation::Equilibrium Cosimulation::parked_equilibrium(const CosimOptions& o, const KiteMesh& mesh,
                                                           const tether::KiteSystem& sys) {
  panel::Body body{"kite", {mesh.surface}, mesh.reference};
  auto model = std::make_shared<const panel::Model>(std::vector<panel::Body>{std::move(body)});
  panel::Options po;
  po.density = o.density;
  const panel::Solver solver(model, po);
  panel::Workspace workspace = solver.make_workspace();
  const tether::Tether& line = sys.tether();

  // The kite at rest hanging on the line under the aerodynamic force F: the node sees F, the
  // parasitic drag (at rest the wind's alone) and (inside the tether model) gravity.
  const Eigen::VectorXd start =
      sys.straight_state(o.initial_elevation_deg * kDeg, o.initial_azimuth_deg * kDeg,
                         line.params().length, o.initial_yaw_deg * kDeg);
  const Eigen::Vector3d drag = sys.parasitic_drag(start);
  const int n = line.state_size();
  tether::Tether t(line.params());
  auto hang = [&](const Eigen::Vector3d& F) {
    Eigen::VectorXd y = start;
    t.set_external_force(F + drag);
    y.head(n) = t.static_equilibrium(start.head(n));
    return y;
  };
  auto force_at = [&](const Eigen::Vector3d& F) {
    return parked_force(solver, workspace, sys, hang(F), o.density);
  };
  // Solve G(F) = F, G(F) the force on the kite hanging under F, by Newton's method on
  // R(F) = G(F) - F with a difference-quotient Jacobian. The plain iteration F <- G(F) is no
  // good: its lateral mode grows about five-fold per pass (a sideways force swings the kite
  // over, which answers with a larger opposite one), and only a start that is symmetric to the
  // last bit keeps it down.
  Equilibrium eq;
  // From the force on the kite at the initial elevation, azimuth and yaw (the line straight):
  // the iteration picks the equilibrium near there (G has others, e.g. the kite hanging below
  // the anchor).
  Eigen::Vector3d F = parked_force(solver, workspace, sys, start, o.density);
  Eigen::Vector3d G = force_at(F);
  const double tolerance = 1e-9 * std::max(1.0, F.norm());
  for (eq.iterations = 1;; ++eq.iterations) {
    const Eigen::Vector3d R = G - F;
    if (R.lpNorm<Eigen::Infinity>() <= tolerance) break;
    if (eq.iterations > 30) {
      std::ostringstream os;
      os << "parked_equilibrium: no convergence (force residual " << R.norm() << " N)";
      throw std::runtime_error(os.str());
    }
    Eigen::Matrix3d J;  // dR/dF
    const double h = 1e-4 * std::max(1.0, F.norm());
    for (int i = 0; i < 3; ++i) {
      Eigen::Vector3d Fp = F;
      Fp[i] += h;
      J.col(i) = (force_at(Fp) - Fp - R) / h;
    }
    const Eigen::Vector3d step = -J.partialPivLu().solve(R);
    if (step.lpNorm<Eigen::Infinity>() <= tolerance) {  // at the level of the solver's rounding
      F += step;
      G = force_at(F);
      break;
    }
    // Halve a step that does not reduce the residual (far from the solution).
    double alpha = 1.0;
    Eigen::Vector3d F_new = F + step, G_new = force_at(F_new);
    while ((G_new - F_new).norm() >= R.norm() && alpha > 1e-3) {
      alpha *= 0.5;
      F_new = F + alpha * step;
      G_new = force_at(F_new);
    }
    F = F_new;
    G = G_new;
  }
  eq.state = hang(F);
  eq.aero_force = G;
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
  client::Session session = client.create_session(session_request(options_, mesh_));
  session.set_wind(options_.tether.wind);
  parts_ = std::make_unique<Parts>(*this, std::move(session), y0, f0);
}

Cosimulation::~Cosimulation() = default;

const Eigen::VectorXd& Cosimulation::state() const { return parts_->kite.y(); }
double Cosimulation::time() const { return parts_->master.time(); }
const cosim::Master& Cosimulation::master() const { return parts_->master; }
const std::string& Cosimulation::session_id() const { return parts_->aero.session().id(); }

client::Fields Cosimulation::fields() { return parts_->aero.session().fields(); }

client::Polyline Cosimulation::tether_line() const {
  const Eigen::VectorXd& y = state();
  const tether::Tether& t = system_->tether();
  client::Polyline line{"tether", {}, {}};
  for (int i = 0; i <= t.segments(); ++i) line.points.push_back(t.position(y, i));
  const Eigen::VectorXd tension = t.tensions(y);
  line.segment_fields.push_back({"tension", {tension.data(), tension.data() + tension.size()}, 1});
  return line;
}

Sample Cosimulation::sample() const {
  const Eigen::VectorXd& y = state();
  const tether::KiteSystem& sys = *system_;
  const tether::KiteFrame f = sys.frame(y);
  const detail::SteeringSimulator::State& steering = parts_->steering.current();
  const detail::AerodynamicsSimulator::State& aero = parts_->aero.current();
  Sample s;
  s.t = time();
  s.position = sys.position(y);
  s.velocity = sys.velocity(y);
  s.yaw = sys.yaw(y);
  s.yaw_rate = sys.yaw_rate(y);
  s.u = steering.u;
  s.u_command = steering.command;
  const SpherePoint sp = sphere_point(s.position);
  s.elevation = sp.elevation;
  s.azimuth = sp.azimuth;
  s.heading = heading(s.position, f.x_b);
  s.path_s = steering.control.s;
  s.cross_track = steering.control.cross_track;
  s.aero_force = aero.loads.force;
  s.aero_moment = aero.loads.moment;
  s.parasitic_drag = sys.parasitic_drag(y);
  s.tension_kite = sys.kite_tension(y);
  s.tension_anchor = sys.anchor_tension(y);
  const Eigen::Vector3d va = sys.tether().params().wind - s.velocity;
  s.apparent_speed = va.norm();
  s.angle_of_attack = std::atan2(va.dot(f.y_b), va.dot(f.x_b));
  s.solver_iterations = aero.iterations;
  return s;
}

Sample Cosimulation::advance() {
  const auto t0 = Clock::now();
  const cosim::StepRecord rec = parts_->master.advance();
  timing_.total += seconds_since(t0);
  Sample s = sample();
  s.h = rec.h;
  s.rejections = rec.rejections;
  return s;
}

void Cosimulation::run_until(double t_end, const std::function<void(const Sample&)>& on_sample) {
  const auto t0 = Clock::now();
  parts_->master.run_until(t_end, [&](const cosim::StepRecord& rec) {
    if (!on_sample) return;
    Sample s = sample();
    s.h = rec.h;
    s.rejections = rec.rejections;
    on_sample(s);
  });
  timing_.total += seconds_since(t0);
}

}  // namespace vortexd::kite
