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
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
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
#include <vector>

#include "vortexd/client/client.h"
#include "vortexd/client/local_daemon.h"
#include "vortexd/kite/cosimulation.h"
#include "vortexd/kite/kite_csv.h"
#include "vortexd/kite/summary.h"

namespace vk = vortexd::kite;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
using Clock = std::chrono::steady_clock;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The command line: the program's own flags and the co-simulation's options.
struct Flags {
  std::string address, daemon_binary, out_dir = "kite-out";
  std::string steering = "path", shape = "figure-eight";
  double t_end = 60.0, progress_every = 1.0;
  bool no_plots = false, quiet = false, free_wake = false;
  int solver_threads = 0;
  std::optional<double> fixed_step;
  std::string vtk_dir;
  int vtk_every = 50;
  vk::CosimOptions o;
};

void add_program_flags(CLI::App& app, Flags& f) {
  app.add_option("--address", f.address,
                 "vortexd address host:port (default: start a local daemon)");
  app.add_option("--daemon", f.daemon_binary,
                 "vortexd binary for the local daemon (default: next to this program)");
  app.add_option("--time", f.t_end, "simulated time, s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--out", f.out_dir, "output directory (kite.csv, summary.txt, PNG plots)")
      ->capture_default_str();
  app.add_flag("--no-plots", f.no_plots, "do not run plot_kite.py");
  app.add_option("--vtk", f.vtk_dir,
                 "ParaView time series into this directory: flight.pvd and binary .vtp frames of "
                 "the kite (Cp, pressure, doublet, source, velocity), its wake (doublet) and the "
                 "tether (tension), world frame, SI");
  app.add_option("--vtk-every", f.vtk_every, "a ParaView frame every this many accepted steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--quiet", f.quiet, "no progress lines");
  app.add_option("--progress", f.progress_every, "progress line every this many simulated seconds")
      ->capture_default_str();
}

void add_steering_flags(CLI::App& app, Flags& f) {
  vk::CosimOptions& o = f.o;
  app.add_option("--steering", f.steering, "path | parked | constant")
      ->check(CLI::IsMember({"path", "parked", "constant"}))
      ->capture_default_str();
  app.add_option("--u", o.constant_u, "steering input for --steering constant, [-1, 1]")
      ->capture_default_str();
  app.add_option("--path", f.shape, "figure-eight | circle")
      ->check(CLI::IsMember({"figure-eight", "circle"}))
      ->capture_default_str();
  app.add_option("--path-elevation", o.path.centre_elevation_deg, "path centre elevation, deg")
      ->capture_default_str();
  app.add_option("--path-azimuth", o.path.centre_azimuth_deg, "path centre azimuth, deg")
      ->capture_default_str();
  app.add_option("--path-width", o.path.half_width_deg, "path half width in azimuth, deg")
      ->capture_default_str();
  app.add_option("--path-height", o.path.height_deg, "figure-eight height, deg")
      ->capture_default_str();
  app.add_option("--controller-start", o.controller_start, "controller engaged after this time, s")
      ->capture_default_str();
  app.add_option("--actuator-tau", o.actuator_time_constant, "steering actuator time constant, s")
      ->capture_default_str();
  app.add_option("--actuator-rate", o.actuator_max_rate, "steering actuator rate limit, 1/s")
      ->capture_default_str();
  app.add_flag("--steering-rate", o.steering_rate,
               "hand the session the steering rate too (deformation velocity; see cosimulation.h)");
  app.add_flag("!--no-load-extrapolation", o.load_extrapolation,
               "hold the session's load constant over a step, not as a ramp (see cosimulation.h)");
  app.add_flag("!--aero-before-ode", o.ode_before_aero,
               "the order before ode_before_aero: the session steps to t + h with the kite's state "
               "at t, then the ODE (see cosimulation.h)");
  app.add_option("--heading-gain", o.gains.heading_gain, "K_chi, 1/s")->capture_default_str();
  app.add_option("--max-yaw-rate", o.gains.max_yaw_rate, "r_max, rad/s")->capture_default_str();
  app.add_option("--yaw-rate-per-u", o.gains.yaw_rate_per_u, "G, rad/s per unit u")
      ->capture_default_str();
  app.add_option("--yaw-rate-gain", o.gains.yaw_rate_gain, "K_r, s/rad")->capture_default_str();
  app.add_option("--steering-sign", o.gains.steering_sign, "+1 or -1")->capture_default_str();
  app.add_option("--lookahead", o.gains.lookahead, "path parameter lookahead, rad")
      ->capture_default_str();
}

void add_model_flags(CLI::App& app, Flags& f) {
  vk::CosimOptions& o = f.o;
  // Master.
  app.add_option("--h0", o.master.h0, "smallest step, s")->capture_default_str();
  app.add_option("--h1", o.master.h1, "largest step, s")->capture_default_str();
  app.add_option("--epsilon", o.master.epsilon, "linearity tolerance")->capture_default_str();
  app.add_option("--doubling-period", o.master.doubling_period, "T_h, accepted steps")
      ->capture_default_str();
  app.add_option("--fixed-step", f.fixed_step, "fixed step size, s (no adaptation)");
  // Physics.
  app.add_option("--wind", o.tether.wind(0), "wind speed along +x, m/s")->capture_default_str();
  app.add_option("--segments", o.tether.segments, "tether segments N")->capture_default_str();
  app.add_option("--tether-length", o.tether.length, "tether length, m")->capture_default_str();
  app.add_option("--cd0", o.kite.parasitic_drag_coefficient, "parasitic drag coefficient C_D0")
      ->capture_default_str();
  app.add_option("--mass", o.kite.mass, "kite mass, kg")->capture_default_str();
  app.add_option("--trim-pitch", o.geometry.trim_pitch_deg, "trim pitch, deg")
      ->capture_default_str();
  app.add_option("--steering-scale", o.geometry.steering_scale,
                 "m of z_b per unit u at the trailing edge")
      ->capture_default_str();
  app.add_option("--elevation", o.initial_elevation_deg, "initial elevation, deg")
      ->capture_default_str();
  app.add_option("--azimuth", o.initial_azimuth_deg, "initial azimuth, deg")->capture_default_str();
  app.add_option("--hold", o.hold_time, "kite held still while the wake develops, s")
      ->capture_default_str();
  // Aerodynamics.
  app.add_flag("--free-wake", f.free_wake,
               "free wake (convected by the local flow; default: by the wind only)");
  app.add_option("--wake-rows", o.wake_max_rows, "wake rows kept before the far wake is merged")
      ->capture_default_str();
  app.add_option("--wake-row-length", o.wake_row_length, "wake row length, m (0: 0.1 mean chord)")
      ->capture_default_str();
  app.add_option("--added-mass-samples", o.added_mass_samples,
                 "steering amplitudes at which the added mass is measured")
      ->capture_default_str();
  app.add_option("--added-mass-update", o.added_mass_update,
                 "s between re-estimates of the added mass (0: once)")
      ->capture_default_str();
  app.add_option("--mode-table-step", o.mode_table_step,
                 "steering-amplitude spacing of the daemon's influence table (0: rebuild every "
                 "steered shape exactly)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--wake-far-field-ratio", o.wake_far_field_ratio,
                 "far-field ratio of the wake's potential at the kite (0: the engine's "
                 "far_field_ratio, 5)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--solver-threads", f.solver_threads,
                 "panel-method threads (0: one for a local daemon, the daemon's default otherwise)")
      ->capture_default_str();
}

/// The options the flags do not set directly. Throws std::invalid_argument (MasterOptions).
void finish_options(Flags& f) {
  vk::CosimOptions& o = f.o;
  if (f.steering == "parked") o.steering = vk::Steering::kParked;
  else if (f.steering == "constant") o.steering = vk::Steering::kConstant;
  else o.steering = vk::Steering::kPath;
  o.path.shape =
      f.shape == "circle" ? vk::PathSpec::Shape::kCircle : vk::PathSpec::Shape::kFigureEight;
  if (f.fixed_step) {
    o.master.adaptive = false;
    o.master.fixed_step = *f.fixed_step;
  }
  o.free_wake = f.free_wake;
  o.solver_threads = f.solver_threads;
  o.master.validate();
}

/// A daemon of our own on a free localhost port, unless --address gives one (then null).
std::unique_ptr<vortexd::client::LocalDaemon> start_local_daemon(Flags& f) {
  if (!f.address.empty()) return nullptr;
  if (f.daemon_binary.empty()) f.daemon_binary = vortexd::client::LocalDaemon::sibling_binary();
  std::vector<std::string> args = {"--log-level", "warn"};
  // The local daemon serves this one session, whose steps alternate with ours: one solver
  // thread on one core, this program on the other. At the kite's 342 panels a second solver
  // thread costs more in waking and joining than it saves (20 s flights on 2 cores, interleaved:
  // 0.453 / 0.454 s per simulated s on one thread, 0.480 / 0.512 on two). Results do not depend
  // on the thread count.
  const int threads = f.solver_threads > 0 ? f.solver_threads : 1;
  args.insert(args.end(), {"--solver-threads", std::to_string(threads)});
  vortexd::client::LocalDaemon::Options lo;
  lo.log_to_stderr = true;
  lo.unix_socket = true;  // less latency per step than a localhost port (README, performance)
  auto local = std::make_unique<vortexd::client::LocalDaemon>(f.daemon_binary, args, lo);
  f.address = local->address();
  if (!f.quiet)
    std::cerr << "vortexd-kite: started " << f.daemon_binary << " on " << f.address << '\n';
  return local;
}

void print_setup(const vk::Cosimulation& sim, double setup_s) {
  std::cerr << "vortexd-kite: kite " << sim.mesh().surface.panel_count() << " panels, S_p "
            << fmt("%.3f", sim.mesh().reference.area) << " m^2, b_p "
            << fmt("%.3f", sim.mesh().reference.span) << " m, R "
            << fmt("%.4f", sim.mesh().arc_radius) << " m; session " << sim.session_id()
            << "; start at elevation "
            << fmt("%.2f", vk::sphere_point(sim.system().position(sim.state())).elevation / kDeg)
            << " deg (setup " << fmt("%.2f", setup_s) << " s)\n";
}

/// The progress line on stderr: rewritten in place on a terminal, one line each otherwise.
void print_progress(const vk::Sample& s, long rejected, double wall, bool tty) {
  std::ostringstream line;
  line << "t " << fmt("%6.2f", s.t) << " s  h " << fmt("%.2e", s.h) << " s  tension "
       << fmt("%7.1f", s.tension_kite) << " N  speed " << fmt("%5.1f", s.velocity.norm())
       << " m/s  elev " << fmt("%5.1f", s.elevation / kDeg) << "  azim "
       << fmt("%6.1f", s.azimuth / kDeg) << "  u " << fmt("%+5.2f", s.u) << "  rejected "
       << rejected << "  wall " << fmt("%.1f", wall) << " s";
  if (tty) std::cerr << '\r' << line.str() << "\033[K" << std::flush;
  else std::cerr << line.str() << '\n';
}

/// Flies to t_end, writing kite.csv at csv_path, and returns summary.txt's text.
std::string fly(const Flags& f, vortexd::client::Client& client, const std::string& csv_path) {
  std::ofstream csv(csv_path);
  if (!csv) throw std::runtime_error("cannot write " + csv_path);
  vk::write_csv_header(csv);
  csv.precision(vk::kCsvPrecision);
  const auto wall0 = Clock::now();
  vk::Cosimulation sim(client, f.o);
  const double setup_s = seconds_since(wall0);
  if (!f.quiet) print_setup(sim, setup_s);
  // Statistics after the start-up.
  vk::FlightStatistics stats(std::min(f.o.hold_time + 10.0, 0.5 * f.t_end), f.o.tether.wind);
  const bool tty = ::isatty(2);
  double next_progress = f.progress_every;
  std::optional<vortexd::client::VtkSeries> vtk;
  if (!f.vtk_dir.empty()) vtk.emplace(f.vtk_dir, "flight");
  long accepted = 0;  // frames after accepted steps 1, 1 + N, 1 + 2 N, ... (no loads before)
  sim.run_until(f.t_end, [&](const vk::Sample& s) {
    stats.add(s);
    vk::write_csv_row(csv, s);
    if (vtk && accepted++ % f.vtk_every == 0) vtk->add(sim.fields(), {sim.tether_line()});
    if (!f.quiet && s.t >= next_progress - 1e-9) {
      next_progress += f.progress_every;
      print_progress(s, sim.master().stats().rejected, seconds_since(wall0), tty);
    }
  });
  if (tty && !f.quiet) std::cerr << '\n';
  csv.close();
  const vk::RunReport run{f.t_end, seconds_since(wall0) - setup_s, setup_s, sim.master().stats(),
                          sim.timing()};
  const vk::LoydFigures loyd =
      vk::loyd_figures(stats, f.o.tether.wind.norm(), f.o.density, sim.mesh().reference.area);
  return vk::summary_text(stats, loyd, run);
}

void plot(const std::string& csv_path, const std::string& out_dir) {
  const std::string script = vortexd::client::LocalDaemon::sibling_binary("plot_kite.py");
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + csv_path + "' '" + out_dir + "'";
  if (std::system(cmd.c_str()) != 0)
    std::cerr << "vortexd-kite: warning: plotting failed (" << cmd << ")\n";
}

int run(Flags& f) {
  std::unique_ptr<vortexd::client::LocalDaemon> local = start_local_daemon(f);
  fs::create_directories(f.out_dir);
  const std::string csv_path = f.out_dir + "/kite.csv";
  vortexd::client::ClientOptions co;
  co.address = f.address;
  co.deadline = std::chrono::milliseconds(120000);
  vortexd::client::Client client(co);
  const std::string summary = fly(f, client, csv_path);
  std::ofstream(f.out_dir + "/summary.txt") << summary;
  std::cout << summary;
  if (local) local->stop();
  if (!f.no_plots) plot(csv_path, f.out_dir);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vortexd-kite: the tethered surf kite of KITE.md, co-simulated against vortexd"};
  Flags f;
  add_program_flags(app, f);
  add_steering_flags(app, f);
  add_model_flags(app, f);
  try {
    app.parse(argc, argv);
    finish_options(f);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::invalid_argument& e) {
    std::cerr << "vortexd-kite: " << e.what() << '\n';
    return 2;
  }
  try {
    return run(f);
  } catch (const std::exception& e) {
    std::cerr << "\nvortexd-kite: " << e.what() << '\n';
    return 1;
  }
}
