// State: everything of a simulation that changes in time, as one copyable value.
//
// Contract
// - Copying a State and handing the copy back to the same Solver reproduces every later result
//   bit for bit: rollback is `state = saved`. Nothing that changes in time lives elsewhere (the
//   caches of a Workspace are pure functions of the model, the options and the geometry, and
//   are checked against it). Solver::check lists what a valid State must hold.
// - Frames: poses map body frame B to world frame W (x_W = position + R(attitude) x_B).
//   Linear velocity is that of the body-frame origin, angular velocity is in W; both in SI.
//   The wind (freestream) is uniform, in W.
// - Deformation: the shape (surface_nodes) and its rate (surface_node_velocities) are given by
//   the caller at each instant; a step moves bodies rigidly but does not integrate the shape.
//   A panel moves with the rigid-body velocity at its centroid plus R times the mean of its
//   corner nodes' deformation velocities, in the source term (normal wash) and in the pressure.
//   A rate without a matching shape change is the transpiration (small-motion) approximation.
// - Per-panel arrays are indexed by the model's global panel numbering (body.h) and have
//   Model::panel_count() entries once a solve has run (empty before).
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vortexd::panel {

using Vector3 = Eigen::Vector3d;

struct Pose {
  Vector3 position = Vector3::Zero();
  Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();  ///< unit quaternion, B -> W
  Eigen::Isometry3d transform() const {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = attitude.toRotationMatrix();
    t.translation() = position;
    return t;
  }
};

struct BodyState {
  Pose pose;
  Vector3 velocity = Vector3::Zero();          ///< of the body origin, W, m/s
  Vector3 angular_velocity = Vector3::Zero();  ///< W, rad/s
  /// Deformed node positions per surface (body frame); empty means the model's rest shape.
  std::vector<std::vector<Vector3>> surface_nodes;
  /// Deformation velocity of every node per surface, d(surface_nodes)/dt in B, m/s (relative to
  /// the body frame; the rigid motion comes on top); empty means zero.
  std::vector<std::vector<Vector3>> surface_node_velocities;
};

/// The wake of one lifting surface (index matches Model::wakes()).
/// Nodes form (rows + 1) x slots: row 0 is the trailing edge itself, row r >= 1 are free nodes.
/// Panel (r, s) spans node rows r and r + 1 along segment s; row 0 is the Kutta row, whose
/// strength follows the trailing-edge doublet jump (mu_upper - mu_lower) of the latest solve.
struct WakeState {
  int slots = 0;
  std::vector<Vector3> nodes;     ///< (rows + 1) * slots, W
  std::vector<double> strength;   ///< rows * segments, doublet strength (= circulation), m^2/s
  /// True for the single-row fixed wake of a steady solve: it is rebuilt on every solve and
  /// cut into free rows when an unsteady step follows.
  bool steady = false;
  int rows() const { return slots == 0 ? 0 : static_cast<int>(nodes.size()) / slots - 1; }
  Vector3& node(int row, int slot) { return nodes[static_cast<std::size_t>(row) * slots + slot]; }
  const Vector3& node(int row, int slot) const {
    return nodes[static_cast<std::size_t>(row) * slots + slot];
  }
};

struct State {
  double time = 0.0;    ///< s
  long step_index = 0;  ///< number of unsteady steps taken (a session also counts its steady ones)
  Vector3 wind = Vector3::Zero();  ///< freestream velocity, W, m/s
  std::vector<BodyState> bodies;
  std::vector<WakeState> wakes;

  // Results of the latest solve (inputs of the next step's dphi/dt and wake convection).
  bool solved = false;
  Eigen::VectorXd doublet;   ///< mu per panel (= perturbation potential outside), m^2/s
  Eigen::VectorXd source;    ///< sigma per panel, m/s
  Eigen::VectorXd dphi_dt;   ///< body-fixed time derivative of mu, m^2/s^2 (0 for steady)
  /// History of the second-order dphi/dt (SolverOptions::time_order): the doublets of the solve
  /// before the latest one, carried onto the latest wake (the remeshing correction of the
  /// latest step applied), and the step between those two solves, s. Empty and 0 after a
  /// steady solve or a first step.
  Eigen::VectorXd previous_doublet;
  double previous_dt = 0.0;
  Eigen::VectorXd pressure;  ///< p - p_inf per panel, Pa
  std::vector<Vector3> surface_velocity;  ///< fluid velocity relative to the panel, W, m/s
};

}  // namespace vortexd::panel
