// The standard gRPC health check (grpc.health.v1.Health/Check) from C++, for readiness probes
// and supervisors; the daemon serves it (README, "The daemon"). Used by vortexd-health.
//
// Contract
// - check_health() makes one unary call on `channel` with the given deadline and returns its
//   status. On OK, *serving_status is HealthCheckResponse.status: 0 UNKNOWN, 1 SERVING,
//   2 NOT_SERVING, 3 SERVICE_UNKNOWN; otherwise -1. A response it cannot parse is INTERNAL.
// - Debian's grpc++ ships no generated health stubs, so the two messages are encoded by hand
//   through a generic stub: HealthCheckRequest { string service = 1; } ("" = the whole server:
//   zero bytes) and HealthCheckResponse { ServingStatus status = 1; } (field 1, varint).
// - Thread-safe; no state.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

namespace vortexd::client {

grpc::Status check_health(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                          int* serving_status,
                          std::chrono::milliseconds timeout = std::chrono::seconds(10));

}  // namespace vortexd::client
