// The figures of a flight and summary.txt: see vortexd/kite/summary.h.
#include "vortexd/kite/summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

namespace vortexd::kite {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

FlightStatistics::FlightStatistics(double from, const Eigen::Vector3d& wind)
    : from_(from), wind_(wind), last_s_(std::nan("")) {}

double FlightStatistics::mean(double sum) const {
  return duration_ > 0 ? sum / duration_ : std::nan("");
}

void FlightStatistics::add(const Sample& s) {
  if (!std::isnan(last_s_) &&
      std::floor(s.path_s / (2 * std::numbers::pi)) > std::floor(last_s_ / (2 * std::numbers::pi)))
    lap_times_.push_back(s.t);
  last_s_ = s.path_s;
  if (s.t <= from_) return;
  const double w = s.h;
  duration_ += w;
  speed_ += w * s.velocity.norm();
  tension_kite_ += w * s.tension_kite;
  tension_anchor_ += w * s.tension_anchor;
  elevation_ += w * s.elevation;
  // Lift and drag with respect to the apparent wind, drag including the parasitic drag.
  const Eigen::Vector3d va = wind_ - s.velocity;
  const Eigen::Vector3d ev = va.normalized();
  const Eigen::Vector3d F = s.aero_force + s.parasitic_drag;
  const double D = F.dot(ev);
  lift_ += w * (F - D * ev).norm();
  drag_ += w * D;
  apparent_ += w * va.norm();
  max_cross_track_ = std::max(max_cross_track_, s.cross_track);
}

double path_period(const std::vector<double>& lap_times) {
  if (lap_times.size() < 2) return std::nan("");
  return (lap_times.back() - lap_times.front()) / double(lap_times.size() - 1);
}

LoydFigures loyd_figures(const FlightStatistics& s, double wind_speed, double density,
                         double area) {
  LoydFigures l;
  const double vw = wind_speed;
  l.elevation = s.mean_elevation();
  l.lift_over_drag = s.lift_over_drag();
  const double beta = l.elevation, LD = l.lift_over_drag;
  l.speed = LD * vw * std::cos(beta);
  // Loyd's crosswind tension: 1/2 rho S C_R v_a^2, v_a = v_w cos(beta) sqrt(1 + (L/D)^2).
  const double va_mean = s.mean_apparent_speed();
  l.apparent_speed = va_mean;
  l.resultant_coefficient =
      std::hypot(s.mean_lift(), s.mean_drag()) / (0.5 * density * area * va_mean * va_mean);
  const double va_loyd = vw * std::cos(beta) * std::sqrt(1 + LD * LD);
  l.tension = 0.5 * density * area * l.resultant_coefficient * va_loyd * va_loyd;
  return l;
}

namespace {

void flight_lines(std::ostream& sum, const FlightStatistics& s, const LoydFigures& l) {
  sum << "statistics over         t > " << fmt("%.1f", s.from()) << " s\n"
      << "mean kite speed         " << fmt("%.2f", s.mean_speed()) << " m/s\n"
      << "Loyd speed (L/D) v_w cos(beta) " << fmt("%.2f", l.speed) << " m/s  (L/D "
      << fmt("%.2f", l.lift_over_drag) << " incl. C_D0, mean elevation "
      << fmt("%.1f", l.elevation / kDeg) << " deg)\n"
      << "mean tension at kite    " << fmt("%.1f", s.mean_tension_kite()) << " N\n"
      << "mean tension at anchor  " << fmt("%.1f", s.mean_tension_anchor()) << " N\n"
      << "Loyd tension            " << fmt("%.1f", l.tension) << " N  (C_R "
      << fmt("%.3f", l.resultant_coefficient) << ")\n"
      << "mean apparent wind      " << fmt("%.2f", l.apparent_speed) << " m/s\n"
      << "path period             " << fmt("%.2f", path_period(s.lap_times())) << " s  ("
      << s.lap_times().size() << " laps started)\n"
      << "max cross-track error   " << fmt("%.2f", s.max_cross_track() / kDeg) << " deg\n";
}

void run_lines(std::ostream& sum, const RunReport& r) {
  const cosim::MasterStats& ms = r.master;
  const Timing& tm = r.timing;
  const double wall = r.wall_time;
  sum << "accepted steps          " << ms.accepted << "\n"
      << "rejected attempts       " << ms.rejected << "  (forced at h0: " << ms.forced_at_h0
      << ")\n"
      << "step size range         " << fmt("%.3g", ms.h_min) << " .. " << fmt("%.3g", ms.h_max)
      << " s\n"
      << "wall time               " << fmt("%.2f", wall) << " s  ("
      << fmt("%.3f", wall / r.simulated_time) << " s per simulated s; setup "
      << fmt("%.2f", r.setup_time) << " s)\n"
      << "  panel method (daemon) " << fmt("%.2f", tm.aero_solver) << " s  ("
      << fmt("%.1f", 100 * tm.aero_solver / wall) << "%)\n"
      << "  gRPC + session layer  " << fmt("%.2f", tm.aero_rpc - tm.aero_solver) << " s  ("
      << fmt("%.1f", 100 * (tm.aero_rpc - tm.aero_solver) / wall) << "%)\n"
      << "  CVODE                 " << fmt("%.2f", tm.cvode) << " s  ("
      << fmt("%.1f", 100 * tm.cvode / wall) << "%)\n"
      << "  rest (master, output) " << fmt("%.2f", wall - tm.aero_rpc - tm.cvode) << " s\n"
      << "aero steps attempted    " << tm.steps_attempted << "\n";
}

}  // namespace

std::string summary_text(const FlightStatistics& s, const LoydFigures& loyd, const RunReport& run) {
  std::ostringstream sum;
  sum << "simulated time          " << fmt("%.3f", run.simulated_time) << " s\n";
  flight_lines(sum, s, loyd);
  run_lines(sum, run);
  return sum.str();
}

}  // namespace vortexd::kite
