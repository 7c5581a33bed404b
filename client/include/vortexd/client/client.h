// vortexd::client: a C++ client library over the vortexd.v1 gRPC contract
// (proto/vortexd/v1/vortexd.proto).
//
// Contract
// - Units: SI throughout (m, s, kg, N, Pa, rad), as in the proto.
// - Frames: as in the proto. The wind, every pose (position, attitude B -> W), velocity and
//   angular velocity are in the world frame W; forces, moments and reference points in the
//   loads are in W; mode amplitudes are per unit of the body's deformation modes (given in B).
// - Every RPC carries a deadline of ClientOptions::deadline from the start of that attempt.
// - Errors: every failed RPC throws vortexd::client::Error (a std::runtime_error) carrying the
//   grpc::StatusCode and the server's message; what() is "<Rpc>: <CODE_NAME>: <message>", e.g.
//   "Step: INVALID_ARGUMENT: dt = 0: must be > 0 and finite". Nothing else is thrown by the
//   library except std::bad_alloc and std::logic_error for use of a moved-from/closed Session.
// - Retries: a call failing with UNAVAILABLE is retried up to ClientOptions::retries more times,
//   sleeping retry_backoff * 2^attempt between attempts, but only when that is safe:
//     * CreateSession is NOT retried (not idempotent: a lost reply would leak a second session).
//     * SaveState is NOT retried (each call creates a checkpoint, evicting the oldest).
//     * Step is retried with the same step_index and dt: the server answers the stored result
//       (replayed) instead of stepping twice.
//     * SetState is retried (absolute values: idempotent).
//     * RestoreState is retried only when discard == false (always for restore_before_step).
//     * GetLoads, ListSessions, ServerInfo, CloseSession are retried (read-only / idempotent;
//       a NOT_FOUND on a retried CloseSession counts as success).
//   After the last attempt the UNAVAILABLE Error is thrown.
// - Thread-safety: a Client may be shared between threads; a Session must be used by one
//   thread at a time.
// - Security: ClientOptions::token is sent as the metadata "authorization: Bearer <token>" on
//   every call (a daemon with --auth-tokens). TLS when ClientOptions::tls or any of the PEM
//   options is set: root_certificates (empty: gRPC's default roots), client_certificate and
//   client_key for mutual TLS (both or neither: else std::invalid_argument from Client()).
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <grpcpp/grpcpp.h>

#include "vortexd/status_code_name.h"
#include "vortexd/v1/vortexd.grpc.pb.h"

namespace vortexd::client {

/// A failed RPC: the status code and the server's message.
class Error : public std::runtime_error {
 public:
  Error(std::string rpc, grpc::StatusCode code, std::string message);
  grpc::StatusCode code() const noexcept { return code_; }
  /// The server's (or gRPC's) error message, without the "<Rpc>: <CODE>: " prefix.
  const std::string& message() const noexcept { return message_; }
  /// The RPC name, e.g. "Step".
  const std::string& rpc() const noexcept { return rpc_; }

 private:
  std::string rpc_;
  grpc::StatusCode code_;
  std::string message_;
};

/// "INVALID_ARGUMENT" etc.
using vortexd::status_code_name;  // "INVALID_ARGUMENT" etc. (vortexd/status_code_name.h)

struct ClientOptions {
  std::string address = "127.0.0.1:50051";
  std::chrono::milliseconds deadline{30000};  ///< per attempt
  int retries = 3;                            ///< extra attempts after UNAVAILABLE (where safe)
  std::chrono::milliseconds retry_backoff{50};  ///< first wait; doubles each retry
  std::string token;               ///< bearer token; empty = none
  bool tls = false;                ///< TLS (also implied by any PEM below)
  std::string root_certificates;   ///< PEM of the CA(s) the daemon's certificate must chain to
  std::string client_certificate;  ///< PEM certificate chain for mutual TLS
  std::string client_key;          ///< PEM private key of client_certificate
};

/// Kinematic state of one body; unset fields keep the server's value. All in W (see header).
struct BodyKinematics {
  std::optional<Eigen::Vector3d> position;          ///< body origin, W, m
  std::optional<Eigen::Vector3d> velocity;          ///< body origin, W, m/s
  std::optional<Eigen::Vector3d> angular_velocity;  ///< W, rad/s
  std::optional<Eigen::Quaterniond> attitude;       ///< B -> W
  std::map<std::string, double> mode_amplitudes;    ///< by mode name; missing keep theirs
  /// Or every node of the body in B (surfaces' nodes concatenated); not with mode_amplitudes.
  std::vector<Eigen::Vector3d> node_positions;
  /// Deformation rates, d amplitude / dt by mode name, 1/s (missing keep theirs), or every
  /// node's velocity in B relative to the body frame, m/s; not both. The panels move with them
  /// in the boundary condition and the pressure; the server does not integrate the shape.
  std::map<std::string, double> mode_rates;
  std::vector<Eigen::Vector3d> node_velocities;
};

/// Loads on one body (pressure only).
struct Loads {
  std::string body;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();            ///< N, W
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();           ///< N m, W, about reference_point
  Eigen::Vector3d reference_point = Eigen::Vector3d::Zero();  ///< W, m
  double dynamic_pressure = 0;                                ///< Pa
  // Wind-axes coefficients (Cl/Cm/Cn: rolling, pitching, yawing moment) and Trefftz-plane ones.
  double CL = 0, CD = 0, CY = 0, Cl = 0, Cm = 0, Cn = 0, CL_trefftz = 0, CDi_trefftz = 0;
};

/// One body's panels and per-panel results (GetLoads with panel_fields), world frame W.
struct BodyFields {
  std::string body;
  std::vector<Eigen::Vector3d> nodes;       ///< m, all surfaces' nodes
  std::vector<std::array<int, 4>> corners;  ///< per panel; [3] == -1 for a triangle
  std::vector<double> cp, pressure;         ///< -, Pa (p - p_inf)
  std::vector<Eigen::Vector3d> velocity;    ///< fluid velocity relative to the panel, m/s
  std::vector<double> doublet, source;      ///< mu m^2/s, sigma m/s
};

/// One body's wake sheet (GetLoads with wake_geometry), world frame W: (rows + 1) x slots nodes
/// row-major (row 0 on the trailing edge), rows x segments strengths, segment s joining slots
/// segment_slots[2 s] and [2 s + 1]. Empty before the first step.
struct WakeFields {
  std::string body;
  int slots = 0;
  std::vector<Eigen::Vector3d> nodes;  ///< m
  std::vector<double> strength;        ///< doublet strength (= circulation), m^2/s
  std::vector<int> segment_slots;
  int rows() const { return slots == 0 ? 0 : static_cast<int>(nodes.size()) / slots - 1; }
};

/// A session's surfaces and wakes at one time (Session::fields).
struct Fields {
  double time = 0;  ///< s
  std::uint64_t step_index = 0;
  std::vector<BodyFields> bodies;
  std::vector<WakeFields> wakes;
};

struct StepResult {
  double time = 0;               ///< s, after the step
  std::uint64_t step_index = 0;  ///< after the step
  std::vector<Loads> loads;      ///< per body
  std::uint32_t iterations = 0;
  double residual = 0;
  bool converged = false;
  double wall_time = 0;          ///< s, server-side
  bool replayed = false;         ///< the server answered a retried step from its store
};

namespace detail {
struct Connection;
}

/// One server-side session. Move-only; the destructor closes it (errors swallowed).
class Session {
 public:
  Session(Session&&) noexcept;
  Session& operator=(Session&&) noexcept;
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  ~Session();

  const std::string& id() const { return id_; }
  /// Freestream velocity, W, m/s.
  void set_wind(const Eigen::Vector3d& wind);
  /// Throws Error(INVALID_ARGUMENT) for an unknown body, among others.
  void set_body(const std::string& body, const BodyKinematics& kinematics);
  /// Advances by dt (s) with the session's current step index; increments it on success
  /// (a replayed answer counts as success).
  StepResult step(double dt);
  /// The one-call step: Step with these bodies' kinematics (by body name) and, when given, the
  /// wind (W, m/s), applied by the server just before the step and atomically with it. The
  /// same bits as set_body() for each body and set_wind() followed by step(dt), in one round
  /// trip; on any error the server's session is unchanged. Retried as step(dt).
  StepResult step(double dt, const std::map<std::string, BodyKinematics>& bodies,
                  const std::optional<Eigen::Vector3d>& wind = std::nullopt);
  /// The steady step (Step with steady = true, dt = 0): the steady solution of the session's
  /// kinematics with a flat fixed wake (proto StepRequest.steady); time stays, the step index
  /// increments. For polars, trim and a steady start of an unsteady run. Retried.
  StepResult solve_steady(const std::map<std::string, BodyKinematics>& bodies = {},
                          const std::optional<Eigen::Vector3d>& wind = std::nullopt);
  /// Current loads (GetLoads).
  std::vector<Loads> loads();
  /// The panels with their results and the wakes (GetLoads with panel_fields and
  /// wake_geometry), for output such as ParaView time series (vtk_series.h). Retried.
  Fields fields();
  /// SaveState: returns the checkpoint id. Not retried.
  std::string save();
  /// RestoreState; re-reads time and step index from the server's answer.
  void restore(const std::string& checkpoint, bool discard = false);
  /// RestoreState(before_step): back, bit for bit, to the state before the step that started
  /// at step index `index` (the server keeps it for the last step only, in memory); the step
  /// index is `index` again. Error(FAILED_PRECONDITION) for any other index. Retried.
  void restore_before_step(std::uint64_t index);
  /// Closes the session on the server (idempotent on this object). Throws on failure.
  void close();

  double time() const { return time_; }
  std::uint64_t step_index() const { return step_index_; }
  bool closed() const { return !conn_; }

 private:
  friend class Client;
  Session(std::shared_ptr<detail::Connection> conn, const v1::SessionInfo& info);
  detail::Connection& conn() const;
  StepResult advance(double dt, bool steady, const std::map<std::string, BodyKinematics>& bodies,
                     const std::optional<Eigen::Vector3d>& wind);

  std::shared_ptr<detail::Connection> conn_;
  std::string id_;
  double time_ = 0;
  std::uint64_t step_index_ = 0;
};

class Client {
 public:
  explicit Client(ClientOptions options = {});
  std::shared_ptr<grpc::Channel> channel();
  /// CreateSession. NOT retried (not idempotent).
  Session create_session(const v1::CreateSessionRequest& request);
  std::vector<v1::SessionInfo> list_sessions();
  v1::ServerInfoResponse server_info();
  const ClientOptions& options() const;

 private:
  std::shared_ptr<detail::Connection> conn_;
};

}  // namespace vortexd::client
