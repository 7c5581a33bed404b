#include "vortexd/panel/solver.h"

#include <omp.h>
#include <sys/mman.h>

#include <Eigen/Dense>
#include <Eigen/IterativeLinearSolvers>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vortexd/panel/influence.h"
#include "vortexd/panel/wake.h"
#include "velocity_field.h"

namespace vortexd::panel {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

void Options::validate() const {
  if (!(density > 0) || !std::isfinite(density)) bad("density = " + num(density) + ": must be > 0");
  if (!(solver.tolerance > 0) || !(solver.tolerance < 1))
    bad("solver.tolerance = " + num(solver.tolerance) + ": must be in (0, 1)");
  if (solver.max_iterations < 1)
    bad("solver.max_iterations = " + num(solver.max_iterations) + ": must be >= 1");
  if (!(solver.far_field_ratio >= 0) || !std::isfinite(solver.far_field_ratio))
    bad("solver.far_field_ratio = " + num(solver.far_field_ratio) + ": must be >= 0 (0 = exact)");
  if (solver.threads < 0) bad("solver.threads = " + num(solver.threads) + ": must be >= 0 (0 = all)");
  if (!(wake.row_length >= 0) || !std::isfinite(wake.row_length))
    bad("wake.row_length = " + num(wake.row_length) + ": must be >= 0 (0 = automatic)");
  if (wake.max_rows < 2) bad("wake.max_rows = " + num(wake.max_rows) + ": must be >= 2");
  if (!(wake.core_radius >= 0) || !std::isfinite(wake.core_radius))
    bad("wake.core_radius = " + num(wake.core_radius) + ": must be >= 0 (0 = automatic)");
  if (!(wake.steady_length > 0) || !std::isfinite(wake.steady_length))
    bad("wake.steady_length = " + num(wake.steady_length) + ": must be > 0");
}

// ---------------------------------------------------------------------------------------------
// Per-solve world geometry and per-body caches.

namespace {

// Dense N x N blocks are large (14 MB at 1300 panels); ask for transparent huge pages before
// their first touch, which cuts the page-fault cost of building them several-fold (the kernel's
// THP mode is "madvise" on Debian). Advisory: a refusal changes nothing but speed.
void resize_huge(Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() == rows && m.cols() == cols) return;
  m.resize(rows, cols);
  constexpr std::uintptr_t kHuge = 2u << 20;
  const auto begin = reinterpret_cast<std::uintptr_t>(m.data());
  const auto end = begin + static_cast<std::uintptr_t>(m.size()) * sizeof(double);
  const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1), last = end & ~(kHuge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

// In-place LU on storage of our own (so that it can be given huge pages too).
struct BlockLU {
  Eigen::MatrixXd storage;
  std::unique_ptr<Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>>> lu;
};

struct Gradient {
  std::vector<int> neighbour;             // body-local panel index
  std::vector<Eigen::Vector2d> weight;    // (l, m) components, 1/m
};

struct World {
  std::vector<PanelData> panels;  // global numbering
  std::vector<Vector3> l, m;      // panel tangents
  std::vector<int> body_of;
  std::vector<Eigen::Isometry3d> transform;  // per body
};

struct BodyCache {
  std::vector<std::vector<Vector3>> nodes;  // the geometry the cache was built for
  bool valid = false;
  Eigen::MatrixXd D, S;                     // self blocks, row = collocation
  Eigen::MatrixXd Vdl, Vdm, Vsl, Vsm;       // tangential velocity influence (Marcov)
  std::vector<Gradient> gradient;
  std::vector<Vector3> l, m;                // body-frame tangent frames of the panels
  // LU of D (the body's doublet block without wake): the block-Jacobi preconditioner. Built on
  // first use; a pure function of D, so results do not depend on when it was built.
  std::shared_ptr<BlockLU> lu;
  // True when `nodes` are the model's rest shape. A deformed body is preconditioned with the LU
  // of its rest shape instead (rest_lu, built once, kept across rebuilds): a pure function of
  // the model, so results stay a function of the state alone, and a body that deforms at every
  // step (a steered kite) does not refactorise at every step. BiCGSTAB still converges to the
  // same tolerance on the deformed matrix; only the iteration count changes.
  bool rest = true;
  std::shared_ptr<BlockLU> rest_lu;
};

// Block-Jacobi preconditioner for Eigen's BiCGSTAB: each body's cached LU. With one body the
// system differs from its block only by the Kutta columns (low rank), so BiCGSTAB converges in a
// handful of iterations instead of ~50 with the diagonal preconditioner.
class BlockLUPreconditioner {
 public:
  struct Block {
    int begin = 0, size = 0;
    const Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>>* lu = nullptr;
  };
  BlockLUPreconditioner() = default;
  template <class M>
  BlockLUPreconditioner& analyzePattern(const M&) { return *this; }
  template <class M>
  BlockLUPreconditioner& factorize(const M&) { return *this; }
  template <class M>
  BlockLUPreconditioner& compute(const M&) { return *this; }
  void set_blocks(std::vector<Block> blocks) { blocks_ = std::move(blocks); }
  template <class Rhs>
  Eigen::VectorXd solve(const Eigen::MatrixBase<Rhs>& b) const {
    Eigen::VectorXd x(b.size());
    for (const Block& blk : blocks_) x.segment(blk.begin, blk.size) = blk.lu->solve(b.segment(blk.begin, blk.size));
    return x;
  }
  Eigen::ComputationInfo info() const { return Eigen::Success; }

 private:
  std::vector<Block> blocks_;
};

const std::vector<Vector3>& surface_nodes(const Body& body, const BodyState& bs, int s) {
  if (!bs.surface_nodes.empty()) return bs.surface_nodes[s];
  return body.surfaces[s].nodes();
}

PanelData panel_of(const Surface& surface, const std::vector<Vector3>& nodes, int i,
                   const Eigen::Isometry3d& t) {
  const auto& p = surface.panels()[i];
  const int c = p[3] < 0 ? 3 : 4;
  std::array<Vector3, 4> corners;
  for (int k = 0; k < c; ++k) corners[k] = t * nodes[p[k]];
  if (c == 3) corners[3] = corners[2];
  return make_panel(corners, c);
}

int thread_count(const Options& o) {
  return o.solver.threads > 0 ? o.solver.threads : std::max(1, omp_get_num_procs());
}

}  // namespace

struct Solver::Impl {
  std::vector<BodyCache> cache;
  Eigen::MatrixXd work;  // the system matrix, kept between solves (no reallocation)
};

Solver::Solver(std::shared_ptr<const Model> model, Options options)
    : model_(std::move(model)), options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  if (!model_) bad("model is null");
  options_.validate();
  impl_->cache.resize(model_->bodies().size());
}

Solver::~Solver() = default;
Solver::Solver(Solver&&) noexcept = default;
Solver& Solver::operator=(Solver&&) noexcept = default;

State Solver::initial_state() const {
  State s;
  s.bodies.resize(model_->bodies().size());
  s.wakes.resize(model_->wakes().size());
  return s;
}

void Solver::check(const State& state) const {
  const auto& bodies = model_->bodies();
  if (state.bodies.size() != bodies.size())
    bad("state.bodies: expected " + num(bodies.size()) + " bodies, got " + num(state.bodies.size()));
  if (!state.wakes.empty() && state.wakes.size() != model_->wakes().size())
    bad("state.wakes: expected " + num(model_->wakes().size()) + " wakes, got " +
        num(state.wakes.size()));
  if (!std::isfinite(state.time)) bad("state.time is not finite");
  if (!state.wind.allFinite()) bad("state.wind is not finite");
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const BodyState& bs = state.bodies[b];
    const std::string name = "state.bodies[" + num(b) + "] ('" + bodies[b].name + "')";
    if (!bs.pose.position.allFinite()) bad(name + ".pose.position is not finite");
    const double qn = bs.pose.attitude.coeffs().norm();
    if (!bs.pose.attitude.coeffs().allFinite() || !(qn > 1e-6))
      bad(name + ".pose.attitude is not a normalisable quaternion (norm " + num(qn) + ")");
    if (!bs.velocity.allFinite()) bad(name + ".velocity is not finite");
    if (!bs.angular_velocity.allFinite()) bad(name + ".angular_velocity is not finite");
    // Per-node arrays (shape, deformation velocity): empty, or one finite vector per node.
    auto check_per_node = [&](const std::vector<std::vector<Vector3>>& per_surface, const std::string& field) {
      if (per_surface.empty()) return;
      if (per_surface.size() != bodies[b].surfaces.size())
        bad(field + ": expected " + num(bodies[b].surfaces.size()) + " surfaces, got " +
            num(per_surface.size()));
      for (std::size_t s = 0; s < per_surface.size(); ++s) {
        if (per_surface[s].size() != bodies[b].surfaces[s].node_count())
          bad(field + "[" + num(s) + "]: expected " + num(bodies[b].surfaces[s].node_count()) +
              " nodes, got " + num(per_surface[s].size()));
        for (std::size_t v = 0; v < per_surface[s].size(); ++v)
          if (!per_surface[s][v].allFinite())
            bad(field + "[" + num(s) + "][" + num(v) + "] is not finite");
      }
    };
    check_per_node(bs.surface_nodes, name + ".surface_nodes");
    check_per_node(bs.surface_node_velocities, name + ".surface_node_velocities");
  }
}

// ---------------------------------------------------------------------------------------------
// The engine proper, as free functions over (model, options, caches, state).

namespace {

struct Context {
  const Model& model;
  const Options& options;
  std::vector<BodyCache>& cache;
  int threads;
  Eigen::MatrixXd* work;
};

Vector3 body_point_velocity(const BodyState& bs, const Vector3& x) {
  return bs.velocity + bs.angular_velocity.cross(x - bs.pose.position);
}

Eigen::Isometry3d body_transform(const BodyState& bs) {
  Pose p = bs.pose;
  p.attitude.normalize();
  return p.transform();
}

World build_world(const Context& ctx, const State& state) {
  World w;
  const auto& bodies = ctx.model.bodies();
  w.panels.reserve(ctx.model.panel_count());
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const Eigen::Isometry3d t = body_transform(state.bodies[b]);
    w.transform.push_back(t);
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s) {
      const Surface& surface = bodies[b].surfaces[s];
      const auto& nodes = surface_nodes(bodies[b], state.bodies[b], static_cast<int>(s));
      for (std::size_t i = 0; i < surface.panel_count(); ++i) {
        w.panels.push_back(panel_of(surface, nodes, static_cast<int>(i), t));
        w.body_of.push_back(static_cast<int>(b));
      }
    }
  }
  // Tangent frames: the body-frame frames of the cache, rotated, so that gradient weights
  // (computed in the body frame) and world tangents always refer to the same basis.
  w.l.resize(w.panels.size());
  w.m.resize(w.panels.size());
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const Eigen::Matrix3d R = w.transform[b].linear();
    const BodyCache& c = ctx.cache[b];
    const int b0 = ctx.model.body_begin(static_cast<int>(b));
    for (std::size_t i = 0; i < c.l.size(); ++i) {
      w.l[b0 + i] = R * c.l[i];
      w.m[b0 + i] = R * c.m[i];
    }
  }
  return w;
}

// Least-squares surface gradient weights of one body, from its body-frame panels.
// Surface-gradient weights of one body, from its body-frame panels: grad(mu)_i =
// sum_k weight_k (mu_{neighbour_k} - mu_i), in (l, m) components. Neighbours are the panels that
// share a node with panel i, reached around that node without crossing a trailing edge (the
// doublet jumps there). A linear least-squares fit over that vertex stencil is second-order
// accurate on regular meshes (the stencil is symmetric) and stays well conditioned on the
// strongly stretched panels of a wing; a quadratic fit was tried and is not.
std::vector<Gradient> gradient_weights(const Model& model, int b,
                                       const std::vector<PanelData>& panels,
                                       const std::vector<Vector3>& l, const std::vector<Vector3>& m) {
  const Body& body = model.bodies()[b];
  std::vector<Gradient> out;
  for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
    const Surface& surface = body.surfaces[s];
    const int base = model.offset(b, static_cast<int>(s)) - model.body_begin(b);
    const int np = static_cast<int>(surface.panel_count());
    // Panels around each node, split into fans that do not cross a trailing edge.
    std::vector<std::vector<int>> around(surface.node_count());
    for (int i = 0; i < np; ++i)
      for (int k = 0; k < surface.corner_count(i); ++k) around[surface.panels()[i][k]].push_back(i);
    std::vector<std::vector<int>> stencil(np);
    for (std::size_t v = 0; v < around.size(); ++v) {
      const auto& fan = around[v];
      std::vector<int> comp(fan.size());
      for (std::size_t a = 0; a < fan.size(); ++a) comp[a] = static_cast<int>(a);
      std::function<int(int)> find = [&](int x) { return comp[x] == x ? x : comp[x] = find(comp[x]); };
      for (std::size_t a = 0; a < fan.size(); ++a)
        for (int k = 0; k < surface.corner_count(fan[a]); ++k) {
          const int j = surface.neighbour(fan[a], k);
          if (j < 0 || surface.is_trailing_edge_pair(fan[a], j)) continue;
          const auto it = std::find(fan.begin(), fan.end(), j);
          if (it != fan.end()) comp[find(static_cast<int>(a))] = find(static_cast<int>(it - fan.begin()));
        }
      for (std::size_t a = 0; a < fan.size(); ++a)
        for (std::size_t c = 0; c < fan.size(); ++c)
          if (a != c && find(static_cast<int>(a)) == find(static_cast<int>(c)))
            stencil[fan[a]].push_back(fan[c]);
    }
    for (int i = 0; i < np; ++i) {
      auto& st = stencil[i];
      std::sort(st.begin(), st.end());
      st.erase(std::unique(st.begin(), st.end()), st.end());
      Gradient g;
      const int gi = base + i;
      const int k = static_cast<int>(st.size());
      const double h = std::max(panels[gi].diameter, 1e-300);
      
      Eigen::MatrixXd M(k, 2);
      for (int r = 0; r < k; ++r) {
        // Unfold the neighbour into the tangent plane, keeping its distance: on a curved
        // surface (a leading edge) plain projection would shorten it and inflate the gradient.
        const Vector3 dx = (panels[base + st[r]].centroid - panels[gi].centroid) / h;
        double x = dx.dot(l[gi]), y = dx.dot(m[gi]);
        const double planar = std::hypot(x, y);
        if (planar > 0) {
          x *= dx.norm() / planar;
          y *= dx.norm() / planar;
        }
        M(r, 0) = x;
        M(r, 1) = y;
      }
      if (k >= 2) {
        Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(M);
        if (cod.rank() == 2) {
          const Eigen::MatrixXd pinv = cod.pseudoInverse();
          for (int r = 0; r < k; ++r) {
            g.neighbour.push_back(base + st[r]);
            g.weight.emplace_back(pinv(0, r) / h, pinv(1, r) / h);
          }
        }
      }
      out.push_back(std::move(g));
    }
  }
  return out;
}

// Builds or reuses the self blocks of every body (body frame, exact in rigid motion).
void build_body_cache(const Context& ctx, std::size_t b, std::vector<std::vector<Vector3>> nodes,
                      BodyCache& c);

void update_caches(const Context& ctx, const State& state) {
  const auto& bodies = ctx.model.bodies();
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    BodyCache& c = ctx.cache[b];
    std::vector<std::vector<Vector3>> nodes;
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s)
      nodes.push_back(surface_nodes(bodies[b], state.bodies[b], static_cast<int>(s)));
    if (c.valid && c.nodes == nodes && (!marcov || c.Vdl.size() > 0)) continue;
    build_body_cache(ctx, b, std::move(nodes), c);
  }
}

void build_body_cache(const Context& ctx, std::size_t b, std::vector<std::vector<Vector3>> nodes,
                      BodyCache& c) {
  const auto& bodies = ctx.model.bodies();
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const double ffr = ctx.options.solver.far_field_ratio;
  {
    std::vector<PanelData> panels;
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s)
      for (std::size_t i = 0; i < bodies[b].surfaces[s].panel_count(); ++i)
        panels.push_back(panel_of(bodies[b].surfaces[s], nodes[s], static_cast<int>(i),
                                  Eigen::Isometry3d::Identity()));
    const int n = static_cast<int>(panels.size());
    // Tangent frames: l along the first edge, projected onto the panel; m = n x l.
    std::vector<Vector3>& l = c.l;
    std::vector<Vector3>& m = c.m;
    l.resize(n);
    m.resize(n);
    for (int i = 0; i < n; ++i) {
      Vector3 e = panels[i].corner[1] - panels[i].corner[0];
      e -= e.dot(panels[i].normal) * panels[i].normal;
      l[i] = e.norm() > 0 ? Vector3(e.normalized()) : panels[i].normal.unitOrthogonal();
      m[i] = panels[i].normal.cross(l[i]);
    }
    resize_huge(c.D, n, n);
    resize_huge(c.S, n, n);
    if (marcov) {
      c.Vdl.resize(n, n);
      c.Vdm.resize(n, n);
      c.Vsl.resize(n, n);
      c.Vsm.resize(n, n);
    } else {
      c.Vdl.resize(0, 0);
      c.Vdm.resize(0, 0);
      c.Vsl.resize(0, 0);
      c.Vsm.resize(0, 0);
    }
    // Column-major storage: fill column j (source panel) for all rows i in one task.
#pragma omp parallel for schedule(dynamic, 8) if (ctx.threads > 1) num_threads(ctx.threads)
    for (int j = 0; j < n; ++j) {
      const PanelData& pj = panels[j];
      for (int i = 0; i < n; ++i) {
        const Vector3& x = panels[i].centroid;
        double s, d;
        source_doublet_potential(pj, x, ffr, &s, &d);
        if (i == j) d = 0.0;  // set below from the closed-surface identity
        c.S(i, j) = s;
        c.D(i, j) = d;
        if (marcov) {
          const Vector3 vd = doublet_velocity(pj, x, ffr, 0.0);
          const Vector3 vs = source_velocity(pj, x, ffr, 0.0);
          c.Vdl(i, j) = vd.dot(l[i]);
          c.Vdm(i, j) = vd.dot(m[i]);
          c.Vsl(i, j) = vs.dot(l[i]);
          c.Vsm(i, j) = vs.dot(m[i]);
        }
      }
    }
    // Self term: the doublet sheet of a closed surface sums to -1 at an inner point, so
    // D_ii = -1 - sum_{j != i} D_ij over the panel's own surface. This is the inner-side limit
    // for a flat panel (-1/2) and the consistent one for a twisted panel, whose centroid is not
    // on its two triangles; it also makes a constant mu give exactly zero inner potential.
    for (std::size_t s = 0, begin = 0; s < bodies[b].surfaces.size(); ++s) {
      const std::size_t end = begin + bodies[b].surfaces[s].panel_count();
      for (std::size_t i = begin; i < end; ++i)
        c.D(i, i) = -1.0 - c.D.block(i, begin, 1, end - begin).sum();
      begin = end;
    }
    c.gradient = gradient_weights(ctx.model, static_cast<int>(b), panels, l, m);
    c.lu.reset();
    c.rest = true;
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s)
      c.rest = c.rest && nodes[s] == bodies[b].surfaces[s].nodes();
    c.nodes = std::move(nodes);
    c.valid = true;
  }
}

std::vector<Vector3> trailing_edge_positions(const Context& ctx, const State& state,
                                             const WakeTopology& topo) {
  const Body& body = ctx.model.bodies()[topo.body];
  const auto& nodes = surface_nodes(body, state.bodies[topo.body], topo.surface);
  const Eigen::Isometry3d t = body_transform(state.bodies[topo.body]);
  std::vector<Vector3> te;
  te.reserve(topo.slot_node.size());
  for (int node : topo.slot_node) te.push_back(t * nodes[node]);
  return te;
}

double row_length(const Context& ctx, const WakeTopology& topo) {
  return ctx.options.wake.row_length > 0 ? ctx.options.wake.row_length : 0.1 * topo.mean_chord;
}

double core_radius(const Context& ctx, const WakeTopology& topo) {
  return ctx.options.wake.core_radius > 0 ? ctx.options.wake.core_radius
                                          : 0.25 * row_length(ctx, topo);
}

// All wake panels of a state, flattened, with strengths and a flag for the Kutta row.
struct WakePanels {
  std::vector<PanelData> panels;
  std::vector<double> strength;
  std::vector<double> core;
  std::vector<int> kutta;  // -1 for frozen rows; else index into the Kutta list
  struct Kutta {
    int upper, lower;
  };
  std::vector<Kutta> kutta_list;
};

WakePanels collect_wake(const Context& ctx, const State& state) {
  WakePanels out;
  for (std::size_t w = 0; w < state.wakes.size(); ++w) {
    const WakeState& wake = state.wakes[w];
    const WakeTopology& topo = ctx.model.wakes()[w];
    const int nseg = static_cast<int>(topo.segment_slots.size());
    const double core = core_radius(ctx, topo);
    for (int r = 0; r < wake.rows(); ++r)
      for (int s = 0; s < nseg; ++s) {
        out.panels.push_back(make_panel(wake_panel_corners(wake, topo, r, s), 4));
        out.strength.push_back(wake.strength[static_cast<std::size_t>(r) * nseg + s]);
        out.core.push_back(core);
        if (r == 0) {
          out.kutta.push_back(static_cast<int>(out.kutta_list.size()));
          out.kutta_list.push_back({topo.upper_panel[s], topo.lower_panel[s]});
        } else {
          out.kutta.push_back(-1);
        }
      }
  }
  return out;
}

// The induced velocity field of bodies and wake (velocity_field.h). Body panels use body_core
// (the wake core when evaluated at wake nodes, so that nodes at a trailing edge stay finite).
detail::VelocityField induced_field(const World& world, const State& state, const WakePanels& wake,
                                    double ffr, double body_core) {
  std::vector<detail::FieldElement> elements;
  elements.reserve(world.panels.size() + wake.panels.size());
  if (state.solved)
    for (std::size_t j = 0; j < world.panels.size(); ++j)
      elements.push_back({&world.panels[j], state.source[j], state.doublet[j], body_core});
  for (std::size_t j = 0; j < wake.panels.size(); ++j)
    elements.push_back({&wake.panels[j], 0.0, wake.strength[j], wake.core[j]});
  return detail::VelocityField(std::move(elements), ffr);
}

// The deformation velocity of every panel (W, m/s): R_b times the mean of its corner nodes'
// surface_node_velocities. Empty when no body has any.
std::vector<Vector3> deformation_velocity(const Context& ctx, const World& world, const State& state) {
  std::vector<Vector3> v;
  const auto& bodies = ctx.model.bodies();
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const auto& velocities = state.bodies[b].surface_node_velocities;
    if (velocities.empty()) continue;
    if (v.empty()) v.assign(static_cast<std::size_t>(ctx.model.panel_count()), Vector3::Zero());
    const Eigen::Matrix3d R = world.transform[b].linear();
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s) {
      const Surface& surface = bodies[b].surfaces[s];
      const int base = ctx.model.offset(static_cast<int>(b), static_cast<int>(s));
      for (std::size_t i = 0; i < surface.panel_count(); ++i) {
        const auto& p = surface.panels()[i];
        const int c = p[3] < 0 ? 3 : 4;
        Vector3 mean = Vector3::Zero();
        for (int k = 0; k < c; ++k) mean += velocities[s][p[k]];
        v[base + i] = R * (mean / c);
      }
    }
  }
  return v;
}

double default_core(const Context& ctx) {
  double core = 0.0;
  for (const auto& topo : ctx.model.wakes()) core = std::max(core, core_radius(ctx, topo));
  return core;
}

// Solves the Dirichlet problem at the state's current geometry and kinematics; fills
// state.doublet, source, surface_velocity, pressure and the Kutta strengths; dphi_dt from
// previous (body-fixed) doublets when given. remesh: wake panels removed / added since
// `previous` was computed, whose effect is taken out of dphi/dt.
SolveSummary solve(const Context& ctx, State& state, const Eigen::VectorXd* previous, double dt,
                   const WakeChange* remesh) {
  SolveSummary summary;
  const auto t0 = Clock::now();
  const double ffr = ctx.options.solver.far_field_ratio;
  const bool marcov = ctx.options.solver.surface_velocity == SurfaceVelocity::kMarcov;
  const int n = ctx.model.panel_count();
  update_caches(ctx, state);
  const World world = build_world(ctx, state);
  const WakePanels wake = collect_wake(ctx, state);
  summary.wake_panels = static_cast<int>(wake.panels.size());
  const int nk = static_cast<int>(wake.kutta_list.size());

  // Sources from the kinematics: rigid motion plus deformation velocity.
  const std::vector<Vector3> vdef = deformation_velocity(ctx, world, state);
  Eigen::VectorXd sigma(n);
  std::vector<Vector3> vkin(n);
  for (int i = 0; i < n; ++i) {
    const BodyState& bs = state.bodies[world.body_of[i]];
    vkin[i] = state.wind - body_point_velocity(bs, world.panels[i].centroid);
    if (!vdef.empty()) vkin[i] -= vdef[i];
    sigma[i] = -world.panels[i].normal.dot(vkin[i]);
  }

  // Matrix: cached self blocks, cross-body blocks, Kutta columns. Right-hand side: sources and
  // frozen wake rows. Marcov: wake velocity at collocation points.
  Eigen::MatrixXd& A = *ctx.work;
  resize_huge(A, n, n);
  const int nb = static_cast<int>(ctx.model.bodies().size());
  Eigen::VectorXd source_rhs(n);  // -S sigma
  for (int b = 0; b < nb; ++b) {
    const int b0 = ctx.model.body_begin(b), nbp = ctx.model.body_end(b) - b0;
    A.block(b0, b0, nbp, nbp) = ctx.cache[b].D;
    source_rhs.segment(b0, nbp).noalias() = -ctx.cache[b].S * sigma.segment(b0, nbp);
  }
  Eigen::MatrixXd kutta_col(n, std::max(nk, 1));
  std::vector<Vector3> kutta_vel(marcov ? static_cast<std::size_t>(n) * nk : 0);
  Eigen::VectorXd wake_rhs = Eigen::VectorXd::Zero(n);
  std::vector<Vector3> wake_w(n, Vector3::Zero());
#pragma omp parallel for schedule(dynamic, 8) if (ctx.threads > 1) num_threads(ctx.threads)
  for (int i = 0; i < n; ++i) {
    const Vector3& x = world.panels[i].centroid;
    const int bi = world.body_of[i];
    double r_i = 0.0;
    for (int j = 0; j < n; ++j) {
      if (world.body_of[j] == bi) continue;
      double s, d;
      source_doublet_potential(world.panels[j], x, ffr, &s, &d);
      A(i, j) = d;
      r_i -= s * sigma[j];
    }
    Vector3 w = Vector3::Zero();
    for (std::size_t k = 0; k < wake.panels.size(); ++k) {
      const PanelData& p = wake.panels[k];
      const double d = doublet_potential(p, x, ffr);
      if (wake.kutta[k] >= 0) {
        kutta_col(i, wake.kutta[k]) = d;
        if (marcov)
          kutta_vel[static_cast<std::size_t>(i) * nk + wake.kutta[k]] =
              doublet_velocity(p, x, ffr, wake.core[k]);
      } else {
        r_i -= d * wake.strength[k];
        if (marcov) w += wake.strength[k] * doublet_velocity(p, x, ffr, wake.core[k]);
      }
    }
    wake_rhs[i] = r_i;
    wake_w[i] = w;
  }
  for (int k = 0; k < nk; ++k) {
    A.col(wake.kutta_list[k].upper) += kutta_col.col(k);
    A.col(wake.kutta_list[k].lower) -= kutta_col.col(k);
  }
  const Eigen::VectorXd rhs = wake_rhs + source_rhs;
  summary.assembly_seconds = seconds_since(t0);

  // Linear solve.
  const auto t1 = Clock::now();
  Eigen::VectorXd mu;
  Eigen::VectorXd correction;  // response of mu to the remeshing, for dphi/dt
  Eigen::VectorXd remesh_rhs;
  if (remesh && !remesh->empty() && previous) {
    remesh_rhs = Eigen::VectorXd::Zero(n);
#pragma omp parallel for schedule(static) if (ctx.threads > 1) num_threads(ctx.threads)
    for (int i = 0; i < n; ++i) {
      const Vector3& x = world.panels[i].centroid;
      double r = 0.0;
      for (std::size_t k = 0; k < remesh->removed.size(); ++k)
        r += remesh->removed_strength[k] * doublet_potential(remesh->removed[k], x, ffr);
      for (std::size_t k = 0; k < remesh->added.size(); ++k)
        r -= remesh->added_strength[k] * doublet_potential(remesh->added[k], x, ffr);
      remesh_rhs[i] = r;
    }
  }
  const double bnorm = rhs.norm();
  if (ctx.options.solver.linear_solver == LinearSolver::kDenseLU) {
    Eigen::PartialPivLU<Eigen::MatrixXd> lu(A);
    mu = lu.solve(rhs);
    if (remesh_rhs.size()) correction = lu.solve(remesh_rhs);
    summary.iterations = 0;
    summary.converged = mu.allFinite();
  } else {
    auto run = [&](auto& solver) {
      solver.setTolerance(ctx.options.solver.tolerance);
      solver.setMaxIterations(ctx.options.solver.max_iterations);
      solver.compute(A);
      if (state.solved && state.doublet.size() == n)
        mu = solver.solveWithGuess(rhs, state.doublet);
      else
        mu = solver.solve(rhs);
      summary.iterations = static_cast<int>(solver.iterations());
      summary.converged = solver.info() == Eigen::Success && mu.allFinite();
      if (!summary.converged) {
        summary.message = "BiCGSTAB did not converge in " + num(solver.iterations()) +
                          " iterations (estimated error " + num(solver.error()) + ")";
      }
      if (remesh_rhs.size() && remesh_rhs.norm() > 0) {
        correction = solver.solve(remesh_rhs);
        if (solver.info() != Eigen::Success) correction.setZero(n);
      }
    };
    if (ctx.options.solver.preconditioner == Preconditioner::kBlockLU) {
      std::vector<BlockLUPreconditioner::Block> blocks;
      for (int b = 0; b < nb; ++b) {
        BodyCache& c = ctx.cache[b];
        const auto factor = [&](const Eigen::MatrixXd& D) {
          auto f = std::make_shared<BlockLU>();
          resize_huge(f->storage, D.rows(), D.cols());
          f->storage = D;
          // Eigen's blocked LU threads its GEMMs over omp_get_max_threads() of the calling
          // thread: hold it to the solver's thread count for the factorisation.
          const int saved = omp_get_max_threads();
          omp_set_num_threads(ctx.threads);
          f->lu = std::make_unique<Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>>>(f->storage);
          omp_set_num_threads(saved);
          return f;
        };
        if (c.rest) {
          if (!c.lu) c.lu = factor(c.D);
          if (!c.rest_lu) c.rest_lu = c.lu;
        } else if (!c.rest_lu) {
          BodyCache rest;
          std::vector<std::vector<Vector3>> rest_nodes;
          for (const auto& surface : ctx.model.bodies()[b].surfaces) rest_nodes.push_back(surface.nodes());
          build_body_cache(ctx, static_cast<std::size_t>(b), std::move(rest_nodes), rest);
          c.rest_lu = factor(rest.D);
        }
        blocks.push_back({ctx.model.body_begin(b), ctx.model.body_end(b) - ctx.model.body_begin(b),
                          c.rest ? c.lu->lu.get() : c.rest_lu->lu.get()});
      }
      Eigen::BiCGSTAB<Eigen::MatrixXd, BlockLUPreconditioner> solver;
      solver.preconditioner().set_blocks(std::move(blocks));
      run(solver);
    } else {
      Eigen::BiCGSTAB<Eigen::MatrixXd> solver;
      run(solver);
    }
  }
  summary.residual = bnorm > 0 ? (A * mu - rhs).norm() / bnorm : (A * mu).norm();
  summary.solve_seconds = seconds_since(t1);
  if (!summary.converged) {
    if (summary.message.empty()) summary.message = "linear solve produced non-finite values";
    summary.total_seconds = seconds_since(t0);
    return summary;
  }

  // Kutta strengths into the wake.
  for (std::size_t w = 0; w < state.wakes.size(); ++w) {
    const WakeTopology& topo = ctx.model.wakes()[w];
    WakeState& ws = state.wakes[w];
    if (ws.rows() < 1) continue;
    for (std::size_t s = 0; s < topo.segment_slots.size(); ++s)
      ws.strength[s] = mu[topo.upper_panel[s]] - mu[topo.lower_panel[s]];
  }

  // Surface velocity and pressure.
  std::vector<Vector3> w_t(n, Vector3::Zero());
  if (marcov) {
    for (int b = 0; b < nb; ++b) {
      const int b0 = ctx.model.body_begin(b), nbp = ctx.model.body_end(b) - b0;
      const BodyCache& c = ctx.cache[b];
      const Eigen::VectorXd wl = c.Vdl * mu.segment(b0, nbp) + c.Vsl * sigma.segment(b0, nbp);
      const Eigen::VectorXd wm = c.Vdm * mu.segment(b0, nbp) + c.Vsm * sigma.segment(b0, nbp);
      for (int i = 0; i < nbp; ++i) w_t[b0 + i] = wl[i] * world.l[b0 + i] + wm[i] * world.m[b0 + i];
    }
#pragma omp parallel for schedule(dynamic, 8) if (ctx.threads > 1) num_threads(ctx.threads)
    for (int i = 0; i < n; ++i) {
      Vector3 w = wake_w[i];
      for (int k = 0; k < nk; ++k)
        w += (mu[wake.kutta_list[k].upper] - mu[wake.kutta_list[k].lower]) *
             kutta_vel[static_cast<std::size_t>(i) * nk + k];
      if (nb > 1) {
        const Vector3& x = world.panels[i].centroid;
        for (int j = 0; j < n; ++j) {
          if (world.body_of[j] == world.body_of[i]) continue;
          w += sigma[j] * source_velocity(world.panels[j], x, ffr, 0.0) +
               mu[j] * doublet_velocity(world.panels[j], x, ffr, 0.0);
        }
      }
      const Vector3& nrm = world.panels[i].normal;
      w_t[i] += w - w.dot(nrm) * nrm;
    }
  }
  state.dphi_dt.setZero(n);
  if (previous && previous->size() == n && dt > 0) {
    if (correction.size() == n)
      state.dphi_dt = (mu - (*previous + correction)) / dt;
    else
      state.dphi_dt = (mu - *previous) / dt;
  }
  state.surface_velocity.resize(n);
  state.pressure.resize(n);
  const double rho = ctx.options.density;
  for (int b = 0; b < nb; ++b) {
    const int b0 = ctx.model.body_begin(b), b1 = ctx.model.body_end(b);
    for (int i = b0; i < b1; ++i) {
      const Gradient& g = ctx.cache[b].gradient[i - b0];
      Eigen::Vector2d grad = Eigen::Vector2d::Zero();
      for (std::size_t k = 0; k < g.neighbour.size(); ++k)
        grad += g.weight[k] * (mu[g.neighbour[k] + b0] - mu[i]);
      const Vector3 gmu = grad[0] * world.l[i] + grad[1] * world.m[i];
      const Vector3& nrm = world.panels[i].normal;
      const Vector3 vt = vkin[i] - vkin[i].dot(nrm) * nrm;
      const Vector3 v = marcov ? Vector3(vt + w_t[i] + 0.5 * gmu) : Vector3(vt + gmu);
      state.surface_velocity[i] = v;
      state.pressure[i] =
          0.5 * rho * (vkin[i].squaredNorm() - v.squaredNorm()) - rho * state.dphi_dt[i];
    }
  }
  state.doublet = std::move(mu);
  state.source = std::move(sigma);
  state.solved = true;
  summary.total_seconds = seconds_since(t0);
  return summary;
}

void throw_if_failed(const SolveSummary& s) {
  if (!s.converged) throw std::runtime_error("panel solve failed: " + s.message);
}

}  // namespace

SolveSummary Solver::solve_steady(State& state) const {
  check(state);
  const Context ctx{*model_, options_, impl_->cache, thread_count(options_), &impl_->work};
  State next = state;
  next.wakes.resize(model_->wakes().size());
  for (std::size_t w = 0; w < model_->wakes().size(); ++w) {
    const WakeTopology& topo = model_->wakes()[w];
    const std::vector<Vector3> te = trailing_edge_positions(ctx, next, topo);
    const BodyState& bs = next.bodies[topo.body];
    std::vector<Vector3> dir(te.size());
    for (std::size_t k = 0; k < te.size(); ++k) {
      const Vector3 v = next.wind - body_point_velocity(bs, te[k]);
      if (!(v.norm() > 0)) bad("solve_steady: no relative wind at the trailing edge of body '" +
                               model_->bodies()[topo.body].name + "'");
      dir[k] = v.normalized();
    }
    const double length = options_.wake.steady_length * model_->bodies()[topo.body].reference.span;
    make_steady_wake(next.wakes[w], topo, te, dir, length);
  }
  const SolveSummary summary = solve(ctx, next, nullptr, 0.0, nullptr);
  throw_if_failed(summary);
  state = std::move(next);
  return summary;
}

SolveSummary Solver::step(State& state, double dt, const std::function<bool()>& cancel) const {
  auto poll = [&] {
    if (cancel && cancel()) throw Cancelled();
  };
  if (!(dt > 0) || !std::isfinite(dt)) bad("dt = " + num(dt) + ": must be > 0 and finite");
  check(state);
  const Context ctx{*model_, options_, impl_->cache, thread_count(options_), &impl_->work};
  const auto t0 = Clock::now();
  State next = state;
  next.wakes.resize(model_->wakes().size());
  const auto& topos = model_->wakes();

  // 0. Wakes: start empty ones at the current trailing edge; cut a steady wake into rows.
  for (std::size_t w = 0; w < topos.size(); ++w) {
    WakeState& ws = next.wakes[w];
    if (ws.rows() < 1) start_wake(ws, topos[w], trailing_edge_positions(ctx, next, topos[w]));
    else unfreeze_steady_wake(ws, topos[w], row_length(ctx, topos[w]), options_.wake.max_rows);
  }

  // 1. Move the free wake nodes with the flow at time t.
  {
    std::vector<Vector3*> free_nodes;
    for (auto& ws : next.wakes)
      for (int r = 1; r <= ws.rows(); ++r)
        for (int k = 0; k < ws.slots; ++k) free_nodes.push_back(&ws.node(r, k));
    std::vector<Vector3> u(free_nodes.size(), next.wind);
    if (options_.wake.mode == WakeMode::kFree) {
      update_caches(ctx, next);
      const World world = build_world(ctx, next);
      const WakePanels wake = collect_wake(ctx, next);
      const double ffr = options_.solver.far_field_ratio;
      const detail::VelocityField field = induced_field(world, next, wake, ffr, default_core(ctx));
#pragma omp parallel for schedule(dynamic, 16) if (ctx.threads > 1) num_threads(ctx.threads)
      for (std::size_t k = 0; k < free_nodes.size(); ++k) u[k] += field(*free_nodes[k]);
    }
    for (std::size_t k = 0; k < free_nodes.size(); ++k) *free_nodes[k] += dt * u[k];
  }
  poll();

  // 2. Rigid motion of the bodies over dt with constant velocities.
  for (auto& bs : next.bodies) {
    bs.pose.position += dt * bs.velocity;
    const double angle = bs.angular_velocity.norm() * dt;
    if (angle > 0) {
      const Eigen::Quaterniond dq(Eigen::AngleAxisd(angle, bs.angular_velocity.normalized()));
      bs.pose.attitude = (dq * bs.pose.attitude.normalized()).normalized();
    }
  }
  next.time += dt;
  next.step_index += 1;

  // 3. Trailing-edge rows follow the bodies; shed and coarsen.
  WakeChange change;
  for (std::size_t w = 0; w < topos.size(); ++w) {
    WakeState& ws = next.wakes[w];
    const std::vector<Vector3> te = trailing_edge_positions(ctx, next, topos[w]);
    for (int k = 0; k < ws.slots; ++k) ws.node(0, k) = te[k];
    // Refuse a dt whose travel would cut the Kutta row into more than kMaxKuttaCutRows rows
    // (tests/fuzz: dt = 1e189 overflowed the int row count); next is a copy, state unchanged.
    const double rows = kutta_cut_rows(ws, row_length(ctx, topos[w]));
    if (!(rows <= kMaxKuttaCutRows))
      bad("dt = " + num(dt) + ": the wake of body '" + model_->bodies()[topos[w].body].name +
          "' would shed " + num(rows) + " rows of " + num(row_length(ctx, topos[w])) +
          " m in one step, more than " + num(kMaxKuttaCutRows) + ": take smaller steps");
    cut_kutta_row(ws, topos[w], row_length(ctx, topos[w]));
    merge_far_wake(ws, topos[w], options_.wake.max_rows, &change);
  }
  const double wake_seconds = seconds_since(t0);
  poll();

  // 4. Solve at t + dt.
  const bool has_previous = state.solved && state.doublet.size() == model_->panel_count();
  const Eigen::VectorXd previous = has_previous ? state.doublet : Eigen::VectorXd();
  SolveSummary summary = solve(ctx, next, has_previous ? &previous : nullptr, dt, &change);
  throw_if_failed(summary);
  poll();
  summary.wake_seconds = wake_seconds;
  summary.total_seconds = seconds_since(t0);
  state = std::move(next);
  return summary;
}

std::vector<Vector3> Solver::flow_velocity(const State& state,
                                           const std::vector<Vector3>& points) const {
  check(state);
  const Context ctx{*model_, options_, impl_->cache, thread_count(options_), &impl_->work};
  update_caches(ctx, state);
  const World world = build_world(ctx, state);
  const WakePanels wake = collect_wake(ctx, state);
  std::vector<Vector3> out(points.size());
  const double ffr = options_.solver.far_field_ratio;
  const detail::VelocityField field = induced_field(world, state, wake, ffr, 0.0);
#pragma omp parallel for schedule(dynamic, 16) if (ctx.threads > 1) num_threads(ctx.threads)
  for (std::size_t k = 0; k < points.size(); ++k) out[k] = state.wind + field(points[k]);
  return out;
}

}  // namespace vortexd::panel
