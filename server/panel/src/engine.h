// Engine internals shared by the phases of a solve (internal header, not installed).
//
// The engine is free functions over (model, options, workspace caches, state), each phase in a
// file of its own:
//   body_cache.*        per-body influence blocks, gradient weights, tangent frames
//   mode_table.*        the self blocks of a one-mode body, interpolated in its amplitude
//   assembly.*          sources, system matrix and right-hand side, remesh correction rhs
//   doublet_tree.*      the frozen wake's potential at the collocation points (multipoles)
//   preconditioner.*    the block-LU preconditioner of BiCGSTAB, with its Kutta correction
//   linear_solve.*      the BiCGSTAB / dense-LU solve (SolveSummary)
//   surface_pressure.*  surface velocity, dmu/dt and pressure
//   solver.cpp          Solver: checks, solve_steady, step, flow_velocity
// This header holds what every phase reads: the Context of a call, the world geometry of the
// panels and the flattened wake of one solve. Frames and units as in solver.h (W, SI).
#pragma once

#include <chrono>
#include <vector>

#include <Eigen/Core>

#include "vortexd/panel/body.h"
#include "vortexd/panel/influence.h"
#include "vortexd/panel/options.h"
#include "vortexd/panel/state.h"
#include "velocity_field.h"

namespace vortexd::panel::detail {

struct BodyCache;  // body_cache.h

/// One call of the engine: the model and options (immutable, shared) and the caller's caches and
/// work matrix (the Workspace, used by this call only).
struct Context {
  const Model& model;
  const Options& options;
  std::vector<BodyCache>& cache;  ///< one per body
  int threads;                    ///< worker threads of the parallel loops (>= 1)
  Eigen::MatrixXd* work;          ///< the system matrix, kept between solves
};

/// options.solver.threads, or every core for 0.
int thread_count(const Options& options);

/// Holds the calling thread's OpenMP thread limit (omp_get_max_threads) at `threads` for its
/// lifetime and restores it after. Eigen threads its own matrix products over that limit when
/// they run outside our parallel loops: unbounded, a one-thread solve ran Eigen's products on
/// every core with busy-waiting workers (the kite on one solver thread: 8x slower). The limit is
/// per calling thread, so concurrent sessions do not see each other's.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  ~ThreadLimit();
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  int saved_;
};

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0);

/// Resizes m (a no-op at the same size) and asks for transparent huge pages before the first
/// touch. Advisory: a refusal changes nothing but speed.
void resize_huge(Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols);

/// The body-frame nodes of surface s: the state's deformed shape or the model's rest shape.
const std::vector<Vector3>& surface_nodes(const Body& body, const BodyState& bs, int s);

/// Panel i of a surface with the given nodes, mapped by t.
PanelData panel_of(const Surface& surface, const std::vector<Vector3>& nodes, int i,
                   const Eigen::Isometry3d& t);

// Inline: tiny, and called per panel from several phase files.

/// Rigid-body velocity of the point x (W) of a body, m/s.
inline Vector3 body_point_velocity(const BodyState& bs, const Vector3& x) {
  return bs.velocity + bs.angular_velocity.cross(x - bs.pose.position);
}

/// B -> W with the attitude normalised.
inline Eigen::Isometry3d body_transform(const BodyState& bs) {
  Pose p = bs.pose;
  p.attitude.normalize();
  return p.transform();
}

/// Effective row length of a wake, m: options.wake.row_length, or 0.1 x the surface's mean
/// chord for 0. The one place this default is applied.
double row_length(const Options& options, const WakeTopology& topo);

/// Vortex core of a wake, m: options.wake.core_radius, or 0.25 x row_length for 0.
double core_radius(const Options& options, const WakeTopology& topo);

/// The largest core radius of the model's wakes (0 without wakes): the core of body panels
/// evaluated at wake nodes.
double default_core(const Context& ctx);

/// World positions of a wake's trailing-edge slots.
std::vector<Vector3> trailing_edge_positions(const Context& ctx, const State& state,
                                             const WakeTopology& topo);

/// Every body panel in W (global numbering), its tangent frame and body.
struct World {
  std::vector<PanelData> panels;
  std::vector<Vector3> l, m;  ///< panel tangents: the cache's body-frame frames, rotated
  std::vector<int> body_of;
  std::vector<Eigen::Isometry3d> transform;  ///< per body
};

/// Needs the caches of the state's shape (update_caches) for the tangent frames.
World build_world(const Context& ctx, const State& state);

/// All wake panels of a state, flattened, with strengths and a flag for the Kutta row.
struct WakePanels {
  std::vector<PanelData> panels;
  std::vector<double> strength;
  std::vector<double> core;
  std::vector<int> kutta;  ///< -1 for frozen rows; else index into kutta_list
  struct Kutta {
    int upper, lower;  ///< global panel indices of the trailing-edge pair
  };
  std::vector<Kutta> kutta_list;
  /// The layout of each started wake in `panels`: rows x segments from `first` on, row-major
  /// (panel first + r * segments + s); row 0 is the Kutta row.
  struct Grid {
    int first, rows, segments;
  };
  std::vector<Grid> grids;
  /// Rows shed by this step (trapezoidal shedding, shed_weight): panel `panel` carries `weight`
  /// x this solve's Kutta strength of kutta_list[kutta] on top of its frozen strength.
  struct Implicit {
    int panel, kutta;
    double weight;
  };
  std::vector<Implicit> implicit;
};

/// The share of this step's Kutta strength in shed row r (1 = next to the Kutta row) of the m
/// rows a step shed: 1 - (r - 1/2) / m, the material's mean time across the step (the older
/// share is the last solve's Kutta strength).
double shed_weight(int r, int m);

/// The wake panels of the state. shed_rows (one count per wake, or null): rows 1 .. count of
/// that wake were shed by this step and are partly implicit (WakePanels::implicit).
WakePanels collect_wake(const Context& ctx, const State& state,
                        const std::vector<int>* shed_rows = nullptr);

/// The induced velocity field of bodies and wake (velocity_field.h). Body panels use body_core
/// (the wake core when evaluated at wake nodes, so that nodes at a trailing edge stay finite).
VelocityField induced_field(const World& world, const State& state, const WakePanels& wake,
                            double far_field_ratio, double body_core);

/// The deformation velocity of every panel (W, m/s): R_b times the mean of its corner nodes'
/// surface_node_velocities. Empty when no body has any.
std::vector<Vector3> deformation_velocity(const Context& ctx, const World& world,
                                          const State& state);

}  // namespace vortexd::panel::detail
