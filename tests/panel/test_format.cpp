// format.h: numbers in error messages read back to the value given.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "fixtures.h"
#include "vortexd/panel/format.h"

using namespace vortexd::panel;
using namespace vortexd::panel::testing;

namespace {

double read_back(const std::string& text) {
  double v = 0.0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  EXPECT_EQ(r.ec, std::errc()) << text;
  EXPECT_EQ(r.ptr, text.data() + text.size()) << text;
  return v;
}

}  // namespace

TEST(Format, DoublesAreTheShortestTextThatReadsBack) {
  EXPECT_EQ(format_number(0.1234567891), "0.1234567891");
  EXPECT_EQ(format_number(1e-300), "1e-300");
  EXPECT_EQ(format_number(-1.0), "-1");
  EXPECT_EQ(format_number(0.1), "0.1");
  EXPECT_EQ(format_number(2000.0), "2000");
  EXPECT_EQ(format_number(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(format_number(-std::numeric_limits<double>::infinity()), "-inf");
  EXPECT_EQ(format_number(std::numeric_limits<double>::quiet_NaN()), "nan");
  EXPECT_EQ(format_number(-std::numeric_limits<double>::quiet_NaN()), "nan");
  for (double v : {0.1234567891, 1e-300, -2.2250738585072014e-308, 4.9e-324, 1.0 / 3.0,
                   std::numeric_limits<double>::max(), -0.0, 123456789.123456789, 1e189}) {
    const std::string text = format_number(v);
    EXPECT_EQ(std::signbit(read_back(text)), std::signbit(v)) << text;
    EXPECT_EQ(read_back(text), v) << text;
  }
}

TEST(Format, IntegersArePlainDecimals) {
  EXPECT_EQ(format_number(0), "0");
  EXPECT_EQ(format_number(-12), "-12");
  EXPECT_EQ(format_number(std::size_t{176}), "176");
  EXPECT_EQ(format_number(std::numeric_limits<std::uint64_t>::max()), "18446744073709551615");
  EXPECT_EQ(format_number(std::numeric_limits<long long>::min()), "-9223372036854775808");
}

// The engine's messages carry the value given, every digit of it.
TEST(Format, EngineMessagesCarryTheValueGiven) {
  Solver solver(model_of(validation_wing(8, 4)), Options{});
  Workspace ws = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = wind_at(10.0, 0.05);
  for (double dt : {-0.1234567891, -1e-300}) {
    try {
      solver.step(ws, s, dt);
      ADD_FAILURE() << dt;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), "dt = " + format_number(dt) + ": must be > 0 and finite");
      EXPECT_NE(std::string(e.what()).find(dt < -1e-3 ? "-0.1234567891" : "-1e-300"),
                std::string::npos);
    }
  }
}
