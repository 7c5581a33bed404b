#include "vortexd/panel/gmsh.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <limits>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <unordered_map>
#include <unordered_set>
#include <utility>

namespace vortexd::panel {

namespace {

std::string format_error(const std::string& source, int line, const std::string& reason) {
  std::ostringstream s;
  s << source;
  if (line > 0) s << ':' << line;
  s << ": " << reason;
  return s.str();
}

}  // namespace

GmshError::GmshError(const std::string& source, int line, const std::string& reason)
    : GeometryError(format_error(source, line, reason)), source_(source), line_(line) {}

namespace {

// Element types of the MSH format: dimension and node count, for the types up to 31 (the ones a
// surface mesher can produce; higher types are only checked loosely).
struct ElementTypeInfo {
  int dim;
  int nodes;
};

std::optional<ElementTypeInfo> element_type_info(long long type) {
  static constexpr std::array<ElementTypeInfo, 32> kTable = {{
      {-1, 0},  // 0: unused
      {1, 2},   // 1: 2-node line
      {2, 3},   // 2: 3-node triangle
      {2, 4},   // 3: 4-node quadrangle
      {3, 4},   // 4: 4-node tetrahedron
      {3, 8},   // 5: 8-node hexahedron
      {3, 6},   // 6: 6-node prism
      {3, 5},   // 7: 5-node pyramid
      {1, 3},   // 8: 3-node line
      {2, 6},   // 9: 6-node triangle
      {2, 9},   // 10: 9-node quadrangle
      {3, 10},  // 11: 10-node tetrahedron
      {3, 27},  // 12: 27-node hexahedron
      {3, 18},  // 13: 18-node prism
      {3, 14},  // 14: 14-node pyramid
      {0, 1},   // 15: point
      {2, 8},   // 16: 8-node quadrangle
      {3, 20},  // 17: 20-node hexahedron
      {3, 15},  // 18: 15-node prism
      {3, 13},  // 19: 13-node pyramid
      {2, 9},   // 20: 9-node incomplete triangle
      {2, 10},  // 21: 10-node triangle
      {2, 12},  // 22: 12-node incomplete triangle
      {2, 15},  // 23: 15-node triangle
      {2, 15},  // 24: 15-node incomplete triangle
      {2, 21},  // 25: 21-node triangle
      {1, 4},   // 26: 4-node line
      {1, 5},   // 27: 5-node line
      {1, 6},   // 28: 6-node line
      {3, 20},  // 29: 20-node tetrahedron
      {3, 35},  // 30: 35-node tetrahedron
      {3, 56},  // 31: 56-node tetrahedron
  }};
  if (type >= 1 && type < static_cast<long long>(kTable.size())) return kTable[type];
  return std::nullopt;
}

constexpr long long kTriangle = 2;
constexpr long long kQuadrangle = 3;
constexpr long long kLine = 1;

// Line-oriented tokenizer that knows which line and section it is in, for error messages.
class Reader {
 public:
  Reader(std::istream& in, const std::string& source) : in_(in), source_(source) {}

  [[noreturn]] void fail(const std::string& reason) const { throw GmshError(source_, line_, reason); }
  [[noreturn]] void fail_at(int line, const std::string& reason) const {
    throw GmshError(source_, line, reason);
  }
  [[noreturn]] void fail_file(const std::string& reason) const { throw GmshError(source_, 0, reason); }

  int line() const { return line_; }
  const std::string& raw_line() const { return raw_; }

  void begin_section(const std::string& name) {
    section_ = name;
    section_line_ = line_;
  }

  // Reads the next section header; false at end of file.
  bool next_section(std::string& name) {
    check_no_pending();
    if (!read_line()) return false;
    if (tokens_[0].empty() || tokens_[0][0] != '$') {
      fail("expected a section header ($Name), found '" + tokens_[0] + "'");
    }
    name = tokens_[0].substr(1);
    idx_ = tokens_.size();
    return true;
  }

  // Next whitespace-separated token of the current section, reading further lines as needed.
  const std::string& token(const char* what) {
    while (idx_ >= tokens_.size()) {
      if (!read_line()) fail_eof(what);
      if (tokens_[0][0] == '$') fail_early_end(what);
    }
    return tokens_[idx_++];
  }

  // The tokens of the next line of the current section (a record that must fit on one line).
  const std::vector<std::string>& record(const char* what) {
    check_no_pending();
    if (!read_line()) fail_eof(what);
    if (tokens_[0][0] == '$') fail_early_end(what);
    idx_ = tokens_.size();
    return tokens_;
  }

  long long integer(const char* what) { return to_integer(token(what), what); }
  double real(const char* what) { return to_real(token(what), what); }

  // A count: a non-negative integer that fits an int.
  int count(const char* what) {
    const long long v = integer(what);
    if (v < 0 || v > 2'000'000'000LL) fail(std::string("invalid ") + what + " " + std::to_string(v));
    return static_cast<int>(v);
  }

  long long to_integer(const std::string& t, const char* what) const {
    const char* b = t.data();
    const char* e = b + t.size();
    if (b != e && *b == '+') ++b;
    long long v = 0;
    const auto [p, ec] = std::from_chars(b, e, v);
    if (ec != std::errc() || p != e || b == e) {
      fail(std::string("expected an integer (") + what + "), found '" + t + "'");
    }
    return v;
  }

  // Parses a real; non-finite values (nan, inf, overflow) are returned as NaN/inf for the caller
  // to reject with context.
  double to_real(const std::string& t, const char* what) const {
    const char* b = t.data();
    const char* e = b + t.size();
    if (b != e && *b == '+') ++b;
    double v = 0.0;
    const auto [p, ec] = std::from_chars(b, e, v, std::chars_format::general);
    if (ec == std::errc::result_out_of_range && p == e) {
      // Underflow (a negative exponent) reads as zero, overflow as infinite.
      const bool underflow = t.find("e-") != std::string::npos || t.find("E-") != std::string::npos;
      return underflow ? 0.0 : std::numeric_limits<double>::infinity();
    }
    if (ec != std::errc() || p != e || b == e) {
      fail(std::string("expected a number (") + what + "), found '" + t + "'");
    }
    return v;
  }

  void expect_end(const std::string& name) {
    check_no_pending();
    if (!read_line()) fail_eof(("$End" + name).c_str());
    if (tokens_[0] != "$End" + name) {
      fail("expected $End" + name + ", found '" + raw_ +
           "' (section $" + name + " holds more data than its counts announce)");
    }
    idx_ = tokens_.size();
  }

  void skip_section(const std::string& name) {
    const std::string end = "$End" + name;
    for (;;) {
      if (!read_line()) fail_eof(end.c_str());
      if (tokens_[0] == end) break;
    }
    idx_ = tokens_.size();
  }

 private:
  bool read_line() {
    while (std::getline(in_, raw_)) {
      ++line_;
      if (!raw_.empty() && raw_.back() == '\r') raw_.pop_back();
      tokens_.clear();
      idx_ = 0;
      std::size_t i = 0;
      while (i < raw_.size()) {
        while (i < raw_.size() && std::isspace(static_cast<unsigned char>(raw_[i]))) ++i;
        std::size_t j = i;
        while (j < raw_.size() && !std::isspace(static_cast<unsigned char>(raw_[j]))) ++j;
        if (j > i) tokens_.emplace_back(raw_, i, j - i);
        i = j;
      }
      if (!tokens_.empty()) return true;
    }
    tokens_.clear();
    idx_ = 0;
    return false;
  }

  void check_no_pending() const {
    if (idx_ < tokens_.size()) {
      fail("unexpected extra data '" + tokens_[idx_] + "' in section $" + section_);
    }
  }

  [[noreturn]] void fail_eof(const char* what) const {
    std::ostringstream s;
    s << "unexpected end of file in section $" << section_ << " (opened at line " << section_line_
      << ") while reading " << what << ": the file is truncated";
    fail(s.str());
  }

  [[noreturn]] void fail_early_end(const char* what) const {
    std::ostringstream s;
    s << "section $" << section_ << " (opened at line " << section_line_ << ") ends at '"
      << tokens_[0] << "' while reading " << what
      << ": the section is truncated or its counts are inconsistent";
    fail(s.str());
  }

  std::istream& in_;
  const std::string& source_;
  std::string raw_;
  std::vector<std::string> tokens_;
  std::size_t idx_ = 0;
  int line_ = 0;
  std::string section_ = "MeshFormat";
  int section_line_ = 0;
};

struct RawPanel {
  std::array<int, 4> nodes;  // global node indices; [3] == -1 for a triangle
  std::vector<int> groups;   // physical surface tags (MSH 2), resolved from entity for MSH 4
  int entity_tag = 0;        // MSH 4 surface entity
  int line = 0;
};

struct RawLine {
  int a = -1, b = -1;  // global node indices of the end points
  long long type = kLine;
  std::vector<int> groups;
  int entity_tag = 0;
  int line = 0;
};

struct RawMesh {
  int major = 0;
  std::vector<Vector3> nodes;
  std::vector<long long> node_tags;  // file tag of each node
  std::unordered_map<long long, int> node_index;
  std::map<std::pair<int, int>, std::string> names;  // (dim, physical tag) -> name
  std::map<std::pair<int, int>, std::vector<int>> entity_groups;  // (dim, entity tag) -> tags
  std::vector<RawPanel> panels;
  std::vector<RawLine> lines;
};

class Parser {
 public:
  Parser(std::istream& in, const std::string& source, const GmshOptions& options)
      : r_(in, source), options_(options) {}

  RawMesh parse() {
    std::string name;
    if (!r_.next_section(name)) r_.fail_file("empty file: no $MeshFormat section");
    if (name == "NOD" || name == "NOE") r_.fail("MSH version 1 files are not supported (use 2.2 or 4.1)");
    if (name != "MeshFormat") r_.fail("missing $MeshFormat: the first section is '$" + name + "'");
    r_.begin_section(name);
    parse_format();
    std::set<std::string> seen;
    while (r_.next_section(name)) {
      r_.begin_section(name);
      if (name.rfind("End", 0) == 0) r_.fail("unexpected '$" + name + "' outside its section");
      const bool once = name == "MeshFormat" || name == "PhysicalNames" || name == "Entities" ||
                        name == "Nodes" || name == "Elements";
      if (once && !seen.insert(name).second) r_.fail("duplicate section $" + name);
      if (name == "MeshFormat") {
        r_.fail("duplicate section $MeshFormat");
      } else if (name == "PhysicalNames") {
        parse_physical_names();
      } else if (name == "Entities" && mesh_.major == 4) {
        parse_entities_v4();
      } else if (name == "PartitionedEntities") {
        r_.fail("partitioned meshes are not supported; save the mesh unpartitioned");
      } else if (name == "Nodes") {
        if (mesh_.major == 2) parse_nodes_v2(); else parse_nodes_v4();
      } else if (name == "Elements") {
        if (seen.count("Nodes") == 0) r_.fail("$Elements appears before $Nodes");
        if (mesh_.major == 2) parse_elements_v2(); else parse_elements_v4();
      } else {
        r_.skip_section(name);  // $Comments, $NodeData, $Periodic, ...: not needed here
      }
    }
    if (mesh_.major == 4) {
      for (auto& p : mesh_.panels) p.groups = groups_of(2, p.entity_tag);
      for (auto& l : mesh_.lines) l.groups = groups_of(1, l.entity_tag);
    }
    return std::move(mesh_);
  }

 private:
  std::vector<int> groups_of(int dim, int entity) const {
    const auto it = mesh_.entity_groups.find({dim, entity});
    return it == mesh_.entity_groups.end() ? std::vector<int>{} : it->second;
  }

  void parse_format() {
    const std::string version = r_.token("format version");
    const long long file_type = r_.integer("file type");
    const long long data_size = r_.integer("data size");
    const double v = r_.to_real(version, "format version");
    if (std::isfinite(v) && v >= 2.0 && v < 3.0) {
      mesh_.major = 2;
    } else if (std::isfinite(v) && std::abs(v - 4.1) < 1e-9) {
      mesh_.major = 4;
    } else {
      r_.fail("unsupported .msh format version " + version + " (supported: 2.2 and 4.1)");
    }
    if (file_type == 1) {
      r_.fail("binary .msh files are not supported; save the mesh as ASCII (Mesh.Binary = 0)");
    }
    if (file_type != 0) r_.fail("unknown .msh file type " + std::to_string(file_type));
    if (data_size != 8) r_.fail("unsupported data size " + std::to_string(data_size) + " (expected 8)");
    r_.expect_end("MeshFormat");
  }

  void parse_physical_names() {
    const int n = r_.count("number of physical names");
    for (int i = 0; i < n; ++i) {
      const auto& t = r_.record("physical name 'dim tag \"name\"'");
      if (t.size() < 3) r_.fail("expected 'dim tag \"name\"', found '" + r_.raw_line() + "'");
      const long long dim = r_.to_integer(t[0], "physical dimension");
      const long long tag = r_.to_integer(t[1], "physical tag");
      if (dim < 0 || dim > 3) r_.fail("invalid physical dimension " + t[0]);
      const std::string& raw = r_.raw_line();
      const auto q1 = raw.find('"');
      const auto q2 = raw.rfind('"');
      std::string name;
      if (q1 != std::string::npos && q2 > q1) {
        name = raw.substr(q1 + 1, q2 - q1 - 1);
      } else {
        for (std::size_t k = 2; k < t.size(); ++k) name += (k > 2 ? " " : "") + t[k];
      }
      mesh_.names[{static_cast<int>(dim), static_cast<int>(tag)}] = name;
    }
    r_.expect_end("PhysicalNames");
  }

  void parse_entities_v4() {
    std::array<int, 4> counts{};
    static constexpr std::array<const char*, 4> kWhat = {"number of points", "number of curves",
                                                         "number of surfaces", "number of volumes"};
    for (int d = 0; d < 4; ++d) counts[d] = r_.count(kWhat[d]);
    for (int d = 0; d < 4; ++d) {
      for (int i = 0; i < counts[d]; ++i) {
        const long long tag = r_.integer("entity tag");
        for (int k = 0; k < (d == 0 ? 3 : 6); ++k) r_.real("entity bounding box");
        const int nphys = r_.count("number of physical tags");
        std::vector<int> phys;
        phys.reserve(std::min(nphys, 64));
        for (int k = 0; k < nphys; ++k) phys.push_back(static_cast<int>(r_.integer("physical tag")));
        if (d > 0) {
          const int nb = r_.count("number of bounding entities");
          for (int k = 0; k < nb; ++k) r_.integer("bounding entity tag");
        }
        if (!phys.empty()) mesh_.entity_groups[{d, static_cast<int>(tag)}] = std::move(phys);
      }
    }
    r_.expect_end("Entities");
  }

  void add_node(long long tag, double x, double y, double z, int line) {
    const Vector3 raw(x, y, z);
    if (!raw.allFinite()) {
      r_.fail_at(line, "node " + std::to_string(tag) + " has a non-finite coordinate");
    }
    const Vector3 p = options_.scale * raw;
    if (!p.allFinite()) {
      r_.fail_at(line, "node " + std::to_string(tag) + " overflows when scaled");
    }
    const int index = static_cast<int>(mesh_.nodes.size());
    if (!mesh_.node_index.emplace(tag, index).second) {
      r_.fail_at(line, "duplicate node tag " + std::to_string(tag));
    }
    mesh_.nodes.push_back(p);
    mesh_.node_tags.push_back(tag);
  }

  void parse_nodes_v2() {
    const int n = r_.count("number of nodes");
    mesh_.nodes.reserve(std::min(n, 1 << 20));
    for (int i = 0; i < n; ++i) {
      const auto& t = r_.record("node 'tag x y z'");
      if (t.size() != 4) r_.fail("expected a node 'tag x y z', found '" + r_.raw_line() + "'");
      add_node(r_.to_integer(t[0], "node tag"), r_.to_real(t[1], "x"), r_.to_real(t[2], "y"),
               r_.to_real(t[3], "z"), r_.line());
    }
    r_.expect_end("Nodes");
  }

  void parse_nodes_v4() {
    const int blocks = r_.count("number of node blocks");
    const int total = r_.count("number of nodes");
    r_.integer("minimum node tag");
    r_.integer("maximum node tag");
    mesh_.nodes.reserve(std::min(total, 1 << 20));
    long long read = 0;
    std::vector<long long> tags;
    for (int b = 0; b < blocks; ++b) {
      const long long dim = r_.integer("entity dimension");
      r_.integer("entity tag");
      const long long parametric = r_.integer("parametric flag");
      const int n = r_.count("number of nodes in block");
      if (dim < 0 || dim > 3) r_.fail("invalid entity dimension " + std::to_string(dim));
      if (parametric != 0 && parametric != 1) {
        r_.fail("invalid parametric flag " + std::to_string(parametric));
      }
      const int extra = parametric ? static_cast<int>(dim) : 0;
      tags.clear();
      for (int i = 0; i < n; ++i) tags.push_back(r_.integer("node tag"));
      for (int i = 0; i < n; ++i) {
        const double x = r_.real("x");
        const int line = r_.line();
        const double y = r_.real("y");
        const double z = r_.real("z");
        for (int k = 0; k < extra; ++k) r_.real("parametric coordinate");
        add_node(tags[i], x, y, z, line);
      }
      read += n;
    }
    if (read != total) {
      r_.fail("$Nodes announces " + std::to_string(total) + " nodes but its blocks hold " +
              std::to_string(read));
    }
    r_.expect_end("Nodes");
  }

  int node(const std::string& token, long long element_tag) {
    const long long tag = r_.to_integer(token, "node tag");
    const auto it = mesh_.node_index.find(tag);
    if (it == mesh_.node_index.end()) {
      r_.fail("element " + std::to_string(element_tag) + " refers to node " + std::to_string(tag) +
              ", which $Nodes does not define");
    }
    return it->second;
  }

  // Common to both versions: checks the node count, resolves the nodes, stores what is used.
  void add_element(long long tag, long long type, int block_dim, const std::vector<std::string>& t,
                   std::size_t first_node, std::vector<int> groups, int entity_tag) {
    const std::size_t nn = t.size() - first_node;
    const auto info = element_type_info(type);
    if (info && static_cast<std::size_t>(info->nodes) != nn) {
      r_.fail("element " + std::to_string(tag) + " of type " + std::to_string(type) + " has " +
              std::to_string(nn) + " nodes, expected " + std::to_string(info->nodes));
    }
    if (nn == 0) r_.fail("element " + std::to_string(tag) + " has no nodes");
    std::vector<int> nodes(nn);
    for (std::size_t k = 0; k < nn; ++k) nodes[k] = node(t[first_node + k], tag);
    const int dim = info ? info->dim : block_dim;
    if (type == kTriangle || type == kQuadrangle) {
      RawPanel p;
      p.nodes = {nodes[0], nodes[1], nodes[2], type == kQuadrangle ? nodes[3] : -1};
      p.groups = std::move(groups);
      p.entity_tag = entity_tag;
      p.line = r_.line();
      mesh_.panels.push_back(std::move(p));
    } else if (dim == 2) {
      r_.fail("unsupported surface element type " + std::to_string(type) +
              ": only 3-node triangles (2) and 4-node quadrangles (3) are supported; mesh with "
              "first-order elements");
    } else if (dim == 1 && nn >= 2) {
      RawLine l;
      l.a = nodes[0];
      l.b = nodes[1];  // the two end points come first in every Gmsh line type
      l.type = type;
      l.groups = std::move(groups);
      l.entity_tag = entity_tag;
      l.line = r_.line();
      mesh_.lines.push_back(std::move(l));
    }
  }

  void parse_elements_v2() {
    const int n = r_.count("number of elements");
    for (int i = 0; i < n; ++i) {
      const auto& t = r_.record("element 'tag type ntags tags... nodes...'");
      if (t.size() < 3) r_.fail("expected an element 'tag type ntags tags... nodes...'");
      const long long tag = r_.to_integer(t[0], "element tag");
      const long long type = r_.to_integer(t[1], "element type");
      const long long ntags = r_.to_integer(t[2], "number of element tags");
      if (ntags < 0 || static_cast<std::size_t>(ntags) > t.size() - 3) {
        r_.fail("element " + std::to_string(tag) + ": invalid number of tags " + t[2]);
      }
      std::vector<int> groups;
      if (ntags >= 1) {
        const long long phys = r_.to_integer(t[3], "physical tag");
        if (phys != 0) groups.push_back(static_cast<int>(phys));
      }
      for (long long k = 1; k < ntags; ++k) r_.to_integer(t[3 + k], "element tag");
      add_element(tag, type, -1, t, 3 + static_cast<std::size_t>(ntags), std::move(groups), 0);
    }
    r_.expect_end("Elements");
  }

  void parse_elements_v4() {
    const int blocks = r_.count("number of element blocks");
    const int total = r_.count("number of elements");
    r_.integer("minimum element tag");
    r_.integer("maximum element tag");
    long long read = 0;
    for (int b = 0; b < blocks; ++b) {
      const long long dim = r_.integer("entity dimension");
      const long long entity = r_.integer("entity tag");
      const long long type = r_.integer("element type");
      const int n = r_.count("number of elements in block");
      if (dim < 0 || dim > 3) r_.fail("invalid entity dimension " + std::to_string(dim));
      const auto info = element_type_info(type);
      if (info && info->dim != dim) {
        r_.fail("element type " + std::to_string(type) + " in a block of dimension " +
                std::to_string(dim));
      }
      for (int i = 0; i < n; ++i) {
        const auto& t = r_.record("element 'tag nodes...'");
        const long long tag = r_.to_integer(t[0], "element tag");
        add_element(tag, type, static_cast<int>(dim), t, 1, {}, static_cast<int>(entity));
      }
      read += n;
    }
    if (read != total) {
      r_.fail("$Elements announces " + std::to_string(total) + " elements but its blocks hold " +
              std::to_string(read));
    }
    r_.expect_end("Elements");
  }

  Reader r_;
  const GmshOptions& options_;
  RawMesh mesh_;
};

Vector3 unit_normal(const std::vector<Vector3>& x, const Surface::Panel& p) {
  Vector3 n;
  if (p[3] < 0) {
    n = (x[p[1]] - x[p[0]]).cross(x[p[2]] - x[p[0]]);
  } else {
    n = (x[p[2]] - x[p[0]]).cross(x[p[3]] - x[p[1]]);
  }
  const double norm = n.norm();
  return norm > 0 ? Vector3(n / norm) : Vector3::Zero();
}

// Position of the directed edge a->b in panel p: true when p lists a then b.
bool lists_forward(const Surface::Panel& p, int a, int b) {
  const int c = p[3] < 0 ? 3 : 4;
  for (int k = 0; k < c; ++k)
    if (p[k] == a && p[(k + 1) % c] == b) return true;
  return false;
}

std::uint64_t edge_key(int a, int b) {
  const auto [lo, hi] = std::minmax(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(lo)) << 32) |
         static_cast<std::uint32_t>(hi);
}

// One imported surface before it is built: its name and its elements (indices in mesh.panels).
struct Group {
  std::string name;
  std::vector<std::size_t> elements;
};

// The surfaces to build: one per physical surface group, in increasing tag, or one named after
// the file when the mesh has no physical surface groups.
std::vector<Group> group_elements(const RawMesh& mesh, const std::string& source) {
  std::set<int> group_tags;
  for (const auto& p : mesh.panels) group_tags.insert(p.groups.begin(), p.groups.end());
  std::vector<Group> groups;
  if (group_tags.empty()) {
    std::string stem = std::filesystem::path(source).stem().string();
    Group g{stem.empty() ? std::string("gmsh") : stem, {}};
    for (std::size_t i = 0; i < mesh.panels.size(); ++i) g.elements.push_back(i);
    groups.push_back(std::move(g));
    return groups;
  }
  std::map<int, std::size_t> slot;
  for (int tag : group_tags) {
    const auto it = mesh.names.find({2, tag});
    slot[tag] = groups.size();
    groups.push_back({it != mesh.names.end() ? it->second : "physical_" + std::to_string(tag), {}});
  }
  for (std::size_t i = 0; i < mesh.panels.size(); ++i) {
    // An element listed twice in the same group (MSH 2 duplicates) is kept once.
    std::set<int> mine(mesh.panels[i].groups.begin(), mesh.panels[i].groups.end());
    for (int tag : mine) groups[slot[tag]].elements.push_back(i);
  }
  return groups;
}

// The physical curve tags the trailing-edge group name designates: those named te_name in
// $PhysicalNames, and the tag N of a name "physical_N". Throws when there is none.
std::set<int> trailing_edge_tags(const RawMesh& mesh, const std::string& source,
                                 const std::string& te_name) {
  std::set<int> te_tags;
  for (const auto& [key, name] : mesh.names)
    if (key.first == 1 && name == te_name) te_tags.insert(key.second);
  if (te_name.rfind("physical_", 0) == 0) {
    const std::string digits = te_name.substr(9);
    int tag = 0;
    const auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), tag);
    if (ec == std::errc() && p == digits.data() + digits.size() && !digits.empty()) {
      te_tags.insert(tag);
    }
  }
  if (te_tags.empty()) {
    throw GmshError(source, 0, "no physical curve group named '" + te_name +
                                   "' (the trailing-edge group) in $PhysicalNames");
  }
  return te_tags;
}

// The 2-node line elements of the trailing-edge group, in file order, duplicates removed; none
// when options.trailing_edge_group is empty. Throws on other line types, on a line with two equal
// nodes and on a group without lines.
std::vector<const RawLine*> trailing_edge_lines(const RawMesh& mesh, const std::string& source,
                                                const GmshOptions& options) {
  std::vector<const RawLine*> te_lines;
  const std::string& te_name = options.trailing_edge_group;
  if (te_name.empty()) return te_lines;
  const std::set<int> te_tags = trailing_edge_tags(mesh, source, te_name);
  std::unordered_set<std::uint64_t> seen;
  for (const auto& l : mesh.lines) {
    const bool marked = std::any_of(l.groups.begin(), l.groups.end(),
                                    [&](int g) { return te_tags.count(g) > 0; });
    if (!marked) continue;
    if (l.type != kLine) {
      throw GmshError(source, l.line,
                      "trailing-edge group '" + te_name + "' holds a line element of type " +
                          std::to_string(l.type) + "; only 2-node lines (type 1) are supported");
    }
    if (l.a == l.b) {
      throw GmshError(source, l.line, "trailing-edge line element has two equal nodes");
    }
    if (seen.insert(edge_key(l.a, l.b)).second) te_lines.push_back(&l);
  }
  if (te_lines.empty()) {
    throw GmshError(source, 0, "physical curve group '" + te_name +
                                   "' (the trailing-edge group) holds no 2-node line elements");
  }
  return te_lines;
}

// A group's nodes and panels in surface-local numbering, and for each trailing-edge edge
// (edge_key of global nodes) the local panels that have it.
struct LocalMesh {
  std::vector<Vector3> nodes;
  std::vector<Surface::Panel> panels;
  std::unordered_map<std::uint64_t, std::vector<int>> te_panels;
};

// Renumbers the group's nodes in increasing global index; local (one entry per global node) is
// work space, left holding the global -> local map of this group (-1 for nodes not in it).
LocalMesh localise_group(const RawMesh& mesh, const Group& g, const GmshOptions& options,
                         const std::unordered_set<std::uint64_t>& te_keys,
                         std::vector<int>& local) {
  LocalMesh out;
  std::fill(local.begin(), local.end(), -1);
  for (std::size_t e : g.elements) {
    const auto& p = mesh.panels[e].nodes;
    for (int k = 0; k < (p[3] < 0 ? 3 : 4); ++k) local[p[k]] = 0;
  }
  for (std::size_t v = 0; v < mesh.nodes.size(); ++v) {
    if (local[v] < 0) continue;
    local[v] = static_cast<int>(out.nodes.size());
    out.nodes.push_back(mesh.nodes[v]);
  }
  out.panels.reserve(g.elements.size());
  for (std::size_t e : g.elements) {
    const auto& raw = mesh.panels[e].nodes;
    Surface::Panel p{local[raw[0]], local[raw[1]], local[raw[2]], raw[3] < 0 ? -1 : local[raw[3]]};
    if (options.flip_normals) {
      if (p[3] < 0) std::swap(p[1], p[2]);
      else std::swap(p[1], p[3]);
    }
    const int c = p[3] < 0 ? 3 : 4;
    if (!te_keys.empty()) {
      for (int k = 0; k < c; ++k) {
        const std::uint64_t key = edge_key(raw[k], raw[(k + 1) % c]);
        if (te_keys.count(key)) out.te_panels[key].push_back(static_cast<int>(out.panels.size()));
      }
    }
    out.panels.push_back(p);
  }
  return out;
}

// The segment of trailing-edge line l, whose edge the local panels `sharing` have: the upper
// panel is the one whose normal has the larger component along up, and node_a -> node_b follows
// the upper panel. Throws unless exactly two consistently oriented panels share the edge and
// their normals tell upper from lower.
TrailingEdgeSegment trailing_edge_segment(const RawMesh& mesh, const std::string& source,
                                          const std::string& surface_name, const LocalMesh& m,
                                          const std::vector<int>& local, const RawLine& l,
                                          const std::vector<int>& sharing, const Vector3& up) {
  auto describe = [&]() {
    return "trailing-edge edge between nodes " + std::to_string(mesh.node_tags[l.a]) + " and " +
           std::to_string(mesh.node_tags[l.b]);
  };
  if (sharing.size() != 2) {
    throw GmshError(source, l.line,
                    describe() + " is shared by " + std::to_string(sharing.size()) +
                        " panel(s) of surface '" + surface_name +
                        "'; a trailing-edge edge must be shared by exactly two panels");
  }
  const int a = local[l.a], b = local[l.b];
  const int p0 = sharing[0], p1 = sharing[1];
  // A consistently oriented pair traverses the edge once in each direction.
  const bool forward0 = lists_forward(m.panels[p0], a, b);
  const bool forward1 = lists_forward(m.panels[p1], a, b);
  if (forward0 == forward1) {
    throw GmshError(source, l.line,
                    describe() + ": its two panels list it in the same direction "
                                 "(inconsistent orientation) in surface '" + surface_name + "'");
  }
  const double d0 = unit_normal(m.nodes, m.panels[p0]).dot(up);
  const double d1 = unit_normal(m.nodes, m.panels[p1]).dot(up);
  if (!(std::abs(d0 - d1) > 1e-9)) {
    throw GmshError(source, l.line,
                    describe() + ": cannot tell the upper panel, both normals have the same "
                                 "component along upper_direction");
  }
  TrailingEdgeSegment seg;
  const bool first_is_upper = d0 > d1;
  seg.upper_panel = first_is_upper ? p0 : p1;
  seg.lower_panel = first_is_upper ? p1 : p0;
  const bool upper_forward = first_is_upper ? forward0 : forward1;
  seg.node_a = upper_forward ? a : b;
  seg.node_b = upper_forward ? b : a;
  return seg;
}

// The segments of the trailing-edge lines that are edges of this group's panels, in line order;
// marks in te_found the lines it used.
std::vector<TrailingEdgeSegment> trailing_edge_segments(
    const RawMesh& mesh, const std::string& source, const std::string& surface_name,
    const LocalMesh& m, const std::vector<int>& local,
    const std::vector<const RawLine*>& te_lines, const Vector3& up, std::vector<bool>& te_found) {
  std::vector<TrailingEdgeSegment> segments;
  for (std::size_t t = 0; t < te_lines.size(); ++t) {
    const RawLine& l = *te_lines[t];
    const auto it = m.te_panels.find(edge_key(l.a, l.b));
    if (it == m.te_panels.end()) continue;
    te_found[t] = true;
    segments.push_back(
        trailing_edge_segment(mesh, source, surface_name, m, local, l, it->second, up));
  }
  return segments;
}

// Throws for the first trailing-edge line that is an edge of no imported panel.
void check_trailing_edges_found(const RawMesh& mesh, const std::string& source,
                                const std::vector<const RawLine*>& te_lines,
                                const std::vector<bool>& te_found) {
  for (std::size_t t = 0; t < te_lines.size(); ++t) {
    if (!te_found[t]) {
      const RawLine& l = *te_lines[t];
      throw GmshError(source, l.line,
                      "trailing-edge edge between nodes " + std::to_string(mesh.node_tags[l.a]) +
                          " and " + std::to_string(mesh.node_tags[l.b]) +
                          " is shared by 0 panels: it is not an edge of any panel of "
                      "an imported surface; a trailing-edge edge must be shared by exactly two "
                      "panels");
    }
  }
}

std::vector<Surface> build_surfaces(const RawMesh& mesh, const std::string& source,
                                    const GmshOptions& options) {
  if (mesh.panels.empty()) {
    throw GmshError(source, 0,
                    "no surface elements (3-node triangles or 4-node quadrangles) in the file");
  }
  const std::vector<Group> groups = group_elements(mesh, source);
  const std::vector<const RawLine*> te_lines = trailing_edge_lines(mesh, source, options);
  std::unordered_set<std::uint64_t> te_keys;
  for (const RawLine* l : te_lines) te_keys.insert(edge_key(l->a, l->b));
  std::vector<bool> te_found(te_lines.size(), false);

  Vector3 up = options.upper_direction.normalized();
  std::vector<Surface> surfaces;
  surfaces.reserve(groups.size());
  std::vector<int> local(mesh.nodes.size(), -1);
  for (const Group& g : groups) {
    LocalMesh m = localise_group(mesh, g, options, te_keys, local);
    std::vector<TrailingEdgeSegment> segments =
        trailing_edge_segments(mesh, source, g.name, m, local, te_lines, up, te_found);
    const SurfaceKind kind = segments.empty() ? SurfaceKind::kNonLifting : SurfaceKind::kLifting;
    surfaces.emplace_back(g.name, kind, std::move(m.nodes), std::move(m.panels),
                          std::move(segments));
  }
  check_trailing_edges_found(mesh, source, te_lines, te_found);
  return surfaces;
}

void check_options(const GmshOptions& options) {
  if (!std::isfinite(options.scale) || !(options.scale > 0)) {
    throw std::invalid_argument("GmshOptions::scale must be finite and positive");
  }
  if (!options.upper_direction.allFinite() || !(options.upper_direction.norm() > 0)) {
    throw std::invalid_argument("GmshOptions::upper_direction must be finite and non-zero");
  }
}

}  // namespace

std::vector<Surface> parse_gmsh(std::istream& in, const std::string& source_name,
                                const GmshOptions& options) {
  check_options(options);
  Parser parser(in, source_name, options);
  const RawMesh mesh = parser.parse();
  return build_surfaces(mesh, source_name, options);
}

std::vector<Surface> read_gmsh(const std::string& path, const GmshOptions& options) {
  check_options(options);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open Gmsh file '" + path + "'");
  return parse_gmsh(in, path, options);
}

}  // namespace vortexd::panel
