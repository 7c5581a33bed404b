// The benchmark kite wing as a BodySpec and a CreateSessionRequest, shared by bench_service,
// bench_persistence, load_test, test_service and the Python reference client so that their
// figures refer to the same body: the Clark-Y
// C-wing of 18 x 18 panels, span 11.25 m (arc length), root chord 3 m, tip chord 0.75 m,
// trailing edges aligned, arc radius 5.0237 m, density 1.225 kg/m^3. (The co-simulation's kite,
// with KITE.md's exact planform and the steering mode, is client/kite/geometry.h.)
// Header-only test support; throws std::runtime_error when the section file cannot be read.
#pragma once

#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "vortexd/v1/vortexd.pb.h"

namespace vortexd::testing {

/// The Clark-Y section file of the repository (server/panel/data/clark-y.dat) as text.
inline std::string clark_y_text(const std::string& source_dir) {
  const std::string path = source_dir + "/server/panel/data/clark-y.dat";
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  if (s.str().empty()) throw std::runtime_error("cannot read " + path);
  return s.str();
}

/// The wing above as one body named `name` (surface "canopy") from the section's text, with
/// KITE.md's steering mode (steering_scale 1) when asked.
inline v1::BodySpec kite_wing_body(const std::string& section_text, bool steering_mode = false,
                                   const std::string& name = "kite") {
  v1::BodySpec body;
  body.set_name(name);
  auto* s = body.add_surfaces();
  s->set_name("canopy");
  auto* w = s->mutable_wing();
  w->mutable_airfoil()->set_dat_text(section_text);
  w->set_airfoil_panels(18);
  w->set_span(11.25);
  w->set_spanwise_panels(18);
  w->set_root_chord(3.0);
  w->set_tip_chord(0.75);
  w->set_alignment(v1::WingSpec::ALIGN_TRAILING_EDGE);
  w->set_arc_radius(5.0237);
  if (steering_mode) {
    auto* m = body.add_modes();
    m->set_name("steering");
    m->set_steering_scale(1.0);
  }
  return body;
}

/// That body alone in a session request, with a wake of at most max_rows rows.
inline v1::CreateSessionRequest kite_wing_request(const std::string& source_dir, int max_rows,
                                                  const std::string& label) {
  v1::CreateSessionRequest r;
  r.set_label(label);
  r.set_density(1.225);
  r.mutable_wake()->set_max_rows(max_rows);
  *r.add_bodies() = kite_wing_body(clark_y_text(source_dir));
  return r;
}

}  // namespace vortexd::testing
