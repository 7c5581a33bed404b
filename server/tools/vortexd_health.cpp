// vortexd-health: a grpc.health.v1 probe (Debian ships no grpc_health_probe). Calls
// grpc.health.v1.Health/Check on ADDR for SERVICE (default "": the whole server) with a deadline.
//
// Contract
// - Exit 0 when the answer is SERVING; 1 otherwise (NOT_SERVING, SERVICE_UNKNOWN, UNKNOWN, any
//   RPC error, e.g. UNAVAILABLE when nothing listens, DEADLINE_EXCEEDED); CLI11's codes for bad
//   flags. One line on stdout: "SERVING", "NOT_SERVING", ... or "error CODE: message".
// - Plaintext (insecure) channel only, as the daemon serves. Used by the container HEALTHCHECK
//   (deploy/docker/Dockerfile) and usable as a Kubernetes exec probe.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include "vortexd/client/health.h"
#include "vortexd/status_code_name.h"

int main(int argc, char** argv) {
  std::string address = "127.0.0.1:50051";
  std::string service;
  double timeout_s = 3.0;
  CLI::App app{"vortexd-health: exit 0 when grpc.health.v1.Health/Check on ADDR answers SERVING, 1 otherwise",
               "vortexd-health"};
  app.add_option("address,--address", address, "host:port of the gRPC server (plaintext)")
      ->capture_default_str()
      ->type_name("ADDR");
  app.add_option("--service", service, "Service name to check (\"\" = the whole server)")->type_name("NAME");
  app.add_option("--timeout", timeout_s, "Deadline of the call, seconds")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 3600.0))
      ->type_name("SECONDS");
  CLI11_PARSE(app, argc, argv);

  const auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  int value = -1;
  const auto timeout = std::chrono::milliseconds(std::max(1LL, std::llround(timeout_s * 1e3)));
  const grpc::Status status = vortexd::client::check_health(channel, service, &value, timeout);
  if (!status.ok()) {
    std::cout << "error " << vortexd::status_code_name(status.error_code()) << ": " << status.error_message()
              << std::endl;
    return 1;
  }
  static const char* const names[] = {"UNKNOWN", "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN"};
  std::cout << names[value] << std::endl;  // check_health: 0..3 on OK
  return value == 1 ? 0 : 1;
}
