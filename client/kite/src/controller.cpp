// Path-following steering controller: see vortexd/kite/controller.h.
#include "vortexd/kite/controller.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace vortexd::kite {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

double wrap(double a) { return std::remainder(a, 2 * kPi); }

Eigen::Vector3d direction(double azimuth, double elevation) {
  return {std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
          std::sin(elevation)};
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

SpherePoint sphere_point(const Eigen::Vector3d& p) {
  SpherePoint s;
  s.e_r = p.normalized();
  s.azimuth = std::atan2(p.y(), p.x());
  s.elevation = std::asin(std::clamp(s.e_r.z(), -1.0, 1.0));
  const double sp = std::sin(s.azimuth), cp = std::cos(s.azimuth);
  const double sb = std::sin(s.elevation), cb = std::cos(s.elevation);
  s.e_phi = Eigen::Vector3d(-sp, cp, 0);
  s.e_beta = Eigen::Vector3d(-sb * cp, -sb * sp, cb);
  return s;
}

double heading(const Eigen::Vector3d& p, const Eigen::Vector3d& x_b) {
  const SpherePoint s = sphere_point(p);
  const Eigen::Vector3d n = -x_b;
  return std::atan2(n.dot(s.e_phi), n.dot(s.e_beta));
}

Controller::Controller(PathSpec path, ControllerGains gains) : path_(path), gains_(gains) {
  if (!(path_.half_width_deg > 0) || !(path_.height_deg >= 0))
    throw std::invalid_argument("PathSpec: half_width_deg must be > 0 and height_deg >= 0");
  if (!(gains_.heading_gain > 0) || !(gains_.max_yaw_rate > 0) || !(gains_.yaw_rate_per_u > 0) ||
      !(gains_.yaw_rate_gain >= 0) || !(gains_.lookahead > 0) ||
      std::abs(std::abs(gains_.steering_sign) - 1) > 0)
    throw std::invalid_argument(
        "ControllerGains: heading_gain, max_yaw_rate, yaw_rate_per_u, lookahead must be > 0, "
        "yaw_rate_gain >= 0, steering_sign +-1");
}

Eigen::Vector3d Controller::path_direction(double s) const {
  const double phi0 = path_.centre_azimuth_deg * kDeg, beta0 = path_.centre_elevation_deg * kDeg;
  const double A = path_.half_width_deg * kDeg, B = path_.height_deg * kDeg;
  if (path_.shape == PathSpec::Shape::kCircle)
    return direction(phi0 + A * std::sin(s), beta0 + A * std::cos(s));
  return direction(phi0 + A * std::sin(s), beta0 - B * std::sin(s) * std::cos(s));
}

Controller::Output Controller::update(Memory& memory, const Eigen::Vector3d& p,
                                      const Eigen::Vector3d& x_b, double r) const {
  const SpherePoint here = sphere_point(p);
  // 1. Progress along the path.
  const double lo = memory.started ? memory.s - 0.2 : 0.0;
  const double hi = memory.started ? memory.s + 1.0 : 2 * kPi;
  const int n = memory.started ? 121 : 361;
  double best_s = lo, best_d = 1e300;
  for (int i = 0; i < n; ++i) {
    const double s = lo + (hi - lo) * i / (n - 1);
    const double d = angle_between(here.e_r, path_direction(s));
    if (d < best_d) {
      best_d = d;
      best_s = s;
    }
  }
  memory.started = true;
  memory.s = best_s;

  Output out;
  out.s = best_s;
  out.cross_track = best_d;
  // 2. Bearing of the target, in the tangent basis at the kite.
  const Eigen::Vector3d target = path_direction(best_s + gains_.lookahead);
  const Eigen::Vector3d t = target - target.dot(here.e_r) * here.e_r;
  out.heading_demand = std::atan2(t.dot(here.e_phi), t.dot(here.e_beta));
  out.heading = heading(p, x_b);
  // 3. Yaw rate demand (d chi / dt ~ -r).
  out.yaw_rate_demand = std::clamp(-gains_.heading_gain * wrap(out.heading_demand - out.heading),
                                   -gains_.max_yaw_rate, gains_.max_yaw_rate);
  // 4. Steering input.
  const double v = gains_.steering_sign * (out.yaw_rate_demand / gains_.yaw_rate_per_u +
                                           gains_.yaw_rate_gain * (out.yaw_rate_demand - r));
  out.u = std::clamp(v, -1.0, 1.0);
  return out;
}

}  // namespace vortexd::kite
