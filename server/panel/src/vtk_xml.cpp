#include "vortexd/panel/vtk_xml.h"

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <set>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "atomic_file.h"

namespace vortexd::panel {

namespace {

static_assert(std::endian::native == std::endian::little,
              "write_vtp writes the machine's bytes and declares them LittleEndian");

std::string number(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round trip
  return ec == std::errc() ? std::string(buf, end) : "0";
}

void check_name(const std::string& name, const char* kind, std::set<std::string>& seen) {
  if (name.empty())
    throw std::invalid_argument(std::string("write_vtp: a ") + kind + " field has an empty name");
  if (name.find_first_of("<&\"") != std::string::npos)
    throw std::invalid_argument(std::string("write_vtp: ") + kind + " field name '" + name +
                                "' contains '<', '&' or '\"'");
  if (!seen.insert(name).second)
    throw std::invalid_argument(std::string("write_vtp: two ") + kind + " fields are named '" +
                                name + "'");
}

void check_fields(const std::vector<VtkField>& fields, std::size_t count, const char* kind) {
  std::set<std::string> seen;
  for (const VtkField& f : fields) {
    check_name(f.name, kind, seen);
    if (f.components != 1 && f.components != 3)
      throw std::invalid_argument("write_vtp: " + std::string(kind) + " field '" + f.name +
                                  "' has " + std::to_string(f.components) +
                                  " components; only 1 and 3 are supported");
    const std::size_t expected = count * static_cast<std::size_t>(f.components);
    if (f.values.size() != expected)
      throw std::invalid_argument("write_vtp: " + std::string(kind) + " field '" + f.name +
                                  "' has " + std::to_string(f.values.size()) +
                                  " values, expected " + std::to_string(expected) + " (" +
                                  std::to_string(count) + " " + kind + "s x " +
                                  std::to_string(f.components) + " components)");
  }
}

void check(const PolyData& d) {
  const auto np = static_cast<long long>(d.points.size());
  const auto in_range = [&](int p) { return p >= 0 && p < np; };
  for (std::size_t i = 0; i < d.lines.size(); ++i) {
    if (d.lines[i].size() < 2)
      throw std::invalid_argument("write_vtp: polyline " + std::to_string(i) + " has " +
                                  std::to_string(d.lines[i].size()) + " points, at least 2 needed");
    for (int p : d.lines[i])
      if (!in_range(p))
        throw std::invalid_argument("write_vtp: polyline " + std::to_string(i) +
                                    " refers to point " + std::to_string(p) + ", outside [0, " +
                                    std::to_string(np) + ")");
  }
  for (std::size_t i = 0; i < d.polygons.size(); ++i)
    for (int k = 0; k < 4; ++k) {
      const int p = d.polygons[i][k];
      if (k == 3 && p == -1) break;
      if (!in_range(p))
        throw std::invalid_argument("write_vtp: polygon " + std::to_string(i) +
                                    " refers to point " + std::to_string(p) + ", outside [0, " +
                                    std::to_string(np) + ")");
    }
  check_fields(d.cell_fields, d.lines.size() + d.polygons.size(), "cell");
  check_fields(d.point_fields, d.points.size(), "point");
}

// The appended block: each array is a UInt64 byte count followed by its bytes; `offset` of the
// array's DataArray element is where its count starts, from the block's first byte.
class Appended {
 public:
  std::size_t add(const void* data, std::size_t bytes) {
    const std::size_t at = block_.size();
    const std::uint64_t n = bytes;
    block_.append(reinterpret_cast<const char*>(&n), sizeof n);
    block_.append(static_cast<const char*>(data), bytes);
    return at;
  }
  const std::string& block() const { return block_; }

 private:
  std::string block_;
};

std::string data_array(const char* type, const std::string& name, int components,
                       std::size_t offset) {
  std::string s = "<DataArray type=\"";
  s += type;
  s += "\"";
  if (!name.empty()) s += " Name=\"" + name + "\"";
  s += " NumberOfComponents=\"" + std::to_string(components) + "\" format=\"appended\" offset=\"" +
       std::to_string(offset) + "\"/>\n";
  return s;
}

// connectivity and offsets of a cell list.
template <class Cells, class Size, class At>
std::string cell_arrays(const Cells& cells, Size size, At at, Appended& block) {
  std::vector<std::int64_t> connectivity, offsets;
  offsets.reserve(cells.size());
  for (const auto& c : cells) {
    for (int k = 0; k < size(c); ++k) connectivity.push_back(at(c, k));
    offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
  }
  std::string s = data_array("Int64", "connectivity", 1,
                             block.add(connectivity.data(), connectivity.size() * 8));
  s += data_array("Int64", "offsets", 1, block.add(offsets.data(), offsets.size() * 8));
  return s;
}

std::string fields_xml(const char* tag, const std::vector<VtkField>& fields, Appended& block) {
  std::string s = std::string("<") + tag + ">\n";
  for (const VtkField& f : fields)
    s += data_array("Float64", f.name, f.components,
                    block.add(f.values.data(), f.values.size() * sizeof(double)));
  return s + "</" + tag + ">\n";
}

std::string xml_escape(const std::string& in) {
  std::string out;
  for (char c : in) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace

void write_vtp(const std::string& path, const PolyData& d) {
  check(d);
  Appended block;
  std::vector<double> xyz;
  xyz.reserve(3 * d.points.size());
  for (const Eigen::Vector3d& p : d.points) xyz.insert(xyz.end(), {p.x(), p.y(), p.z()});
  std::string x =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\">\n<PolyData>\n";
  x += "<Piece NumberOfPoints=\"" + std::to_string(d.points.size()) +
       "\" NumberOfVerts=\"0\" NumberOfLines=\"" + std::to_string(d.lines.size()) +
       "\" NumberOfStrips=\"0\" NumberOfPolys=\"" + std::to_string(d.polygons.size()) + "\">\n";
  x += fields_xml("PointData", d.point_fields, block);
  x += fields_xml("CellData", d.cell_fields, block);
  x += "<Points>\n" + data_array("Float64", "Points", 3, block.add(xyz.data(), xyz.size() * 8)) +
       "</Points>\n";
  if (!d.lines.empty())
    x += "<Lines>\n" +
         cell_arrays(
             d.lines, [](const std::vector<int>& c) { return static_cast<int>(c.size()); },
             [](const std::vector<int>& c, int k) { return c[k]; }, block) +
         "</Lines>\n";
  if (!d.polygons.empty())
    x += "<Polys>\n" +
         cell_arrays(
             d.polygons, [](const std::array<int, 4>& c) { return c[3] == -1 ? 3 : 4; },
             [](const std::array<int, 4>& c, int k) { return c[k]; }, block) +
         "</Polys>\n";
  x += "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  x += block.block();
  x += "\n</AppendedData>\n</VTKFile>\n";
  detail::write_file_atomically(path, x, "VTK XML file");
}

void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries) {
  std::string x =
      "<?xml version=\"1.0\"?>\n"
      "<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      "<Collection>\n";
  for (const PvdEntry& e : entries)
    x += "<DataSet timestep=\"" + number(e.time) + "\" part=\"" + std::to_string(e.part) +
         "\" name=\"" + xml_escape(e.name) + "\" file=\"" + xml_escape(e.file) + "\"/>\n";
  x += "</Collection>\n</VTKFile>\n";
  detail::write_file_atomically(path, x, "ParaView collection");
}

}  // namespace vortexd::panel
