// The README's client example: a wing in a 30 m/s wind at 10 deg, ten steps, CL per step.
// Usage: hello_vortexd [ADDRESS]   (default 127.0.0.1:50051)
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "vortexd/v1/vortexd.grpc.pb.h"

using namespace vortexd::v1;

int main(int argc, char** argv) {
  auto stub = Aerodynamics::NewStub(grpc::CreateChannel(argc > 1 ? argv[1] : "127.0.0.1:50051",
                                                        grpc::InsecureChannelCredentials()));
  auto call = [] {  // every call carries a deadline
    auto ctx = std::make_unique<grpc::ClientContext>();
    ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    return ctx;
  };
  CreateSessionRequest create;
  WingSpec* wing = create.add_bodies()->add_surfaces()->mutable_wing();
  create.mutable_bodies(0)->set_name("wing");
  wing->mutable_airfoil()->set_naca("0012");
  wing->set_span(6.0);
  wing->set_root_chord(1.0);
  CreateSessionResponse session;
  grpc::Status status = stub->CreateSession(call().get(), create, &session);
  if (!status.ok()) return std::fprintf(stderr, "CreateSession: %s\n", status.error_message().c_str()), 1;
  const std::string id = session.session().session_id();

  SetStateRequest set;
  set.set_session_id(id);
  set.mutable_wind()->set_x(30.0 * std::cos(0.1745));
  set.mutable_wind()->set_z(30.0 * std::sin(0.1745));
  SetStateResponse set_reply;
  status = stub->SetState(call().get(), set, &set_reply);
  if (!status.ok()) return std::fprintf(stderr, "SetState: %s\n", status.error_message().c_str()), 1;

  for (std::uint64_t k = 0; k < 10; ++k) {
    StepRequest step;
    step.set_session_id(id);
    step.set_dt(0.01);
    step.set_step_index(k);  // a retried call with the same index is answered, not re-run
    StepResponse loads;
    status = stub->Step(call().get(), step, &loads);
    if (!status.ok()) return std::fprintf(stderr, "Step: %s\n", status.error_message().c_str()), 1;
    std::printf("t = %.2f s  CL = %.4f  CDi = %.5f  (%u iterations)\n", loads.time_s(),
                loads.loads(0).coefficients().cl(), loads.loads(0).coefficients().cdi_trefftz(),
                loads.summary().iterations());
  }
  CloseSessionRequest close;
  close.set_session_id(id);
  CloseSessionResponse closed;
  return stub->CloseSession(call().get(), close, &closed).ok() ? 0 : 1;
}
