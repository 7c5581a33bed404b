#include "vortexd/panel/vtk.h"

#include "atomic_file.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace vortexd::panel {

namespace {

// Writes numbers as printf("%.9g") would, without depending on the C locale.
class NumberWriter {
 public:
  explicit NumberWriter(std::ostream& out) : out_(out) {}

  void real(double v) {
    if (!std::isfinite(v)) v = 0.0;  // counted beforehand
    const auto [end, ec] = std::to_chars(buf_, buf_ + sizeof buf_, v, std::chars_format::general, 9);
    out_.write(buf_, ec == std::errc() ? end - buf_ : 0);
  }
  void integer(long long v) {
    const auto [end, ec] = std::to_chars(buf_, buf_ + sizeof buf_, v);
    out_.write(buf_, ec == std::errc() ? end - buf_ : 0);
  }

 private:
  std::ostream& out_;
  char buf_[64];
};

std::size_t count_non_finite(const std::vector<Eigen::Vector3d>& points,
                             const std::vector<VtkField>& fields) {
  std::size_t n = 0;
  for (const auto& p : points)
    for (int k = 0; k < 3; ++k) n += std::isfinite(p[k]) ? 0 : 1;
  for (const auto& f : fields)
    for (double v : f.values) n += std::isfinite(v) ? 0 : 1;
  return n;
}

void check_input(const std::vector<Eigen::Vector3d>& points,
                 const std::vector<std::array<int, 4>>& polygons,
                 const std::vector<VtkField>& fields) {
  const long long np = static_cast<long long>(points.size());
  for (std::size_t i = 0; i < polygons.size(); ++i) {
    const auto& p = polygons[i];
    for (int k = 0; k < 4; ++k) {
      if (k == 3 && p[3] == -1) break;
      if (p[k] < 0 || p[k] >= np) {
        throw std::invalid_argument("write_vtk: polygon " + std::to_string(i) + " refers to point " +
                                    std::to_string(p[k]) + ", outside [0, " + std::to_string(np) +
                                    ")");
      }
    }
  }
  std::set<std::string> names;
  for (const auto& f : fields) {
    if (f.name.empty()) throw std::invalid_argument("write_vtk: a cell field has an empty name");
    if (std::any_of(f.name.begin(), f.name.end(),
                    [](unsigned char c) { return std::isspace(c) || !std::isprint(c); })) {
      throw std::invalid_argument("write_vtk: cell field name '" + f.name +
                                  "' contains white space or control characters");
    }
    if (!names.insert(f.name).second) {
      throw std::invalid_argument("write_vtk: two cell fields are named '" + f.name + "'");
    }
    if (f.components != 1 && f.components != 3) {
      throw std::invalid_argument("write_vtk: cell field '" + f.name + "' has " +
                                  std::to_string(f.components) +
                                  " components; only 1 (scalar) and 3 (vector) are supported");
    }
    const std::size_t expected = polygons.size() * static_cast<std::size_t>(f.components);
    if (f.values.size() != expected) {
      throw std::invalid_argument("write_vtk: cell field '" + f.name + "' has " +
                                  std::to_string(f.values.size()) + " values, expected " +
                                  std::to_string(expected) + " (" + std::to_string(polygons.size()) +
                                  " polygons x " + std::to_string(f.components) + " components)");
    }
  }
}

std::string title_line(const std::string& title, std::size_t non_finite) {
  std::string t = title;
  std::replace(t.begin(), t.end(), '\n', ' ');
  std::replace(t.begin(), t.end(), '\r', ' ');
  if (non_finite > 0) {
    std::string note(1, '[');
    note.append(std::to_string(non_finite)).append(" non-finite values written as 0]");
    const std::size_t room = 255 - note.size() - 1;
    if (t.size() > room) t.resize(room);
    if (!t.empty()) t.push_back(' ');
    t.append(note);
  }
  if (t.size() > 255) t.resize(255);
  if (t.empty()) t = "vortexd";
  return t;
}

}  // namespace

std::size_t write_vtk(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                      const std::vector<std::array<int, 4>>& polygons,
                      const std::vector<VtkField>& cell_fields, const std::string& title) {
  check_input(points, polygons, cell_fields);
  const std::size_t non_finite = count_non_finite(points, cell_fields);

  std::ostringstream out;
  {
    NumberWriter w(out);
    out << "# vtk DataFile Version 3.0\n" << title_line(title, non_finite) << "\nASCII\n"
        << "DATASET POLYDATA\n";
    out << "POINTS " << points.size() << " double\n";
    for (const auto& p : points) {
      w.real(p.x());
      out.put(' ');
      w.real(p.y());
      out.put(' ');
      w.real(p.z());
      out.put('\n');
    }
    std::size_t size = 0;
    for (const auto& p : polygons) size += (p[3] == -1 ? 4 : 5);
    out << "POLYGONS " << polygons.size() << ' ' << size << '\n';
    for (const auto& p : polygons) {
      const int c = p[3] == -1 ? 3 : 4;
      w.integer(c);
      for (int k = 0; k < c; ++k) {
        out.put(' ');
        w.integer(p[k]);
      }
      out.put('\n');
    }
    if (!cell_fields.empty()) {
      out << "CELL_DATA " << polygons.size() << '\n';
      for (const auto& f : cell_fields) {
        if (f.components == 1) {
          out << "SCALARS " << f.name << " double 1\nLOOKUP_TABLE default\n";
          for (double v : f.values) {
            w.real(v);
            out.put('\n');
          }
        } else {
          out << "VECTORS " << f.name << " double\n";
          for (std::size_t i = 0; i < f.values.size(); i += 3) {
            w.real(f.values[i]);
            out.put(' ');
            w.real(f.values[i + 1]);
            out.put(' ');
            w.real(f.values[i + 2]);
            out.put('\n');
          }
        }
      }
    }
  }
  detail::write_file_atomically(path, out.view(), "VTK file");
  return non_finite;
}

std::size_t write_surface_vtk(const std::string& path, const Surface& surface,
                              const Eigen::Isometry3d& body_to_world,
                              const std::vector<VtkField>& cell_fields, const std::string& title) {
  std::vector<Eigen::Vector3d> points;
  points.reserve(surface.node_count());
  for (const auto& x : surface.nodes()) points.push_back(body_to_world * x);
  return write_vtk(path, points, surface.panels(), cell_fields,
                   title.empty() ? "vortexd surface '" + surface.name() + "'" : title);
}

}  // namespace vortexd::panel
