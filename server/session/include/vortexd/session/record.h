// Record: the binary form of a session's data in the store (store.h). Compact, versioned,
// checksummed; no protobuf, no SQLite here.
//
// Contract
// - Layout of every record: "VXR" + kind (1 byte), format version (u16), reserved (u16 = 0),
//   payload length (u64), payload, CRC-32 (IEEE 802.3, as zlib) of everything before it (u32).
//   Integers little-endian; doubles as their IEEE-754 bits, so a decoded State is bit for bit
//   the encoded one (rollback identity holds across a restart).
// - Kinds: kSnapshot (a SessionSnapshot: panel State, mode amplitudes and rates, the last step's
// answer and
//   dt), kInfo (Info plus the owner, for listing a session without loading it), kRecipe (opaque
//   bytes, e.g. a serialised CreateSessionRequest, plus the owner).
// - decode_*() never trusts the input: a wrong magic, kind or version, a length that does not
//   match, a checksum mismatch, a count larger than the bytes left, trailing bytes or a
//   non-canonical flag all throw SessionError(Code::kDataLoss) with a message saying which; no
//   allocation exceeds the record's size. Decoded values are not checked against a model
//   (Session::recover() does that).
// - kFormatVersion changes whenever the payload layout changes; an unknown version is kDataLoss
//   (never a silent misread). Older versions this daemon knows are read: version 1 (before the
//   deformation rates) decodes with zero rates and no node velocities; versions 1 and 2 (before
//   the second-order dphi/dt) decode with no dphi/dt history, so the first step after recovery
//   is first order, as after a start. The test Durability.RecordLayoutMatchesEngineTypes fails when
//   a panel type gains or loses a member, as a reminder to bump it.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "vortexd/session/session.h"

namespace vortexd::session::record {

inline constexpr std::uint16_t kFormatVersion = 3;
inline constexpr std::uint16_t kOldestFormatVersion = 1;

enum class Kind : std::uint8_t { kSnapshot = 1, kInfo = 2, kRecipe = 3 };

/// CRC-32 (polynomial 0xEDB88320, init and final xor 0xFFFFFFFF).
std::uint32_t crc32(std::string_view bytes);

std::string encode_snapshot(const SessionSnapshot& snapshot);
SessionSnapshot decode_snapshot(std::string_view record);

struct StoredInfo {
  std::string owner;
  Info info;
};
std::string encode_info(const std::string& owner, const Info& info);
StoredInfo decode_info(std::string_view record);

struct Recipe {
  std::string owner;
  std::string bytes;
};
std::string encode_recipe(const std::string& owner, std::string_view bytes);
Recipe decode_recipe(std::string_view record);

}  // namespace vortexd::session::record
