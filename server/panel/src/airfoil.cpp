#include "vortexd/panel/airfoil.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <istream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "vortexd/panel/format.h"

namespace vortexd::panel {

namespace {

using Vector2 = Eigen::Vector2d;

void check_panels(int panels, const char* who) {
  if (panels < 8 || panels % 2 != 0) {
    std::ostringstream s;
    s << who << ": panels = " << panels << ": must be even and >= 8";
    throw std::invalid_argument(s.str());
  }
}

/// Cosine station i of m (0 at the leading edge, 1 at the trailing edge).
double cosine_station(int i, int m) {
  return 0.5 * (1.0 - std::cos(std::numbers::pi * static_cast<double>(i) / m));
}

// ---------------------------------------------------------------------------------------------
// .dat parsing

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

[[noreturn]] void fail(const std::string& source, int line, const std::string& what) {
  std::ostringstream s;
  s << "airfoil file '" << source << "', line " << line << ": " << what;
  throw std::runtime_error(s.str());
}

struct DataLine {
  Vector2 v;
  int line;
};

/// Parses "a b" (blank or comma separated) into two finite numbers.
Vector2 parse_pair(const std::string& text, const std::string& source, int line) {
  std::string t = text;
  std::replace(t.begin(), t.end(), ',', ' ');
  std::istringstream in(t);
  std::string tok;
  std::vector<std::string> toks;
  while (in >> tok) toks.push_back(tok);
  if (toks.size() != 2) {
    std::ostringstream s;
    s << "expected two values 'x y', got " << toks.size() << " in '" << text << "'";
    fail(source, line, s.str());
  }
  Vector2 v;
  for (int i = 0; i < 2; ++i) {
    const char* begin = toks[i].c_str();
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(begin, &end);
    if (end == begin || *end != '\0') fail(source, line, "non-numeric value '" + toks[i] + "'");
    if (!std::isfinite(x) || errno == ERANGE)
      fail(source, line, "non-finite value '" + toks[i] + "'");
    v[i] = x;
  }
  return v;
}

bool is_count(double v) { return v >= 2.0 && v < 1e7 && v == std::floor(v); }

}  // namespace

double airfoil_area(const Airfoil& airfoil) {
  const auto& p = airfoil.points;
  double a = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vector2& u = p[i];
    const Vector2& w = p[(i + 1) % p.size()];
    a += u.x() * w.y() - w.x() * u.y();
  }
  return 0.5 * a;
}

Airfoil naca4(const std::string& digits, int panels) {
  if (digits.size() != 4 ||
      !std::all_of(digits.begin(), digits.end(),
                   [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) {
    throw std::invalid_argument("naca4: digits = '" + digits + "': must be four digits, e.g. 2412");
  }
  check_panels(panels, "naca4");
  const double mc = (digits[0] - '0') / 100.0;  // maximum camber
  const double pc = (digits[1] - '0') / 10.0;   // its position
  const double t = std::stoi(digits.substr(2)) / 100.0;
  if (t <= 0.0) throw std::invalid_argument("naca4: digits = '" + digits + "': zero thickness");
  if ((mc > 0.0) != (pc > 0.0)) {
    throw std::invalid_argument("naca4: digits = '" + digits +
                                "': camber and its position must both be zero or both non-zero");
  }

  const auto thickness = [t](double x) {
    return 5.0 * t *
           (0.2969 * std::sqrt(x) + x * (-0.1260 + x * (-0.3516 + x * (0.2843 + x * -0.1036))));
  };
  // Camber line and its slope.
  const auto camber = [mc, pc](double x) -> std::pair<double, double> {
    if (mc == 0.0) return {0.0, 0.0};
    if (x < pc) return {mc / (pc * pc) * (2.0 * pc * x - x * x), 2.0 * mc / (pc * pc) * (pc - x)};
    const double q = (1.0 - pc) * (1.0 - pc);
    return {mc / q * (1.0 - 2.0 * pc + 2.0 * pc * x - x * x), 2.0 * mc / q * (pc - x)};
  };

  const int m = panels / 2;
  Airfoil a;
  a.name = "NACA " + digits;
  a.points.resize(panels);
  a.points[0] = Vector2(1.0, 0.0);  // closed TE: thickness and camber both vanish at x = 1
  a.points[m] = Vector2(0.0, 0.0);
  for (int i = 1; i < m; ++i) {
    const double x = cosine_station(i, m);
    const double yt = thickness(x);
    const auto [yc, slope] = camber(x);
    const double theta = std::atan(slope);
    const Vector2 n(-std::sin(theta), std::cos(theta));  // unit normal to the camber line
    const Vector2 c(x, yc);
    a.points[m - i] = c + yt * n;  // upper
    a.points[m + i] = c - yt * n;  // lower
  }
  return a;
}

Airfoil parse_dat(std::istream& in, const std::string& source) {
  std::string raw;
  int line_no = 0;
  std::string title;
  bool have_title = false;
  std::vector<DataLine> data;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string text = trim(raw);
    if (!have_title) {
      if (text.empty()) continue;
      title = text;
      have_title = true;
      continue;
    }
    if (text.empty()) continue;
    data.push_back({parse_pair(text, source, line_no), line_no});
  }
  if (!have_title) fail(source, line_no, "empty file (no title line)");
  const int last_line = line_no;
  auto too_few = [&](std::size_t found) {
    std::ostringstream s;
    s << "an airfoil needs at least 5 points, found " << found;
    fail(source, last_line, s.str());
  };

  std::vector<Vector2> contour;
  if (!data.empty() && is_count(data[0].v.x()) && is_count(data[0].v.y())) {
    // Lednicer: counts, then upper LE -> TE, then lower LE -> TE.
    const auto nu = static_cast<std::size_t>(data[0].v.x());
    const auto nl = static_cast<std::size_t>(data[0].v.y());
    const std::size_t have = data.size() - 1;
    if (have < 5) too_few(have);
    if (have != nu + nl) {
      std::ostringstream s;
      s << "the header on line " << data[0].line << " declares " << nu << " + " << nl
        << " points, but the file has " << have;
      fail(source, have > nu + nl ? data[1 + nu + nl].line : last_line, s.str());
    }
    for (std::size_t i = nu; i >= 1; --i) contour.push_back(data[i].v);  // upper TE -> LE
    const std::size_t first_lower = 1 + nu;
    for (std::size_t i = first_lower; i < data.size(); ++i) {
      if (i == first_lower && (data[i].v - contour.back()).norm() <= 1e-12) continue;  // shared LE
      contour.push_back(data[i].v);
    }
  } else {
    if (data.size() < 5) too_few(data.size());
    for (const auto& d : data) contour.push_back(d.v);
  }

  // Drop consecutive duplicates, then close the trailing edge.
  std::vector<Vector2> pts;
  pts.reserve(contour.size());
  for (const auto& p : contour)
    if (pts.empty() || (p - pts.back()).norm() > 1e-12) pts.push_back(p);
  if (pts.size() >= 2) {
    const Vector2 mid = 0.5 * (pts.front() + pts.back());
    pts.pop_back();
    pts.front() = mid;  // coincident TE points: mid == the point itself
  }
  if (pts.size() < 4) {
    std::ostringstream s;
    s << "only " << pts.size() << " distinct points remain after closing the trailing edge";
    fail(source, last_line, s.str());
  }
  Airfoil a;
  a.name = title;
  a.points = std::move(pts);
  if (airfoil_area(a) < 0.0) std::reverse(a.points.begin() + 1, a.points.end());
  return a;
}

Airfoil read_dat(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("airfoil file '" + path + "': cannot be opened");
  return parse_dat(in, path);
}

namespace {

/// Monotone piecewise-cubic Hermite interpolant through (x_i, y_i), x strictly increasing.
/// Derivatives: weighted harmonic mean of adjacent slopes inside, zero at extrema (Fritsch and
/// Butland 1984); one-sided three-point estimates at the ends, limited to preserve shape.
class MonotoneCubic {
 public:
  MonotoneCubic(std::vector<double> x, std::vector<double> y) : x_(std::move(x)), y_(std::move(y)) {
    const std::size_t n = x_.size();
    d_.assign(n, 0.0);
    std::vector<double> h(n - 1), delta(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i) {
      h[i] = x_[i + 1] - x_[i];
      delta[i] = (y_[i + 1] - y_[i]) / h[i];
    }
    if (n == 2) {
      d_[0] = d_[1] = delta[0];
      return;
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
      if (delta[i - 1] * delta[i] <= 0.0) continue;
      const double w1 = 2.0 * h[i] + h[i - 1], w2 = h[i] + 2.0 * h[i - 1];
      d_[i] = (w1 + w2) / (w1 / delta[i - 1] + w2 / delta[i]);
    }
    d_[0] = end_slope(h[0], h[1], delta[0], delta[1]);
    d_[n - 1] = end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
  }

  double operator()(double x) const {
    const auto it = std::upper_bound(x_.begin(), x_.end(), x);
    std::size_t i = it == x_.begin() ? 0 : static_cast<std::size_t>(it - x_.begin()) - 1;
    i = std::min(i, x_.size() - 2);
    const double h = x_[i + 1] - x_[i];
    const double t = (x - x_[i]) / h;
    const double t2 = t * t, t3 = t2 * t;
    return (2 * t3 - 3 * t2 + 1) * y_[i] + (t3 - 2 * t2 + t) * h * d_[i] +
           (-2 * t3 + 3 * t2) * y_[i + 1] + (t3 - t2) * h * d_[i + 1];
  }

 private:
  static double end_slope(double h0, double h1, double d0, double d1) {
    double d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
    if (d * d0 <= 0.0) return 0.0;
    if (d0 * d1 <= 0.0 && std::abs(d) > 3.0 * std::abs(d0)) return 3.0 * d0;
    return d;
  }

  std::vector<double> x_, y_, d_;
};

MonotoneCubic side(const std::vector<Vector2>& p, const std::string& name, const char* which) {
  std::vector<double> x, y;
  x.reserve(p.size());
  y.reserve(p.size());
  for (const auto& q : p) {
    if (!x.empty() && !(q.x() > x.back())) {
      std::ostringstream s;
      s << "resample: the " << which << " surface of '" << name
        << "' is not single-valued in x near x = " << format_number(q.x());
      throw std::runtime_error(s.str());
    }
    x.push_back(q.x());
    y.push_back(q.y());
  }
  return MonotoneCubic(std::move(x), std::move(y));
}

}  // namespace

Airfoil resample(const Airfoil& raw, int panels) {
  check_panels(panels, "resample");
  const auto& p = raw.points;
  const std::size_t n = p.size();
  if (n < 4) {
    std::ostringstream s;
    s << "resample: airfoil '" << raw.name << "' has " << n << " points, needs at least 4";
    throw std::runtime_error(s.str());
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!p[i].allFinite()) {
      std::ostringstream s;
      s << "resample: airfoil '" << raw.name << "': point " << i << " is not finite";
      throw std::runtime_error(s.str());
    }
  std::size_t le = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (p[i].x() < p[le].x()) le = i;
  const double x_le = p[le].x(), chord = p[0].x() - x_le;
  if (le == 0 || !(chord > 0.0))
    throw std::runtime_error("resample: airfoil '" + raw.name +
                             "': the trailing edge (first point) must lie behind the leading edge");

  auto normalised = [&](std::size_t i) { return Vector2((p[i].x() - x_le) / chord, p[i].y() / chord); };
  std::vector<Vector2> upper, lower;  // both from the leading edge to the trailing edge
  for (std::size_t i = le + 1; i-- > 0;) upper.push_back(normalised(i));
  for (std::size_t i = le; i < n; ++i) lower.push_back(normalised(i));
  lower.push_back(normalised(0));
  upper.back().x() = lower.back().x() = 1.0;  // exact, despite rounding
  upper.front().x() = lower.front().x() = 0.0;
  const MonotoneCubic yu = side(upper, raw.name, "upper");
  const MonotoneCubic yl = side(lower, raw.name, "lower");

  const int m = panels / 2;
  Airfoil a;
  a.name = raw.name;
  a.points.resize(panels);
  a.points[0] = upper.back();
  a.points[m] = upper.front();
  for (int i = 1; i < m; ++i) {
    const double x = cosine_station(i, m);
    a.points[m - i] = Vector2(x, yu(x));
    a.points[m + i] = Vector2(x, yl(x));
  }
  return a;
}

}  // namespace vortexd::panel
