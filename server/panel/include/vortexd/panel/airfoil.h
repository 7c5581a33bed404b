// Airfoil sections: NACA 4-digit generation, Selig/Lednicer .dat import, cosine re-panelling.
//
// Contract
// - Coordinates are chord-normalised and dimensionless: x from 0 at the leading edge to 1 at the
//   trailing edge, y up (towards the suction side of a positively cambered section).
// - Airfoil::points is a closed contour with a sharp trailing edge. It starts at the trailing
//   edge, runs over the upper surface to the leading edge and back along the lower surface; the
//   trailing-edge point is stored once (at index 0) and the contour closes from the last point
//   back to it. Seen with x to the right and y up the contour runs counter-clockwise.
// - "Panel layout" (the output of naca4 and resample, relied on by wing.h): for panels = 2m the
//   contour has exactly 2m points: index 0 the trailing edge, 1..m-1 the upper surface (x
//   decreasing), m the leading edge, m+1..2m-1 the lower surface (x increasing). Upper point k
//   and lower point 2m-k sit at the same cosine station x = 0.5 (1 - cos(pi (m-k) / m)) (NACA:
//   the same station of the camber line).
// - Errors: std::invalid_argument for bad arguments (digits, panel count); std::runtime_error for
//   unreadable or malformed files, naming the source and the line number.
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vortexd::panel {

struct Airfoil {
  std::string name;
  std::vector<Eigen::Vector2d> points;  ///< closed contour, TE -> upper -> LE -> lower (see above)
};

/// NACA 4-digit section "MPTT" (e.g. "0012", "2412") with a closed trailing edge: the x^4
/// thickness coefficient is -0.1036. Thickness is laid off normal to the camber line, so the
/// upper/lower points of a cambered section lie off their station in x (with fine panelling the
/// upper surface reaches slightly ahead of x = 0). `panels` must be even and >= 8: panels/2 per side, cosine
/// spacing; the result is in panel layout. Throws std::invalid_argument.
Airfoil naca4(const std::string& digits, int panels);

/// Reads a .dat coordinate file (see parse_dat). Throws std::runtime_error if it cannot be
/// opened or is malformed; the message names `path` and the line.
Airfoil read_dat(const std::string& path);

/// Parses a coordinate file. The first non-blank line is the title (becomes Airfoil::name, or
/// `source` if blank); then, auto-detected:
/// - Selig: "x y" lines from the trailing edge over the upper surface to the leading edge and
///   along the lower surface back to the trailing edge;
/// - Lednicer: a line with the two point counts ("61.0 61.0": both integral and >= 2), then the
///   upper surface leading edge -> trailing edge, then the lower surface leading edge -> trailing
///   edge (blank lines are ignored).
/// Values may be separated by blanks or commas. The result is a closed contour as described at
/// the top: the leading-edge point shared by the two Lednicer sides is kept once, consecutive
/// duplicate points are dropped, a finite-thickness trailing edge is closed at the mid-point of
/// its two points, and a clockwise contour is reversed. Points are kept as given otherwise (no
/// normalisation; see resample). Throws std::runtime_error "<source>, line N: ..." for a
/// non-numeric or non-finite value, a line without exactly two values, fewer than 5 points in
/// the file (or fewer than 4 distinct ones once closed), or point counts that do not match the
/// Lednicer header.
Airfoil parse_dat(std::istream& in, const std::string& source);

/// Re-panels a closed contour (as produced by parse_dat) to `panels` panels in panel layout.
/// The contour is split at its minimum-x point (the leading edge); each side is interpolated as
/// y(x) with a monotone piecewise-cubic Hermite interpolant (Fritsch and Carlson 1980) at cosine
/// stations. The section is normalised on the way: x is shifted so that the leading edge is at 0
/// and both coordinates are scaled so that the trailing edge is at x = 1 (y is not shifted).
/// Throws std::invalid_argument for a bad panel count, std::runtime_error for a contour with
/// fewer than 4 points, non-finite points, or a side that is not single-valued in x.
Airfoil resample(const Airfoil& raw, int panels);

/// Area enclosed by the contour (shoelace formula), in chord^2; positive for counter-clockwise.
double airfoil_area(const Airfoil& airfoil);

}  // namespace vortexd::panel
