// kite.csv: see vortexd/kite/kite_csv.h.
#include "vortexd/kite/kite_csv.h"

#include <array>
#include <numbers>

namespace vortexd::kite {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// clang-format off
constexpr std::array<CsvColumn, 32> kColumns = {{
    {"t", "s", [](const Sample& s) { return s.t; }},
    {"h", "s", [](const Sample& s) { return s.h; }},
    {"rejections", "1", [](const Sample& s) { return double(s.rejections); }, true},
    {"x", "m", [](const Sample& s) { return s.position.x(); }},
    {"y", "m", [](const Sample& s) { return s.position.y(); }},
    {"z", "m", [](const Sample& s) { return s.position.z(); }},
    {"vx", "m/s", [](const Sample& s) { return s.velocity.x(); }},
    {"vy", "m/s", [](const Sample& s) { return s.velocity.y(); }},
    {"vz", "m/s", [](const Sample& s) { return s.velocity.z(); }},
    {"speed", "m/s", [](const Sample& s) { return s.velocity.norm(); }},
    {"elevation_deg", "deg", [](const Sample& s) { return s.elevation / kDeg; }},
    {"azimuth_deg", "deg", [](const Sample& s) { return s.azimuth / kDeg; }},
    {"yaw_deg", "deg", [](const Sample& s) { return s.yaw / kDeg; }},
    {"yaw_rate", "rad/s", [](const Sample& s) { return s.yaw_rate; }},
    {"heading_deg", "deg", [](const Sample& s) { return s.heading / kDeg; }},
    {"u", "1", [](const Sample& s) { return s.u; }},
    {"u_command", "1", [](const Sample& s) { return s.u_command; }},
    {"Fx", "N", [](const Sample& s) { return s.aero_force.x(); }},
    {"Fy", "N", [](const Sample& s) { return s.aero_force.y(); }},
    {"Fz", "N", [](const Sample& s) { return s.aero_force.z(); }},
    {"Mx", "N m", [](const Sample& s) { return s.aero_moment.x(); }},
    {"My", "N m", [](const Sample& s) { return s.aero_moment.y(); }},
    {"Mz", "N m", [](const Sample& s) { return s.aero_moment.z(); }},
    {"Dpx", "N", [](const Sample& s) { return s.parasitic_drag.x(); }},
    {"Dpy", "N", [](const Sample& s) { return s.parasitic_drag.y(); }},
    {"Dpz", "N", [](const Sample& s) { return s.parasitic_drag.z(); }},
    {"tension_kite", "N", [](const Sample& s) { return s.tension_kite; }},
    {"tension_anchor", "N", [](const Sample& s) { return s.tension_anchor; }},
    {"apparent_speed", "m/s", [](const Sample& s) { return s.apparent_speed; }},
    {"aoa_deg", "deg", [](const Sample& s) { return s.angle_of_attack / kDeg; }},
    {"cross_track_deg", "deg", [](const Sample& s) { return s.cross_track / kDeg; }},
    {"iterations", "1", [](const Sample& s) { return double(s.solver_iterations); }, true},
}};
// clang-format on

}  // namespace

std::span<const CsvColumn> csv_columns() { return kColumns; }

void write_csv_header(std::ostream& os) {
  const char* sep = "";
  for (const CsvColumn& c : kColumns) {
    os << sep << c.name;
    sep = ",";
  }
  os << '\n';
}

void write_csv_row(std::ostream& os, const Sample& s) {
  const char* sep = "";
  for (const CsvColumn& c : kColumns) {
    os << sep;
    if (c.integer) os << static_cast<long long>(c.value(s));
    else os << c.value(s);
    sep = ",";
  }
  os << '\n';
}

}  // namespace vortexd::kite
