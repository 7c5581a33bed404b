// bench_persistence: what durability costs per Step, in process (no gRPC): the kite of
// tests/bench/bench_service.cpp (Clark-Y, 342 panels, free wake, max_rows 50, wind 10 m/s at
// 8 deg) stepped through the session layer three ways in lockstep, each pair of steps seeing
// the same machine load:
//   memory   SessionManager without a store (today's in-memory daemon)
//   normal   with a Store, synchronous = NORMAL (survives kill -9; the daemon's default)
//   full     with a Store, synchronous = FULL (also survives power loss: an fsync per commit)
// After 60 warm-up steps of 0.025 s (the wake at max_rows), N steps of 0.005 s; prints the
// median step time of each, the median extra cost of normal and full over memory, the record
// size and the encode time. Usage: bench_persistence [N=100] [DIR=/tmp]  (DIR: where the
// stores go; use the disk the daemon's --data-dir would be on).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "convert.h"
#include "service.h"
#include "vortexd/session/record.h"
#include "vortexd/session/store.h"
#include "kite_wing_request.h"

namespace v1 = vortexd::v1;
namespace session = vortexd::session;
using Clock = std::chrono::steady_clock;

namespace {

v1::CreateSessionRequest kite() {
  return vortexd::testing::kite_wing_request(VORTEXD_SOURCE_DIR, 50, "");
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 100;
  const std::string base = argc > 2 ? argv[2] : "/tmp";
  const std::string dir = base + "/vortexd-bench-persistence-" + std::to_string(getpid());
  session::Limits limits;
  limits.solver_threads = 1;
  const auto request = kite();
  session::Store normal_store(dir + "/normal", session::Store::Sync::kNormal);
  session::Store full_store(dir + "/full", session::Store::Sync::kFull);
  auto options = [&](session::Store* s) {
    session::ManagerOptions o;
    o.store = s;
    o.rebuild = vortexd::daemon::rebuild_from_request(limits);
    return o;
  };
  session::SessionManager memory(limits), normal(limits, options(&normal_store)), full(limits, options(&full_store));
  std::vector<std::pair<session::SessionManager*, std::string>> sides;
  for (auto* m : {&memory, &normal, &full})
    sides.emplace_back(m, m->create(vortexd::daemon::to_setup(request, limits), "", request.SerializeAsString())->id());
  session::StateUpdate wind;
  wind.wind = vortexd::panel::Vector3(10 * std::cos(8 * M_PI / 180), 0, 10 * std::sin(8 * M_PI / 180));
  for (auto& [m, id] : sides) m->acquire(id)->set_state(wind);

  std::vector<std::vector<double>> t(3);
  std::vector<double> extra_normal, extra_full;
  for (int k = 0; k < 60 + n; ++k) {
    const double dt = k < 60 ? 0.025 : 0.005;
    double s[3];
    for (int i = 0; i < 3; ++i) {
      auto lease = sides[i].first->acquire(sides[i].second);
      const auto start = Clock::now();
      lease->step(dt, static_cast<std::uint64_t>(k));
      s[i] = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    }
    if (k < 60) continue;
    for (int i = 0; i < 3; ++i) t[i].push_back(s[i]);
    extra_normal.push_back(s[1] - s[0]);
    extra_full.push_back(s[2] - s[0]);
  }
  auto lease = memory.acquire(sides[0].second);
  std::vector<double> enc;
  std::size_t bytes = 0;
  for (int i = 0; i < 50; ++i) {
    const auto start = Clock::now();
    bytes = session::record::encode_snapshot(lease->snapshot()).size();
    enc.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::printf("kite, %d panels, %d wake panels, %d steps of 0.005 s after 60 warm-up steps (medians)\n",
              lease->info().panels, lease->info().wake_panels, n);
  std::printf("  step, memory only           %8.3f ms\n", median(t[0]));
  std::printf("  step, store NORMAL          %8.3f ms   extra %+.3f ms per step\n", median(t[1]), median(extra_normal));
  std::printf("  step, store FULL (fsync)    %8.3f ms   extra %+.3f ms per step\n", median(t[2]), median(extra_full));
  std::printf("  state record %zu bytes, encoded in %.3f ms\n", bytes, median(enc));
  std::filesystem::remove_all(dir);
  return 0;
}
