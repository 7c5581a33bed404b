// Daemon: runs the real vortexd binary as a child process for integration tests and benchmarks.
//
// Contract
// - The constructor fork/execs `vortexd --listen 127.0.0.1:0 --port-file <tmp>/port <extra...>`
//   (stdout and stderr go to <tmp>/vortexd.log, stdin is /dev/null), waits at most 20 s for the
//   port file, connects an insecure channel to 127.0.0.1:PORT and waits at most 20 s more for it
//   to be ready. Any failure throws std::runtime_error with the reason and the tail of the log;
//   the child is then killed and reaped.
// - stop() sends SIGTERM and waits at most 30 s for the child to exit, then SIGKILLs it. It
//   returns the exit status: the exit code (0..255) for a normal exit, -signal for a child
//   killed by a signal (e.g. -9 after the SIGKILL). Idempotent: later calls return the same
//   value. The destructor calls stop().
// - The child gets PR_SET_PDEATHSIG = SIGKILL, so it cannot outlive the test process (nor the
//   thread that constructed the Daemon: construct it on the main thread).
// - The first Daemon sets GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS=50 in the process
//   environment (unless already set): an idle client channel otherwise notices the server's
//   shutdown only at its next backup poll, 5 s later, and every stop() would take 5 s.
// - Every RPC made by a test carries a deadline: use context() to make the ClientContext.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "vortexd/v1/vortexd.grpc.pb.h"

namespace vortexd::testing {

/// Default deadline of one RPC in the tests (generous: a first step assembles the influence
/// matrix; on a busy two-core machine that may take seconds).
inline constexpr std::chrono::milliseconds kRpcTimeout{60000};

/// A ClientContext whose deadline is `timeout` from now.
std::unique_ptr<grpc::ClientContext> context(std::chrono::milliseconds timeout = kRpcTimeout);

class Daemon {
 public:
  /// Starts `binary` (default: the VORTEXD_DAEMON compile definition) with the extra args.
  explicit Daemon(std::vector<std::string> extra_args = {}, std::string binary = "");
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  /// A new stub on the shared channel.
  std::unique_ptr<vortexd::v1::Aerodynamics::Stub> stub() const;

  /// True while the child has not been reaped (and has not exited on its own).
  bool running();
  /// SIGTERM, wait (bounded), SIGKILL after; see the header comment.
  int stop(std::chrono::milliseconds timeout = std::chrono::seconds(30));
  /// Everything the daemon wrote to stdout and stderr so far.
  std::string log() const;

 private:
  void kill_and_reap();
  bool reap(bool block);

  std::string dir_, port_file_, log_file_;
  pid_t pid_ = -1;
  bool reaped_ = false;
  int exit_status_ = 0;  ///< see stop()
  int port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
};

/// grpc.health.v1.Health/Check through a generic stub (Debian's grpc++ ships no generated health
/// stubs): the request is hand-serialised (empty service name = zero bytes, otherwise field 1,
/// length-delimited) and the response parsed as field 1 varint. *serving_status receives
/// HealthCheckResponse.status (0 UNKNOWN, 1 SERVING, 2 NOT_SERVING, 3 SERVICE_UNKNOWN).
grpc::Status health_check(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                          int* serving_status,
                          std::chrono::milliseconds timeout = std::chrono::seconds(10));

}  // namespace vortexd::testing
