// Workspace: the mutable part of the engine, owned by the caller (as Pinocchio's Data or
// Drake's Context next to an immutable Model or System).
//
// Contract
// - A Workspace holds the per-body influence caches (the body-on-body doublet and source blocks,
//   gradient weights, block-LU preconditioner factors; solver.h) and the work arrays of the
//   linear system of one Model. Solver's solve_steady, step and flow_velocity read and write it;
//   nothing else does. A Solver holds no mutable state of its own.
// - Built for one Model (Solver::make_workspace(), Workspace(solver) or Workspace(model)); a
//   Solver refuses a Workspace of another Model object with std::invalid_argument. Any Solver of
//   the same Model may use it: caches built with other options (far_field_ratio, surface
//   velocity) are rebuilt, never reused.
// - Results never depend on a workspace's history: every cache entry is a pure function of the
//   model, the options and the state's shape, so a fresh Workspace and one that has served any
//   sequence of calls give bit-identical results for the same (Solver, State).
// - Threading: a Workspace is used by one thread at a time (it is not synchronised). One Solver
//   may serve many threads at once, each with a Workspace of its own.
// - Movable, not copyable. A moved-from Workspace is empty: using it throws
//   std::invalid_argument. Memory: about 4 n_b^2 doubles per body of n_b panels (four more for
//   Marcov) plus n^2 for the system matrix, n the model's panel count; a body with a mode table
//   (SolverOptions::mode_table_step) up to 256 MiB more (mode_table.h). memory_bytes() counts it.
#pragma once

#include <cstddef>
#include <memory>

#include "vortexd/panel/body.h"

namespace vortexd::panel {

class Solver;
namespace detail {
struct WorkspaceImpl;  // src/workspace_impl.h
}  // namespace detail

class Workspace {
 public:
  /// Empty caches for `model`. Throws std::invalid_argument if model is null.
  explicit Workspace(std::shared_ptr<const Model> model);
  /// Empty caches for the solver's model.
  explicit Workspace(const Solver& solver);
  ~Workspace();
  Workspace(Workspace&&) noexcept;
  Workspace& operator=(Workspace&&) noexcept;
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  /// The model this workspace was built for (nullptr once moved from).
  const Model* model() const;
  /// Bytes held by the caches' matrices (self blocks, preconditioner factors, mode tables) and
  /// the system matrix; 0 once moved from.
  std::size_t memory_bytes() const;

 private:
  friend class Solver;
  std::unique_ptr<detail::WorkspaceImpl> impl_;
};

}  // namespace vortexd::panel
