// BodyCache (internal header): what the engine keeps per body between solves, in the body frame.
//
// - D, S: the body's own doublet and source influence blocks (row = collocation point, column =
//   panel), exact in rigid motion, so they are reused while the body's nodes are unchanged and
//   rebuilt when its shape changes. Diagonal of D: the closed-surface identity (see
//   build_body_cache); cross-body blocks and everything involving the wake are per solve.
// - Vdl, Vdm, Vsl, Vsm: the tangential velocity influence of the body on itself (Marcov only).
// - gradient: least-squares surface-gradient weights over stencils (topology, kept across
//   rebuilds); l, m: tangent frames of the panels.
// - lu, rest_lu: block-LU preconditioner factors (preconditioner.h), built on first use.
// - table: the self blocks of a body with one deformation mode over its amplitude
//   (mode_table.h); a deformed shape of that family takes its D, S (and Marcov blocks) from it.
// Every entry is a pure function of the model, the options and the body's nodes, so results
// never depend on the cache's history. Lives in a Workspace (workspace_impl.h).
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "engine.h"
#include "mode_table.h"
#include "preconditioner.h"

namespace vortexd::panel::detail {

struct Gradient {
  std::vector<int> neighbour;           ///< body-local panel index
  std::vector<Eigen::Vector2d> weight;  ///< (l, m) components, 1/m
};

/// D, S: self blocks, row = collocation; Vdl, Vdm, Vsl, Vsm: tangential velocity influence
/// (Marcov), from SelfBlocks.
struct BodyCache : SelfBlocks {
  std::vector<std::vector<Vector3>> nodes;  ///< the geometry the cache was built for
  bool valid = false;
  std::vector<Gradient> gradient;
  /// gradient_stencils of the body: topology only, built once and kept across rebuilds.
  std::vector<std::vector<int>> stencils;
  std::vector<Vector3> l, m;           ///< body-frame tangent frames of the panels
  /// LU of D (the body's doublet block without wake): the block-Jacobi preconditioner. Built on
  /// first use; a pure function of D, so results do not depend on when it was built.
  std::shared_ptr<BlockLU> lu;
  /// True when `nodes` are the model's rest shape. A deformed body is preconditioned with the LU
  /// of its rest shape instead (rest_lu, built once, kept across rebuilds): a pure function of
  /// the model, so results stay a function of the state alone, and a body that deforms at every
  /// step (a steered kite) does not refactorise at every step. BiCGSTAB still converges to the
  /// same tolerance on the deformed matrix; only the iteration count changes.
  bool rest = true;
  std::shared_ptr<BlockLU> rest_lu;
  /// The mode table of the body (empty unless mode_table_step > 0 and the body has one mode),
  /// and, when the current blocks come from it, its entry nearest to the shape's amplitude: the
  /// LU of that entry preconditions the body instead of rest_lu.
  ModeTable table;
  std::shared_ptr<ModeTable::Entry> nearest;
};

/// The gradient stencil of each panel of body b (body-local numbering): its neighbours around
/// its nodes, not across a trailing edge. Topology only.
std::vector<std::vector<int>> gradient_stencils(const Model& model, int b);
/// Surface-gradient weights from the stencils, the body-frame panels and tangent frames (body-
/// local numbering): grad(mu)_i = sum_k weight_k (mu_{neighbour_k} - mu_i) in (l, m)
/// components; fitted on `threads` threads (the result does not depend on them).
std::vector<Gradient> gradient_weights(const std::vector<std::vector<int>>& stencils,
                                       const std::vector<PanelData>& panels,
                                       const std::vector<Vector3>& l, const std::vector<Vector3>& m,
                                       int threads);
/// The body-frame panels of body b with the given nodes (one vector per surface), in the body's
/// panel order.
std::vector<PanelData> body_panels(const Body& body,
                                   const std::vector<std::vector<Vector3>>& nodes);
/// Tangent frames of the panels: l along the first edge, projected onto the panel; m = n x l.
void tangent_frames(const std::vector<PanelData>& panels, std::vector<Vector3>& l,
                    std::vector<Vector3>& m);
/// The exact self blocks of a body made of these body-frame panels into out (Marcov blocks only
/// if the options ask for them, with the panels' tangent frames l, m).
void build_self_blocks(const Context& ctx, const Body& body, const std::vector<PanelData>& panels,
                       const std::vector<Vector3>& l, const std::vector<Vector3>& m,
                       SelfBlocks& out);
/// Builds the cache of body b for the given body-frame nodes (one vector per surface) into c,
/// keeping c.rest_lu and c.table. The self blocks come from the mode table when the options ask
/// for it and the shape is of the body's one-mode family, else they are computed exactly.
void build_body_cache(const Context& ctx, std::size_t b, std::vector<std::vector<Vector3>> nodes,
                      BodyCache& c);

/// Rebuilds the cache of every body whose nodes differ from the state's shape (or that lacks the
/// Marcov matrices the options need); reuses the others.
void update_caches(const Context& ctx, const State& state);

}  // namespace vortexd::panel::detail
