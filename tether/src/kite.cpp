// The kite on its tether: see vortexd/tether/kite.h for the model.
#include "vortexd/tether/kite.h"

#include <Eigen/LU>
#include <Eigen/Geometry>

#include <cmath>
#include <stdexcept>

namespace vortexd::tether {

namespace {

TetherParams with_kite_mass(TetherParams p, double mass) {
  p.end_mass = mass;
  return p;
}

}  // namespace

KiteSystem::KiteSystem(TetherParams tether, KiteParams kite)
    : tether_(with_kite_mass(std::move(tether), kite.mass)), kite_(kite) {
  if (!(kite_.mass > 0)) throw std::invalid_argument("KiteParams::mass: must be > 0");
  if (!(kite_.yaw_inertia > 0)) throw std::invalid_argument("KiteParams::yaw_inertia: must be > 0");
  if (!(kite_.reference_area > 0))
    throw std::invalid_argument("KiteParams::reference_area: must be > 0");
  if (!(kite_.parasitic_drag_coefficient >= 0))
    throw std::invalid_argument("KiteParams::parasitic_drag_coefficient: must be >= 0");
  set_added_mass(AddedMass::Zero());
}

void KiteSystem::set_added_mass(const AddedMass& B) {
  if (!B.allFinite()) throw std::invalid_argument("KiteSystem::set_added_mass: not finite");
  const int N = tether_.segments();
  Eigen::Matrix<double, 7, 7> M = Eigen::Matrix<double, 7, 7>::Zero();
  const double m_below = N >= 2 ? tether_.node_mass(N - 1) : 1.0;  // N = 1: a dummy row
  M.diagonal() << m_below, m_below, m_below, Eigen::Vector3d::Constant(tether_.node_mass(N)),
      kite_.yaw_inertia;
  M.bottomRows<4>() += B;
  if (N < 2) M.block<4, 3>(3, 0).setZero();
  const Eigen::FullPivLU<Eigen::Matrix<double, 7, 7>> lu(M);
  if (!lu.isInvertible() || lu.rcond() < 1e-12)
    throw std::invalid_argument("KiteSystem::set_added_mass: effective mass matrix singular");
  added_ = B;
  inverse_mass_ = lu.inverse();
}

void KiteSystem::set_aerodynamic_load(const Eigen::Vector3d& force, double yaw_moment,
                                      const Eigen::Vector3d& force_rate, double yaw_moment_rate,
                                      double t0) {
  aero_force_ = force;
  aero_yaw_moment_ = yaw_moment;
  aero_force_rate_ = force_rate;
  aero_yaw_moment_rate_ = yaw_moment_rate;
  aero_t0_ = t0;
}

Eigen::Vector3d KiteSystem::position(const Eigen::VectorXd& y) const {
  return tether_.position(y, tether_.segments());
}

Eigen::Vector3d KiteSystem::velocity(const Eigen::VectorXd& y) const {
  return tether_.velocity(y, tether_.segments());
}

KiteSystem::GeneralisedVelocity KiteSystem::generalised_velocity(const Eigen::VectorXd& y) const {
  const int N = tether_.segments();
  GeneralisedVelocity q;
  q.head<3>() = tether_.velocity(y, N - 1);
  q.segment<3>(3) = tether_.velocity(y, N);
  q(6) = yaw_rate(y);
  return q;
}

void KiteSystem::add_to_generalised_velocity(Eigen::VectorXd& y,
                                             const GeneralisedVelocity& dq) const {
  const int N = tether_.segments();
  if (N >= 2) tether_.mutable_velocity(y, N - 1) += dq.head<3>();
  tether_.mutable_velocity(y, N) += dq.segment<3>(3);
  y(yaw_rate_index()) += dq(6);
}

KiteFrame KiteSystem::frame(const Eigen::VectorXd& y) const {
  const int N = tether_.segments();
  const Eigen::Vector3d d = tether_.position(y, N) - tether_.position(y, N - 1);
  const double l = d.norm();
  KiteFrame f;
  f.y_b = d / l;
  const Eigen::Vector3d dv = tether_.velocity(y, N) - tether_.velocity(y, N - 1);
  const Eigen::Vector3d ydot = (dv - f.y_b * f.y_b.dot(dv)) / l;

  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d a = z - z.dot(f.y_b) * f.y_b;
  const double n = a.norm();
  const Eigen::Vector3d e_up = a / n;
  const Eigen::Vector3d x0 = -e_up;
  const Eigen::Vector3d z0 = x0.cross(f.y_b);
  const double psi = yaw(y), r = yaw_rate(y);
  f.x_b = std::cos(psi) * x0 - std::sin(psi) * z0;
  f.z_b = std::sin(psi) * x0 + std::cos(psi) * z0;
  f.R.col(0) = f.x_b;
  f.R.col(1) = f.y_b;
  f.R.col(2) = f.z_b;
  f.omega = f.y_b.cross(ydot) + r * f.y_b;
  f.reference_rate = z.dot(f.y_b) * ydot.dot(e_up.cross(f.y_b)) / n;
  return f;
}

Eigen::Vector3d KiteSystem::parasitic_drag(const Eigen::VectorXd& y) const {
  const Eigen::Vector3d va = tether_.params().wind - velocity(y);
  return 0.5 * tether_.params().air_density * kite_.parasitic_drag_coefficient *
         kite_.reference_area * va.norm() * va;
}

double KiteSystem::anchor_tension(const Eigen::VectorXd& y) const {
  return tether_.tensions(tether_state(y))(0);
}

double KiteSystem::kite_tension(const Eigen::VectorXd& y) const {
  return tether_.tensions(tether_state(y))(tether_.segments() - 1);
}

void KiteSystem::rhs(double t, const Eigen::VectorXd& y, Eigen::VectorXd& ydot) const {
  if (y.size() != state_size()) throw std::invalid_argument("KiteSystem::rhs: wrong state size");
  const int N = tether_.segments();
  const int n = tether_.state_size();
  ydot.resize(state_size());
  // The tether's rhs (its own external force stays zero), then the kite's forces on node N (accelerations
  // are linear in the force).
  Eigen::VectorXd tdot(n);
  tether_.rhs(t, y.head(n), tdot);
  ydot.head(n) = tdot;
  const int top = tether_.velocity_offset(N), below = top - 3;  // nodes N and N - 1
  Eigen::Matrix<double, 7, 1> load;
  load.head<3>() = N >= 2 ? Eigen::Vector3d(tdot.segment<3>(below) * tether_.node_mass(N - 1))
                          : Eigen::Vector3d::Zero();
  const double since = t - aero_t0_;
  load.segment<3>(3) = tdot.segment<3>(top) * tether_.node_mass(N) + aero_force_ +
                       since * aero_force_rate_ + parasitic_drag(y);
  load(6) = aero_yaw_moment_ + since * aero_yaw_moment_rate_;
  const Eigen::Matrix<double, 7, 1> acc = inverse_mass_ * load;
  if (N >= 2) ydot.segment<3>(below) = acc.head<3>();
  ydot.segment<3>(top) = acc.segment<3>(3);
  const KiteFrame f = frame(y);
  ydot(yaw_index()) = yaw_rate(y) - f.reference_rate;
  ydot(yaw_rate_index()) = acc(6);
}

Integrator::Rhs KiteSystem::make_rhs() const {
  return [this](double t, const Eigen::VectorXd& y, Eigen::VectorXd& ydot) {
    rhs(t, y, ydot);
    return 0;
  };
}

Eigen::VectorXd KiteSystem::straight_state(double elevation, double azimuth, double length,
                                           double yaw) const {
  const Eigen::Vector3d dir(std::cos(elevation) * std::cos(azimuth),
                            std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  Eigen::VectorXd y = Eigen::VectorXd::Zero(state_size());
  y.head(tether_.state_size()) = tether_.straight_state(dir, length);
  y(yaw_index()) = yaw;
  return y;
}

}  // namespace vortexd::tether
