#include "vortexd/client/vtk_series.h"

#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "vortexd/panel/vtk_xml.h"

namespace vortexd::client {

namespace {

panel::VtkField scalar(const char* name, const std::vector<double>& v) { return {name, v, 1}; }

panel::VtkField vector(const char* name, const std::vector<Eigen::Vector3d>& v) {
  panel::VtkField f{name, {}, 3};
  f.values.reserve(3 * v.size());
  for (const auto& x : v) f.values.insert(f.values.end(), {x.x(), x.y(), x.z()});
  return f;
}

panel::PolyData surface(const BodyFields& b) {
  panel::PolyData d;
  d.points = b.nodes;
  d.polygons = b.corners;
  d.cell_fields = {scalar("Cp", b.cp), scalar("pressure", b.pressure), scalar("doublet", b.doublet),
                   scalar("source", b.source), vector("velocity", b.velocity)};
  return d;
}

panel::PolyData wake(const WakeFields& w) {
  const int rows = w.rows(), nseg = static_cast<int>(w.segment_slots.size() / 2);
  if (w.slots <= 0 || w.nodes.size() != static_cast<std::size_t>(rows + 1) * w.slots ||
      w.strength.size() != static_cast<std::size_t>(rows) * nseg)
    throw std::invalid_argument(
        "VtkSeries: the wake of body '" + w.body + "' has " + std::to_string(w.nodes.size()) +
        " nodes of " + std::to_string(w.slots) + " slots and " + std::to_string(w.strength.size()) +
        " strengths for " + std::to_string(nseg) + " segments");
  panel::PolyData d;
  d.points = w.nodes;
  for (int r = 0; r < rows; ++r)
    for (int s = 0; s < nseg; ++s) {
      const auto k = static_cast<std::size_t>(s);
      const int a = w.segment_slots[2 * k], b = w.segment_slots[2 * k + 1];
      d.polygons.push_back(
          {r * w.slots + b, r * w.slots + a, (r + 1) * w.slots + a, (r + 1) * w.slots + b});
    }
  d.cell_fields = {scalar("doublet", w.strength)};
  return d;
}

panel::PolyData polyline(const Polyline& l) {
  panel::PolyData d;
  d.points = l.points;
  for (int k = 0; k + 1 < static_cast<int>(l.points.size()); ++k) d.lines.push_back({k, k + 1});
  d.cell_fields = l.segment_fields;
  return d;
}

}  // namespace

VtkSeries::VtkSeries(std::string dir, std::string name)
    : dir_(std::move(dir)), name_(std::move(name)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("VtkSeries: cannot create '" + dir_ + "': " + ec.message());
}

int VtkSeries::add(const Fields& fields, const std::vector<Polyline>& lines) {
  struct Part {
    std::string name;
    panel::PolyData data;
  };
  std::vector<Part> parts;
  for (const BodyFields& b : fields.bodies) parts.push_back({b.body, surface(b)});
  for (const WakeFields& w : fields.wakes)
    if (w.rows() > 0) parts.push_back({w.body + " wake", wake(w)});
  for (const Polyline& l : lines) parts.push_back({l.name, polyline(l)});
  const int frame = frames_;
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const std::string file = name_ + "_" + std::to_string(frame) + "_" + std::to_string(p) + ".vtp";
    panel::write_vtp(dir_ + "/" + file, parts[p].data);
    entries_.push_back({fields.time, static_cast<int>(p), parts[p].name, file});
  }
  panel::write_pvd(pvd_path(), entries_);
  ++frames_;
  return frame;
}

}  // namespace vortexd::client
