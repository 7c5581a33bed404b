// Bearer tokens and the loopback test; see auth.h for the contract.
#include "auth.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vortexd::daemon {

namespace {

bool valid_owner(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '@' || c == '-';
  });
}

bool valid_token(const std::string& s) {
  if (s.size() < 16 || s.size() > 512) return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return c > 0x20 && c < 0x7f; });
}

/// Equal in constant time over the bytes of `stored` (the length of a guess is not secret).
bool same(std::string_view stored, std::string_view guess) {
  unsigned char diff = stored.size() == guess.size() ? 0 : 1;
  for (std::size_t i = 0; i < stored.size(); ++i)
    diff |= static_cast<unsigned char>(stored[i] ^ (i < guess.size() ? guess[i] : 0));
  return diff == 0;
}

}  // namespace

TokenTable TokenTable::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("auth tokens " + path + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  return parse(text.str(), path);
}

TokenTable TokenTable::parse(const std::string& text, const std::string& name) {
  TokenTable table;
  std::set<std::string> tokens;
  std::istringstream lines(text);
  std::string line;
  for (int n = 1; std::getline(lines, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream words(line);
    std::string owner, token, extra;
    words >> owner >> token;
    const std::string where = name + ":" + std::to_string(n);
    if (words >> extra) throw std::runtime_error(where + ": expected \"owner token\", found more words");
    if (!valid_owner(owner)) throw std::runtime_error(where + ": owner must be 1..64 of [A-Za-z0-9._@-]");
    if (!valid_token(token))
      throw std::runtime_error(where + ": token must be 16..512 printable characters without spaces");
    if (!tokens.insert(token).second) throw std::runtime_error(where + ": duplicate token");
    table.entries_.emplace_back(token, owner);
  }
  if (table.entries_.empty()) throw std::runtime_error(name + ": no tokens");
  return table;
}

std::optional<std::string> TokenTable::owner_of(std::string_view authorization) const {
  constexpr std::string_view scheme = "bearer ";
  if (authorization.size() <= scheme.size()) return std::nullopt;
  for (std::size_t i = 0; i < scheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(authorization[i])) != scheme[i]) return std::nullopt;
  const std::string_view token = authorization.substr(scheme.size());
  std::optional<std::string> owner;
  for (const auto& [stored, who] : entries_)  // no early exit: every token is compared
    if (same(stored, token)) owner = who;
  return owner;
}

std::vector<std::string> TokenTable::owners() const {
  std::set<std::string> s;
  for (const auto& [t, o] : entries_) s.insert(o);
  return {s.begin(), s.end()};
}

std::optional<std::string> owner_of_call(const TokenTable& tokens,
                                         const std::vector<std::string_view>& authorization,
                                         std::string* error) {
  std::optional<std::string> owner;
  for (const std::string_view value : authorization) owner = tokens.owner_of(value);
  if (authorization.empty())
    *error = "missing credentials: send the metadata \"authorization: Bearer <token>\"";
  else if (authorization.size() > 1 || !owner) *error = "invalid credentials: unknown bearer token";
  else return owner;
  return std::nullopt;
}

bool is_loopback(const std::string& address) {
  // A unix domain socket is reachable from this machine only (its file's permissions decide who).
  if (address.rfind("unix:", 0) == 0 || address.rfind("unix-abstract:", 0) == 0) return true;
  std::string host = address;
  if (!host.empty() && host.front() == '[') {
    const auto close = host.find(']');
    host = close == std::string::npos ? host.substr(1) : host.substr(1, close - 1);
  } else {
    const auto colon = host.rfind(':');
    if (colon != std::string::npos && host.find(':') == colon) host = host.substr(0, colon);
  }
  if (host.rfind("ipv4:", 0) == 0) host = host.substr(5);
  if (host == "localhost" || host == "::1") return true;
  // 127.0.0.0/8, dotted quad
  int parts = 0, value = -1;
  bool ok = host.rfind("127.", 0) == 0;
  for (char c : host) {
    if (c == '.') {
      if (value < 0 || value > 255) ok = false;
      ++parts;
      value = -1;
    } else if (c >= '0' && c <= '9') {
      value = (value < 0 ? 0 : std::min(value, 1000) * 10) + (c - '0');
    } else {
      ok = false;
    }
  }
  return ok && parts == 3 && value >= 0 && value <= 255;
}

}  // namespace vortexd::daemon
