// Wake: shedding, remeshing and geometry of the wake of one lifting surface.
//
// Contract
// - A WakeState (state.h) is a structured sheet of (rows + 1) x slots nodes in the world frame;
//   row 0 sits on the trailing edge and moves with the body, rows >= 1 are free.
// - Panel (r, s) has corners node(r, b), node(r, a), node(r + 1, a), node(r + 1, b) for
//   segment s = (a, b): it continues the upper surface, so its normal points to the suction
//   side, and its doublet strength equals the circulation of that strip at the time it was shed.
// - Shedding is governed by distance, not by step count: the Kutta row (row 0) stretches with
//   the flow; once its mean length reaches 2 * row_length it is cut into m = floor(len /
//   row_length) equal rows, the downstream m - 1 of which are frozen with the Kutta strength of
//   the last solve. Cutting a straight panel into pieces of equal strength leaves the induced
//   field unchanged, so shedding is continuous in time for any step size.
// - Far wake: beyond max_rows the two oldest rows merge into one (the shared node row is
//   dropped; strength area-weighted, which keeps the sheet's total dipole moment).
#pragma once

#include <array>
#include <vector>

#include "vortexd/panel/body.h"
#include "vortexd/panel/influence.h"
#include "vortexd/panel/state.h"

namespace vortexd::panel {

/// Corners of wake panel (row, segment).
std::array<Vector3, 4> wake_panel_corners(const WakeState& wake, const WakeTopology& topo, int row,
                                          int segment);

/// Mean length of the Kutta row over the slots (0 for a wake without rows).
double kutta_row_length(const WakeState& wake);

/// Starts a wake: rows 0 and 1 both on the trailing edge (te: one position per slot, W).
void start_wake(WakeState& wake, const WakeTopology& topo, const std::vector<Vector3>& te);

/// A flat fixed wake of one row for a steady solve: from each trailing-edge node along
/// direction[slot] (unit) for the given length.
void make_steady_wake(WakeState& wake, const WakeTopology& topo, const std::vector<Vector3>& te,
                      const std::vector<Vector3>& direction, double length);

/// Turns a steady fixed wake into rows of row_length (the last one takes the remainder, at most
/// max_rows rows). The induced field is unchanged.
void unfreeze_steady_wake(WakeState& wake, const WakeTopology& topo, double row_length,
                          int max_rows);

/// Most rows one cut of the Kutta row may make (kutta_row_length / row_length). A legitimate
/// step sheds a few rows (Solver::step refuses a dt above Solver::max_step, a kinematic travel
/// of kMaxStepTravelRows = 10000 rows); 100000 rows would already mean millions of wake nodes
/// and merged panels in one step.
inline constexpr double kMaxKuttaCutRows = 100000;

/// Number of rows floor(kutta_row_length / row_length) the Kutta row would be cut into, as a
/// double (no cast: it may be huge, infinite or NaN for an absurd step).
double kutta_cut_rows(const WakeState& wake, double row_length);

/// Cuts the Kutta row when it is at least twice row_length; returns the number of rows added.
/// Throws std::invalid_argument (wake unchanged) if it would make more than kMaxKuttaCutRows
/// rows or the count is not finite.
int cut_kutta_row(WakeState& wake, const WakeTopology& topo, double row_length);

/// What a remeshing removed and added, for the dphi/dt correction of the solver.
struct WakeChange {
  std::vector<PanelData> removed;
  std::vector<double> removed_strength;
  std::vector<PanelData> added;
  std::vector<double> added_strength;
  bool empty() const { return removed.empty() && added.empty(); }
};

/// Merges the two oldest rows while rows > max_rows (>= 2). Appends what changed to *change.
void merge_far_wake(WakeState& wake, const WakeTopology& topo, int max_rows, WakeChange* change);

}  // namespace vortexd::panel
