// Conversions between the vortexd.v1 messages and the session / engine types. Nothing else: no
// gRPC status, no locking, no logging (service.h does those).
//
// Contract
// - Units SI, frames as in the proto (world W, body B); nothing is rescaled on the way.
// - Every error of a request conversion throws session::SessionError with Code::kInvalidArgument
//   and a message that starts with the field path of the request
//   ("bodies[0].surfaces[1].wing.span = -1: must be > 0"). That covers non-finite numbers in the
//   doubles of bodies and modes, indices out of range in a mesh, unknown enum values, counts
//   that do not fit an int, and the std::invalid_argument / std::runtime_error / GeometryError
//   of the engine's builders (prefixed with the path of the message they came from).
// - Options are converted, not validated: the engine's rules (Options::validate) and the
//   session's limits are checked once, by the Session constructor, whose kInvalidArgument
//   message is "options: " and the field ("options: wake.row_length = -1: must be >= 0 ...").
// - The one exception: a parametric wing whose panel count alone would exceed
//   Limits::max_panels_per_session is refused with Code::kResourceExhausted before it is built
//   (a few bytes of request must not allocate gigabytes).
// - Defaults (proto value 0 / unset):
//   WingSpec: airfoil NACA 0012, airfoil_panels 32, spanwise_panels 40, tip_chord = root_chord.
//   ReferenceValues: area, chord, span from panel::wing_reference() of the body's first wing
//   surface (area, mean aerodynamic chord, flat span), moment point (root_chord / 4, 0, 0) of
//   that wing; a body without wings needs area > 0 (chord and span default to 1 m, the moment
//   point to the origin); lift_axis (0, 0, 1), span_axis (0, 1, 0), normalised.
//   Options: density 1.225, tolerance 1e-10, max_iterations 20000, far_field_ratio 5 (negative:
//   0 = exact everywhere), wake max_rows 100; threads, mode_table_step (off),
//   wake_far_field_ratio (0: far_field_ratio; negative refused by validate), row_length and
//   core_radius 0 stay 0 (the session's default thread count Limits::solver_threads, no mode
//   table, the engine's automatic values).
// - Modes: displacement with exactly the body's node count (surfaces' nodes concatenated), split
//   per surface; or (displacement empty) steering_scale != 0 for a body made only of wings:
//   displacement (0, steering_scale * x_b, 0) with x_b = panel::chordwise_fractions().
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "vortexd/session/session.h"
#include "vortexd/v1/vortexd.pb.h"

namespace vortexd::daemon {

namespace v1 = ::vortexd::v1;

/// The longest name or id a request may carry (body, surface and mode names, mode keys of
/// SetState, session and checkpoint ids; service.cpp checks the ids), and the longest session
/// label, in bytes. Longer ones are INVALID_ARGUMENT naming the field and the length: two 40 MB
/// labels once made every ListSessions answer too large.
inline constexpr std::size_t kMaxTextLength = 256;
inline constexpr std::size_t kMaxLabelLength = 4096;

// ---- requests -> session / engine (throw session::SessionError) ---------------------------

/// CreateSessionRequest -> SessionSetup (bodies built, options filled with defaults, label).
session::SessionSetup to_setup(const v1::CreateSessionRequest& request, const session::Limits& limits);

/// SetStateRequest -> StateUpdate: optional fields are set only when the message field is
/// present (has_position(), ..., has_wind()).
session::StateUpdate to_update(const v1::SetStateRequest& request);
/// StepRequest's bodies and wind -> StateUpdate, by the same code and with the same field
/// paths ("bodies[0].velocity.x", "wind.y") as SetStateRequest's.
session::StateUpdate to_update(const v1::StepRequest& request);

/// A map of moment points (W) by body name; `field` is the path used in error messages.
std::map<std::string, panel::Vector3> to_moment_points(
    const google::protobuf::Map<std::string, v1::Vec3>& points, const std::string& field);

// ---- session / engine -> responses (never throw except std::bad_alloc) --------------------

void to_proto(const panel::Vector3& v, v1::Vec3* out);
void to_proto(const session::Info& info, v1::SessionInfo* out);
void to_proto(const std::string& body, const panel::BodyLoads& loads, v1::BodyLoads* out);
void to_proto(const panel::SolveSummary& summary, v1::SolverSummary* out);
/// Time, step index, loads of every body, summary, replayed.
void to_proto(const session::StepResult& result, v1::StepResponse* out);
/// Time, step index and loads of every body (fields and wakes are added separately).
void to_proto(const session::LoadsResult& result, v1::GetLoadsResponse* out);
void to_proto(const session::BodyFields& fields, v1::PanelFields* out);
/// One wake; `topology` gives segment_slots (nullptr: left empty).
void to_proto(const std::string& body, const panel::WakeState& wake,
              const panel::WakeTopology* topology, v1::WakeGeometry* out);

}  // namespace vortexd::daemon
