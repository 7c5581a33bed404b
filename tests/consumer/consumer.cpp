// Uses the installed vortexd libraries: a steady solve with vortexd::panel, and the client of
// vortexd::client against the daemon whose address is argv[1] (ServerInfo).
#include <cstdio>
#include <memory>

#include "vortexd/client/client.h"
#include "vortexd/cosim/master.h"
#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/wing.h"

int main(int argc, char** argv) {
  using namespace vortexd::panel;
  WingSpec spec;
  spec.airfoil = naca4("0012", 16);
  spec.airfoil_panels = 16;
  spec.spanwise_panels = 8;
  Body body{"wing", {build_wing(spec)}, {}};
  body.reference.area = spec.span * spec.root_chord;
  auto model = std::make_shared<const Model>(std::vector<Body>{body});
  const Solver solver(model, Options{});
  Workspace workspace = solver.make_workspace();
  State s = solver.initial_state();
  s.wind = Vector3(30.0, 0.0, 3.0);
  solver.solve_steady(workspace, s);
  const BodyLoads l = compute_loads(*model, s, 1.225)[0];
  std::printf("CL %.4f\n", l.CL());
  if (!(l.CL() > 0.3 && l.CL() < 0.6)) return 1;
  if (argc > 1) {
    vortexd::client::ClientOptions o;
    o.address = argv[1];
    vortexd::client::Client client(o);
    std::printf("server %s\n", client.server_info().api().c_str());
  }
  return 0;
}
