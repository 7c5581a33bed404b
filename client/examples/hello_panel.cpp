// The README's use of the panel engine in process (section "Using the library"): the validation
// wing (NACA 0012, span 6 m, 32 x 40 panels), impulsively started in a 30 m/s wind at 5.7 deg,
// 100 free-wake steps of 0.01 s; prints CL and the force. The lines between "README snippet
// begins" and "ends" are the README's snippet: the CTest test Readme.Commands fails when the two
// differ (whitespace aside), and runs this program.
// Usage: hello_panel
#include <cstdio>
#include <memory>
#include <vector>

// README snippet begins
#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"
#include "vortexd/panel/wing.h"
using namespace vortexd::panel;
// README snippet ends

int main() {
  // README snippet begins
  WingSpec spec;  // NACA 0012, x chordwise, y spanwise, z up
  spec.airfoil = naca4("0012", 32);
  spec.airfoil_panels = 32;
  spec.span = 6.0;
  spec.spanwise_panels = 40;
  Body body{"wing", {build_wing(spec)}, {}};
  body.reference.area = 6.0;
  auto model = std::make_shared<const Model>(std::vector<Body>{body});
  Solver solver(model, Options{});                // immutable: model and options
  Workspace workspace = solver.make_workspace();  // the caches, owned by the caller
  State state = solver.initial_state();
  state.wind = Vector3(30.0, 0.0, 3.0);  // m/s, world frame
  for (int k = 0; k < 100; ++k) solver.step(workspace, state, 0.01);  // impulsive start, free wake
  const BodyLoads loads = compute_loads(*model, state, solver.options().density)[0];
  // README snippet ends
  std::printf("t = %.2f s  CL = %.4f  force = (%.2f, %.2f, %.2f) N\n", state.time, loads.CL(),
              loads.force.x(), loads.force.y(), loads.force.z());
  return 0;
}
