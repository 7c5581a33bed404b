#include "preconditioner.h"

#include <omp.h>

#include <algorithm>

#include "body_cache.h"
#include "parallel_for.h"

namespace vortexd::panel::detail {

void multiply(const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y,
              int threads) {
  // Two halves up to 4096 rows, then blocks of 2048: a function of n alone (so the bits do not
  // depend on the thread count), and long blocks, which the column-major product needs to run
  // as fast as one call (blocks of 176 rows cost the 1312-panel wing 20% on one thread).
  const Eigen::Index n = A.rows();
  const Eigen::Index row_block = n <= 4096 ? std::max<Eigen::Index>(1, (n + 1) / 2) : 2048;
  const int blocks = static_cast<int>((n + row_block - 1) / row_block);
  // Below about a million entries (8 MB) one thread: at the kite's 342 panels a half is about
  // 10 us of work, and waking the second thread and joining it cost more (in the flight a
  // third of the products' time was OpenMP's fork and join). The same blocks either way.
  constexpr Eigen::Index kParallelEntries = Eigen::Index{1} << 20;
  const int product_threads = A.size() >= kParallelEntries ? threads : 1;
  parallel_for(blocks, product_threads, Schedule::fixed(), [&](int b) {
    const Eigen::Index r0 = b * row_block, rows = std::min(row_block, n - r0);
    y.segment(r0, rows).noalias() = A.middleRows(r0, rows) * x;
  });
}

std::shared_ptr<BlockLU> factorize_block(const Eigen::MatrixXd& D, int threads) {
  auto f = std::make_shared<BlockLU>();
  resize_huge(f->storage, D.rows(), D.cols());
  f->storage = D;
  // Eigen's blocked LU threads its GEMMs over omp_get_max_threads() of the calling thread: hold
  // it to the solver's thread count for the factorisation.
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  f->lu = std::make_unique<Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>>>(f->storage);
  if (D.rows() <= kInverseMaxSize) f->inverse = f->lu->inverse();
  omp_set_num_threads(saved);
  return f;
}

void BlockLUPreconditioner::apply(const Eigen::VectorXd& b, Eigen::VectorXd& x, int threads) const {
  x.resize(b.size());
  for (const Block& blk : blocks_) {
    auto xb = x.segment(blk.begin, blk.size);
    if (blk.inverse) multiply(*blk.inverse, b.segment(blk.begin, blk.size), xb, threads);
    else xb = blk.lu->solve(b.segment(blk.begin, blk.size));
    if (blk.upper.empty()) continue;
    Eigen::VectorXd t(static_cast<Eigen::Index>(blk.upper.size()));
    for (std::size_t q = 0; q < blk.upper.size(); ++q) t[q] = xb[blk.upper[q]] - xb[blk.lower[q]];
    xb.noalias() -= blk.PU * blk.capacitance.solve(t);
  }
}

void BlockLUPreconditioner::add_kutta(const KuttaColumns& kutta, int threads) {
  if (!kutta.columns || !kutta.pairs || kutta.pairs->empty()) return;
  for (Block& blk : blocks_) {
    std::vector<int> columns;
    blk.upper.clear();
    blk.lower.clear();
    for (std::size_t k = 0; k < kutta.pairs->size(); ++k) {
      const auto [up, lo] = (*kutta.pairs)[k];
      if (up < blk.begin || up >= blk.begin + blk.size || lo < blk.begin ||
          lo >= blk.begin + blk.size)
        continue;
      columns.push_back(static_cast<int>(k));
      blk.upper.push_back(up - blk.begin);
      blk.lower.push_back(lo - blk.begin);
    }
    const auto k = static_cast<Eigen::Index>(columns.size());
    if (k == 0) continue;
    Eigen::MatrixXd U(blk.size, k);
    for (Eigen::Index q = 0; q < k; ++q)
      U.col(q) = kutta.columns->col(columns[q]).segment(blk.begin, blk.size);
    blk.PU.resize(blk.size, k);
    if (blk.inverse) {
      // P U over fixed blocks of rows (as multiply), each a single-threaded product.
      const Eigen::Index n = blk.size;
      const Eigen::Index row_block = std::max<Eigen::Index>(1, (n + 1) / 2);
      const int parts = static_cast<int>((n + row_block - 1) / row_block);
      parallel_for(parts, threads, Schedule::fixed(), [&](int p) {
        const Eigen::Index r0 = p * row_block, rows = std::min(row_block, n - r0);
        blk.PU.middleRows(r0, rows).noalias() = blk.inverse->middleRows(r0, rows) * U;
      });
    } else {
      blk.PU = blk.lu->solve(U);
    }
    Eigen::MatrixXd C = Eigen::MatrixXd::Identity(k, k);
    for (Eigen::Index q = 0; q < k; ++q)
      C.row(q) += blk.PU.row(blk.upper[q]) - blk.PU.row(blk.lower[q]);
    blk.capacitance.compute(C);
  }
}

std::vector<BlockLUPreconditioner::Block> block_lu_blocks(const Context& ctx) {
  std::vector<BlockLUPreconditioner::Block> blocks;
  const int nb = static_cast<int>(ctx.model.bodies().size());
  for (int b = 0; b < nb; ++b) {
    BodyCache& c = ctx.cache[b];
    if (!c.rest && c.nearest) {  // a deformed body with blocks from its mode table
      if (!c.nearest->lu) c.nearest->lu = factorize_block(c.nearest->blocks.D, ctx.threads);
      const BlockLU& f = *c.nearest->lu;
      blocks.push_back({ctx.model.body_begin(b), ctx.model.body_end(b) - ctx.model.body_begin(b),
                        f.lu.get(), f.inverse.size() > 0 ? &f.inverse : nullptr});
      continue;
    }
    if (c.rest) {
      if (!c.lu) c.lu = factorize_block(c.D, ctx.threads);
      if (!c.rest_lu) c.rest_lu = c.lu;
    } else if (!c.rest_lu) {
      BodyCache rest;
      std::vector<std::vector<Vector3>> rest_nodes;
      for (const auto& surface : ctx.model.bodies()[b].surfaces)
        rest_nodes.push_back(surface.nodes());
      build_body_cache(ctx, static_cast<std::size_t>(b), std::move(rest_nodes), rest);
      c.rest_lu = factorize_block(rest.D, ctx.threads);
    }
    blocks.push_back({ctx.model.body_begin(b), ctx.model.body_end(b) - ctx.model.body_begin(b),
                      c.rest ? c.lu->lu.get() : c.rest_lu->lu.get(), nullptr});
    const BlockLU& f = c.rest ? *c.lu : *c.rest_lu;
    if (f.inverse.size() > 0) blocks.back().inverse = &f.inverse;
  }
  return blocks;
}

}  // namespace vortexd::panel::detail
