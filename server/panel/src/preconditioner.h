// The block-LU preconditioner of BiCGSTAB (internal header).
//
// Block Jacobi over the bodies: each body's block of the system is preconditioned with the LU
// factorisation of a doublet block of that body alone (no wake, no other body), taken from its
// BodyCache: the block of its current shape when the body is at its rest shape, else the block
// of its rest shape (built once per Workspace), or, when its blocks come from its mode table
// (mode_table.h), the block of the table's grid shape nearest to it. With one body the system
// differs from that block by the Kutta columns (low rank) and, for a deformed body, by the
// deformation, so BiCGSTAB converges in a handful of iterations instead of ~50 with Eigen's
// diagonal preconditioner; it still converges to the same tolerance on the true matrix. Every
// factor is a pure function of the model, the options and the state's shape, so results never
// depend on when it was built.
//
// The Kutta columns (add_kutta): the system's block of a lifting body is D + U V^T, U its Kutta
// columns (one per trailing-edge segment: the Kutta row's potential at the body's collocation
// points), V^T mu = mu_upper - mu_lower. With P the block's inverse (or LU), the Woodbury
// identity (D + U V^T)^-1 = P - P U (I + V^T P U)^-1 V^T P corrects the preconditioner for them at
// the cost of P U (one product with k columns, k the segments) per solve: a rigid body's block
// is then inverted exactly, and BiCGSTAB needs one or two iterations instead of five to ten.
#pragma once

#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "engine.h"

namespace vortexd::panel::detail {

/// In-place LU on storage of our own (so that it can be given huge pages too).
struct BlockLU {
  Eigen::MatrixXd storage;
  std::unique_ptr<Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>>> lu;
  /// The explicit inverse of a block of at most kInverseMaxSize panels (else empty): applied as
  /// a matrix-vector product on the solver's threads, where the LU's triangular solves are
  /// sequential. A pure function of the block's size, so results never depend on history.
  Eigen::MatrixXd inverse;
};

/// Blocks up to this size also keep their inverse: it costs about 2 n^3 once (20 ms at 512), a
/// one-off a steady solve of a larger body would feel, and saves the sequential triangular
/// solves at every iteration.
constexpr Eigen::Index kInverseMaxSize = 512;

/// y = A x over fixed blocks of rows, the blocks shared among `threads` threads: each row is
/// computed by one thread with the same kernel whatever the thread count, so the product does
/// not depend on it.
void multiply(const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> y,
              int threads);

/// The LU of D with Eigen's blocked partial-pivoting LU, its GEMMs on `threads` threads.
std::shared_ptr<BlockLU> factorize_block(const Eigen::MatrixXd& D, int threads);

/// The Kutta part of a system matrix: A += columns.col(k) (e_upper_k - e_lower_k)^T for each
/// pair k = (upper, lower) of global panel indices (assembly.h, System).
struct KuttaColumns {
  const Eigen::MatrixXd* columns = nullptr;  ///< n x pairs.size()
  const std::vector<std::pair<int, int>>* pairs = nullptr;
};

/// The block-Jacobi preconditioner of the BiCGSTAB of linear_solve.cpp: each body's block by its
/// inverse or its LU (set_blocks, then apply), corrected for the body's Kutta columns when
/// add_kutta was called.
class BlockLUPreconditioner {
 public:
  struct Block {
    int begin = 0, size = 0;  ///< global panel range of the body
    const Eigen::PartialPivLU<Eigen::Ref<Eigen::MatrixXd>>* lu = nullptr;
    const Eigen::MatrixXd* inverse = nullptr;  ///< BlockLU::inverse when it has one
    // Woodbury correction (empty without Kutta columns in the block): block-local upper and
    // lower panel of each column, P U, and the LU of I + V^T P U.
    std::vector<int> upper, lower;
    Eigen::MatrixXd PU;
    Eigen::PartialPivLU<Eigen::MatrixXd> capacitance;
  };
  BlockLUPreconditioner() = default;
  void set_blocks(std::vector<Block> blocks) { blocks_ = std::move(blocks); }
  /// Adds the Woodbury correction for the Kutta columns whose upper and lower panels both lie in
  /// one block (P U on `threads` threads over fixed row blocks, so the bits do not depend on the
  /// thread count).
  void add_kutta(const KuttaColumns& kutta, int threads);
  /// x = M^-1 b: each block by its inverse on `threads` threads (multiply), or by its LU, then
  /// its Woodbury correction.
  void apply(const Eigen::VectorXd& b, Eigen::VectorXd& x, int threads) const;

 private:
  std::vector<Block> blocks_;
};

/// The blocks of every body, factorising (into the caches of ctx) what is not factorised yet:
/// the LU of a body at rest shape, or the LU of its rest shape for a deformed body. Needs the
/// caches of the state's shape (update_caches).
std::vector<BlockLUPreconditioner::Block> block_lu_blocks(const Context& ctx);

}  // namespace vortexd::panel::detail
