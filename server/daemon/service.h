// The vortexd.v1.Aerodynamics service: a thin gRPC layer over session::SessionManager.
//
// Contract
// - Every handler: convert the request (convert.h), get the session, lock session->mutex() for
//   the call, call the session, convert the answer back. Calls on one session are serialised,
//   calls on different sessions run in parallel (one gRPC thread each).
// - Errors: session::SessionError codes map to gRPC codes in one place (status_code()); any
//   other exception is INTERNAL with its message. No exception ever leaves a handler.
// - Step polls ServerContext::IsCancelled() between solver phases; a cancelled step leaves the
//   session unchanged and answers CANCELLED, or DEADLINE_EXCEEDED when the deadline has passed.
// - A response larger than Limits::max_message_bytes (GetLoads with fields and wakes) is
//   RESOURCE_EXHAUSTED with a message saying so, rather than a transport error.
// - Logging (spdlog): every call at debug, every error at warn, in key=value form
//   ("method=Step session=s-1 code=OK ms=12.5").
#pragma once

#include <grpcpp/grpcpp.h>

#include "vortexd/session/session.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

namespace vortexd::daemon {

/// The daemon's version (the CMake project version).
const char* version();

/// The gRPC code of a session error. kCancelled is DEADLINE_EXCEEDED when `context` (may be
/// null) has a deadline that has passed, CANCELLED otherwise.
grpc::StatusCode status_code(session::Code code, const grpc::ServerContext* context);

class AerodynamicsService final : public vortexd::v1::Aerodynamics::Service {
 public:
  explicit AerodynamicsService(session::SessionManager& sessions) : sessions_(sessions) {}

  grpc::Status CreateSession(grpc::ServerContext* context, const v1::CreateSessionRequest* request,
                             v1::CreateSessionResponse* response) override;
  grpc::Status SetState(grpc::ServerContext* context, const v1::SetStateRequest* request,
                        v1::SetStateResponse* response) override;
  grpc::Status Step(grpc::ServerContext* context, const v1::StepRequest* request,
                    v1::StepResponse* response) override;
  grpc::Status GetLoads(grpc::ServerContext* context, const v1::GetLoadsRequest* request,
                        v1::GetLoadsResponse* response) override;
  grpc::Status SaveState(grpc::ServerContext* context, const v1::SaveStateRequest* request,
                         v1::SaveStateResponse* response) override;
  grpc::Status RestoreState(grpc::ServerContext* context, const v1::RestoreStateRequest* request,
                            v1::RestoreStateResponse* response) override;
  grpc::Status CloseSession(grpc::ServerContext* context, const v1::CloseSessionRequest* request,
                            v1::CloseSessionResponse* response) override;
  grpc::Status ListSessions(grpc::ServerContext* context, const v1::ListSessionsRequest* request,
                            v1::ListSessionsResponse* response) override;
  grpc::Status ServerInfo(grpc::ServerContext* context, const v1::ServerInfoRequest* request,
                          v1::ServerInfoResponse* response) override;

 private:
  session::SessionManager& sessions_;
};

}  // namespace vortexd::daemon
