#include "mode_table.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "body_cache.h"
#include "parallel_for.h"

namespace vortexd::panel::detail {

std::size_t SelfBlocks::bytes() const {
  std::size_t n = 0;
  for (const Eigen::MatrixXd* m : {&D, &S, &Vdl, &Vdm, &Vsl, &Vsm})
    n += static_cast<std::size_t>(m->size()) * sizeof(double);
  return n;
}

bool mode_table_fits(std::size_t panels, bool marcov) {
  const std::size_t per_entry = (marcov ? 8 : 4) * panels * panels * sizeof(double);
  return panels > 0 && panels < (std::size_t{1} << 20) && 4 * per_entry <= kModeTableBytes;
}

std::optional<double> mode_amplitude(const Body& body,
                                     const std::vector<std::vector<Vector3>>& nodes) {
  if (body.modes.size() != 1 || nodes.size() != body.surfaces.size()) return std::nullopt;
  const Mode& mode = body.modes[0];
  // Least-squares amplitude, then the shape must be that member of the family.
  double num = 0.0, den = 0.0, size = 0.0, reach = 0.0;
  for (std::size_t s = 0; s < nodes.size(); ++s) {
    const auto& rest = body.surfaces[s].nodes();
    const auto& d = mode.displacement[s];
    if (nodes[s].size() != rest.size()) return std::nullopt;
    for (std::size_t v = 0; v < rest.size(); ++v) {
      num += (nodes[s][v] - rest[v]).dot(d[v]);
      den += d[v].squaredNorm();
      size = std::max(size, rest[v].norm());
      reach = std::max(reach, d[v].norm());
    }
  }
  if (!(den > 0.0)) return std::nullopt;
  const double a = num / den;
  if (!std::isfinite(a)) return std::nullopt;
  const double tolerance = 1e-10 * (size + std::abs(a) * reach);
  for (std::size_t s = 0; s < nodes.size(); ++s) {
    const auto& rest = body.surfaces[s].nodes();
    const auto& d = mode.displacement[s];
    for (std::size_t v = 0; v < rest.size(); ++v)
      if (!((nodes[s][v] - (rest[v] + a * d[v])).norm() <= tolerance)) return std::nullopt;
  }
  return a;
}

namespace {

// The exact blocks of grid point k: the shape rest + k step mode, built like any other shape.
std::shared_ptr<ModeTable::Entry> build_entry(const Context& ctx, const Body& body, long k) {
  const double a = static_cast<double>(k) * ctx.options.solver.mode_table_step;
  std::vector<std::vector<Vector3>> nodes;
  for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
    nodes.push_back(body.surfaces[s].nodes());
    const auto& d = body.modes[0].displacement[s];
    for (std::size_t v = 0; v < nodes[s].size(); ++v) nodes[s][v] += a * d[v];
  }
  const std::vector<PanelData> panels = body_panels(body, nodes);
  std::vector<Vector3> l, m;
  tangent_frames(panels, l, m);
  auto e = std::make_shared<ModeTable::Entry>();
  build_self_blocks(ctx, body, panels, l, m, e->blocks);
  for (const Eigen::MatrixXd* x :
       {&e->blocks.D, &e->blocks.S, &e->blocks.Vdl, &e->blocks.Vdm, &e->blocks.Vsl, &e->blocks.Vsm})
    e->finite = e->finite && x->allFinite();
  return e;
}

// Drops the least recently used entries beyond the byte budget, keeping those in `keep`.
void trim(ModeTable& table, const std::array<long, 4>& keep) {
  if (table.entries.empty()) return;
  const std::size_t each = table.entries.begin()->second->blocks.bytes() * 2;  // + its LU
  const std::size_t most = std::max<std::size_t>(
      4, kModeTableBytes / std::max<std::size_t>(each, 1));  // >= 4: mode_table_fits
  while (table.entries.size() > most) {
    auto oldest = table.entries.end();
    for (auto it = table.entries.begin(); it != table.entries.end(); ++it) {
      if (std::find(keep.begin(), keep.end(), it->first) != keep.end()) continue;
      if (oldest == table.entries.end() || it->second->last_use < oldest->second->last_use)
        oldest = it;
    }
    if (oldest == table.entries.end()) return;
    table.entries.erase(oldest);
  }
}

}  // namespace

std::shared_ptr<ModeTable::Entry> interpolate_self_blocks(const Context& ctx, std::size_t b,
                                                          double a, ModeTable& table,
                                                          SelfBlocks& out) {
  const Body& body = ctx.model.bodies()[b];
  const double x = a / ctx.options.solver.mode_table_step;
  if (!(std::abs(x) < 1e9)) return nullptr;
  const long k0 = static_cast<long>(std::floor(x));
  const double t = x - static_cast<double>(k0);
  // Cubic Lagrange weights of the grid points k0 - 1 .. k0 + 2 at k0 + t, t in [0, 1); at t = 0
  // exactly (0, 1, 0, 0).
  const std::array<double, 4> w = {
      -t * (t - 1.0) * (t - 2.0) / 6.0, (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
      -(t + 1.0) * t * (t - 2.0) / 2.0, (t + 1.0) * t * (t - 1.0) / 6.0};
  const std::array<long, 4> k = {k0 - 1, k0, k0 + 1, k0 + 2};
  std::array<const SelfBlocks*, 4> e = {nullptr, nullptr, nullptr, nullptr};
  ++table.clock;
  for (int i = 0; i < 4; ++i) {
    if (w[i] == 0.0) continue;
    auto& entry = table.entries[k[i]];
    if (!entry) entry = build_entry(ctx, body, k[i]);
    if (!entry->finite) return nullptr;
    entry->last_use = table.clock;
    e[i] = &entry->blocks;
  }
  std::shared_ptr<ModeTable::Entry> nearest = table.entries.at(t < 0.5 ? k0 : k0 + 1);
  trim(table, k);

  // out = sum_i w_i e_i, column by column, the terms in a fixed order (skipping zero weights),
  // so the bits depend on a alone.
  const auto blend = [&](Eigen::MatrixXd SelfBlocks::*member) {
    const Eigen::MatrixXd& first = nearest->blocks.*member;
    Eigen::MatrixXd& dst = out.*member;
    if (first.size() == 0) {
      dst.resize(0, 0);
      return;
    }
    resize_huge(dst, first.rows(), first.cols());
    const int n = static_cast<int>(first.cols());
    // The terms with a nonzero weight, in order; one pass over each column (the entries are
    // read from memory at every step: one pass instead of one per term).
    std::array<const Eigen::MatrixXd*, 4> src{};
    std::array<double, 4> wt{};
    int terms = 0;
    for (int i = 0; i < 4; ++i)
      if (e[i]) {
        src[terms] = &(e[i]->*member);
        wt[terms++] = w[i];
      }
    parallel_for(n, ctx.threads, Schedule::fixed(), [&](int j) {
      auto col = dst.col(j);
      switch (terms) {
        case 1: col = wt[0] * src[0]->col(j); break;
        case 2: col = wt[0] * src[0]->col(j) + wt[1] * src[1]->col(j); break;
        case 3:
          col = wt[0] * src[0]->col(j) + wt[1] * src[1]->col(j) + wt[2] * src[2]->col(j);
          break;
        default:
          col = wt[0] * src[0]->col(j) + wt[1] * src[1]->col(j) + wt[2] * src[2]->col(j) +
                wt[3] * src[3]->col(j);
      }
    });
  };
  for (auto member : {&SelfBlocks::D, &SelfBlocks::S, &SelfBlocks::Vdl, &SelfBlocks::Vdm,
                      &SelfBlocks::Vsl, &SelfBlocks::Vsm})
    blend(member);
  return nearest;
}

}  // namespace vortexd::panel::detail
