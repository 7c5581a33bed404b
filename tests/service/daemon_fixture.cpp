// See daemon_fixture.h.
#include "daemon_fixture.h"

#include <cstdint>
#include <string>
#include <vector>

#include <grpcpp/generic/generic_stub.h>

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

grpc::Status health_check(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                          int* serving_status, std::chrono::milliseconds timeout) {
  *serving_status = -1;
  // HealthCheckRequest { string service = 1; }: tag 0x0a, varint length, bytes (nothing if empty).
  std::string request;
  if (!service.empty()) {
    request.push_back('\x0a');
    std::size_t n = service.size();
    while (n >= 0x80) {
      request.push_back(static_cast<char>((n & 0x7f) | 0x80));
      n >>= 7;
    }
    request.push_back(static_cast<char>(n));
    request += service;
  }
  grpc::Slice slice(request);
  grpc::ByteBuffer request_buffer(&slice, 1);

  grpc::GenericStub stub(channel);
  grpc::CompletionQueue cq;
  auto ctx = context(timeout);
  auto call = stub.PrepareUnaryCall(ctx.get(), "/grpc.health.v1.Health/Check", request_buffer, &cq);
  call->StartCall();
  grpc::ByteBuffer response_buffer;
  grpc::Status status;
  call->Finish(&response_buffer, &status, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  if (!cq.Next(&tag, &ok) || !ok) status = grpc::Status(grpc::StatusCode::UNKNOWN, "completion queue failed");
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  if (!status.ok()) return status;

  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response_buffer.Valid() && response_buffer.Dump(&slices).ok())
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  // HealthCheckResponse { ServingStatus status = 1; }: tag 0x08, varint. Absent = 0 (UNKNOWN).
  int value = 0;
  std::size_t i = 0;
  while (i < bytes.size()) {
    const auto key = static_cast<unsigned char>(bytes[i++]);
    if (key == 0x08) {
      std::uint64_t v = 0;
      int shift = 0;
      while (i < bytes.size()) {
        const auto b = static_cast<unsigned char>(bytes[i++]);
        v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
        shift += 7;
        if (!(b & 0x80)) break;
      }
      value = static_cast<int>(v);
    } else {
      return grpc::Status(grpc::StatusCode::INTERNAL, "unexpected HealthCheckResponse bytes");
    }
  }
  *serving_status = value;
  return status;
}

}  // namespace vortexd::testing
