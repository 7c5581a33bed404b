// Prometheus metrics of the daemon (text exposition format 0.0.4) and a minimal HTTP endpoint
// serving them. No dependency beyond POSIX sockets (Debian 12 has no prometheus-cpp package).
//
// Contract
// - Metrics is thread safe (one mutex; every record_* call takes it for a few hundred ns).
//   Families, all prefixed vortexd_:
//     sessions_open                      gauge     from the callback given to the constructor
//     rpcs_total{method,code}            counter   every Aerodynamics call, by method and gRPC code
//     rpc_errors_total{code}             counter   every call that did not end OK, by gRPC code
//     steps_total                        counter   Step calls that computed a step
//     step_replays_total                 counter   Step calls answered from the stored result
//     step_duration_seconds              histogram wall time of a computed step (s), without the
//                                                  wait for the session lock
//     solver_iterations                  histogram BiCGSTAB iterations of a computed step
//     build_info{version,replica}        gauge     always 1
//   Label values are escaped (backslash, quote, newline) as the format requires.
// - MetricsServer listens on host:port (IPv4 "127.0.0.1:9464", IPv6 "[::1]:9464", port 0 picks a
//   free one, see port()) and answers GET /metrics with Metrics::render() (Content-Type
//   text/plain; version=0.0.4), GET / with a one-line pointer, other paths 404, other methods
//   405. One thread serves up to 64 connections at once (poll(2), non-blocking), at most 16 of
//   them from one IP address. Every connection is closed after one answer, and 2 s after it was
//   accepted in any case: a client that trickles its request or never reads holds one slot that
//   long, and never blocks another client's scrape. A new connection always gets a slot: when
//   they are full (or its address holds 16), the oldest connection still sending its request
//   (from that address, in the second case) is closed for it, so connections that stay silent
//   and are renewed as they expire cannot keep a scraper out. The constructor throws
//   std::runtime_error when the address cannot be parsed or bound. The destructor stops the thread
//   (bounded: it closes the listening socket, which ends accept()).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace vortexd::daemon {

class Metrics {
 public:
  /// `sessions_open` is called at every render (may be empty: the gauge then reads 0).
  Metrics(std::string version, std::string replica, std::function<double()> sessions_open);

  /// One finished Aerodynamics call; `code` is the gRPC code name ("OK", "NOT_FOUND", ...).
  void record_call(const std::string& method, const std::string& code);
  /// One computed step: its wall time (s) and solver iterations.
  void record_step(double seconds, int iterations);
  /// One Step answered from the stored result (a retry).
  void record_replay();

  /// The exposition text of every family.
  std::string render() const;

  /// The histogram bucket upper bounds (le), ascending; +Inf is implicit.
  static const std::vector<double>& step_seconds_buckets();
  static const std::vector<double>& iteration_buckets();

 private:
  struct Histogram {
    std::vector<std::uint64_t> counts;  ///< per bucket, not cumulative
    std::uint64_t count = 0;
    double sum = 0.0;
  };
  static void observe(Histogram& h, const std::vector<double>& bounds, double value);
  static void render_histogram(std::string& out, const std::string& name, const std::string& help,
                               const Histogram& h, const std::vector<double>& bounds);

  const std::string version_, replica_;
  const std::function<double()> sessions_open_;
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, std::string>, std::uint64_t> rpcs_;  ///< (method, code)
  std::map<std::string, std::uint64_t> errors_;                         ///< code
  std::uint64_t steps_ = 0, replays_ = 0;
  Histogram step_seconds_, iterations_;
};

class MetricsServer {
 public:
  MetricsServer(const std::string& address, const Metrics& metrics);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  /// The bound TCP port.
  int port() const { return port_; }

 private:
  void serve();
  /// The HTTP answer to one request (its bytes as read).
  std::string reply(const std::string& request) const;

  const Metrics& metrics_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace vortexd::daemon
