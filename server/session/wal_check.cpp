#include "vortexd/session/wal_check.h"

#include <cstdint>
#include <fstream>
#include <iterator>

namespace vortexd::session {

namespace {

constexpr std::size_t kHeaderBytes = 32;
constexpr std::size_t kFrameHeaderBytes = 24;

std::uint32_t big_endian(const std::string& b, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3]));
}

std::uint32_t little_endian(const std::string& b, std::size_t at) {
  return static_cast<std::uint32_t>(static_cast<unsigned char>(b[at])) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 1])) << 8) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 2])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(b[at + 3])) << 24);
}

/// SQLite's WAL checksum over bytes [at, at + n) (n a multiple of 8), continuing from s.
struct Sum {
  std::uint32_t s0 = 0, s1 = 0;
  void add(const std::string& b, std::size_t at, std::size_t n, bool big) {
    for (std::size_t i = at; i + 8 <= at + n; i += 8) {
      s0 += (big ? big_endian(b, i) : little_endian(b, i)) + s1;
      s1 += (big ? big_endian(b, i + 4) : little_endian(b, i + 4)) + s0;
    }
  }
};

}  // namespace

WalCheck check_wal(const std::string& path) {
  WalCheck r;
  std::ifstream in(path, std::ios::binary);
  if (!in) return r;  // no WAL: nothing to lose
  const std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    r.detail = "cannot read " + path;
    return r;
  }
  if (b.size() < kHeaderBytes) return r;
  const std::uint32_t magic = big_endian(b, 0);
  const std::uint32_t page = big_endian(b, 8);
  const bool valid_page = page >= 512 && page <= 65536 && (page & (page - 1)) == 0;
  if ((magic != 0x377f0682U && magic != 0x377f0683U) || !valid_page) {
    // Not a WAL header SQLite would use; frames cannot even be delimited.
    if (b.size() > kHeaderBytes) {
      r.header_damaged = true;
      r.detail =
          path + ": the WAL header is damaged (magic or page size): SQLite ignores the whole WAL";
    }
    return r;
  }
  const bool big = (magic & 1U) != 0;
  const std::size_t frame = kFrameHeaderBytes + page;
  const std::uint32_t salt1 = big_endian(b, 16), salt2 = big_endian(b, 20);
  Sum sum;
  sum.add(b, 0, 24, big);
  r.header_damaged = sum.s0 != big_endian(b, 24) || sum.s1 != big_endian(b, 28);
  bool damaged = r.header_damaged;
  std::string pending;  // pages of the valid frames after the last valid commit: lost with it
  for (std::size_t at = kHeaderBytes; at + frame <= b.size(); at += frame) {
    const bool ours = big_endian(b, at + 8) == salt1 && big_endian(b, at + 12) == salt2;
    if (!ours && !r.header_damaged) break;  // an older log's frame: the end of this one
    const bool commit = big_endian(b, at + 4) != 0;
    if (!damaged) {
      Sum next = sum;
      next.add(b, at, 8, big);
      next.add(b, at + kFrameHeaderBytes, page, big);
      if (next.s0 == big_endian(b, at + 16) && next.s1 == big_endian(b, at + 20)) {
        sum = next;
        ++r.valid_frames;
        if (commit) {
          ++r.valid_commits;
          pending.clear();
        } else {
          pending.append(b, at + kFrameHeaderBytes, page);
        }
        continue;
      }
      damaged = true;
    }
    ++r.damaged_frames;
    if (commit) ++r.damaged_commits;
    r.damaged_pages.append(b, at + kFrameHeaderBytes, page);
  }
  if (r.damaged_frames == 0) return r;
  r.damaged_pages.insert(0, pending);
  r.lost_acknowledged =
      r.damaged_commits > 0 && (r.header_damaged || r.valid_commits > 0 || r.damaged_frames > 1);
  r.detail =
      path + ": " +
      (r.header_damaged ? std::string("the WAL header's checksum fails")
                        : "frame " + std::to_string(r.valid_frames + 1) + "'s checksum fails") +
      "; SQLite drops " + std::to_string(r.damaged_frames) + " frames holding " +
      std::to_string(r.damaged_commits) + " committed transactions" +
      (r.lost_acknowledged ? std::string(" that had been acknowledged")
                           : std::string(" (possibly a torn last write, not an acknowledged one)"));
  return r;
}

}  // namespace vortexd::session
