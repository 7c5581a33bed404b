// See daemon_fixture.h.
#include "daemon_fixture.h"

#include <cstdint>
#include <string>
#include <vector>


#ifndef VORTEXD_DAEMON
#define VORTEXD_DAEMON "vortexd"
#endif

namespace vortexd::testing {

std::unique_ptr<grpc::ClientContext> context(std::chrono::milliseconds timeout) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + timeout);
  return ctx;
}

Daemon::Daemon(std::vector<std::string> extra_args, std::string binary)
    : LocalDaemon(binary.empty() ? std::string(VORTEXD_DAEMON) : std::move(binary), std::move(extra_args)) {}

std::unique_ptr<vortexd::v1::Aerodynamics::Stub> Daemon::stub() const {
  return vortexd::v1::Aerodynamics::NewStub(channel());
}

}  // namespace vortexd::testing
