// Authentication of callers by bearer token, and the listening-address policy.
//
// Contract
// - A token file has one "owner token" pair per line; blank lines and lines starting with '#'
//   are ignored. Owner: 1..64 of [A-Za-z0-9._@-]; token: 16..512 printable ASCII characters
//   without spaces. Tokens are unique (an owner may have several). load() throws
//   std::runtime_error naming the file and line for anything else, and when the file has no
//   token at all (a daemon with --auth-tokens must never accept everyone).
// - owner_of(header) takes the value of the "authorization" metadata and answers the owner for
//   "Bearer <token>" (scheme case-insensitive, one space) with a known token, nullopt otherwise.
//   The comparison reads every stored token in full (constant time in the token's bytes), so
//   response times do not reveal how much of a guess was right.
// - owner_of_call(tokens, values, &error): the same for a whole call (all its authorization
//   values); the gRPC service and reflection both use it.
// - is_loopback(address): true when the host of host:port is localhost, 127.0.0.0/8 or ::1
//   (bracketed or not), and for unix: and unix-abstract: addresses (local by construction).
//   Any other host, including 0.0.0.0 and [::], is remote.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace vortexd::daemon {

class TokenTable {
 public:
  static TokenTable load(const std::string& path);
  /// From text in the file's format; `name` is used in error messages.
  static TokenTable parse(const std::string& text, const std::string& name);

  std::optional<std::string> owner_of(std::string_view authorization) const;
  std::size_t size() const { return entries_.size(); }
  /// Distinct owners, sorted.
  std::vector<std::string> owners() const;

 private:
  std::vector<std::pair<std::string, std::string>> entries_;  ///< token, owner
};

/// Who a call is: `authorization` holds every value of its "authorization" metadata, in
/// order. The owner for exactly one value with a known token; otherwise nullopt, and `error`
/// (not null) gets the UNAUTHENTICATED message ("missing credentials: ..." for none, "invalid
/// credentials: unknown bearer token" for an unknown token or more than one value).
std::optional<std::string> owner_of_call(const TokenTable& tokens,
                                         const std::vector<std::string_view>& authorization,
                                         std::string* error);

bool is_loopback(const std::string& address);

}  // namespace vortexd::daemon
