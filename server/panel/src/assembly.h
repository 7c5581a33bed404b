// Assembly (internal header): the sources and the linear system of one solve.
//
// Dirichlet condition at the collocation point (centroid, inner side) of every body panel i:
//     sum_j D_ij mu_j + sum_w D_iw mu_w = -sum_j S_ij sigma_j
// D, S: doublet and source potentials of unit strength (influence.h) at x_i; the body's own
// blocks come from its BodyCache (diagonal from the closed-surface identity), the blocks of
// other bodies are computed here. Wake: the Kutta row of each trailing-edge segment has
// strength mu_upper - mu_lower, so its doublet potential is added to the upper panel's column
// and subtracted from the lower's (the Kutta columns); every older row has a known strength and
// enters the right-hand side. Sizes: n = Model::panel_count(), global numbering.
#pragma once

#include <utility>

#include <vector>

#include <Eigen/Core>

#include "engine.h"
#include "vortexd/panel/wake.h"

namespace vortexd::panel::detail {

/// The kinematics of the panels and their source strengths.
struct Sources {
  /// v_wind - v_body(x_i) - v_deformation_i at each centroid (W, m/s): the velocity of the fluid
  /// relative to the panel without the perturbation.
  std::vector<Vector3> vkin;
  Eigen::VectorXd sigma;  ///< -n_i . vkin_i, m/s
};

Sources panel_sources(const Context& ctx, const World& world, const State& state);

/// The right-hand side of the system and what the Marcov surface velocity needs of the wake.
struct System {
  Eigen::VectorXd rhs;  ///< -S sigma - (frozen wake rows' doublet potential), n
  /// Marcov only (else empty): velocity of each Kutta-row panel k of unit strength at
  /// collocation point i, [i * kutta_list.size() + k]; and the velocity of the frozen wake rows
  /// (their strengths) at every collocation point.
  std::vector<Vector3> kutta_velocity;
  std::vector<Vector3> wake_velocity;
  /// The Kutta columns: the potential of each Kutta-row panel k of unit strength at every
  /// collocation point (n x kutta_list.size()), added to A as +column of its upper panel and
  /// -column of its lower one; with kutta_pairs (upper, lower) the low-rank part of A that the
  /// preconditioner corrects for (preconditioner.h).
  Eigen::MatrixXd kutta_columns;
  std::vector<std::pair<int, int>> kutta_pairs;
};

/// Fills the system matrix *ctx.work (n x n, resized as needed) and returns the right-hand side.
/// Needs the caches of the state's shape (update_caches).
System assemble(const Context& ctx, const World& world, const WakePanels& wake,
                const Eigen::VectorXd& sigma);

/// The right-hand side of the remesh correction: the potential at every collocation point of
/// the wake panels a remeshing removed minus that of those it added. A correction solved from
/// it takes the remeshing out of dmu/dt (solver.h).
Eigen::VectorXd remesh_rhs(const Context& ctx, const World& world, const WakeChange& remesh);

}  // namespace vortexd::panel::detail
