// ParaView time series of a session: one set of binary VTK XML PolyData files per frame and a
// .pvd collection that ParaView opens as a time series (server/panel's vtk_xml.h writes them).
//
// Contract
// - VtkSeries(dir, name) creates dir. add(fields, lines) writes frame k (k = 0, 1, ...) as
//   <name>_<k>_<part>.vtp, one file per part, and rewrites <dir>/<name>.pvd (atomically) with
//   every frame so far, each at its simulation time fields.time (s): the collection is valid
//   after every frame, also when the run stops early.
// - Parts, in this order, with their names in ParaView:
//   - each body's surface ("<body>"), panels as polygons in the world frame W (m), cell arrays
//     Cp, pressure (p - p_inf, Pa), doublet (mu, m^2/s), source (sigma, m/s) and velocity (the
//     fluid velocity relative to the panel, m/s, 3 components);
//   - each body's wake ("<body> wake", once it has rows), its panels with the cell array
//     doublet (m^2/s; the strength, = circulation);
//   - each extra polyline ("<name>", e.g. the tether), one line cell per segment with its cell
//     arrays (e.g. tension, N).
//   The parts of a frame are numbered in that order; a part that is missing in a frame (a wake
//   before the first step) keeps the numbers of the others unchanged only when it is the last:
//   give the same bodies and lines in every frame.
// - Errors: std::runtime_error naming the path (a file or the directory cannot be written),
//   std::invalid_argument for inconsistent fields (a wake whose sizes disagree, a polyline
//   field of the wrong size).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "vortexd/client/client.h"
#include "vortexd/panel/vtk_xml.h"

namespace vortexd::client {

/// An extra polyline of a frame (W, m) with one value per segment in each field.
struct Polyline {
  std::string name;
  std::vector<Eigen::Vector3d> points;
  std::vector<panel::VtkField> segment_fields;  ///< points.size() - 1 values (x components)
};

class VtkSeries {
 public:
  explicit VtkSeries(std::string dir, std::string name = "session");

  /// Writes one frame at fields.time and the collection so far; returns the frame's index.
  int add(const Fields& fields, const std::vector<Polyline>& lines = {});

  int frames() const { return frames_; }
  std::string pvd_path() const { return dir_ + "/" + name_ + ".pvd"; }

 private:
  std::string dir_, name_;
  int frames_ = 0;
  std::vector<panel::PvdEntry> entries_;
};

}  // namespace vortexd::client
