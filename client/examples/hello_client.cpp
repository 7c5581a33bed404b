// The README's client over the C++ client library vortexd::client (section "The daemon"): the
// wing of hello_vortexd.cpp in the same wind, ten steps of 0.01 s, CL after each. The lines
// between "README snippet begins" and "ends" are the README's snippet: the CTest test
// Readme.Commands fails when the two differ (whitespace aside), and runs this program.
// Usage: hello_client [ADDRESS]   (default 127.0.0.1:50051)
#include <cstdio>
#include <exception>
#include <string>

#include "vortexd/client/client.h"

int main(int argc, char** argv) try {
  std::string address = argc > 1 ? argv[1] : "127.0.0.1:50051";
  vortexd::v1::CreateSessionRequest create;  // as in hello_vortexd.cpp
  vortexd::v1::BodySpec* body = create.add_bodies();
  body->set_name("wing");
  vortexd::v1::WingSpec* wing = body->add_surfaces()->mutable_wing();
  wing->mutable_airfoil()->set_naca("0012");
  wing->set_span(6);
  wing->set_root_chord(1);
  // README snippet begins
  vortexd::client::ClientOptions options;  // deadlines, retries, token, TLS: client.h
  options.address = address;
  vortexd::client::Client client(options);       // every call throws client::Error on failure
  auto session = client.create_session(create);  // closed by its destructor
  session.set_wind({29.5, 0.0, 5.2});            // m/s, world frame
  for (int k = 0; k < 10; ++k) std::printf("CL = %.4f\n", session.step(0.01).loads[0].CL);
  // README snippet ends
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "hello_client: %s\n", e.what());
  return 1;
}
