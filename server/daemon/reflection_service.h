// gRPC server reflection (grpc.reflection.v1alpha.ServerReflection) on the callback API, behind
// the daemon's tokens.
//
// Why not gRPC's plugin: in gRPC 1.51 it is a sync service, and every open reflection stream
// holds one thread of the sync server until the client closes it: 70 idle streams, opened
// without any token, starved every other call. Here an open stream holds no thread (only its
// HTTP/2 stream, which GRPC_ARG_MAX_CONCURRENT_STREAMS bounds per connection), and with tokens
// (TokenTable not null) a stream without a valid "authorization: Bearer <token>" is answered
// UNAUTHENTICATED at once.
//
// Contract
// - Answers each request of the stream in order, one at a time, from the process's generated
//   descriptor pool (google::protobuf::DescriptorPool::generated_pool()):
//     list_services                  the services given to the constructor (sorted);
//     file_by_filename               the file and the files it imports, transitively;
//     file_containing_symbol         the same for the file that defines the symbol (a message,
//                                    enum, service, method or field's full name);
//     file_containing_extension      the file of that extension;
//     all_extension_numbers_of_type  the extension numbers of the message type.
//   A file already sent on the stream is not sent again (as gRPC's own implementation does).
//   Unknown names are an error_response with NOT_FOUND (5); a request with no case set is
//   INVALID_ARGUMENT (3). The stream ends OK when the client half-closes.
// - Thread-safe: reactors run on gRPC's callback threads; the service itself is immutable.
#pragma once

#include <string>
#include <vector>

#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"

namespace vortexd::daemon {

class TokenTable;

class ReflectionService final
    : public grpc::reflection::v1alpha::ServerReflection::CallbackService {
 public:
  /// `services`: the full names to list; `tokens` (not owned, may be null = no authentication).
  ReflectionService(std::vector<std::string> services, const TokenTable* tokens);

  grpc::ServerBidiReactor<grpc::reflection::v1alpha::ServerReflectionRequest,
                          grpc::reflection::v1alpha::ServerReflectionResponse>*
  ServerReflectionInfo(grpc::CallbackServerContext* context) override;

  /// The answer to one request; `sent` holds the files already sent on the stream.
  void answer(const grpc::reflection::v1alpha::ServerReflectionRequest& request,
              grpc::reflection::v1alpha::ServerReflectionResponse* response,
              std::vector<std::string>& sent) const;

  /// Empty when the call may use reflection, else the UNAUTHENTICATED message.
  std::string auth_error(const grpc::CallbackServerContext& context) const;

 private:
  std::vector<std::string> services_;
  const TokenTable* tokens_;
};

}  // namespace vortexd::daemon
