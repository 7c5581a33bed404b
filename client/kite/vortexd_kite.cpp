// vortexd-kite: the tethered-kite co-simulation of ../shared/KITE.md against a vortexd daemon.
//
// Without --address it starts a vortexd of its own (the binary next to this program, or
// --daemon PATH) on a free localhost port and stops it at the end. It shows progress on stderr
// (simulated time, step size, tension, speed), writes <out>/kite.csv (one row per accepted
// step), <out>/summary.txt (the figures of the run) and, unless --no-plots, PNG plots made by
// plot_kite.py (Debian's python3-matplotlib): the trajectory seen from downwind, the tensions
// and the step-size history.
//
// Exit status: 0 on success, 2 for a usage error, 1 for a runtime failure (an RPC error, a
// CVODE failure, a daemon that does not start).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "vortexd/client/client.h"
#include "vortexd/client/local_daemon.h"
#include "vortexd/kite/cosimulation.h"

namespace vk = vortexd::kite;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

/// Running statistics of the flight after `from` seconds.
struct Stats {
  double from = 0;
  double duration = 0, speed = 0, tension_kite = 0, tension_anchor = 0, elevation = 0;
  double lift = 0, drag = 0, apparent = 0, max_cross_track = 0;
  double h_min = 1e300, h_max = 0;
  long steps = 0, rejections = 0;
  std::vector<double> lap_times;  // times at which the path parameter passed a multiple of 2 pi
  double last_s = std::nan("");

  void add(const vk::Sample& s, const Eigen::Vector3d& wind) {
    h_min = std::min(h_min, s.h);
    h_max = std::max(h_max, s.h);
    ++steps;
    rejections += s.rejections;
    if (!std::isnan(last_s) && std::floor(s.path_s / (2 * std::numbers::pi)) >
                                   std::floor(last_s / (2 * std::numbers::pi)))
      lap_times.push_back(s.t);
    last_s = s.path_s;
    if (s.t <= from) return;
    const double w = s.h;
    duration += w;
    speed += w * s.velocity.norm();
    tension_kite += w * s.tension_kite;
    tension_anchor += w * s.tension_anchor;
    elevation += w * s.elevation;
    // Lift and drag with respect to the apparent wind, drag including the parasitic drag.
    const Eigen::Vector3d va = wind - s.velocity;
    const Eigen::Vector3d ev = va.normalized();
    const Eigen::Vector3d F = s.aero_force + s.parasitic_drag;
    const double D = F.dot(ev);
    lift += w * (F - D * ev).norm();
    drag += w * D;
    apparent += w * va.norm();
    max_cross_track = std::max(max_cross_track, s.cross_track);
  }
  double mean(double sum) const { return duration > 0 ? sum / duration : std::nan(""); }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vortexd-kite: the tethered surf kite of KITE.md, co-simulated against vortexd"};
  std::string address, daemon_binary, out_dir = "kite-out", steering = "path", shape = "figure-eight";
  double t_end = 60.0, progress_every = 1.0;
  bool no_plots = false, quiet = false, free_wake = false;
  vk::CosimOptions o;
  int solver_threads = 0;
  app.add_option("--address", address, "vortexd address host:port (default: start a local daemon)");
  app.add_option("--daemon", daemon_binary, "vortexd binary for the local daemon (default: next to this program)");
  app.add_option("--time", t_end, "simulated time, s")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--out", out_dir, "output directory (kite.csv, summary.txt, PNG plots)")->capture_default_str();
  app.add_flag("--no-plots", no_plots, "do not run plot_kite.py");
  app.add_flag("--quiet", quiet, "no progress lines");
  app.add_option("--progress", progress_every, "progress line every this many simulated seconds")->capture_default_str();
  // Steering.
  app.add_option("--steering", steering, "path | parked | constant")
      ->check(CLI::IsMember({"path", "parked", "constant"}))->capture_default_str();
  app.add_option("--u", o.constant_u, "steering input for --steering constant, [-1, 1]")->capture_default_str();
  app.add_option("--path", shape, "figure-eight | circle")->check(CLI::IsMember({"figure-eight", "circle"}))->capture_default_str();
  app.add_option("--path-elevation", o.path.centre_elevation_deg, "path centre elevation, deg")->capture_default_str();
  app.add_option("--path-azimuth", o.path.centre_azimuth_deg, "path centre azimuth, deg")->capture_default_str();
  app.add_option("--path-width", o.path.half_width_deg, "path half width in azimuth, deg")->capture_default_str();
  app.add_option("--path-height", o.path.height_deg, "figure-eight height, deg")->capture_default_str();
  app.add_option("--controller-start", o.controller_start, "controller engaged after this time, s")->capture_default_str();
  app.add_option("--actuator-tau", o.actuator_time_constant, "steering actuator time constant, s")->capture_default_str();
  app.add_option("--actuator-rate", o.actuator_max_rate, "steering actuator rate limit, 1/s")->capture_default_str();
  app.add_flag("--steering-rate", o.steering_rate,
               "hand the session the steering rate too (deformation velocity; see cosimulation.h)");
  app.add_option("--heading-gain", o.gains.heading_gain, "K_chi, 1/s")->capture_default_str();
  app.add_option("--max-yaw-rate", o.gains.max_yaw_rate, "r_max, rad/s")->capture_default_str();
  app.add_option("--yaw-rate-per-u", o.gains.yaw_rate_per_u, "G, rad/s per unit u")->capture_default_str();
  app.add_option("--yaw-rate-gain", o.gains.yaw_rate_gain, "K_r, s/rad")->capture_default_str();
  app.add_option("--steering-sign", o.gains.steering_sign, "+1 or -1")->capture_default_str();
  app.add_option("--lookahead", o.gains.lookahead, "path parameter lookahead, rad")->capture_default_str();
  // Master.
  app.add_option("--h0", o.master.h0, "smallest step, s")->capture_default_str();
  app.add_option("--h1", o.master.h1, "largest step, s")->capture_default_str();
  app.add_option("--epsilon", o.master.epsilon, "linearity tolerance")->capture_default_str();
  app.add_option("--doubling-period", o.master.doubling_period, "T_h, accepted steps")->capture_default_str();
  std::optional<double> fixed_step;
  app.add_option("--fixed-step", fixed_step, "fixed step size, s (no adaptation)");
  // Physics.
  app.add_option("--wind", o.tether.wind(0), "wind speed along +x, m/s")->capture_default_str();
  app.add_option("--segments", o.tether.segments, "tether segments N")->capture_default_str();
  app.add_option("--tether-length", o.tether.length, "tether length, m")->capture_default_str();
  app.add_option("--cd0", o.kite.parasitic_drag_coefficient, "parasitic drag coefficient C_D0")->capture_default_str();
  app.add_option("--mass", o.kite.mass, "kite mass, kg")->capture_default_str();
  app.add_option("--trim-pitch", o.geometry.trim_pitch_deg, "trim pitch, deg")->capture_default_str();
  app.add_option("--steering-scale", o.geometry.steering_scale, "m of z_b per unit u at the trailing edge")->capture_default_str();
  app.add_option("--elevation", o.initial_elevation_deg, "initial elevation, deg")->capture_default_str();
  app.add_option("--azimuth", o.initial_azimuth_deg, "initial azimuth, deg")->capture_default_str();
  app.add_option("--hold", o.hold_time, "kite held still while the wake develops, s")->capture_default_str();
  // Aerodynamics.
  app.add_flag("--free-wake", free_wake, "free wake (convected by the local flow; default: by the wind only)");
  app.add_option("--wake-rows", o.wake_max_rows, "wake rows kept before the far wake is merged")->capture_default_str();
  app.add_option("--wake-row-length", o.wake_row_length, "wake row length, m (0: 0.1 mean chord)")->capture_default_str();
  app.add_option("--added-mass-samples", o.added_mass_samples, "steering amplitudes at which the added mass is measured")->capture_default_str();
  app.add_option("--added-mass-update", o.added_mass_update, "s between re-estimates of the added mass (0: once)")->capture_default_str();
  app.add_option("--solver-threads", solver_threads,
                 "panel-method threads (0: all cores for a local daemon, the daemon's default otherwise)")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
    if (steering == "parked") o.steering = vk::Steering::kParked;
    else if (steering == "constant") o.steering = vk::Steering::kConstant;
    else o.steering = vk::Steering::kPath;
    o.path.shape = shape == "circle" ? vk::PathSpec::Shape::kCircle : vk::PathSpec::Shape::kFigureEight;
    if (fixed_step) {
      o.master.adaptive = false;
      o.master.fixed_step = *fixed_step;
    }
    o.free_wake = free_wake;
    o.solver_threads = solver_threads;
    o.master.validate();
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::invalid_argument& e) {
    std::cerr << "vortexd-kite: " << e.what() << '\n';
    return 2;
  }

  try {
    std::unique_ptr<vortexd::client::LocalDaemon> local;
    if (address.empty()) {
      if (daemon_binary.empty()) daemon_binary = vortexd::client::LocalDaemon::sibling_binary();
      std::vector<std::string> args = {"--log-level", "warn"};
      // The local daemon serves this one session: give its solver every core (results do not
      // depend on the thread count; 12 s of flight on 2 cores: 3.2 -> 2.3 s per simulated s).
      const int threads = solver_threads > 0 ? solver_threads
                                             : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
      args.insert(args.end(), {"--solver-threads", std::to_string(threads)});
      vortexd::client::LocalDaemon::Options lo;
      lo.log_to_stderr = true;
      local = std::make_unique<vortexd::client::LocalDaemon>(daemon_binary, args, lo);
      address = local->address();
      if (!quiet) std::cerr << "vortexd-kite: started " << daemon_binary << " on " << address << '\n';
    }
    fs::create_directories(out_dir);
    const std::string csv_path = out_dir + "/kite.csv";
    std::ofstream csv(csv_path);
    if (!csv) throw std::runtime_error("cannot write " + csv_path);
    csv << "t,h,rejections,x,y,z,vx,vy,vz,speed,elevation_deg,azimuth_deg,yaw_deg,yaw_rate,heading_deg,u,u_command,"
           "Fx,Fy,Fz,Mx,My,Mz,Dpx,Dpy,Dpz,tension_kite,tension_anchor,apparent_speed,aoa_deg,"
           "cross_track_deg,iterations\n";
    csv.precision(9);

    vortexd::client::ClientOptions co;
    co.address = address;
    co.deadline = std::chrono::milliseconds(120000);
    vortexd::client::Client client(co);
    const auto wall0 = std::chrono::steady_clock::now();
    vk::Cosimulation sim(client, o);
    const double setup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    if (!quiet)
      std::cerr << "vortexd-kite: kite " << sim.mesh().surface.panel_count() << " panels, S_p "
                << fmt("%.3f", sim.mesh().reference.area) << " m^2, b_p " << fmt("%.3f", sim.mesh().reference.span)
                << " m, R " << fmt("%.4f", sim.mesh().arc_radius) << " m; session " << sim.session_id()
                << "; start at elevation "
                << fmt("%.2f", vk::sphere_point(sim.system().position(sim.state())).elevation / kDeg)
                << " deg (setup " << fmt("%.2f", setup_s) << " s)\n";

    Stats stats;
    stats.from = std::min(o.hold_time + 10.0, 0.5 * t_end);  // statistics after the start-up
    const bool tty = ::isatty(2);
    double next_progress = progress_every;
    sim.run_until(t_end, [&](const vk::Sample& s) {
      stats.add(s, o.tether.wind);
      csv << s.t << ',' << s.h << ',' << s.rejections << ',' << s.position.x() << ',' << s.position.y() << ','
          << s.position.z() << ',' << s.velocity.x() << ',' << s.velocity.y() << ',' << s.velocity.z() << ','
          << s.velocity.norm() << ',' << s.elevation / kDeg << ',' << s.azimuth / kDeg << ','
          << s.yaw / kDeg << ',' << s.yaw_rate << ',' << s.heading / kDeg << ',' << s.u << ',' << s.u_command << ','
          << s.aero_force.x() << ',' << s.aero_force.y() << ',' << s.aero_force.z() << ','
          << s.aero_moment.x() << ',' << s.aero_moment.y() << ',' << s.aero_moment.z() << ','
          << s.parasitic_drag.x() << ',' << s.parasitic_drag.y() << ',' << s.parasitic_drag.z() << ','
          << s.tension_kite << ',' << s.tension_anchor << ',' << s.apparent_speed << ','
          << s.angle_of_attack / kDeg << ',' << s.cross_track / kDeg << ',' << s.solver_iterations << '\n';
      if (!quiet && s.t >= next_progress - 1e-9) {
        next_progress += progress_every;
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
        std::ostringstream line;
        line << "t " << fmt("%6.2f", s.t) << " s  h " << fmt("%.2e", s.h) << " s  tension "
             << fmt("%7.1f", s.tension_kite) << " N  speed " << fmt("%5.1f", s.velocity.norm())
             << " m/s  elev " << fmt("%5.1f", s.elevation / kDeg) << "  azim "
             << fmt("%6.1f", s.azimuth / kDeg) << "  u " << fmt("%+5.2f", s.u) << "  rejected "
             << sim.master().stats().rejected << "  wall " << fmt("%.1f", wall) << " s";
        if (tty) std::cerr << '\r' << line.str() << "\033[K" << std::flush;
        else std::cerr << line.str() << '\n';
      }
    });
    if (tty && !quiet) std::cerr << '\n';
    csv.close();
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count() - setup_s;

    // Summary.
    const auto& ms = sim.master().stats();
    const vk::Timing& tm = sim.timing();
    const double vw = o.tether.wind.norm();
    const double beta = stats.mean(stats.elevation);
    const double LD = stats.lift / stats.drag;
    const double loyd_speed = LD * vw * std::cos(beta);
    // Loyd's crosswind tension: 1/2 rho S C_R v_a^2, v_a = v_w cos(beta) sqrt(1 + (L/D)^2).
    const double va_mean = stats.mean(stats.apparent);
    const double CR = std::hypot(stats.mean(stats.lift), stats.mean(stats.drag)) /
                      (0.5 * o.density * sim.mesh().reference.area * va_mean * va_mean);
    const double va_loyd = vw * std::cos(beta) * std::sqrt(1 + LD * LD);
    const double loyd_tension = 0.5 * o.density * sim.mesh().reference.area * CR * va_loyd * va_loyd;
    double period = std::nan("");
    if (stats.lap_times.size() >= 2)
      period = (stats.lap_times.back() - stats.lap_times.front()) / double(stats.lap_times.size() - 1);
    std::ostringstream sum;
    sum << "simulated time          " << fmt("%.3f", t_end) << " s\n"
        << "statistics over         t > " << fmt("%.1f", stats.from) << " s\n"
        << "mean kite speed         " << fmt("%.2f", stats.mean(stats.speed)) << " m/s\n"
        << "Loyd speed (L/D) v_w cos(beta) " << fmt("%.2f", loyd_speed) << " m/s  (L/D "
        << fmt("%.2f", LD) << " incl. C_D0, mean elevation " << fmt("%.1f", beta / kDeg) << " deg)\n"
        << "mean tension at kite    " << fmt("%.1f", stats.mean(stats.tension_kite)) << " N\n"
        << "mean tension at anchor  " << fmt("%.1f", stats.mean(stats.tension_anchor)) << " N\n"
        << "Loyd tension            " << fmt("%.1f", loyd_tension) << " N  (C_R " << fmt("%.3f", CR) << ")\n"
        << "mean apparent wind      " << fmt("%.2f", va_mean) << " m/s\n"
        << "path period             " << fmt("%.2f", period) << " s  (" << stats.lap_times.size() << " laps started)\n"
        << "max cross-track error   " << fmt("%.2f", stats.max_cross_track / kDeg) << " deg\n"
        << "accepted steps          " << ms.accepted << "\n"
        << "rejected attempts       " << ms.rejected << "  (forced at h0: " << ms.forced_at_h0 << ")\n"
        << "step size range         " << fmt("%.3g", ms.h_min) << " .. " << fmt("%.3g", ms.h_max) << " s\n"
        << "wall time               " << fmt("%.2f", wall) << " s  (" << fmt("%.3f", wall / t_end)
        << " s per simulated s; setup " << fmt("%.2f", setup_s) << " s)\n"
        << "  panel method (daemon) " << fmt("%.2f", tm.aero_solver) << " s  (" << fmt("%.1f", 100 * tm.aero_solver / wall) << "%)\n"
        << "  gRPC + session layer  " << fmt("%.2f", tm.aero_rpc - tm.aero_solver) << " s  ("
        << fmt("%.1f", 100 * (tm.aero_rpc - tm.aero_solver) / wall) << "%)\n"
        << "  CVODE                 " << fmt("%.2f", tm.cvode) << " s  (" << fmt("%.1f", 100 * tm.cvode / wall) << "%)\n"
        << "  rest (master, output) " << fmt("%.2f", wall - tm.aero_rpc - tm.cvode) << " s\n"
        << "aero steps attempted    " << tm.steps_attempted << "\n";
    std::ofstream(out_dir + "/summary.txt") << sum.str();
    std::cout << sum.str();

    if (local) local->stop();
    if (!no_plots) {
      const std::string script = vortexd::client::LocalDaemon::sibling_binary("plot_kite.py");
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + csv_path + "' '" + out_dir + "'";
      if (std::system(cmd.c_str()) != 0)
        std::cerr << "vortexd-kite: warning: plotting failed (" << cmd << ")\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "\nvortexd-kite: " << e.what() << '\n';
    return 1;
  }
}
