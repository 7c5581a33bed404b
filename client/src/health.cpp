// See vortexd/client/health.h.
#include "vortexd/client/health.h"

#include <cstdint>
#include <vector>

#include <grpcpp/generic/generic_stub.h>

namespace vortexd::client {

namespace {

std::string encode_request(const std::string& service) {
  std::string out;
  if (service.empty()) return out;
  out.push_back('\x0a');  // field 1, length-delimited
  std::size_t n = service.size();
  while (n >= 0x80) {
    out.push_back(static_cast<char>((n & 0x7f) | 0x80));
    n >>= 7;
  }
  out.push_back(static_cast<char>(n));
  return out + service;
}

/// The status of a HealthCheckResponse (absent = 0, UNKNOWN); -1 for bytes it does not parse.
int decode_status(const std::string& bytes) {
  std::size_t i = 0;
  int value = 0;
  while (i < bytes.size()) {
    if (static_cast<unsigned char>(bytes[i++]) != 0x08) return -1;  // field 1, varint only
    std::uint64_t v = 0;
    int shift = 0;
    bool done = false;
    while (i < bytes.size() && shift < 64) {
      const auto b = static_cast<unsigned char>(bytes[i++]);
      v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
      shift += 7;
      if (!(b & 0x80)) {
        done = true;
        break;
      }
    }
    if (!done || v > 3) return -1;
    value = static_cast<int>(v);
  }
  return value;
}

}  // namespace

grpc::Status check_health(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                          int* serving_status, std::chrono::milliseconds timeout) {
  *serving_status = -1;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + timeout);
  const std::string request = encode_request(service);
  grpc::Slice slice(request);
  grpc::ByteBuffer request_buffer(&slice, 1);
  grpc::GenericStub stub(channel);
  grpc::CompletionQueue cq;
  auto call = stub.PrepareUnaryCall(&context, "/grpc.health.v1.Health/Check", request_buffer, &cq);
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
  const int value = decode_status(bytes);
  if (value < 0) return grpc::Status(grpc::StatusCode::INTERNAL, "unparseable HealthCheckResponse");
  *serving_status = value;
  return status;
}

}  // namespace vortexd::client
