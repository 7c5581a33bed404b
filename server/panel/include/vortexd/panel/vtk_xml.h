// VTK XML output for ParaView: binary PolyData files (.vtp) and time-series collections (.pvd).
//
// Contract
// - write_vtp writes one VTK XML PolyData file (VTKFile version 1.0, byte_order LittleEndian,
//   header_type UInt64) with every array in one AppendedData block, encoding "raw": Points as
//   Float64 x 3, the cells' connectivity and offsets as Int64, cell and point arrays as Float64
//   with 1 or 3 components. ParaView, VTK's vtkXMLPolyDataReader and meshio read it.
// - Cells: polylines first, then polygons (VTK numbers a PolyData's cells verts, lines, polys,
//   strips), so a cell array holds lines.size() + polygons.size() values (times its components)
//   in that order. polygons[i][3] == -1 marks a triangle; the corners are written in the order
//   given (the right-hand-rule normal is the panel's).
// - Values are written bit for bit as given (non-finite values too: ParaView shows NaN as such).
//   Units and frames are the caller's: vortexd writes SI in the world frame W.
// - write_pvd writes a ParaView collection of datasets: one DataSet element per entry with its
//   timestep (the simulation time, s), part (the block within a time step) and name, the file
//   relative to the .pvd's directory. ParaView opens it as a time series, one block per part.
// - Files are replaced atomically (written to path + ".tmp", then renamed), so a viewer never
//   reads a half-written file; on failure the temporary file is removed and path is unchanged.
//
// Errors
// - std::invalid_argument (nothing written) when a cell refers to a missing point, a polyline
//   has fewer than 2 points, a field has components other than 1 or 3 or a number of values
//   other than its cells (or points) x components (the message names the field), or a field
//   name is empty, contains a character that XML attributes cannot hold ('<', '&', '"') or
//   repeats another of the same kind.
// - std::runtime_error naming the path when the file cannot be created, written or renamed.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "vortexd/panel/vtk.h"

namespace vortexd::panel {

/// One PolyData piece: points, polylines and polygons, with per-cell and per-point arrays.
struct PolyData {
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int>> lines;       ///< polylines: point indices, >= 2 each
  std::vector<std::array<int, 4>> polygons;  ///< 3 or 4 corners ([3] == -1: a triangle)
  std::vector<VtkField> cell_fields;         ///< lines first, then polygons
  std::vector<VtkField> point_fields;        ///< one value (or vector) per point
};

/// Writes a binary (appended raw) VTK XML PolyData file.
void write_vtp(const std::string& path, const PolyData& data);

/// One dataset of a collection.
struct PvdEntry {
  double time = 0.0;  ///< s
  int part = 0;       ///< block within a time step
  std::string name;   ///< the block's name in ParaView
  std::string file;   ///< relative to the .pvd's directory
};

/// Writes a ParaView collection (.pvd) of the entries, in the order given.
void write_pvd(const std::string& path, const std::vector<PvdEntry>& entries);

}  // namespace vortexd::panel
