// The figures of a flight that vortexd-kite writes to summary.txt, computed from its samples
// (cosimulation.h, Sample), and the text of summary.txt.
//
// Contract (SI units, angles in rad, world frame of KITE.md)
// - FlightStatistics: every accepted step's Sample is added in order. Means are weighted by the
//   step length h over the samples with t > from (the start-up left out):
//     mean(x) = sum(h x) / sum(h),   NaN when no sample has t > from.
//   Lift and drag are those of the total aerodynamic force F = F_a + F_p (pressure plus
//   parasitic drag) with respect to the apparent wind v_a = wind - v:
//     D = F . e_a,  L = |F - D e_a|,  e_a = v_a / |v_a|,   L/D = sum(h L) / sum(h D).
//   The largest cross-track error is taken over t > from as well. A lap starts at every sample
//   whose path parameter s (Sample::path_s, unwrapped) has passed a multiple of 2 pi since the
//   previous sample; laps count over all samples, start-up included.
// - path_period: (last lap start - first lap start) / (laps - 1); NaN for fewer than 2 laps.
// - Loyd's crosswind kite (M. L. Loyd, "Crosswind kite power", J. Energy 4(3), 1980), with the
//   mean elevation beta, the wind speed v_w, the density rho and the kite's reference area S:
//     speed     v_L = (L/D) v_w cos(beta)
//     C_R       = hypot(mean L, mean D) / (1/2 rho S mean|v_a|^2)     (mean|v_a| squared)
//     tension   T_L = 1/2 rho S C_R v_aL^2,   v_aL = v_w cos(beta) sqrt(1 + (L/D)^2).
//   NaN figures when the statistics are empty. Nothing here throws.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "vortexd/cosim/master.h"
#include "vortexd/kite/cosimulation.h"

namespace vortexd::kite {

class FlightStatistics {
 public:
  /// Statistics over t > from (s), with the wind (W, m/s) that defines the apparent wind.
  FlightStatistics(double from, const Eigen::Vector3d& wind);

  void add(const Sample& s);

  double from() const { return from_; }
  double duration() const { return duration_; }  ///< sum(h) over t > from, s
  double mean_speed() const { return mean(speed_); }
  double mean_tension_kite() const { return mean(tension_kite_); }
  double mean_tension_anchor() const { return mean(tension_anchor_); }
  double mean_elevation() const { return mean(elevation_); }
  double mean_lift() const { return mean(lift_); }
  double mean_drag() const { return mean(drag_); }
  double mean_apparent_speed() const { return mean(apparent_); }
  double lift_over_drag() const { return lift_ / drag_; }
  double max_cross_track() const { return max_cross_track_; }          ///< rad; 0 when empty
  const std::vector<double>& lap_times() const { return lap_times_; }  ///< lap starts, s

 private:
  double mean(double sum) const;

  double from_;
  Eigen::Vector3d wind_;
  // Sums of h x over the samples with t > from.
  double duration_ = 0, speed_ = 0, tension_kite_ = 0, tension_anchor_ = 0, elevation_ = 0;
  double lift_ = 0, drag_ = 0, apparent_ = 0, max_cross_track_ = 0;
  std::vector<double> lap_times_;
  double last_s_;  // path parameter of the previous sample (NaN before the first)
};

/// (last - first) / (n - 1) of the lap start times; NaN for fewer than 2.
double path_period(const std::vector<double>& lap_times);

struct LoydFigures {
  double elevation = 0;              ///< mean elevation beta, rad
  double lift_over_drag = 0;         ///< L/D (parasitic drag included)
  double speed = 0;                  ///< v_L, m/s
  double apparent_speed = 0;         ///< mean |v_a| of the flight, m/s
  double resultant_coefficient = 0;  ///< C_R
  double tension = 0;                ///< T_L, N
};

/// Loyd's figures (header comment) for the statistics s, wind speed v_w (m/s), density
/// (kg/m^3) and reference area (m^2).
LoydFigures loyd_figures(const FlightStatistics& s, double wind_speed, double density, double area);

/// What summary.txt reports besides the flight statistics.
struct RunReport {
  double simulated_time = 0;  ///< s
  double wall_time = 0;       ///< s, the flight (setup excluded)
  double setup_time = 0;      ///< s, Cosimulation's constructor
  cosim::MasterStats master;
  Timing timing;
};

/// The text of summary.txt (lines of "label  value unit").
std::string summary_text(const FlightStatistics& s, const LoydFigures& loyd, const RunReport& run);

}  // namespace vortexd::kite
