// Session: one persistent panel-method simulation (model, solver, state, deformation modes,
// checkpoints, the last step's answer for idempotent retries). No gRPC here: the daemon converts
// messages into these types and maps SessionError::code() to a gRPC status in one place.
//
// Contract
// - Units SI; frames as in state.h (world W, body B).
// - Every mutating call validates all of its input first and then applies it: on any error the
//   session is exactly as before (State is a value; the solver works on a copy).
// - A Session is not thread-safe by itself: callers hold mutex() for the duration of a call
//   (SessionManager hands out sessions; the daemon locks per call), so calls on one session are
//   serialised while different sessions run in parallel.
// - Step semantics: step(dt, expected_index) with expected_index == step_index() advances by dt
//   and returns the loads at the new time (bodies moved rigidly with their velocities, wake shed
//   and convected). A retry of the last step (expected_index == step_index() - 1 and the same
//   dt, bit for bit) returns the stored result with replayed = true and changes nothing. Any
//   other index is kAborted.
// - Checkpoints: save() stores a copy of the whole session state (panel State, mode amplitudes,
//   step index, the stored last step) under a new id; at most Limits::max_saved_states are kept,
//   saving more evicts the oldest. restore(id) puts it back bit for bit; later calls then give
//   bit-identical results.
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "vortexd/panel/loads.h"
#include "vortexd/panel/solver.h"

namespace vortexd::session {

using panel::Vector3;

/// Error classes of the service; the daemon maps each to one gRPC status code.
enum class Code {
  kInvalidArgument,     ///< bad input; the message names the field
  kNotFound,            ///< unknown session or checkpoint
  kResourceExhausted,   ///< a limit was hit; the message names it
  kFailedPrecondition,  ///< a call in the wrong order (e.g. loads before any step)
  kAborted,             ///< step index mismatch
  kCancelled,           ///< the caller cancelled (deadline); the session is unchanged
  kInternal,            ///< the solver failed (did not converge); the session is unchanged
};

class SessionError : public std::runtime_error {
 public:
  SessionError(Code code, const std::string& message) : std::runtime_error(message), code_(code) {}
  Code code() const { return code_; }

 private:
  Code code_;
};

struct Limits {
  int max_sessions = 64;
  int max_panels_per_session = 20000;
  int max_wake_panels = 200000;   ///< wake.max_rows * segments must not exceed it
  int max_saved_states = 16;      ///< per session
  int max_message_bytes = 64 << 20;
  int solver_threads = 0;         ///< default Options::solver.threads for new sessions
};

/// A deformation mode: displacement per node (per surface, body frame), m per unit amplitude.
struct Mode {
  std::string name;
  std::vector<std::vector<Vector3>> displacement;  ///< [surface][node]
};

struct BodySetup {
  panel::Body body;
  std::vector<Mode> modes;
};

/// Everything CreateSession needs, already converted to engine types (Body surfaces built).
struct SessionSetup {
  std::vector<BodySetup> bodies;
  panel::Options options;
  std::string label;
};

/// A partial update of one body: fields left empty keep their value.
struct BodyUpdate {
  std::string body;  ///< name
  std::optional<Vector3> position, velocity, angular_velocity;
  std::optional<Eigen::Quaterniond> attitude;  ///< normalised by the session
  std::map<std::string, double> mode_amplitudes;
  std::vector<Vector3> node_positions;  ///< all surfaces' nodes concatenated, B; empty = keep
};

struct StateUpdate {
  std::vector<BodyUpdate> bodies;
  std::optional<Vector3> wind;
};

struct Info {
  std::string id;
  std::string label;
  double time = 0.0;
  std::uint64_t step_index = 0;
  int panels = 0;
  int wake_panels = 0;
  int saved_states = 0;
  std::vector<std::string> bodies;
};

/// Loads of every body at one instant.
struct LoadsResult {
  double time = 0.0;
  std::uint64_t step_index = 0;
  std::vector<std::string> bodies;          ///< names, same order as loads
  std::vector<panel::BodyLoads> loads;
};

struct StepResult : LoadsResult {
  panel::SolveSummary summary;
  bool replayed = false;
};

/// Per-panel fields of one body, world frame (for plots and VTK).
struct BodyFields {
  std::string body;
  std::vector<Vector3> nodes;               ///< all surfaces' nodes, W
  std::vector<std::array<int, 4>> panels;   ///< indices into nodes; [3] = -1 for triangles
  std::vector<double> cp, pressure, doublet, source;
  std::vector<Vector3> velocity;
};

/// Returns true when the caller has given up (deadline passed, call cancelled).
using CancelCheck = std::function<bool()>;

class Session {
 public:
  /// Builds the model (validating every surface), the solver and the initial state (t = 0, bodies
  /// at the origin at rest, no wind). Throws SessionError kInvalidArgument (bad geometry,
  /// options, modes of the wrong size, duplicate body names) or kResourceExhausted (panels,
  /// wake panels over the limits).
  Session(std::string id, SessionSetup setup, const Limits& limits);

  const std::string& id() const { return id_; }
  Info info() const;
  /// info() as of the last completed call; safe without mutex() and never waits for a call in
  /// progress (ListSessions uses it, so a long Step does not stall it).
  Info published() const;
  std::mutex& mutex() const { return mutex_; }

  /// Validates and applies. kInvalidArgument names the field: "bodies[1].attitude: ...",
  /// "unknown body 'x'", "unknown mode 'u' of body 'kite'", non-finite values, node count.
  void set_state(const StateUpdate& update);

  /// See the header comment. kInvalidArgument for dt <= 0 or non-finite; kAborted for an index
  /// mismatch; kCancelled if cancel() turns true before the step commits; kInternal if the
  /// solver fails. moment_points: per body name, W; others use the body's default.
  StepResult step(double dt, std::uint64_t expected_index,
                  const std::map<std::string, Vector3>& moment_points = {},
                  const CancelCheck& cancel = {});

  /// Latest loads; kFailedPrecondition before the first step.
  LoadsResult loads(const std::map<std::string, Vector3>& moment_points = {}) const;
  /// Per-panel fields of every body; kFailedPrecondition before the first step.
  std::vector<BodyFields> fields() const;
  /// The wake of every lifting surface (WakeState in W) with its body name.
  std::vector<std::pair<std::string, panel::WakeState>> wakes() const;
  const panel::Model& model() const { return solver_->model(); }

  /// Checkpoints (see the header comment). restore: kNotFound for an unknown id.
  std::string save();
  void restore(const std::string& checkpoint_id, bool discard);
  int saved_states() const { return static_cast<int>(checkpoints_.size()); }

 private:
  struct Snapshot {
    panel::State state;
    std::vector<std::vector<double>> amplitudes;  ///< [body][mode]
    std::optional<StepResult> last_step;
    double last_dt = 0.0;
  };
  std::string id_;
  std::string label_;
  Limits limits_;
  std::vector<BodySetup> setups_;  ///< modes per body (bodies themselves live in the model)
  std::unique_ptr<panel::Solver> solver_;
  Snapshot now_;
  std::deque<std::pair<std::string, Snapshot>> checkpoints_;
  std::uint64_t checkpoint_counter_ = 0;
  mutable std::mutex mutex_;
  void publish();
  mutable std::mutex published_mutex_;
  Info published_;
};

/// Owns the sessions; thread-safe.
class SessionManager {
 public:
  explicit SessionManager(Limits limits);
  const Limits& limits() const { return limits_; }

  /// kResourceExhausted when max_sessions are open.
  std::shared_ptr<Session> create(SessionSetup setup);
  /// kNotFound for an unknown id.
  std::shared_ptr<Session> get(const std::string& id) const;
  /// kNotFound for an unknown id. A call in flight on the session finishes on its own copy.
  void close(const std::string& id);
  std::vector<std::shared_ptr<Session>> list() const;
  int size() const;

 private:
  Limits limits_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::uint64_t counter_ = 0;
};

}  // namespace vortexd::session
