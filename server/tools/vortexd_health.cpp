// vortexd-health: a grpc.health.v1 probe (Debian ships no grpc_health_probe). Calls
// grpc.health.v1.Health/Check on ADDR for SERVICE (default "": the whole server) with a deadline.
//
// Contract
// - Exit 0 when the answer is SERVING; 1 otherwise (NOT_SERVING, SERVICE_UNKNOWN, UNKNOWN, any
//   RPC error, e.g. UNAVAILABLE when nothing listens, DEADLINE_EXCEEDED); CLI11's codes for bad
//   flags. One line on stdout: "SERVING", "NOT_SERVING", ... or "error CODE: message".
// - Plaintext (insecure) channel only, as the daemon serves. Used by the container HEALTHCHECK
//   (deploy/docker/Dockerfile) and usable as a Kubernetes exec probe.
#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>

#include "vortexd/status_code_name.h"

namespace {

/// HealthCheckRequest { string service = 1; } by hand: Debian's grpc++ ships no health stubs.
std::string encode_request(const std::string& service) {
  std::string out;
  if (service.empty()) return out;
  out.push_back('\x0a');
  std::size_t n = service.size();
  while (n >= 0x80) {
    out.push_back(static_cast<char>((n & 0x7f) | 0x80));
    n >>= 7;
  }
  out.push_back(static_cast<char>(n));
  return out + service;
}

/// HealthCheckResponse { ServingStatus status = 1; }: field 1 varint; absent = 0 (UNKNOWN).
int decode_status(const std::string& bytes) {
  std::size_t i = 0;
  int value = 0;
  while (i < bytes.size()) {
    const auto key = static_cast<unsigned char>(bytes[i++]);
    if (key == 0x08) {
      std::uint64_t v = 0;
      int shift = 0;
      while (i < bytes.size() && shift < 64) {
        const auto b = static_cast<unsigned char>(bytes[i++]);
        v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
        shift += 7;
        if (!(b & 0x80)) break;
      }
      value = static_cast<int>(v);
    } else {
      return -1;  // unexpected field: not a HealthCheckResponse we understand
    }
  }
  return value;
}

}  // namespace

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

  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::microseconds(static_cast<long long>(timeout_s * 1e6)));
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
  if (!status.ok()) {
    std::cout << "error " << vortexd::status_code_name(status.error_code()) << ": " << status.error_message()
              << std::endl;
    return 1;
  }
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response_buffer.Valid() && response_buffer.Dump(&slices).ok())
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  const int value = decode_status(bytes);
  static const char* const names[] = {"UNKNOWN", "SERVING", "NOT_SERVING", "SERVICE_UNKNOWN"};
  std::cout << (value >= 0 && value <= 3 ? names[value] : "UNPARSEABLE") << std::endl;
  return value == 1 ? 0 : 1;
}
