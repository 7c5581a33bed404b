// Body and Model: what is simulated (immutable once built).
//
// Contract
// - A Body groups surfaces that move together. Its surfaces' nodes are in the body frame B.
//   The pose (in State, see state.h) maps B to the world frame W: x_W = position + R(attitude) x_B.
// - Every surface must be closed (Surface::validate with require_closed): the Dirichlet
//   condition (zero perturbation potential inside) needs a closed boundary.
// - ReferenceValues define the coefficients of the body's loads (loads.h). lift_axis and
//   span_axis are body-frame unit vectors: "up" and "to the side" (the validation wing: z and y;
//   the kite of KITE.md: y_b and z_b).
// - Model is the immutable scene: bodies plus the flattened panel numbering used by the linear
//   system. Panel g of the model is panel `local` of surface `surface` of body `body`.
// - Modes (optional) are the body's known deformation modes: node positions rest + sum_k a_k
//   mode_k. They do not deform anything by themselves (the state's surface_nodes are the shape,
//   state.h); they tell the engine the family a shape comes from, so that with
//   SolverOptions::mode_table_step > 0 a body with exactly one mode has its self-influence
//   blocks interpolated in the amplitude instead of rebuilt for every shape (mode_table.h).
#pragma once

#include <string>
#include <vector>

#include "vortexd/panel/surface.h"

namespace vortexd::panel {

struct ReferenceValues {
  double area = 1.0;   ///< S_ref, m^2
  double chord = 1.0;  ///< c_ref (pitching moment), m
  double span = 1.0;   ///< b_ref (rolling and yawing moments), m
  Vector3 moment_point = Vector3::Zero();  ///< body frame, m
  Vector3 lift_axis = Vector3::UnitZ();    ///< body frame, unit
  Vector3 span_axis = Vector3::UnitY();    ///< body frame, unit, normal to lift_axis
};

/// A deformation mode: a body-frame displacement per node of every surface, m per unit
/// amplitude ([surface][node], the surfaces' node order).
struct Mode {
  std::string name;
  std::vector<std::vector<Vector3>> displacement;
};

struct Body {
  std::string name;
  std::vector<Surface> surfaces;
  ReferenceValues reference;
  std::vector<Mode> modes;  ///< optional; Model checks their sizes and that they are finite
};

/// Where panel g of the model lives.
struct PanelRef {
  int body = 0;
  int surface = 0;
  int local = 0;
};

/// The wake topology of one lifting surface: its trailing-edge segments mapped onto "slots"
/// (distinct trailing-edge nodes), so that neighbouring wake strips share wake nodes.
struct WakeTopology {
  int body = 0;
  int surface = 0;
  std::vector<int> slot_node;            ///< slot -> surface node index
  std::vector<std::array<int, 2>> segment_slots;  ///< segment -> (slot of node_a, slot of node_b)
  std::vector<int> upper_panel;          ///< segment -> global panel index
  std::vector<int> lower_panel;          ///< segment -> global panel index
  double mean_chord = 0.0;               ///< wetted area / (2 * trailing-edge length), m
};

class Model {
 public:
  /// Validates every surface (closed, well-formed) and builds the numbering.
  /// Throws GeometryError with the body and surface named.
  explicit Model(std::vector<Body> bodies);

  const std::vector<Body>& bodies() const { return bodies_; }
  int panel_count() const { return static_cast<int>(refs_.size()); }
  const PanelRef& panel_ref(int g) const { return refs_[g]; }
  /// First global panel index of (body, surface).
  int offset(int body, int surface) const { return offsets_[body][surface]; }
  /// Global panel range [begin, end) of a body.
  int body_begin(int body) const { return offsets_[body].front(); }
  int body_end(int body) const { return body_end_[body]; }
  const std::vector<WakeTopology>& wakes() const { return wakes_; }

 private:
  std::vector<Body> bodies_;
  std::vector<PanelRef> refs_;
  std::vector<std::vector<int>> offsets_;
  std::vector<int> body_end_;
  std::vector<WakeTopology> wakes_;
};

}  // namespace vortexd::panel
