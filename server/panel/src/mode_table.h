// ModeTable (internal header): the self-influence blocks of a body with one deformation mode,
// tabulated in the mode's amplitude (SolverOptions::mode_table_step, Body::modes).
//
// A steered kite changes shape at every step, and rebuilding its dense self blocks (D, S and,
// for Marcov, the tangential velocity blocks) is most of such a step. Its shapes are one family,
// rest + a x mode, and every block entry is a smooth function of a. The table keeps exact blocks
// at the grid amplitudes a_k = k x step (built on first use from the grid shape, each with the
// LU of its doublet block once the preconditioner asks for it), and the blocks of any a are the
// cubic Lagrange interpolant through the four grid points around it. At a grid amplitude the
// interpolant is that point's exact blocks, bit for bit.
//
// Accuracy (tests/panel/test_mode_table.cpp, the kite of KITE.md, 342 panels, steering scale
// 1 m): see that test for the measured block and load errors against exact rebuilds.
//
// Contract: every entry is a pure function of the model, the options and k, so the blocks of a
// shape do not depend on which entries exist (results never depend on the table's history).
// Entries beyond the byte budget are dropped least recently used first; that changes no result.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "engine.h"
#include "preconditioner.h"

namespace vortexd::panel::detail {

/// The self blocks of one body: row = collocation point, column = panel.
struct SelfBlocks {
  Eigen::MatrixXd D, S;                ///< doublet and source potentials
  Eigen::MatrixXd Vdl, Vdm, Vsl, Vsm;  ///< tangential velocity influence (Marcov only)
  std::size_t bytes() const;
};

struct ModeTable {
  struct Entry {
    SelfBlocks blocks;
    bool finite = true;           ///< false if the grid shape gives non-finite blocks
    std::shared_ptr<BlockLU> lu;  ///< LU of blocks.D, built on first use (preconditioner)
    long last_use = 0;
  };
  std::map<long, std::shared_ptr<Entry>> entries;  ///< by grid index k
  long clock = 0;
};

/// At most this many bytes of entries per body (least recently used dropped first).
constexpr std::size_t kModeTableBytes = std::size_t{256} << 20;

/// True when the four entries an interpolation needs (D, S, the LU and inverse of D: 4 n^2
/// doubles each, more for Marcov) fit in kModeTableBytes: n <= 1448 panels for Maskew, 1024
/// for Marcov. A larger body is rebuilt exactly: the table is for small steered bodies, and it
/// must not multiply a large one's memory.
bool mode_table_fits(std::size_t panels, bool marcov);

/// The amplitude a such that nodes = rest + a x mode of the body's only mode, within 1e-10 of
/// the body's size; nullopt if the body has not exactly one mode or the shape is not of the family.
std::optional<double> mode_amplitude(const Body& body,
                                     const std::vector<std::vector<Vector3>>& nodes);

/// Interpolates the self blocks of body b at amplitude a into `out`, building the grid entries it
/// needs into `table`. Returns the entry nearest to a (its LU preconditions the deformed body),
/// or nullptr if a grid shape gives non-finite blocks or a is beyond the grid's range (then the
/// caller rebuilds exactly; `out` is unspecified).
std::shared_ptr<ModeTable::Entry> interpolate_self_blocks(const Context& ctx, std::size_t b,
                                                          double a, ModeTable& table,
                                                          SelfBlocks& out);

}  // namespace vortexd::panel::detail
