// Wake: shedding, remeshing and geometry of the wake of one lifting surface.
//
// Contract
// - A WakeState (state.h) is a structured sheet of (rows + 1) x slots nodes in the world frame;
//   row 0 sits on the trailing edge and moves with the body, rows >= 1 are free.
// - Panel (r, s) has corners node(r, b), node(r, a), node(r + 1, a), node(r + 1, b) for
//   segment s = (a, b): it continues the upper surface, so its normal points to the suction
//   side, and its doublet strength equals the circulation of that strip at the time it was shed.
// - Shedding is governed by distance, not by step count, and the Kutta row (row 0) always
//   spans row_length from the trailing edge once the wake is that long. Each step the flow
//   stretches it; the part beyond row_length (the sliver, U dt long) is cut off with the Kutta
//   strength of the last solve. While row 1 is shorter than row_length it is open and takes the
//   sliver in (strength averaged by area); otherwise the sliver becomes a new row (m =
//   floor(sliver / row_length) rows if it is longer than one). The Kutta row's length, and
//   with it the lag of the wake behind the trailing edge, is thus the same at every step for
//   any step size: a Kutta row stretching from row_length to 2 * row_length between cuts
//   modulated the loads with the period of the cuts (a sawtooth in CL(t)).
// - Trapezoidal shedding (Solver::step): the material of the rows one step sheds left the
//   trailing edge over the whole step, so row r of the m rows takes w_r = 1 - (r - 1/2) / m of
//   the step's own (new) Kutta strength and the rest of the last one: the solve carries w_r in
//   the Kutta columns. shed_kutta_row itself gives the new rows the last Kutta strength; the
//   step scales them by 1 - w_r before the solve. With the last strength alone the loads of a
//   lifting body carried a first-order error in dt.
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

/// What a remeshing removed and added, for the dphi/dt correction of the solver.
struct WakeChange {
  std::vector<PanelData> removed;
  std::vector<double> removed_strength;
  std::vector<PanelData> added;
  std::vector<double> added_strength;
  bool empty() const { return removed.empty() && added.empty(); }
};

/// Most rows one step may shed (the sliver / row_length). A legitimate step sheds a few rows
/// (Solver::step refuses a dt above Solver::max_step, a kinematic travel of kMaxStepTravelRows =
/// 10000 rows); 100000 rows would already mean millions of wake nodes and merged panels in one
/// step.
inline constexpr double kMaxKuttaCutRows = 100000;

/// Number of rows floor((kutta_row_length - row_length) / row_length) one shedding would make,
/// as a double (no cast: it may be huge, infinite or NaN for an absurd step).
double kutta_cut_rows(const WakeState& wake, double row_length);

/// Sheds the part of the Kutta row beyond row_length (see the contract above); returns the
/// number of rows added (0 when the sliver joined the open row 1 or the Kutta row is not yet
/// row_length long). Throws std::invalid_argument (wake unchanged) if it would make more than
/// kMaxKuttaCutRows rows or the count is not finite. The merge into the open row is a remeshing,
/// not flow: what it removed and added goes to *change (if not null) for the dphi/dt correction.
int shed_kutta_row(WakeState& wake, const WakeTopology& topo, double row_length,
                   WakeChange* change = nullptr);

/// Rows of one step each kept behind the Kutta row before shed rows are joined.
inline constexpr int kYoungWakeRows = 4;

/// Joins rows row and row + 1 into one (strength area-weighted; node row row + 1 goes) and
/// appends what changed to *change.
void merge_wake_rows(WakeState& wake, const WakeTopology& topo, int row, WakeChange* change);

/// Merges the two oldest rows while rows > max_rows (>= 2). Appends what changed to *change.
void merge_far_wake(WakeState& wake, const WakeTopology& topo, int max_rows, WakeChange* change);

}  // namespace vortexd::panel
