// vortexd_py_reference: the C++ client side of the Python client's acceptance checks
// (tests/python/test_bit_identity.py, client/python/bench/bench_step.py).
//
// Usage
//   vortexd_py_reference loads ADDRESS
//     Runs the fixed call sequence below through vortexd::client against the daemon at ADDRESS
//     and prints one line per loads record:
//       <tag> <time> <step_index> <body> <fx fy fz mx my mz rx ry rz q CL CD CY Cl Cm Cn CLt CDit>
//     every double as a C99 hex float (%a), so that the Python side can compare bit for bit.
//     The Python test replays the same sequence (test_bit_identity.py: keep them in step).
//   vortexd_py_reference bench ADDRESS CLARK_Y_DAT
//     Creates the kite session of tests/bench/bench_service.cpp (Clark-Y re-panelled to 18,
//     root chord 3 m, tip 0.75 m, trailing edges aligned, span 11.25 m on an arc of radius
//     5.0237 m, 18 strips, free wake max_rows 50, rho 1.225, wind 10 m/s at 8 deg), prints
//     "ready <session_id>", then serves commands read from stdin, one per line:
//       step DT   one Session::step(DT); prints
//                 "<round trip s, %.9e> <fx, %a> <step_index> <server solver wall time s, %.9e>"
//       quit      closes the session and exits 0
//     The round trip is timed around Session::step (request, RPC, conversion of the answer).
// Errors: a vortexd::client::Error prints "error: <what()>" on stderr and exits 1.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "kite_wing_request.h"
#include "vortexd/client/client.h"

namespace {

namespace v1 = vortexd::v1;
using vortexd::client::BodyKinematics;
using vortexd::client::Client;
using vortexd::client::ClientOptions;
using vortexd::client::Loads;
using vortexd::client::Session;

void print(const char* tag, double time, std::uint64_t step_index, const std::vector<Loads>& loads) {
  for (const Loads& l : loads) {
    std::printf("%s %a %llu %s", tag, time, static_cast<unsigned long long>(step_index),
                l.body.c_str());
    const double values[] = {l.force.x(), l.force.y(), l.force.z(), l.moment.x(), l.moment.y(),
                             l.moment.z(), l.reference_point.x(), l.reference_point.y(),
                             l.reference_point.z(), l.dynamic_pressure, l.CL, l.CD, l.CY, l.Cl,
                             l.Cm, l.Cn, l.CL_trefftz, l.CDi_trefftz};
    for (double v : values) std::printf(" %a", v);
    std::printf("\n");
  }
}

// The fixed sequence; test_bit_identity.py::run_python_sequence mirrors it call for call.
int run_loads(const std::string& address) {
  ClientOptions o;
  o.address = address;
  o.deadline = std::chrono::milliseconds(120000);
  Client client(o);
  v1::CreateSessionRequest req;
  req.set_label("bit-identity");
  req.set_density(1.2);
  req.mutable_wake()->set_max_rows(30);
  for (const char* name : {"wing", "tail"}) {
    auto* body = req.add_bodies();
    body->set_name(name);
    auto* w = body->add_surfaces()->mutable_wing();
    const bool main = std::string(name) == "wing";
    w->mutable_airfoil()->set_naca(main ? "2412" : "0012");
    w->set_span(main ? 6.0 : 2.0);
    w->set_root_chord(main ? 1.0 : 0.5);
    w->set_tip_chord(main ? 0.6 : 0.0);
    w->set_airfoil_panels(16);
    w->set_spanwise_panels(main ? 12 : 6);
    w->set_root_twist_deg(main ? 2.0 : 0.0);
    if (main) {
      auto* mode = body->add_modes();
      mode->set_name("steer");
      mode->set_steering_scale(0.05);
    }
  }
  Session s = client.create_session(req);
  s.set_wind(Eigen::Vector3d(29.5, 0.3, 5.2));
  BodyKinematics wing;
  wing.position = Eigen::Vector3d(0.1, -0.2, 0.3);
  wing.velocity = Eigen::Vector3d(0.5, 0.0, -0.2);
  wing.angular_velocity = Eigen::Vector3d(0.0, 0.1, 0.0);
  wing.attitude = Eigen::Quaterniond(0.9987502603949663, 0.0, 0.04997916927067833, 0.0);
  wing.mode_amplitudes["steer"] = 0.3;
  s.set_body("wing", wing);
  BodyKinematics tail;
  tail.position = Eigen::Vector3d(4.0, 0.0, 0.5);
  s.set_body("tail", tail);
  const double dts[] = {0.01, 0.004, 0.02, 1e-5, 0.01};
  for (double dt : dts) {
    const auto r = s.step(dt);
    print("step", r.time, r.step_index, r.loads);
  }
  const std::string checkpoint = s.save();
  BodyKinematics moved;
  moved.velocity = Eigen::Vector3d(0.0, 0.0, 1.5);
  s.set_body("wing", moved);
  auto r = s.step(0.01);
  print("branch", r.time, r.step_index, r.loads);
  s.restore(checkpoint);
  r = s.step(0.01);
  print("restored", r.time, r.step_index, r.loads);
  print("loads", s.time(), s.step_index(), s.loads());
  s.close();
  return 0;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  if (text.str().empty()) throw std::runtime_error("cannot read " + path);
  return text.str();
}

int run_bench(const std::string& address, const std::string& dat_path) {
  ClientOptions o;
  o.address = address;
  o.deadline = std::chrono::milliseconds(120000);
  Client client(o);
  v1::CreateSessionRequest req;
  req.set_density(1.225);
  req.set_label("bench_step C++");
  req.mutable_wake()->set_max_rows(50);
  *req.add_bodies() = vortexd::testing::kite_wing_body(read_text(dat_path));
  Session s = client.create_session(req);
  const double a = 8.0 * std::numbers::pi / 180.0;
  s.set_wind(10.0 * Eigen::Vector3d(std::cos(a), 0.0, std::sin(a)));
  std::printf("ready %s\n", s.id().c_str());
  std::fflush(stdout);
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string command;
    in >> command;
    if (command == "quit") break;
    if (command != "step") {
      std::fprintf(stderr, "error: unknown command '%s'\n", line.c_str());
      return 2;
    }
    double dt = 0;
    in >> dt;
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = s.step(dt);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("%.9e %a %llu %.9e\n", seconds, r.loads.at(0).force.x(),
                static_cast<unsigned long long>(r.step_index), r.wall_time);
    std::fflush(stdout);
  }
  s.close();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::vector<std::string> args(argv + 1, argv + argc);
    if (args.size() == 2 && args[0] == "loads") return run_loads(args[1]);
    if (args.size() == 3 && args[0] == "bench") return run_bench(args[1], args[2]);
    std::fprintf(stderr, "usage: %s loads ADDRESS | bench ADDRESS CLARK_Y_DAT\n", argv[0]);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
