// VTK output of panel meshes and per-panel results, for ParaView and other VTK readers.
//
// Contract
// - Format: legacy VTK, ASCII, "# vtk DataFile Version 3.0", DATASET POLYDATA: POINTS (double),
//   POLYGONS (one cell per panel, 3 or 4 corners, in the order given, so the right-hand-rule
//   normal of each cell is the panel normal) and, when there are fields, CELL_DATA with one
//   SCALARS (1 component, LOOKUP_TABLE default) or VECTORS (3 components) block per field, in the
//   order given. Chosen because every VTK reader, old or new, reads it.
// - Units and frames: written as given. write_vtk takes points in whatever frame the caller uses;
//   write_surface_vtk writes the surface's nodes transformed by body_to_world (world frame,
//   metres). Vector fields are written as given: transform them to the world frame first if they
//   were computed in the body frame. Field values are in the caller's units (SI by convention).
// - Numbers are written with 9 significant digits (printf "%.9g", locale-independent).
// - Non-finite values (NaN, +-inf) in points or fields cannot be read back portably, so each one
//   is written as 0. The functions return how many values were replaced, and when that count is
//   non-zero the file's title line says so ("[N non-finite values written as 0]").
// - The title is written on one line: line breaks become spaces and it is cut to 255 characters.
// - The file is replaced atomically: the data goes to path + ".tmp", which is then renamed onto
//   path, so a reader never sees a half-written file. On failure the temporary file is removed
//   and path is left as it was.
//
// Errors
// - std::invalid_argument (before anything is written) when a polygon refers to a missing point
//   or has a negative index other than [3] == -1, when a field has a number of components other
//   than 1 or 3, or a number of values other than polygons.size() * components (the message names
//   the field), or when a field name is empty, contains white space or repeats another's.
// - std::runtime_error naming the path when the file cannot be created, written or renamed.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vortexd/panel/surface.h"

namespace vortexd::panel {

/// One per-cell (per-panel) array.
struct VtkField {
  std::string name;            ///< no white space (legacy VTK names are single tokens)
  std::vector<double> values;  ///< polygons.size() * components values, interleaved (x0 y0 z0 x1 ...)
  int components = 1;          ///< 1 = scalar, 3 = vector
};

/// Writes a legacy ASCII .vtk POLYDATA file. polygons[i][3] == -1 marks a triangle. Returns the
/// number of non-finite values written as 0.
std::size_t write_vtk(const std::string& path, const std::vector<Eigen::Vector3d>& points,
                      const std::vector<std::array<int, 4>>& polygons,
                      const std::vector<VtkField>& cell_fields, const std::string& title);

/// Writes surface's panels with its nodes mapped to the world frame by body_to_world; one value
/// (or vector) per panel in each field. An empty title becomes "vortexd surface '<name>'".
/// Returns the number of non-finite values written as 0.
std::size_t write_surface_vtk(const std::string& path, const Surface& surface,
                              const Eigen::Isometry3d& body_to_world,
                              const std::vector<VtkField>& cell_fields = {},
                              const std::string& title = "");

}  // namespace vortexd::panel
