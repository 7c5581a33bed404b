#include "vortexd/panel/wake.h"

#include "vortexd/panel/format.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vortexd::panel {

std::array<Vector3, 4> wake_panel_corners(const WakeState& wake, const WakeTopology& topo, int row,
                                          int segment) {
  const auto [a, b] = topo.segment_slots[segment];
  return {wake.node(row, b), wake.node(row, a), wake.node(row + 1, a), wake.node(row + 1, b)};
}

double kutta_row_length(const WakeState& wake) {
  if (wake.rows() < 1) return 0.0;
  double sum = 0.0;
  for (int k = 0; k < wake.slots; ++k) sum += (wake.node(1, k) - wake.node(0, k)).norm();
  return sum / wake.slots;
}

void start_wake(WakeState& wake, const WakeTopology& topo, const std::vector<Vector3>& te) {
  wake.slots = static_cast<int>(te.size());
  wake.nodes = te;
  wake.nodes.insert(wake.nodes.end(), te.begin(), te.end());
  wake.strength.assign(topo.segment_slots.size(), 0.0);
  wake.steady = false;
}

void make_steady_wake(WakeState& wake, const WakeTopology& topo, const std::vector<Vector3>& te,
                      const std::vector<Vector3>& direction, double length) {
  std::vector<double> strength = wake.strength;
  strength.resize(topo.segment_slots.size(), 0.0);
  wake.slots = static_cast<int>(te.size());
  wake.nodes = te;
  for (std::size_t k = 0; k < te.size(); ++k) wake.nodes.push_back(te[k] + length * direction[k]);
  wake.strength = std::move(strength);
  wake.steady = true;
}

void unfreeze_steady_wake(WakeState& wake, const WakeTopology& topo, double row_length,
                          int max_rows) {
  if (!wake.steady) return;
  wake.steady = false;
  if (wake.rows() != 1) return;
  const double length = kutta_row_length(wake);
  // Clamp in double before the cast: length / row_length may exceed INT_MAX.
  const int rows = static_cast<int>(
      std::clamp(std::floor(length / row_length), 1.0, static_cast<double>(std::max(max_rows, 1))));
  if (rows == 1) return;
  const int S = wake.slots;
  std::vector<Vector3> first(wake.nodes.begin(), wake.nodes.begin() + S);
  std::vector<Vector3> dir(S);
  for (int k = 0; k < S; ++k) dir[k] = (wake.node(1, k) - wake.node(0, k)) / length;
  std::vector<Vector3> nodes;
  nodes.reserve(static_cast<std::size_t>(rows + 1) * S);
  for (int r = 0; r <= rows; ++r) {
    // Rows of row_length, the last one reaching the original far edge.
    const double d = r < rows ? r * row_length : length;
    for (int k = 0; k < S; ++k)
      nodes.push_back(r < rows ? Vector3(first[k] + d * dir[k]) : wake.node(1, k));
  }
  const std::vector<double> kutta(wake.strength.begin(),
                                  wake.strength.begin() + topo.segment_slots.size());
  wake.nodes = std::move(nodes);
  wake.strength.clear();
  for (int r = 0; r < rows; ++r) wake.strength.insert(wake.strength.end(), kutta.begin(), kutta.end());
}

double kutta_cut_rows(const WakeState& wake, double row_length) {
  return std::floor((kutta_row_length(wake) - row_length) / row_length);
}

namespace {

double row_length_at(const WakeState& wake, int row) {
  double sum = 0.0;
  for (int k = 0; k < wake.slots; ++k) sum += (wake.node(row + 1, k) - wake.node(row, k)).norm();
  return sum / wake.slots;
}

}  // namespace

void merge_wake_rows(WakeState& wake, const WakeTopology& topo, int row, WakeChange* change) {
  const int S = wake.slots;
  const int nseg = static_cast<int>(topo.segment_slots.size());
  for (int s = 0; s < nseg; ++s) {
    const auto c1 = wake_panel_corners(wake, topo, row, s);
    const auto c2 = wake_panel_corners(wake, topo, row + 1, s);
    const PanelData p1 = make_panel(c1, 4), p2 = make_panel(c2, 4);
    double& m1 = wake.strength[static_cast<std::size_t>(row) * nseg + s];
    const double m2 = wake.strength[static_cast<std::size_t>(row + 1) * nseg + s];
    const double area = p1.area + p2.area;
    const double m = area > 0 ? (m1 * p1.area + m2 * p2.area) / area : 0.5 * (m1 + m2);
    if (change) {
      change->removed.push_back(p1);
      change->removed_strength.push_back(m1);
      change->removed.push_back(p2);
      change->removed_strength.push_back(m2);
      change->added.push_back(make_panel({c1[0], c1[1], c2[2], c2[3]}, 4));
      change->added_strength.push_back(m);
    }
    m1 = m;
  }
  wake.strength.erase(wake.strength.begin() + static_cast<std::ptrdiff_t>(row + 1) * nseg,
                      wake.strength.begin() + static_cast<std::ptrdiff_t>(row + 2) * nseg);
  wake.nodes.erase(wake.nodes.begin() + static_cast<std::ptrdiff_t>(row + 1) * S,
                   wake.nodes.begin() + static_cast<std::ptrdiff_t>(row + 2) * S);
}

int shed_kutta_row(WakeState& wake, const WakeTopology& topo, double row_length,
                   WakeChange* change) {
  const double length = kutta_row_length(wake);
  if (!(length > row_length)) return 0;
  const double rows = std::floor((length - row_length) / row_length);
  if (!(rows <= kMaxKuttaCutRows)) {  // also NaN / inf; checked before the cast to int
    throw std::invalid_argument("shed_kutta_row: the Kutta row (" + format_number(length) +
                                " m) would shed " + format_number(rows) + " rows of " +
                                format_number(row_length) + " m, more than " +
                                format_number(kMaxKuttaCutRows));
  }
  const int S = wake.slots;
  const std::size_t nseg = topo.segment_slots.size();
  // The sliver beyond row_length becomes max(m, 1) rows of the last Kutta strength.
  const int added = std::max(static_cast<int>(rows), 1);
  const double f = row_length / length;
  std::vector<Vector3> inserted;
  inserted.reserve(static_cast<std::size_t>(added) * S);
  for (int j = 0; j < added; ++j) {
    const double g = f + (1.0 - f) * static_cast<double>(j) / added;
    for (int k = 0; k < S; ++k)
      inserted.push_back(wake.node(0, k) + g * (wake.node(1, k) - wake.node(0, k)));
  }
  wake.nodes.insert(wake.nodes.begin() + S, inserted.begin(), inserted.end());
  const std::vector<double> kutta(wake.strength.begin(), wake.strength.begin() + nseg);
  for (int j = 0; j < added; ++j)
    wake.strength.insert(wake.strength.begin() + nseg, kutta.begin(), kutta.end());
  // Behind the young rows, the first two short rows join while together at most row_length.
  const int r = std::max(kYoungWakeRows, added) + 1;
  if (wake.rows() > r + 1) {
    const double a = row_length_at(wake, r), b = row_length_at(wake, r + 1);
    if (a + b <= row_length * (1.0 + 1e-9)) merge_wake_rows(wake, topo, r, change);
  }
  return added;
}

void merge_far_wake(WakeState& wake, const WakeTopology& topo, int max_rows, WakeChange* change) {
  // Panel rows merge; node row R-1 goes.
  while (wake.rows() > std::max(max_rows, 2)) merge_wake_rows(wake, topo, wake.rows() - 2, change);
}

}  // namespace vortexd::panel
