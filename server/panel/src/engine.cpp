#include "engine.h"

#include <omp.h>
#include <sys/mman.h>

#include <algorithm>
#include <cstdint>

#include "body_cache.h"
#include "parallel_for.h"
#include "vortexd/panel/wake.h"

namespace vortexd::panel::detail {

int thread_count(const Options& o) {
  return o.solver.threads > 0 ? o.solver.threads : std::max(1, omp_get_num_procs());
}

ThreadLimit::ThreadLimit(int threads) : saved_(omp_get_max_threads()) {
  omp_set_num_threads(std::max(1, threads));
}

ThreadLimit::~ThreadLimit() { omp_set_num_threads(saved_); }

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Dense N x N blocks are large (14 MB at 1300 panels); ask for transparent huge pages before
// their first touch, which cuts the page-fault cost of building them several-fold (the kernel's
// THP mode is "madvise" on Debian).
void resize_huge(Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() == rows && m.cols() == cols) return;
  m.resize(rows, cols);
  constexpr std::uintptr_t kHuge = 2u << 20;
  const auto begin = reinterpret_cast<std::uintptr_t>(m.data());
  const auto end = begin + static_cast<std::uintptr_t>(m.size()) * sizeof(double);
  const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1), last = end & ~(kHuge - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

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
  return make_panel(corners, c, surface.diagonal(i));
}

double row_length(const Options& options, const WakeTopology& topo) {
  return options.wake.row_length > 0 ? options.wake.row_length : 0.1 * topo.mean_chord;
}

double core_radius(const Options& options, const WakeTopology& topo) {
  return options.wake.core_radius > 0 ? options.wake.core_radius
                                      : 0.25 * row_length(options, topo);
}

double default_core(const Context& ctx) {
  double core = 0.0;
  for (const auto& topo : ctx.model.wakes()) core = std::max(core, core_radius(ctx.options, topo));
  return core;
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

World build_world(const Context& ctx, const State& state) {
  World w;
  const auto& bodies = ctx.model.bodies();
  w.panels.resize(ctx.model.panel_count());
  w.body_of.resize(ctx.model.panel_count());
  for (std::size_t b = 0; b < bodies.size(); ++b) {
    const Eigen::Isometry3d t = body_transform(state.bodies[b]);
    w.transform.push_back(t);
    for (std::size_t s = 0; s < bodies[b].surfaces.size(); ++s) {
      const Surface& surface = bodies[b].surfaces[s];
      const auto& nodes = surface_nodes(bodies[b], state.bodies[b], static_cast<int>(s));
      const int base = ctx.model.offset(static_cast<int>(b), static_cast<int>(s));
      const int np = static_cast<int>(surface.panel_count());
      parallel_for(np, np > 64 ? ctx.threads : 1, Schedule::fixed(), [&](int i) {
        w.panels[base + i] = panel_of(surface, nodes, i, t);
        w.body_of[base + i] = static_cast<int>(b);
      });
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

double shed_weight(int r, int m) { return 1.0 - (r - 0.5) / m; }

WakePanels collect_wake(const Context& ctx, const State& state, const std::vector<int>* shed_rows) {
  WakePanels out;
  struct Row {
    std::size_t wake;
    int row;
  };
  std::vector<Row> rows;  // every (wake, row), in output order
  for (std::size_t w = 0; w < state.wakes.size(); ++w) {
    const WakeState& wake = state.wakes[w];
    const WakeTopology& topo = ctx.model.wakes()[w];
    const int nseg = static_cast<int>(topo.segment_slots.size());
    const double core = core_radius(ctx.options, topo);
    if (wake.rows() > 0)
      out.grids.push_back({static_cast<int>(out.strength.size()), wake.rows(), nseg});
    const int shed = shed_rows && w < shed_rows->size() ? (*shed_rows)[w] : 0;
    const int kutta0 = static_cast<int>(out.kutta_list.size());
    const int panel0 = static_cast<int>(out.strength.size());
    for (int r = 1; r <= std::min(shed, wake.rows() - 1); ++r)
      for (int s = 0; s < nseg; ++s)
        out.implicit.push_back({panel0 + r * nseg + s, kutta0 + s, shed_weight(r, shed)});
    for (int r = 0; r < wake.rows(); ++r) {
      rows.push_back({w, r});
      for (int s = 0; s < nseg; ++s) {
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
  }
  // The panels themselves (the costly part) row by row in parallel, each at its place.
  std::vector<std::size_t> first(rows.size() + 1, 0);
  for (std::size_t k = 0; k < rows.size(); ++k)
    first[k + 1] = first[k] + ctx.model.wakes()[rows[k].wake].segment_slots.size();
  out.panels.resize(first.back());
  const int nrows = static_cast<int>(rows.size());
  parallel_for(nrows, nrows > 4 ? ctx.threads : 1, Schedule::fixed(), [&](int k) {
    const WakeState& wake = state.wakes[rows[k].wake];
    const WakeTopology& topo = ctx.model.wakes()[rows[k].wake];
    for (std::size_t s = 0; s < topo.segment_slots.size(); ++s)
      out.panels[first[k] + s] =
          make_panel(wake_panel_corners(wake, topo, rows[k].row, static_cast<int>(s)), 4);
  });
  return out;
}

VelocityField induced_field(const World& world, const State& state, const WakePanels& wake,
                            double ffr, double body_core) {
  std::vector<FieldElement> elements;
  elements.reserve(world.panels.size() + wake.panels.size());
  if (state.solved)
    for (std::size_t j = 0; j < world.panels.size(); ++j)
      elements.push_back({&world.panels[j], state.source[j], state.doublet[j], body_core});
  for (std::size_t j = 0; j < wake.panels.size(); ++j)
    elements.push_back({&wake.panels[j], 0.0, wake.strength[j], wake.core[j]});
  return VelocityField(std::move(elements), ffr);
}

std::vector<Vector3> deformation_velocity(const Context& ctx, const World& world,
                                          const State& state) {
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

}  // namespace vortexd::panel::detail
