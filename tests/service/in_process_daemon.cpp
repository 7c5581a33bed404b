// See in_process_daemon.h.
#include "in_process_daemon.h"

#include <chrono>
#include <cstdlib>
#include <stdexcept>

#include <spdlog/spdlog.h>

namespace vortexd::testing {

namespace {

void prepare_process() {
  static const bool done = [] {
    ::setenv("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50", /*overwrite=*/0);
    const char* level = std::getenv("VORTEXD_TEST_LOG_LEVEL");
    spdlog::set_level(level ? spdlog::level::from_str(level) : spdlog::level::err);
    return true;
  }();
  (void)done;
}

}  // namespace

vortexd::daemon::DaemonOptions InProcessDaemon::options() {
  vortexd::daemon::DaemonOptions o;
  o.listen = "127.0.0.1:0";
  o.solver_threads = 1;
  return o;
}

InProcessDaemon::InProcessDaemon(vortexd::daemon::DaemonOptions options) {
  prepare_process();
  daemon_ = std::make_unique<vortexd::daemon::Daemon>(std::move(options));
  daemon_->start();
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // a channel of its own per daemon
  channel_ = grpc::CreateCustomChannel(daemon_->address(), grpc::InsecureChannelCredentials(), args);
  if (!channel_->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(20)))
    throw std::runtime_error("InProcessDaemon: channel to " + daemon_->address() + " not ready after 20 s");
}

std::unique_ptr<vortexd::v1::Aerodynamics::Stub> InProcessDaemon::stub() const {
  return vortexd::v1::Aerodynamics::NewStub(channel_);
}

}  // namespace vortexd::testing
