// WorkspaceImpl (internal header): what a Workspace holds (workspace.h).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "body_cache.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/workspace.h"

namespace vortexd::panel::detail {

struct WorkspaceImpl {
  std::shared_ptr<const Model> model;
  std::vector<BodyCache> cache;  ///< one per body
  Eigen::MatrixXd work;          ///< the system matrix, kept between solves
  /// The options the caches were built with (far_field_ratio, surface_velocity, mode_table_step);
  /// caches built with others are dropped before use (Solver::open).
  double far_field_ratio = 0.0;
  SurfaceVelocity surface_velocity = SurfaceVelocity::kMaskew;
  double mode_table_step = 0.0;
  bool built = false;  ///< false until a Solver has used the caches
};

}  // namespace vortexd::panel::detail
