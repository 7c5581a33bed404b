// The service's request handlers under arbitrary bytes, in process (no gRPC transport, no
// ServerContext: AerodynamicsService::invoke()).
//
// Input layout: byte 0 selects the RPC (low nibble mod 9: CreateSession, SetState, Step,
// GetLoads, SaveState, RestoreState, CloseSession, ListSessions, ServerInfo); bit 4 replaces
// the request's session_id with the id of a live session (a small wing with a deformation mode,
// one checkpoint "cp-1"), so that mutated inputs reach the session code rather than NOT_FOUND.
// The rest is the request message in protobuf wire format (inputs that do not parse return).
// Sessions an input creates are closed again, so the state stays bounded.
//
// The contract checked: no crash, no sanitizer report, no exception out of a handler, every
// status one of the service's codes (never UNKNOWN), and the response within
// max_message_bytes when OK. Built two ways: with libFuzzer (VORTEXD_BUILD_FUZZ, clang,
// -fsanitize=fuzzer,address,undefined; tests/fuzz/run_fuzz.sh) and as fuzz_replay in the normal
// build, which runs every file of the seed corpus and of tests/fuzz/regressions (crashes found,
// kept as regression tests) once.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include <spdlog/spdlog.h>

#include "service.h"
#include "vortexd/session/session.h"

namespace {

namespace v1 = vortexd::v1;
using vortexd::daemon::AerodynamicsService;
using vortexd::daemon::Caller;

struct World {
  vortexd::session::Limits limits;
  std::unique_ptr<vortexd::session::SessionManager> sessions;
  std::unique_ptr<AerodynamicsService> service;
  std::string live;  ///< id of the live session

  World() {
    spdlog::set_level(spdlog::level::off);  // every rejected input would log a warning
    limits.max_sessions = 16;
    limits.max_panels_per_session = 600;
    limits.max_wake_panels = 4000;
    limits.max_saved_states = 4;
    limits.max_message_bytes = 4 << 20;
    limits.solver_threads = 1;
    sessions = std::make_unique<vortexd::session::SessionManager>(limits);
    service = std::make_unique<AerodynamicsService>(*sessions);
    v1::CreateSessionRequest create;
    auto* body = create.add_bodies();
    body->set_name("wing");
    auto* w = body->add_surfaces()->mutable_wing();
    w->set_airfoil_panels(8);
    w->set_spanwise_panels(3);
    w->set_span(3);
    w->set_root_chord(1);
    body->add_modes()->set_name("steer");
    body->mutable_modes(0)->set_steering_scale(0.1);
    create.mutable_wake()->set_max_rows(4);
    v1::CreateSessionResponse created;
    if (!service->invoke(Caller{}, create, &created).ok()) std::abort();
    live = created.session().session_id();
    v1::SaveStateRequest save;
    save.set_session_id(live);
    v1::SaveStateResponse saved;
    if (!service->invoke(Caller{}, save, &saved).ok()) std::abort();
  }
};

World& world() {
  static World w;
  return w;
}

void check(const grpc::Status& status, const google::protobuf::Message& response, const World& w) {
  switch (status.error_code()) {
    case grpc::StatusCode::OK:
      if (response.ByteSizeLong() > static_cast<std::size_t>(w.limits.max_message_bytes)) std::abort();
      return;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::NOT_FOUND:
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::ABORTED:
    case grpc::StatusCode::INTERNAL:  // the solver may fail to converge on absurd input
      if (status.error_message().empty()) std::abort();  // every error says why
      return;
    default:
      std::fprintf(stderr, "unexpected status %d: %s\n", static_cast<int>(status.error_code()),
                   status.error_message().c_str());
      std::abort();
  }
}

template <class Request, class Response>
void run(World& w, const std::uint8_t* data, std::size_t size, bool live) {
  Request request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return;
  if constexpr (requires { request.set_session_id(std::string()); })
    if (live) request.set_session_id(w.live);
  Response response;
  const grpc::Status status = w.service->invoke(Caller{}, request, &response);
  check(status, response, w);
  if constexpr (std::is_same_v<Response, v1::CreateSessionResponse>) {
    if (status.ok()) {
      v1::CloseSessionRequest close;
      close.set_session_id(response.session().session_id());
      v1::CloseSessionResponse closed;
      if (!w.service->invoke(Caller{}, close, &closed).ok()) std::abort();
    }
  }
  if constexpr (std::is_same_v<Request, v1::CloseSessionRequest>) {
    if (live && status.ok()) w = World();  // the live session was closed: start over
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  World& w = world();
  const std::uint8_t selector = data[0];
  const bool live = (selector & 0x10) != 0;
  ++data;
  --size;
  switch ((selector & 0x0f) % 9) {
    case 0: run<v1::CreateSessionRequest, v1::CreateSessionResponse>(w, data, size, live); break;
    case 1: run<v1::SetStateRequest, v1::SetStateResponse>(w, data, size, live); break;
    case 2: run<v1::StepRequest, v1::StepResponse>(w, data, size, live); break;
    case 3: run<v1::GetLoadsRequest, v1::GetLoadsResponse>(w, data, size, live); break;
    case 4: run<v1::SaveStateRequest, v1::SaveStateResponse>(w, data, size, live); break;
    case 5: run<v1::RestoreStateRequest, v1::RestoreStateResponse>(w, data, size, live); break;
    case 6: run<v1::CloseSessionRequest, v1::CloseSessionResponse>(w, data, size, live); break;
    case 7: run<v1::ListSessionsRequest, v1::ListSessionsResponse>(w, data, size, live); break;
    case 8: run<v1::ServerInfoRequest, v1::ServerInfoResponse>(w, data, size, live); break;
  }
  return 0;
}
