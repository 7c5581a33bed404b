// WalCheck: finds committed transactions that SQLite would silently drop from a damaged WAL.
//
// Why: SQLite reads a WAL (write-ahead log) up to the first frame whose checksum fails and
// ignores the rest, because after a crash that is how a torn last write looks. A byte flipped
// in a WAL that holds acknowledged steps then brings the sessions back one or more steps
// earlier, silently (issue 12). The store runs this check before SQLite opens the database.
//
// Contract
// - check_wal(path) reads the WAL file (format: https://www.sqlite.org/fileformat2.html#walformat)
//   and returns what it found. A missing or empty file, or one shorter than its 32-byte header,
//   is clean. It throws nothing for any content (a damaged file is what it is for); a file it
//   cannot read is reported in `detail` and treated as clean.
// - valid_frames: the frames SQLite will use (matching salts and a checksum chain that holds).
//   A complete frame after them that has the log's salts but breaks the chain starts the
//   damage: damaged_frames counts it and the complete frames with the same salts after it,
//   damaged_commits the commit frames among them. damaged_pages holds the page images of every
//   frame SQLite drops with them (from the last valid commit on: the first frames of a damaged
//   transaction go with it), for finding the sessions they touched.
// - lost_acknowledged: damaged_commits > 0 and the damage cannot be a torn write of a process
//   that died (no acknowledged transaction is lost then). The store's WAL is truncated after the
//   first commit of each restarted log (journal_size_limit = 0), so a torn write leaves at most
//   an incomplete last frame, or a complete frame over an old log's frame only in the first
//   transaction of a restarted log. Hence: a valid commit frame before the damage, or complete
//   frames with the log's salts after the damaged one, mean a transaction that was committed
//   (acknowledged) is gone. What stays undetected: damage in the first transaction after a
//   restart of the log, damage to a frame's salt (it reads as an old log's frame), and damage to
//   the WAL header (SQLite then ignores the whole WAL; reported as header_damaged).
#pragma once

#include <cstddef>
#include <string>

namespace vortexd::session {

struct WalCheck {
  std::size_t valid_frames = 0;
  std::size_t valid_commits = 0;
  std::size_t damaged_frames = 0;
  std::size_t damaged_commits = 0;
  bool header_damaged = false;  ///< the header's checksum fails: SQLite ignores every frame
  bool lost_acknowledged = false;
  std::string damaged_pages;  ///< page images of the frames dropped, concatenated
  std::string detail;         ///< a sentence for the log when anything is damaged or unreadable
};

WalCheck check_wal(const std::string& path);

}  // namespace vortexd::session
