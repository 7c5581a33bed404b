#include "vortexd/panel/format.h"

#include <cmath>

namespace vortexd::panel {

std::string format_number(double v) {
  if (std::isnan(v)) return "nan";  // to_chars would print "-nan" for a negative NaN
  char buf[32];  // the longest shortest form is 24 characters ("-2.2250738585072014e-308")
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace vortexd::panel
