// Gmsh .msh import: surface meshes (triangles and quadrangles) as panel-method Surfaces.
//
// Contract
// - Formats: ASCII MSH 2.2 (2.0 and 2.1 share its syntax and are accepted too) and ASCII MSH 4.1,
//   detected from the $MeshFormat section. Binary files, MSH 1 files, MSH 4.0 and partitioned
//   4.1 files are rejected.
// - Units and frame: coordinates are read as they are written and multiplied by
//   GmshOptions::scale (so a mesh drawn in millimetres is imported with scale = 1e-3). The
//   result is in the frame of the body that will own the surfaces (see body.h); no other
//   transformation is applied.
// - Elements: only type 2 (3-node triangle) and type 3 (4-node quadrangle) become panels. Points,
//   lines and volume elements are ignored, except the 2-node lines (type 1) of the physical curve
//   group named by GmshOptions::trailing_edge_group. Higher-order surface elements (6-node
//   triangles, 8/9-node quadrangles, ...) are an error rather than a silent hole in the surface.
// - Grouping: one Surface per physical surface group (dimension 2), in increasing physical tag,
//   named by its $PhysicalNames entry or "physical_<tag>". An element belonging to several
//   physical groups goes into each. When the file defines physical surface groups, elements in
//   none of them are ignored (Gmsh itself only saves them with Mesh.SaveAll). Without any physical
//   surface group all surface elements form one surface named after the file (the stem of
//   source_name, e.g. "wing" for "meshes/wing.msh"). MSH 2: the physical tag is the first element
//   tag (0 = none). MSH 4.1: physical tags come from the $Entities section.
// - Nodes are compacted per surface: a surface holds only the nodes its panels use, in the order
//   in which the file lists them, re-indexed from 0. MSH 4 node tags may be sparse.
// - Orientation: panels keep the file's node order (Gmsh orients surface elements by the
//   geometry; the panel method needs counter-clockwise seen from the fluid side, i.e. normals
//   pointing into the fluid). flip_normals reverses every panel (the first node is kept:
//   a b c d -> a d c b).
// - Trailing edges: when trailing_edge_group is non-empty, it names a physical curve group
//   (dimension 1; "physical_<tag>" also matches an unnamed group). Each of its 2-node line
//   elements marks one edge; every surface containing that edge must hold exactly two panels
//   sharing it, with opposite orientations along it. The surface becomes SurfaceKind::kLifting
//   and gets one TrailingEdgeSegment per marked edge (in file order, duplicates removed): the
//   upper panel is the one whose unit normal has the larger component along upper_direction
//   (default +z); node_a -> node_b is the edge as the upper panel lists it. Surfaces without
//   marked edges are SurfaceKind::kNonLifting.
// - The surfaces are constructed but not validated: call Surface::validate() (closedness,
//   degenerate panels) as the application requires.
//
// Errors
// - GmshError (a GeometryError, hence a std::runtime_error) for malformed or unsupported content:
//   its message is "<source_name>:<line>: <reason>" (the line is 1-based; messages about the whole
//   file omit it). Cases: missing $MeshFormat, unknown format version, binary file, truncated or
//   unclosed section, inconsistent counts, malformed number, non-finite coordinate, duplicate node
//   tag, element referring to a missing node, element with the wrong number of nodes, unsupported
//   surface element type, trailing-edge group missing or empty, marked edge not shared by exactly
//   two panels or shared by panels of inconsistent orientation, upper panel undecidable, no
//   surface elements at all.
// - GeometryError from the Surface constructor (cannot happen for a file that parsed).
// - std::invalid_argument for bad options (scale not finite and positive, upper_direction not
//   finite or zero).
// - read_gmsh: std::runtime_error naming the path when the file cannot be opened.
#pragma once

#include <istream>
#include <string>
#include <vector>

#include "vortexd/panel/surface.h"

namespace vortexd::panel {

/// A parse error in a .msh file; what() is "<source>:<line>: <reason>".
class GmshError : public GeometryError {
 public:
  /// line <= 0 means the error concerns the file as a whole and the message omits the line.
  GmshError(const std::string& source, int line, const std::string& reason);
  const std::string& source() const { return source_; }
  int line() const { return line_; }

 private:
  std::string source_;
  int line_ = 0;
};

struct GmshOptions {
  bool flip_normals = false;  ///< reverse the node order of every panel
  double scale = 1.0;         ///< multiplies every coordinate (file units -> metres)
  /// Physical curve group whose 2-node lines mark trailing-edge edges; empty: no trailing edge.
  std::string trailing_edge_group;
  /// Direction of the suction side at the trailing edge, used to pick the upper panel.
  Vector3 upper_direction = Vector3::UnitZ();
};

/// Reads the .msh file at path. The file name (its stem) names an ungrouped surface.
std::vector<Surface> read_gmsh(const std::string& path, const GmshOptions& options = {});

/// Parses .msh text from a stream; source_name appears in error messages and (its stem) names an
/// ungrouped surface.
std::vector<Surface> parse_gmsh(std::istream& in, const std::string& source_name,
                                const GmshOptions& options = {});

}  // namespace vortexd::panel
