#include "vortexd/tether/tether.h"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace vortexd::tether {

Tether::Tether(TetherParams p) : p_(std::move(p)) {
  if (p_.segments < 1) throw std::invalid_argument("Tether: segments must be >= 1");
  if (!(p_.length > 0) || !(p_.EA > 0) || !(p_.mass_per_length > 0))
    throw std::invalid_argument("Tether: length, EA and mass_per_length must be positive");
  if (p_.end_mass < 0 || p_.damping < 0 || p_.tension_smoothing < 0)
    throw std::invalid_argument("Tether: negative end_mass, damping or tension_smoothing");
  l0_ = p_.length / p_.segments;
  k_ = p_.EA / l0_;
  c_ = p_.enable_damping ? p_.damping / l0_ : 0.0;
}

double Tether::node_mass(int i) const {
  if (i < 1 || i > p_.segments) throw std::out_of_range("Tether::node_mass: node index");
  const double m = p_.mass_per_length * l0_;
  return i < p_.segments ? m : 0.5 * m + p_.end_mass;
}

double Tether::total_mass() const { return p_.mass_per_length * p_.length + p_.end_mass; }

Eigen::Vector3d Tether::position(const Eigen::VectorXd& y, int i) const {
  if (i == 0) return p_.anchor;
  return y.segment<3>(position_offset(i));
}

Eigen::Vector3d Tether::velocity(const Eigen::VectorXd& y, int i) const {
  if (i == 0) return Eigen::Vector3d::Zero();
  return y.segment<3>(velocity_offset(i));
}

Eigen::VectorBlock<Eigen::VectorXd, 3> Tether::mutable_velocity(Eigen::VectorXd& y, int i) const {
  if (i < 1 || i > p_.segments) throw std::out_of_range("Tether::mutable_velocity: node index");
  return y.segment<3>(velocity_offset(i));
}

double Tether::smooth_max(double T, double eps) {
  if (eps == 0.0) return T > 0.0 ? T : 0.0;
  const double s = std::hypot(T, eps);
  // (T + s) / 2 without cancellation for T < 0.
  return T >= 0.0 ? 0.5 * (T + s) : 0.5 * eps * eps / (s - T);
}

double Tether::segment_elastic_energy(double e, double k, double eps) {
  if (eps == 0.0) return e > 0.0 ? 0.5 * k * e * e : 0.0;
  // V(e) = int_0^e smax(k s) ds = (1 / 2k) [x^2 / 2 + (x s + eps^2 asinh(x / eps)) / 2],
  // x = k e, s = sqrt(x^2 + eps^2).
  const double x = k * e;
  const double s = std::hypot(x, eps);
  const double a = x >= 0.0 ? 0.5 * x * (x + s) : 0.5 * x * eps * eps / (s - x);
  return (a + 0.5 * eps * eps * std::asinh(x / eps)) / (2.0 * k);
}

Tether::Segment Tether::segment(const Eigen::VectorXd& y, int j) const {
  Segment s;
  const Eigen::Vector3d ra = position(y, j - 1), rb = position(y, j);
  const Eigen::Vector3d va = velocity(y, j - 1), vb = velocity(y, j);
  const Eigen::Vector3d d = rb - ra;
  s.l = d.norm();
  s.e = s.l - l0_;
  if (s.l > 1e-12 * l0_) {
    s.t = d / s.l;
    s.edot = s.t.dot(vb - va);
    s.T_elastic = smooth_max(k_ * s.e, p_.tension_smoothing);
    s.T_eff = smooth_max(k_ * s.e + c_ * s.edot, p_.tension_smoothing);
  } else {  // collapsed segment: no direction, no force
    s.t.setZero();
    s.edot = 0.0;
    s.T_elastic = s.T_eff = 0.0;
  }
  s.drag.setZero();
  if (p_.enable_drag) {
    const Eigen::Vector3d v_app = p_.wind - 0.5 * (va + vb);
    const Eigen::Vector3d v_n = v_app - v_app.dot(s.t) * s.t;
    s.drag = 0.5 * p_.air_density * p_.drag_coefficient * p_.line_diameter * s.l * v_n.norm() *
             v_n;
  }
  return s;
}

Eigen::Matrix3Xd Tether::nodal_forces(const Eigen::VectorXd& y) const {
  const int N = p_.segments;
  if (y.size() != state_size()) throw std::invalid_argument("Tether: wrong state size");
  Eigen::Matrix3Xd F = Eigen::Matrix3Xd::Zero(3, N);
  for (int j = 1; j <= N; ++j) {
    const Segment s = segment(y, j);
    const Eigen::Vector3d f = s.T_eff * s.t;  // pulls node j-1 towards j and j towards j-1
    F.col(j - 1) += -f + 0.5 * s.drag;
    if (j >= 2) F.col(j - 2) += f + 0.5 * s.drag;
  }
  if (p_.enable_gravity) {
    for (int i = 1; i <= N; ++i) F(2, i - 1) -= node_mass(i) * p_.g;
  }
  F.col(N - 1) += f_ext_;
  return F;
}

void Tether::rhs(double /*t*/, const Eigen::VectorXd& y, Eigen::VectorXd& ydot) const {
  const int N = p_.segments;
  if (y.size() != state_size()) throw std::invalid_argument("Tether::rhs: wrong state size");
  ydot.resize(6 * N);
  const Eigen::Matrix3Xd F = nodal_forces(y);
  ydot.head(3 * N) = y.tail(3 * N);
  for (int i = 1; i <= N; ++i) ydot.segment<3>(velocity_offset(i)) = F.col(i - 1) / node_mass(i);
}

Integrator::Rhs Tether::make_rhs() const {
  return [this](double t, const Eigen::VectorXd& y, Eigen::VectorXd& ydot) {
    rhs(t, y, ydot);
    return 0;
  };
}

Eigen::Vector3d Tether::top_segment_force(const Eigen::VectorXd& y) const {
  const Segment s = segment(y, p_.segments);
  return -s.T_eff * s.t;
}

Eigen::VectorXd Tether::tensions(const Eigen::VectorXd& y) const {
  Eigen::VectorXd T(p_.segments);
  for (int j = 1; j <= p_.segments; ++j) T[j - 1] = segment(y, j).T_eff;
  return T;
}

Eigen::VectorXd Tether::segment_lengths(const Eigen::VectorXd& y) const {
  Eigen::VectorXd l(p_.segments);
  for (int j = 1; j <= p_.segments; ++j) l[j - 1] = (position(y, j) - position(y, j - 1)).norm();
  return l;
}

double Tether::stretched_length(const Eigen::VectorXd& y) const { return segment_lengths(y).sum(); }

double Tether::kinetic_energy(const Eigen::VectorXd& y) const {
  double E = 0.0;
  for (int i = 1; i <= p_.segments; ++i) E += 0.5 * node_mass(i) * velocity(y, i).squaredNorm();
  return E;
}

double Tether::elastic_energy(const Eigen::VectorXd& y) const {
  double E = 0.0;
  for (int j = 1; j <= p_.segments; ++j) {
    const double l = (position(y, j) - position(y, j - 1)).norm();
    E += segment_elastic_energy(l - l0_, k_, p_.tension_smoothing);
  }
  return E;
}

double Tether::gravity_energy(const Eigen::VectorXd& y) const {
  if (!p_.enable_gravity) return 0.0;
  double E = 0.0;
  for (int i = 1; i <= p_.segments; ++i) E += node_mass(i) * p_.g * position(y, i).z();
  return E;
}

double Tether::mechanical_energy(const Eigen::VectorXd& y) const {
  return kinetic_energy(y) + elastic_energy(y) + gravity_energy(y);
}

double Tether::damping_power(const Eigen::VectorXd& y) const {
  double P = 0.0;
  for (int j = 1; j <= p_.segments; ++j) {
    const Segment s = segment(y, j);
    P += (s.T_eff - s.T_elastic) * s.edot;
  }
  return P;
}

double Tether::drag_power(const Eigen::VectorXd& y) const {
  if (!p_.enable_drag) return 0.0;
  double P = 0.0;
  for (int j = 1; j <= p_.segments; ++j) {
    const Segment s = segment(y, j);
    P += s.drag.dot(0.5 * (velocity(y, j - 1) + velocity(y, j)));
  }
  return P;
}

double Tether::dissipated_power(const Eigen::VectorXd& y) const {
  return damping_power(y) - drag_power(y);
}

double Tether::external_power(const Eigen::VectorXd& y) const {
  return f_ext_.dot(velocity(y, p_.segments));
}

Eigen::VectorXd Tether::straight_state(const Eigen::Vector3d& direction, double length) const {
  const double n = direction.norm();
  if (!(n > 0)) throw std::invalid_argument("Tether::straight_state: zero direction");
  const int N = p_.segments;
  Eigen::Matrix3Xd P(3, N);
  for (int i = 1; i <= N; ++i) P.col(i - 1) = p_.anchor + direction / n * (length * i / N);
  return make_state(P, Eigen::Matrix3Xd::Zero(3, N));
}

Eigen::VectorXd Tether::make_state(const Eigen::Matrix3Xd& positions,
                                   const Eigen::Matrix3Xd& velocities) {
  if (positions.cols() != velocities.cols())
    throw std::invalid_argument("Tether::make_state: size mismatch");
  const Eigen::Index N = positions.cols();
  Eigen::VectorXd y(6 * N);
  y.head(3 * N) = Eigen::Map<const Eigen::VectorXd>(positions.data(), 3 * N);
  y.tail(3 * N) = Eigen::Map<const Eigen::VectorXd>(velocities.data(), 3 * N);
  return y;
}

Eigen::Matrix3Xd Tether::positions(const Eigen::VectorXd& y) const {
  return Eigen::Map<const Eigen::Matrix3Xd>(y.data(), 3, p_.segments);
}

Eigen::Matrix3Xd Tether::velocities(const Eigen::VectorXd& y) const {
  return Eigen::Map<const Eigen::Matrix3Xd>(y.data() + 3 * p_.segments, 3, p_.segments);
}

bool Tether::newton_equilibrium(Eigen::VectorXd& y, StaticOptions o, double& largest) const {
  const int N = p_.segments, n = 3 * N;
  auto residual = [&](const Eigen::VectorXd& state) -> Eigen::VectorXd {
    const Eigen::Matrix3Xd F = nodal_forces(state);
    return Eigen::Map<const Eigen::VectorXd>(F.data(), n);
  };
  // Drag of the wind on the line at rest (depends on the segment directions and lengths).
  auto drag_residual = [&](const Eigen::VectorXd& state) -> Eigen::VectorXd {
    Eigen::VectorXd f = Eigen::VectorXd::Zero(n);
    for (int j = 1; j <= N; ++j) {
      const Segment s = segment(state, j);
      f.segment<3>(3 * (j - 1)) += 0.5 * s.drag;
      if (j >= 2) f.segment<3>(3 * (j - 2)) += 0.5 * s.drag;
    }
    return f;
  };
  const bool conservative = !(p_.enable_drag && p_.wind.squaredNorm() > 0);
  auto merit = [&](const Eigen::VectorXd& state, const Eigen::VectorXd& f) {
    if (!conservative) return f.squaredNorm();
    return elastic_energy(state) + gravity_energy(state) - f_ext_.dot(position(state, N));
  };
  const double eps = p_.tension_smoothing;
  // Small Levenberg-Marquardt shift: keeps the Newton matrix regular where the line is slack
  // or straight (no transverse stiffness); it changes the iteration, not the solution.
  const double mu = 1e-9 * k_;
  Eigen::VectorXd f = residual(y);
  Eigen::MatrixXd J(n, n);
  for (int it = 0; it < o.max_iterations; ++it) {
    if (f.lpNorm<Eigen::Infinity>() < o.force_tolerance) return true;
    // Jacobian of the tension forces, analytic: d(T t)/dd = T' t t^T + (T / l) (I - t t^T).
    J.setZero();
    for (int j = 1; j <= N; ++j) {
      const Segment s = segment(y, j);
      if (s.l <= 1e-12 * l0_) continue;
      const double x = k_ * s.e;
      const double dT = eps == 0.0 ? (x > 0 ? k_ : 0.0)
                                   : 0.5 * k_ * (1.0 + x / std::hypot(x, eps));
      const Eigen::Matrix3d tt = s.t * s.t.transpose();
      const Eigen::Matrix3d K = dT * tt + (s.T_eff / s.l) * (Eigen::Matrix3d::Identity() - tt);
      const int b = 3 * (j - 1), a = 3 * (j - 2);
      J.block<3, 3>(b, b) -= K;
      if (j >= 2) {
        J.block<3, 3>(b, a) += K;
        J.block<3, 3>(a, a) -= K;
        J.block<3, 3>(a, b) += K;
      }
    }
    if (p_.enable_drag && p_.wind.squaredNorm() > 0) {  // difference quotients for the drag
      const Eigen::VectorXd d0 = drag_residual(y);
      for (int i = 0; i < n; ++i) {
        const double h = 1e-7 * std::max(1.0, std::abs(y[i]));
        Eigen::VectorXd yp = y;
        yp[i] += h;
        J.col(i) += (drag_residual(yp) - d0) / (yp[i] - y[i]);
      }
    }
    J.diagonal().array() -= mu;
    const Eigen::VectorXd dp = -J.partialPivLu().solve(f);
    if (!dp.allFinite()) break;
    Eigen::VectorXd step = dp;
    // Merit function: without drag the equilibrium minimises the potential energy
    // Pi = elastic + gravity - F_ext . r_N, whose gradient is -f; with drag, |f|^2.
    if (conservative && f.dot(step) <= 0.0) step = f / k_;  // not a descent direction
    const double merit0 = merit(y, f);
    double alpha = 1.0;
    Eigen::VectorXd y_new = y, f_new;
    for (int ls = 0; ls < 60; ++ls) {
      y_new.head(n) = y.head(n) + alpha * step;
      f_new = residual(y_new);
      if (merit(y_new, f_new) < merit0 ||
          alpha * step.lpNorm<Eigen::Infinity>() < o.step_tolerance)
        break;
      alpha *= 0.5;
    }
    y = y_new;
    f = f_new;
    if (alpha == 1.0 && step.lpNorm<Eigen::Infinity>() < o.step_tolerance) return true;
  }
  largest = f.lpNorm<Eigen::Infinity>();
  return false;
}

bool Tether::determinate_equilibrium(Eigen::VectorXd& y) const {
  const int N = p_.segments;
  const double eps = p_.tension_smoothing;
  // S_j = T_j t_j, the tension vector of segment j (t_j from node j-1 to node j). Node j's
  // balance: S_j = S_{j+1} + (D_j + D_{j+1}) / 2 + W_j (+ F_ext at j = N), D_j the drag of
  // segment j (a function of t_j and l_j), W_j the node's weight.
  std::vector<Eigen::Vector3d> t(N + 1);
  std::vector<double> l(N + 1);
  Eigen::Vector3d above = f_ext_;  // S_{j+1} + D_{j+1} / 2 (+ F_ext)
  for (int j = N; j >= 1; --j) {
    Eigen::Vector3d base = above;
    if (p_.enable_gravity) base.z() -= node_mass(j) * p_.g;
    Eigen::Vector3d S = base, drag = Eigen::Vector3d::Zero();
    bool settled = false;
    for (int it = 0; it < 100 && !settled; ++it) {
      const double T = S.norm();
      // Invert T = smax(k e): k e = T - eps^2 / (4 T).
      if (!(T > 0) || !std::isfinite(T)) return false;
      const double x = eps == 0.0 ? T : T - eps * eps / (4.0 * T);
      l[j] = l0_ + x / k_;
      if (!(l[j] > 1e-12 * l0_)) return false;
      t[j] = S / T;
      drag.setZero();
      if (p_.enable_drag) {
        const Eigen::Vector3d v_n = p_.wind - p_.wind.dot(t[j]) * t[j];
        drag =
            0.5 * p_.air_density * p_.drag_coefficient * p_.line_diameter * l[j] * v_n.norm() * v_n;
      }
      const Eigen::Vector3d S_new = base + 0.5 * drag;
      settled = (S_new - S).norm() <= 1e-14 * T;
      S = S_new;
    }
    if (!settled) return false;
    above = S + 0.5 * drag;
  }
  Eigen::Vector3d r = p_.anchor;
  for (int j = 1; j <= N; ++j) {
    r += l[j] * t[j];
    y.segment<3>(position_offset(j)) = r;
  }
  return true;
}

Eigen::VectorXd Tether::static_equilibrium(const Eigen::VectorXd& guess, StaticOptions o) const {
  if (guess.size() != state_size())
    throw std::invalid_argument("Tether::static_equilibrium: wrong state size");
  const int n = 3 * p_.segments;
  double residual = 0.0;
  Eigen::VectorXd y = guess;
  y.tail(n).setZero();
  if (determinate_equilibrium(y) && newton_equilibrium(y, o, residual)) return y;
  y = guess;
  y.tail(n).setZero();
  if (newton_equilibrium(y, o, residual)) return y;
  std::ostringstream os;
  os << "Tether::static_equilibrium: no convergence (largest residual force " << residual << " N)";
  throw std::runtime_error(os.str());
}

}  // namespace vortexd::tether
