// load_test: a bounded load generator over localhost. C clients (threads, one vortexd::client::
// Client each, so one HTTP/2 connection each) create a kite-sized session each (the kite of
// tests/bench/bench_service.cpp: Clark-Y, 342 panels, free wake; max_rows 20 here so the step
// cost is stationary after a few seconds), set the wind, then step it (dt 0.005 s, SetState of
// a slowly varying wind every 10 steps) until the time is up. Prints throughput (steps/s over
// all clients), Step latency p50 / p90 / p99 / max (client side, call to decoded answer) and the
// number of errors; exit 1 on any error (the test's only assertion: zero errors under load).
//
// Usage: load_test [--clients 32] [--seconds 10] [--address HOST:PORT | --vortexd BIN]
//                  [--data-dir DIR] [--token T] [--defaults 1]
// Without --address it starts BIN (default: the vortexd next to this program) on a free port
// with --solver-threads 1 and --max-sessions clients + 4 (and --data-dir DIR, to measure with
// persistence); with --defaults 1 with no limit flags at all (the daemon's defaults: 64
// sessions, threads 2 x max-sessions + 16, one solver thread per session).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "vortexd/client/client.h"
#include "vortexd/client/local_daemon.h"
#include "kite_wing_request.h"

namespace v1 = vortexd::v1;
using Clock = std::chrono::steady_clock;

namespace {

v1::CreateSessionRequest kite(int k) {
  return vortexd::testing::kite_wing_request(VORTEXD_SOURCE_DIR, 20, "load " + std::to_string(k));
}

double percentile(std::vector<double>& v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::min<double>(v.size() - 1, std::floor(p * (v.size() - 1) + 0.5)));
  return v[i];
}

}  // namespace

int main(int argc, char** argv) {
  int clients = 32;
  double seconds = 10;
  std::string address, binary, data_dir, token;
  bool defaults = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--clients") clients = std::stoi(v);
    else if (a == "--seconds") seconds = std::stod(v);
    else if (a == "--address") address = v;
    else if (a == "--vortexd") binary = v;
    else if (a == "--data-dir") data_dir = v;
    else if (a == "--token") token = v;
    else if (a == "--defaults") defaults = v == "1";
    else {
      std::fprintf(stderr, "load_test: unknown flag %s\n", a.c_str());
      return 2;
    }
  }
  std::unique_ptr<vortexd::client::LocalDaemon> daemon;
  if (address.empty()) {
    std::vector<std::string> args = {"--log-level", "warn"};
    if (!defaults)
      args.insert(args.end(),
                  {"--solver-threads", "1", "--max-sessions", std::to_string(clients + 4)});
    if (!data_dir.empty()) args.insert(args.end(), {"--data-dir", data_dir});
    daemon = std::make_unique<vortexd::client::LocalDaemon>(
        binary.empty() ? vortexd::client::LocalDaemon::sibling_binary() : binary, args);
    address = daemon->address();
  }
  std::atomic<long> errors{0}, steps{0};
  std::mutex mutex;
  std::vector<double> latencies;  // ms
  std::vector<std::string> first_errors;
  std::atomic<int> ready{0};
  std::atomic<bool> go{false};
  Clock::time_point start, stop;
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      std::vector<double> mine;
      try {
        vortexd::client::ClientOptions o;
        o.address = address;
        o.token = token;
        o.deadline = std::chrono::milliseconds(120000);
        vortexd::client::Client client(o);
        auto session = client.create_session(kite(c));
        const double a = 8 * M_PI / 180;
        session.set_wind({10 * std::cos(a), 0, 10 * std::sin(a)});
        session.step(0.025);  // the first step assembles the influence cache: not measured
        ++ready;
        while (!go.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        for (int k = 0; Clock::now() < stop; ++k) {
          if (k % 10 == 9) session.set_wind({10 * std::cos(a), 0.2 * std::sin(0.01 * k + c), 10 * std::sin(a)});
          const auto t0 = Clock::now();
          session.step(0.005);
          mine.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          ++steps;
        }
        session.close();
      } catch (const std::exception& e) {
        ++errors;
        ++ready;
        const std::lock_guard lock(mutex);
        if (first_errors.size() < 5) first_errors.push_back(e.what());
      }
      const std::lock_guard lock(mutex);
      latencies.insert(latencies.end(), mine.begin(), mine.end());
    });
  }
  while (ready.load() < clients) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  start = Clock::now();
  stop = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  go = true;
  for (auto& t : threads) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  const long n = steps.load();
  std::printf("load_test: %d clients, kite (342 panels, free wake, max_rows 20), %.1f s%s\n", clients, elapsed,
              data_dir.empty() ? "" : ", with --data-dir");
  std::printf("  steps %ld, throughput %.1f steps/s, errors %ld\n", n, n / elapsed, errors.load());
  std::printf("  Step latency ms: p50 %.1f  p90 %.1f  p99 %.1f  max %.1f\n", percentile(latencies, 0.5),
              percentile(latencies, 0.9), percentile(latencies, 0.99), percentile(latencies, 1.0));
  for (const auto& e : first_errors) std::printf("  error: %s\n", e.c_str());
  if (daemon) daemon->stop();
  return errors.load() == 0 && n > 0 ? 0 : 1;
}
