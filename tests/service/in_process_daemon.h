// InProcessDaemon: the vortexd daemon library (vortexd/daemon/daemon.h) started in the test's own
// process, for tests where a process is not the point (no fork, no port file; test hooks such
// as DaemonOptions::step_hook reach it).
//
// Contract
// - The constructor starts a vortexd::daemon::Daemon with the given options (options() is the
//   usual test set-up: 127.0.0.1:0, one solver thread) and connects an insecure channel,
//   waiting at most 20 s for it (std::runtime_error otherwise). Start-up errors propagate
//   (InvalidOption, StartError, ...).
// - The destructor drains with no grace and waits (vortexd::daemon::Daemon's destructor).
// - Logging: the daemon logs through spdlog's default logger; the first InProcessDaemon sets its
//   level to error (the calls the tests refuse on purpose would fill the output with warnings),
//   or to the level VORTEXD_TEST_LOG_LEVEL names (trace, debug, info, warn, err, critical, off).
// - Like LocalDaemon it sets GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS=50 (unless set) before
//   gRPC initialises, so that the process tests of the same binary stop quickly.
#pragma once

#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "vortexd/daemon/daemon.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

namespace vortexd::testing {

class InProcessDaemon {
 public:
  /// 127.0.0.1:0, solver_threads 1, otherwise the daemon's defaults.
  static vortexd::daemon::DaemonOptions options();

  explicit InProcessDaemon(vortexd::daemon::DaemonOptions options = InProcessDaemon::options());

  vortexd::daemon::Daemon& daemon() { return *daemon_; }
  int port() const { return daemon_->port(); }
  std::string address() const { return daemon_->address(); }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }
  /// A new stub on the shared channel.
  std::unique_ptr<vortexd::v1::Aerodynamics::Stub> stub() const;

 private:
  std::unique_ptr<vortexd::daemon::Daemon> daemon_;
  std::shared_ptr<grpc::Channel> channel_;
};

}  // namespace vortexd::testing
