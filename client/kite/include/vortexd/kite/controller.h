// A path-following steering controller for the kite on the sphere of tether directions.
//
// Geometry (world frame W of KITE.md: x downwind, z up, origin at the anchor)
// - The kite's direction e_r = p / |p| has azimuth phi = atan2(p_y, p_x) (0 downwind, positive
//   towards +y) and elevation beta = asin(p_z / |p|). The local tangent basis is
//   e_phi = (-sin phi, cos phi, 0) and e_beta = (-sin beta cos phi, -sin beta sin phi, cos beta).
// - Heading chi: the bearing of the kite's nose n = -x_b (kite.h) in that basis,
//   chi = atan2(n . e_phi, n . e_beta): 0 = nose towards the zenith, +90 deg = towards +phi.
//   Yawing at rate r about y_b (~ e_r) changes the heading by d chi / dt ~ -r.
//
// Path (PathSpec), parameter s in [0, 2 pi):
//   figure-eight: phi(s) = phi_0 + A sin s,  beta(s) = beta_0 - B sin s cos s
//     (lobes at phi_0 +- A; the kite crosses the centre flying down, turns up at the sides);
//   circle:       phi(s) = phi_0 + A sin s,  beta(s) = beta_0 + A cos s.
//
// Control law (one evaluation per co-simulation step, from the state at its start)
// 1. Progress: s* = the parameter of the nearest path point (great-circle distance), searched
//    on a grid of 121 points over [s*_prev - 0.2, s*_prev + 1.0] (so that the estimate never
//    jumps to the other branch at the crossing); the first call searches the whole path.
// 2. Target: the path point at s* + lookahead; chi_d = initial bearing of the great circle
//    from e_r to the target, in the (e_beta, e_phi) basis.
// 3. Demanded yaw rate: r_d = -K_chi wrap(chi_d - chi), clamped to +- r_max.
// 4. Steering: u = sat(steering_sign (r_d / G + K_r (r_d - r))), sat to [-1, 1], where G is
//    the steady yaw rate per unit u (identified from open-loop steps, see README) and
//    steering_sign = +1 if positive u yaws the kite positively.
// The controller's memory is s*_prev (and whether it has started): a Controller::Memory value
// that the caller owns and hands to update(), so that the co-simulation's rollback is a copy of
// it. The Controller itself is immutable (path and gains) and may be shared between threads.
#pragma once

#include <Eigen/Core>

namespace vortexd::kite {

struct PathSpec {
  enum class Shape { kFigureEight, kCircle };
  Shape shape = Shape::kFigureEight;
  double centre_azimuth_deg = 0.0;    ///< phi_0
  double centre_elevation_deg = 30.0; ///< beta_0
  double half_width_deg = 25.0;       ///< A
  double height_deg = 16.0;           ///< B (figure-eight; total height B of a lobe pair)
};

struct ControllerGains {
  double heading_gain = 2.0;        ///< K_chi, 1/s
  double max_yaw_rate = 1.5;        ///< r_max, rad/s
  double yaw_rate_per_u = 2.0;      ///< G, rad/s per unit u (feed-forward)
  double yaw_rate_gain = 0.3;       ///< K_r, s/rad
  double steering_sign = -1.0;      ///< +1 or -1 (the kite of KITE.md: u > 0 yaws negatively)
  double lookahead = 0.35;          ///< rad of path parameter
};

/// Spherical coordinates and tangent basis of a direction.
struct SpherePoint {
  double azimuth = 0, elevation = 0;
  Eigen::Vector3d e_r, e_phi, e_beta;
};
SpherePoint sphere_point(const Eigen::Vector3d& p);

/// Heading chi of the nose -x_b at position p (see the header comment), rad in (-pi, pi].
double heading(const Eigen::Vector3d& p, const Eigen::Vector3d& x_b);

class Controller {
 public:
  Controller(PathSpec path, ControllerGains gains);

  /// Unit direction of the path point at parameter s.
  Eigen::Vector3d path_direction(double s) const;

  struct Output {
    double u = 0;            ///< steering input in [-1, 1]
    double s = 0;            ///< progress s* (rad, unwrapped: counts laps)
    double heading = 0;      ///< chi, rad
    double heading_demand = 0;  ///< chi_d, rad
    double yaw_rate_demand = 0; ///< r_d, rad/s
    double cross_track = 0;  ///< great-circle distance to the path, rad
  };
  /// What the controller remembers from one evaluation to the next.
  struct Memory {
    bool started = false;  ///< false: the next evaluation searches the whole path
    double s = 0;          ///< s*_prev, rad (unwrapped)
  };

  /// One evaluation from the kite's position p (W), body axis x_b (W) and yaw rate r [rad/s];
  /// updates `memory`.
  Output update(Memory& memory, const Eigen::Vector3d& p, const Eigen::Vector3d& x_b,
                double r) const;

  const PathSpec& path() const { return path_; }
  const ControllerGains& gains() const { return gains_; }

 private:
  PathSpec path_;
  ControllerGains gains_;
};

}  // namespace vortexd::kite
