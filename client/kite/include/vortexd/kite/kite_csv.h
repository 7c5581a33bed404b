// kite.csv, vortexd-kite's flight log: one header line of column names, then one row per
// accepted step (a Sample, cosimulation.h), comma-separated, "\n"-terminated.
//
// Contract
// - The columns are csv_columns(), in that order; the header line and every row are written
//   from that one table, so they cannot disagree. Names and order are those plot_kite.py and
//   the README read: t,h,rejections,x,y,z,vx,vy,vz,speed,elevation_deg,... (32 columns).
// - Values: SI units in the world frame of KITE.md except where the name ends in _deg
//   (degrees); each column's unit is in CsvColumn::unit. Counts (rejections, iterations) are
//   written as integers, everything else with the stream's floating-point format: vortexd-kite
//   sets precision kCsvPrecision (9 significant digits, the default float field).
// - Nothing here throws (stream errors are the stream's state).
#pragma once

#include <ostream>
#include <span>

#include "vortexd/kite/cosimulation.h"

namespace vortexd::kite {

struct CsvColumn {
  const char* name;                  ///< header text
  const char* unit;                  ///< "m", "m/s", "deg", "1" (dimensionless), ...
  double (*value)(const Sample& s);  ///< the value written for s
  bool integer = false;              ///< written as an integer (a count)
};

/// The columns of kite.csv, in order.
std::span<const CsvColumn> csv_columns();

inline constexpr int kCsvPrecision = 9;

/// The header line (names, with the trailing "\n").
void write_csv_header(std::ostream& os);
/// One row for s (with the trailing "\n"), in the stream's format.
void write_csv_row(std::ostream& os, const Sample& s);

}  // namespace vortexd::kite
