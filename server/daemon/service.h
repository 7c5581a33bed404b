// The vortexd.v1.Aerodynamics service: a thin gRPC layer over session::SessionManager.
//
// Contract
// - gRPC's callback API: a handler only hands its call to the service's CallPool (call_pool.h)
//   and returns; a pool thread runs it and finishes the call. No thread waits for a session, for
//   a slow client or for an unread answer, so no client can take the threads of the others.
//   Calls on one session (one owner's calls naming one session id) run one at a time, in order,
//   and hold no thread while they wait; calls on different sessions run in parallel. Over the
//   pool's limits (ServiceOptions::calls: --threads call threads, as many calls waiting for
//   them, kMaxCallsPerSession per session) a call is RESOURCE_EXHAUSTED at once, saying which
//   limit. A call whose client gave up while it waited is CANCELLED without being run.
// - Requests arrive as bytes and are parsed here: bytes that are not the method's request are
//   INVALID_ARGUMENT "the request (N bytes) is not a valid vortexd.v1.StepRequest", and the bytes
//   are freed as soon as they are parsed.
// - Every call that runs: convert the request (convert.h), get the session, lock
//   session->mutex() for the call, call the session, convert the answer back.
// - Errors: session::SessionError codes map to gRPC codes in one place (status_code()); any
//   other exception is INTERNAL with its message. No exception ever leaves a handler.
// - Step checks between solver phases whether its call was given up: the deadline at every
//   check, ServerContextBase::IsCancelled() at most every 5 ms.
//   A cancelled step leaves the session unchanged and answers CANCELLED, or DEADLINE_EXCEEDED
//   when the deadline has passed.
// - A response larger than Limits::max_message_bytes (GetLoads with fields and wakes) is
//   RESOURCE_EXHAUSTED with a message saying so, rather than a transport error.
// - Logging (spdlog): every call at debug, every error at warn, in key=value form
//   ("method=Step session=s-1 code=OK ms=12.5").
// - Replica id (ServiceOptions::replica_id, the daemon's --replica-id): when set, every session
//   id this service hands out is "<replica_id>.<id of the session layer>" and every incoming id
//   must carry that prefix. An id with another prefix is NOT_FOUND naming both replicas (a
//   routing error); an unknown id with our prefix is NOT_FOUND saying that sessions live in
//   memory only (lost when the replica restarts). A router sends every call of a session to the
//   replica named by the prefix (deploy/README.md). Empty (default): ids are passed through.
// - Metrics (ServiceOptions::metrics, may be null): every call is counted by method and gRPC
//   code where its status is final (handle()); Step records its wall time and iterations.
// - Authentication (ServiceOptions::tokens, may be null = none): every call must carry the
//   metadata "authorization: Bearer <token>" of a known token, else UNAUTHENTICATED (before the
//   request is looked at). The token's owner owns the sessions it creates; a call naming a
//   session of another owner, or one that does not exist, is PERMISSION_DENIED with the same
//   message ("session '<id>' does not exist or belongs to another owner"), so that ids cannot
//   be probed. ListSessions lists the caller's sessions only, ServerInfo.sessions counts them.
//   Without tokens every caller is the owner "" (today's behaviour: NOT_FOUND for unknown ids).
// - A session whose stored records are corrupt answers DATA_LOSS (after the owner check); the
//   others are served as usual. CloseSession removes it.
// - In-process calls (the fuzz target, tests): invoke(caller, request, &response) runs exactly
//   the code of the RPC without a grpc::ServerContext (Caller::context null: never cancelled,
//   no deadline); the RPC methods are invoke(caller_of(context), ...).
// - Test hook (ServiceOptions::step_hook, empty in the daemon): Step calls it at the points of
//   vortexd/daemon/step_hook.h, so that a test can hold a Step at a known point.
// - At trace level every call also logs its start ("method=Step session=s-1 event=call_started"),
//   before it waits for the session: a process test can see that a call has reached the handler.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "call_pool.h"
#include "vortexd/daemon/step_hook.h"
#include "vortexd/session/session.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

namespace vortexd::daemon {

/// The daemon's version (the CMake project version).
const char* version();

/// The gRPC code of a session error. kCancelled is DEADLINE_EXCEEDED when `context` (may be
/// null) has a deadline that has passed, CANCELLED otherwise.
grpc::StatusCode status_code(session::Code code, const grpc::ServerContextBase* context);

class Metrics;

/// A DNS-label-like replica id: 1..63 of [a-z0-9-], starting and ending with [a-z0-9].
bool valid_replica_id(const std::string& id);

class TokenTable;

/// The most calls one session may have in flight (running or waiting for it).
constexpr int kMaxCallsPerSession = 16;

struct ServiceOptions {
  std::string replica_id;     ///< "" = no session id prefix; else valid_replica_id()
  /// The call pool's limits (max_per_key is kMaxCallsPerSession, whatever is set here).
  CallPool::Options calls{};
  Metrics* metrics = nullptr;  ///< not owned; outlives the service
  const TokenTable* tokens = nullptr;  ///< not owned; null = no authentication
  StepHook step_hook;                  ///< tests only (step_hook.h); empty = none
};

/// Who is calling, as the service sees it.
struct Caller {
  const grpc::ServerContextBase* context = nullptr;  ///< null for in-process calls
  std::string owner;                             ///< "" without authentication
  std::optional<std::string> auth_error;         ///< set: the call is refused UNAUTHENTICATED
};

/// The daemon's session::Rebuild: parses a stored CreateSessionRequest and converts it with
/// to_setup() under `limits` (unparsable bytes are kDataLoss).
session::Rebuild rebuild_from_request(const session::Limits& limits);

/// The service's gRPC base: every method on the callback API with raw bytes, so that the
/// service parses each request itself (an unparsable one is INVALID_ARGUMENT naming its type,
/// where gRPC's own parsing answers UNIMPLEMENTED) and frees its bytes once parsed.
using AerodynamicsRawService = v1::Aerodynamics::WithRawCallbackMethod_CreateSession<
    v1::Aerodynamics::WithRawCallbackMethod_SetState<v1::Aerodynamics::WithRawCallbackMethod_Step<
        v1::Aerodynamics::WithRawCallbackMethod_GetLoads<
            v1::Aerodynamics::WithRawCallbackMethod_SaveState<
                v1::Aerodynamics::WithRawCallbackMethod_RestoreState<
                    v1::Aerodynamics::WithRawCallbackMethod_CloseSession<
                        v1::Aerodynamics::WithRawCallbackMethod_ListSessions<
                            v1::Aerodynamics::WithRawCallbackMethod_ServerInfo<
                                v1::Aerodynamics::Service>>>>>>>>>;

class AerodynamicsService final : public AerodynamicsRawService {
 public:
  /// Throws std::invalid_argument for an invalid options.replica_id.
  explicit AerodynamicsService(session::SessionManager& sessions, ServiceOptions options = {});

  grpc::ServerUnaryReactor* CreateSession(grpc::CallbackServerContext* context,
                                          const grpc::ByteBuffer* request,
                                          grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* SetState(grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* Step(grpc::CallbackServerContext* context,
                                 const grpc::ByteBuffer* request,
                                 grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* GetLoads(grpc::CallbackServerContext* context,
                                     const grpc::ByteBuffer* request,
                                     grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* SaveState(grpc::CallbackServerContext* context,
                                      const grpc::ByteBuffer* request,
                                      grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* RestoreState(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* CloseSession(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* context,
                                         const grpc::ByteBuffer* request,
                                         grpc::ByteBuffer* response) override;
  grpc::ServerUnaryReactor* ServerInfo(grpc::CallbackServerContext* context,
                                       const grpc::ByteBuffer* request,
                                       grpc::ByteBuffer* response) override;

  /// The caller of a gRPC call: its context and, with tokens, its owner or auth error.
  Caller caller_of(const grpc::ServerContextBase* context) const;

  /// The pool that runs the calls (the daemon watches its saturation for health).
  CallPool& calls() { return *calls_; }

  grpc::Status invoke(const Caller& c, const v1::CreateSessionRequest& q, v1::CreateSessionResponse* r);
  grpc::Status invoke(const Caller& c, const v1::SetStateRequest& q, v1::SetStateResponse* r);
  grpc::Status invoke(const Caller& c, const v1::StepRequest& q, v1::StepResponse* r);
  grpc::Status invoke(const Caller& c, const v1::GetLoadsRequest& q, v1::GetLoadsResponse* r);
  grpc::Status invoke(const Caller& c, const v1::SaveStateRequest& q, v1::SaveStateResponse* r);
  grpc::Status invoke(const Caller& c, const v1::RestoreStateRequest& q, v1::RestoreStateResponse* r);
  grpc::Status invoke(const Caller& c, const v1::CloseSessionRequest& q, v1::CloseSessionResponse* r);
  grpc::Status invoke(const Caller& c, const v1::ListSessionsRequest& q, v1::ListSessionsResponse* r);
  grpc::Status invoke(const Caller& c, const v1::ServerInfoRequest& q, v1::ServerInfoResponse* r);

 private:
  /// The id clients see for a session-layer id.
  std::string external_id(const std::string& id) const;
  /// The session-layer id of a client's id (see the header comment for the errors).
  std::string internal_id(const std::string& id) const;
  /// The session of a client's id, locked for the call (see the header comment for the errors).
  session::SessionManager::Lease find(const Caller& caller, const std::string& id) const;
  /// Turns the manager's kNotFound / kPermissionDenied into the answer the header describes.
  [[noreturn]] void refuse(const session::SessionError& e, const std::string& id) const;

  /// Parses a gRPC call's request and hands the call to the pool, keyed by the session it
  /// names (see the header).
  template <class Request, class Response>
  grpc::ServerUnaryReactor* start(const char* method, grpc::CallbackServerContext* context,
                                  const grpc::ByteBuffer* request, grpc::ByteBuffer* response);

  session::SessionManager& sessions_;
  ServiceOptions options_;
  std::unique_ptr<CallPool> calls_;
  std::string prefix_;  ///< replica_id + "." or ""
};

}  // namespace vortexd::daemon
