#include "vortexd/panel/sphere.h"

#include <array>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "vortexd/panel/format.h"

namespace vortexd::panel {

Surface make_sphere(double radius, int n, const Eigen::Vector3d& centre) {
  if (!(radius > 0.0) || !std::isfinite(radius) || n < 1 || !centre.allFinite()) {
    std::ostringstream s;
    s << "make_sphere: radius = " << format_number(radius) << ", n = " << n
      << ": radius must be > 0 and finite, n >= 1, centre finite";
    throw std::invalid_argument(s.str());
  }
  // Nodes are addressed by integer cube-lattice coordinates (i, j, k) in [0, n]^3 with at least
  // one coordinate on the boundary; the lattice index makes shared edge and corner nodes unique.
  const int q = n + 1;
  std::vector<double> u(q);
  for (int i = 0; i <= n; ++i)
    u[i] = std::tan(std::numbers::pi * (static_cast<double>(i) / n - 0.5) / 2.0);
  u[0] = -1.0;
  u[n] = 1.0;
  if (n % 2 == 0) u[n / 2] = 0.0;

  std::vector<int> index(static_cast<std::size_t>(q) * q * q, -1);
  std::vector<Vector3> nodes;
  nodes.reserve(static_cast<std::size_t>(6 * n * n + 2));
  auto node = [&](const std::array<int, 3>& c) {
    int& id = index[(static_cast<std::size_t>(c[0]) * q + c[1]) * q + c[2]];
    if (id < 0) {
      id = static_cast<int>(nodes.size());
      nodes.push_back(centre + radius * Vector3(u[c[0]], u[c[1]], u[c[2]]).normalized());
    }
    return id;
  };

  std::vector<Surface::Panel> panels;
  panels.reserve(static_cast<std::size_t>(6 * n * n));
  for (int d = 0; d < 3; ++d) {
    // (d1, d2) cyclic after d, so e_d1 x e_d2 = e_d: (p, q) counter-clockwise seen from +e_d.
    const int d1 = (d + 1) % 3, d2 = (d + 2) % 3;
    for (const int side : {0, n}) {
      for (int a = 0; a < n; ++a) {
        for (int b = 0; b < n; ++b) {
          auto at = [&](int pa, int pb) {
            std::array<int, 3> c{};
            c[d] = side;
            c[d1] = pa;
            c[d2] = pb;
            return node(c);
          };
          if (side == n)
            panels.push_back({at(a, b), at(a + 1, b), at(a + 1, b + 1), at(a, b + 1)});
          else
            panels.push_back({at(a, b), at(a, b + 1), at(a + 1, b + 1), at(a + 1, b)});
        }
      }
    }
  }
  return Surface("sphere", SurfaceKind::kNonLifting, std::move(nodes), std::move(panels));
}

}  // namespace vortexd::panel
