#include "vortexd/panel/body.h"

#include <map>
#include <sstream>
#include <string>

namespace vortexd::panel {

Model::Model(std::vector<Body> bodies) : bodies_(std::move(bodies)) {
  if (bodies_.empty()) throw GeometryError("model has no bodies");
  int g = 0;
  offsets_.resize(bodies_.size());
  body_end_.resize(bodies_.size());
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const Body& body = bodies_[b];
    if (body.surfaces.empty()) throw GeometryError("body '" + body.name + "' has no surfaces");
    const auto& ref = body.reference;
    if (!(ref.area > 0) || !(ref.chord > 0) || !(ref.span > 0) || !ref.moment_point.allFinite() ||
        std::abs(ref.lift_axis.norm() - 1) > 1e-9 || std::abs(ref.span_axis.norm() - 1) > 1e-9 ||
        std::abs(ref.lift_axis.dot(ref.span_axis)) > 1e-9) {
      throw GeometryError("body '" + body.name +
                          "': reference values need area, chord, span > 0 and orthonormal "
                          "lift_axis, span_axis");
    }
    for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
      const Surface& surface = body.surfaces[s];
      try {
        surface.validate(/*require_closed=*/true);
      } catch (const GeometryError& e) {
        throw GeometryError("body '" + body.name + "': " + e.what());
      }
      offsets_[b].push_back(g);
      for (std::size_t i = 0; i < surface.panel_count(); ++i)
        refs_.push_back({static_cast<int>(b), static_cast<int>(s), static_cast<int>(i)});
      if (surface.kind() == SurfaceKind::kLifting) {
        WakeTopology w;
        w.body = static_cast<int>(b);
        w.surface = static_cast<int>(s);
        std::map<int, int> slot_of;
        auto slot = [&](int node) {
          auto [it, inserted] = slot_of.try_emplace(node, static_cast<int>(w.slot_node.size()));
          if (inserted) w.slot_node.push_back(node);
          return it->second;
        };
        double te_length = 0.0;
        for (const auto& te : surface.trailing_edges()) {
          w.segment_slots.push_back({slot(te.node_a), slot(te.node_b)});
          w.upper_panel.push_back(g + te.upper_panel);
          w.lower_panel.push_back(g + te.lower_panel);
          te_length += (surface.nodes()[te.node_b] - surface.nodes()[te.node_a]).norm();
        }
        double area = 0.0;
        for (const auto& pg : surface.geometry()) area += pg.area;
        w.mean_chord = area / (2.0 * te_length);
        wakes_.push_back(std::move(w));
      }
      g += static_cast<int>(surface.panel_count());
    }
    body_end_[b] = g;
    for (std::size_t k = 0; k < body.modes.size(); ++k) {
      const Mode& mode = body.modes[k];
      const std::string what =
          "body '" + body.name + "': mode " + std::to_string(k) + " ('" + mode.name + "')";
      if (mode.displacement.size() != body.surfaces.size())
        throw GeometryError(what + ": has " + std::to_string(mode.displacement.size()) +
                            " surfaces' displacements, the body " +
                            std::to_string(body.surfaces.size()) + " surfaces");
      for (std::size_t s = 0; s < body.surfaces.size(); ++s) {
        if (mode.displacement[s].size() != body.surfaces[s].node_count())
          throw GeometryError(what + ": surface " + std::to_string(s) + " has " +
                              std::to_string(body.surfaces[s].node_count()) + " nodes, the mode " +
                              std::to_string(mode.displacement[s].size()) + " displacements");
        for (const Vector3& d : mode.displacement[s])
          if (!d.allFinite()) throw GeometryError(what + ": a displacement is not finite");
      }
    }
  }
}

}  // namespace vortexd::panel
