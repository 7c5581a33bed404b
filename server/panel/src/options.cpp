#include "vortexd/panel/options.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "vortexd/panel/format.h"

namespace vortexd::panel {

namespace {

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

template <class T>
std::string is(const char* field, T value) {
  return std::string(field) + " = " + format_number(value);
}

}  // namespace

void Options::validate() const {
  if (!(density > 0) || !std::isfinite(density))
    bad(is("density", density) + ": must be > 0 and finite");
  // Below 1e-14 BiCGSTAB in double precision stalls at its rounding floor and every solve
  // would fail (1e-300 made every Step INTERNAL): refuse it here.
  if (!(solver.tolerance >= kMinTolerance) || !(solver.tolerance < 1))
    bad(is("solver.tolerance", solver.tolerance) + ": must be in [1e-14, 1)");
  if (solver.max_iterations < 1)
    bad(is("solver.max_iterations", solver.max_iterations) + ": must be >= 1");
  if (!(solver.far_field_ratio >= 0) || !std::isfinite(solver.far_field_ratio))
    bad(is("solver.far_field_ratio", solver.far_field_ratio) +
        ": must be >= 0 and finite (0 = exact)");
  if (!(solver.wake_far_field_ratio >= 0) || !std::isfinite(solver.wake_far_field_ratio))
    bad(is("solver.wake_far_field_ratio", solver.wake_far_field_ratio) +
        ": must be >= 0 and finite (0 = solver.far_field_ratio)");
  if (!(solver.mode_table_step >= 0) || !std::isfinite(solver.mode_table_step))
    bad(is("solver.mode_table_step", solver.mode_table_step) +
        ": must be >= 0 and finite (0 = off)");
  if (solver.threads < 0) bad(is("solver.threads", solver.threads) + ": must be >= 0 (0 = all)");
  if (solver.time_order != 1 && solver.time_order != 2)
    bad(is("solver.time_order", solver.time_order) + ": must be 1 or 2");
  if (!(wake.row_length >= 0) || !std::isfinite(wake.row_length))
    bad(is("wake.row_length", wake.row_length) +
        ": must be >= 0 and finite (0 = 0.1 x mean chord)");
  if (wake.max_rows < 2) bad(is("wake.max_rows", wake.max_rows) + ": must be >= 2");
  if (!(wake.core_radius >= 0) || !std::isfinite(wake.core_radius))
    bad(is("wake.core_radius", wake.core_radius) +
        ": must be >= 0 and finite (0 = 0.25 x row_length)");
  if (!(wake.steady_length > 0) || !std::isfinite(wake.steady_length))
    bad(is("wake.steady_length", wake.steady_length) + ": must be > 0 and finite");
}

}  // namespace vortexd::panel
