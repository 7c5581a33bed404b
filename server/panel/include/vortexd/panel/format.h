// Numbers in error messages: the one formatter of the engine, the session and the daemon.
//
// Contract
// - format_number(double) is the shortest text that reads back (std::from_chars, strtod) to the
//   same double: std::to_chars without a precision. So a message shows exactly the value it was
//   given: "0.1", "-1", "0.1234567891", "1e-300", "1.7976931348623157e+308", "inf", "-inf",
//   "nan" (the sign of a NaN is not shown).
// - format_number(integer) is the plain decimal value ("-12", "18446744073709551615").
// - Pure functions; never throw except std::bad_alloc.
#pragma once

#include <charconv>
#include <concepts>
#include <string>

namespace vortexd::panel {

std::string format_number(double v);

template <std::integral T>
std::string format_number(T v) {
  char buf[24];  // 20 digits of a 64-bit value, a sign and room to spare
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace vortexd::panel
