// Loads: forces, moments and coefficients from a solved State; Trefftz-plane cross-check.
//
// Contract
// - Force on panel i: F_i = -(p_i - p_inf) A_i n_i (pressure only: the panel method has no
//   viscous drag). Moments about the reference point, all in the world frame W, SI units.
// - Dynamic pressure q = rho/2 |v_wind - v_body(origin)|^2; coefficients are divided by q S_ref
//   (forces) and q S_ref c_ref or q S_ref b_ref (moments). With q = 0 every coefficient is 0.
// - Wind axes: x_a along the relative wind (drag positive downstream), z_a the body's lift axis
//   made normal to x_a (lift positive up), y_a = z_a x x_a. CL, CD, CY along z_a, x_a, y_a;
//   Cl, Cm, Cn about x_a, y_a, z_a (Cm positive nose up for the validation wing).
// - Body axes: coefficients along and about the body frame's x, y, z axes.
// - Trefftz plane (far downstream, normal to the relative wind), from the Kutta strengths Gamma
//   of the latest solve: lift L = rho sum_s Gamma_s (V x (b_s - a_s)) . z_a; induced drag
//   D_i = rho/2 integral Gamma(s) w_n(s) ds over the projected trailing edge, with Gamma
//   interpolated linearly between strip midpoints (zero at free tips) so that the trailing
//   sheet has finite energy, w_n the normal wash of that sheet (constant-vorticity 2-D vortex
//   panels, exact), the integral by 6-point Gauss-Legendre per piece. Point vortices with
//   mid-strip collocation, the textbook shortcut, overestimate e by 2-3% at 40 strips.
#pragma once

#include <array>
#include <vector>

#include "vortexd/panel/body.h"
#include "vortexd/panel/state.h"

namespace vortexd::panel {

struct Coefficients {
  double force[3] = {0, 0, 0};   ///< wind axes: CD, CY, CL; body axes: CX, CY, CZ
  double moment[3] = {0, 0, 0};  ///< Cl, Cm, Cn about the same axes
};

struct BodyLoads {
  Vector3 force = Vector3::Zero();   ///< N, W
  Vector3 moment = Vector3::Zero();  ///< N m, W, about reference_point
  Vector3 reference_point = Vector3::Zero();  ///< W
  double dynamic_pressure = 0.0;              ///< Pa
  Eigen::Matrix3d wind_axes = Eigen::Matrix3d::Identity();  ///< columns x_a, y_a, z_a in W
  Coefficients wind;  ///< CD, CY, CL / Cl, Cm, Cn
  Coefficients body;  ///< CX, CY, CZ / Cl, Cm, Cn in body axes
  double CL() const { return wind.force[2]; }
  double CD() const { return wind.force[0]; }
  double CY() const { return wind.force[1]; }
  double Cl() const { return wind.moment[0]; }
  double Cm() const { return wind.moment[1]; }
  double Cn() const { return wind.moment[2]; }
  double CL_trefftz = 0.0;   ///< Trefftz-plane lift coefficient
  double CDi_trefftz = 0.0;  ///< Trefftz-plane induced drag coefficient
};

/// Loads on every body. reference_points (W), when non-empty, overrides each body's
/// ReferenceValues::moment_point. Throws std::invalid_argument if the state is not solved.
std::vector<BodyLoads> compute_loads(const Model& model, const State& state, double density,
                                     const std::vector<Vector3>& reference_points = {});

struct TrefftzResult {
  double lift = 0.0;           ///< N
  double induced_drag = 0.0;   ///< N
};

/// Trefftz-plane lift and induced drag of trailing-edge strips (nodes in W, strips as pairs of
/// node indices a -> b ordered as the upper panel lists them, strengths Gamma per strip) in a
/// relative wind v (m/s, W) with lift direction lift_dir (unit, W).
TrefftzResult trefftz(const std::vector<Vector3>& nodes, const std::vector<std::array<int, 2>>& strips,
                      const std::vector<double>& gamma, const Vector3& v, const Vector3& lift_dir,
                      double density);

/// Pressure coefficient per panel: (p - p_inf) / q of the panel's body (0 where q = 0).
Eigen::VectorXd pressure_coefficients(const Model& model, const State& state, double density);

}  // namespace vortexd::panel
