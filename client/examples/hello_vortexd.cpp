// The README's client over the generated gRPC stubs (section "The daemon"): a NACA 0012 wing,
// span 6 m, chord 1 m, in a 30 m/s wind at 10 deg; ten steps of 0.01 s, CL after each.
// The lines between "README snippet begins" and "ends" are the README's snippet: the CTest test
// Readme.Commands fails when the two differ (whitespace aside), and runs this program.
// Usage: hello_vortexd [ADDRESS]   (default 127.0.0.1:50051)
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "vortexd/v1/vortexd.grpc.pb.h"

using namespace vortexd::v1;

namespace {

// A context for one call, with a deadline 30 s from now.
std::unique_ptr<grpc::ClientContext> ctx() {
  auto context = std::make_unique<grpc::ClientContext>();
  context->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  return context;
}

// Exits with the server's message unless the call succeeded.
void check(const grpc::Status& status) {
  if (status.ok()) return;
  std::fprintf(stderr, "hello_vortexd: %d: %s\n", static_cast<int>(status.error_code()),
               status.error_message().c_str());
  std::exit(1);
}

}  // namespace

int main(int argc, char** argv) {
  // README snippet begins
  std::string address = argc > 1 ? argv[1] : "127.0.0.1:50051";
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = Aerodynamics::NewStub(channel);
  CreateSessionRequest create;  // one body "wing": NACA 0012, span 6 m, chord 1 m
  BodySpec* body = create.add_bodies();
  body->set_name("wing");  // required: unique in the session, named by SetState and the loads
  WingSpec* wing = body->add_surfaces()->mutable_wing();
  wing->mutable_airfoil()->set_naca("0012");
  wing->set_span(6);
  wing->set_root_chord(1);
  CreateSessionResponse session;  // ctx(): a ClientContext with a deadline
  check(stub->CreateSession(ctx().get(), create, &session));  // check(): exit unless OK
  SetStateRequest set;
  set.set_session_id(session.session().session_id());
  set.mutable_wind()->set_x(29.5);  // m/s, world frame
  set.mutable_wind()->set_z(5.2);
  SetStateResponse set_reply;
  check(stub->SetState(ctx().get(), set, &set_reply));
  for (std::uint64_t k = 0; k < 10; ++k) {  // Step k carries step_index k
    StepRequest step;
    step.set_session_id(set.session_id());
    step.set_dt(0.01);  // s
    step.set_step_index(k);
    StepResponse loads;
    check(stub->Step(ctx().get(), step, &loads));
    std::printf("t = %.2f s  CL = %.4f\n", loads.time_s(), loads.loads(0).coefficients().cl());
  }
  // README snippet ends
  CloseSessionRequest close;
  close.set_session_id(set.session_id());
  CloseSessionResponse closed;
  check(stub->CloseSession(ctx().get(), close, &closed));
  return 0;
}
