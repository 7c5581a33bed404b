// Daemon: runs the real vortexd binary as a child process for integration tests and benchmarks.
//
// Contract
// - Daemon is vortexd::client::LocalDaemon (client/include/vortexd/client/local_daemon.h):
//   fork/exec on 127.0.0.1:0 with a port file, bounded start, SIGTERM-then-SIGKILL stop(),
//   PR_SET_PDEATHSIG, the 50 ms backup-poll setting; it adds the default binary and stub().
// - Every RPC made by a test carries a deadline: use context() to make the ClientContext.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "vortexd/client/local_daemon.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

namespace vortexd::testing {

/// Default deadline of one RPC in the tests (generous: a first step assembles the influence
/// matrix; on a busy two-core machine that may take seconds).
inline constexpr std::chrono::milliseconds kRpcTimeout{60000};

/// A ClientContext whose deadline is `timeout` from now.
std::unique_ptr<grpc::ClientContext> context(std::chrono::milliseconds timeout = kRpcTimeout);

/// vortexd::client::LocalDaemon (see its header for the contract) started from the binary of
/// the VORTEXD_DAEMON compile definition unless another is given, with a stub factory.
class Daemon : public vortexd::client::LocalDaemon {
 public:
  explicit Daemon(std::vector<std::string> extra_args = {}, std::string binary = "");

  /// A new stub on the shared channel.
  std::unique_ptr<vortexd::v1::Aerodynamics::Stub> stub() const;
};

}  // namespace vortexd::testing
