// vortexd::client implementation; see client.h for the contract.
#include "vortexd/client/client.h"

#include <thread>
#include <utility>

namespace vortexd::client {

namespace v1 = vortexd::v1;

Error::Error(std::string rpc, grpc::StatusCode code, std::string message)
    : std::runtime_error(rpc + ": " + status_code_name(code) + ": " + message),
      rpc_(std::move(rpc)),
      code_(code),
      message_(std::move(message)) {}

namespace detail {

struct Connection {
  ClientOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Aerodynamics::Stub> stub;

  explicit Connection(ClientOptions o) : options(std::move(o)) {
    if (options.client_certificate.empty() != options.client_key.empty())
      throw std::invalid_argument("vortexd::client: client_certificate and client_key go together (mutual TLS)");
    if (options.token.find_first_of(" \t\r\n") != std::string::npos)
      throw std::invalid_argument("vortexd::client: token must not contain whitespace");
    std::shared_ptr<grpc::ChannelCredentials> credentials = grpc::InsecureChannelCredentials();
    if (options.tls || !options.root_certificates.empty() || !options.client_certificate.empty()) {
      grpc::SslCredentialsOptions ssl;
      ssl.pem_root_certs = options.root_certificates;
      ssl.pem_cert_chain = options.client_certificate;
      ssl.pem_private_key = options.client_key;
      credentials = grpc::SslCredentials(ssl);
    }
    channel = grpc::CreateChannel(options.address, credentials);
    stub = v1::Aerodynamics::NewStub(channel);
  }

  /// Runs `rpc(ctx, &reply)` with a fresh deadline per attempt; retries UNAVAILABLE when
  /// `retry`. `ok_on_retry` (optional) turns a status seen on a retried attempt into success.
  template <class Reply, class Fn>
  Reply call(const char* name, bool retry, Fn&& rpc,
             grpc::StatusCode ok_on_retry = grpc::StatusCode::OK) {
    const int attempts = retry ? 1 + std::max(0, options.retries) : 1;
    auto backoff = options.retry_backoff;
    for (int attempt = 0;; ++attempt) {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + options.deadline);
      if (!options.token.empty()) ctx.AddMetadata("authorization", "Bearer " + options.token);
      Reply reply;
      const grpc::Status status = rpc(&ctx, &reply);
      if (status.ok()) return reply;
      if (attempt > 0 && ok_on_retry != grpc::StatusCode::OK &&
          status.error_code() == ok_on_retry)
        return reply;
      if (status.error_code() != grpc::StatusCode::UNAVAILABLE || attempt + 1 >= attempts)
        throw Error(name, status.error_code(), status.error_message());
      std::this_thread::sleep_for(backoff);
      backoff *= 2;
    }
  }
};

}  // namespace detail

namespace {

void to_proto(const Eigen::Vector3d& v, v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Eigen::Vector3d from_proto(const v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

/// Every call of a session carries its id in this metadata header, so that a router in front of
/// several replicas sends it to the replica holding the session (deploy/README.md).
constexpr const char* kSessionHeader = "x-vortexd-session";

grpc::ClientContext* with_session(grpc::ClientContext* ctx, const std::string& session_id) {
  ctx->AddMetadata(kSessionHeader, session_id);
  return ctx;
}

Loads from_proto(const v1::BodyLoads& b) {
  Loads l;
  l.body = b.body();
  l.force = from_proto(b.force());
  l.moment = from_proto(b.moment());
  l.reference_point = from_proto(b.reference_point());
  l.dynamic_pressure = b.dynamic_pressure();
  const auto& c = b.coefficients();
  l.CL = c.cl();
  l.CD = c.cd();
  l.CY = c.cy();
  l.Cl = c.cl_roll();
  l.Cm = c.cm();
  l.Cn = c.cn();
  l.CL_trefftz = c.cl_trefftz();
  l.CDi_trefftz = c.cdi_trefftz();
  return l;
}

std::vector<Loads> from_proto(const google::protobuf::RepeatedPtrField<v1::BodyLoads>& in) {
  std::vector<Loads> out;
  out.reserve(in.size());
  for (const auto& b : in) out.push_back(from_proto(b));
  return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Session

Session::Session(std::shared_ptr<detail::Connection> conn, const v1::SessionInfo& info)
    : conn_(std::move(conn)),
      id_(info.session_id()),
      time_(info.time_s()),
      step_index_(info.step_index()) {}

Session::Session(Session&& o) noexcept
    : conn_(std::move(o.conn_)), id_(std::move(o.id_)), time_(o.time_), step_index_(o.step_index_) {
  o.conn_.reset();
}

Session& Session::operator=(Session&& o) noexcept {
  if (this != &o) {
    try {
      close();
    } catch (...) {
    }
    conn_ = std::move(o.conn_);
    o.conn_.reset();
    id_ = std::move(o.id_);
    time_ = o.time_;
    step_index_ = o.step_index_;
  }
  return *this;
}

Session::~Session() {
  try {
    close();
  } catch (...) {
  }
}

detail::Connection& Session::conn() const {
  if (!conn_) throw std::logic_error("vortexd::client::Session: closed or moved-from");
  return *conn_;
}

void Session::close() {
  if (!conn_) return;
  auto conn = std::move(conn_);
  conn_.reset();
  v1::CloseSessionRequest req;
  req.set_session_id(id_);
  conn->call<v1::CloseSessionResponse>(
      "CloseSession", true,
      [&](grpc::ClientContext* ctx, v1::CloseSessionResponse* r) {
        return conn->stub->CloseSession(with_session(ctx, id_), req, r);
      },
      grpc::StatusCode::NOT_FOUND);
}

void Session::set_wind(const Eigen::Vector3d& wind) {
  auto& c = conn();
  v1::SetStateRequest req;
  req.set_session_id(id_);
  to_proto(wind, req.mutable_wind());
  auto r = c.call<v1::SetStateResponse>("SetState", true, [&](auto* ctx, auto* reply) {
    return c.stub->SetState(with_session(ctx, id_), req, reply);
  });
  time_ = r.session().time_s();
}

namespace {

/// One body's kinematics into a BodyState (of SetState or Step).
void to_proto(const std::string& body, const BodyKinematics& k, v1::BodyState* b) {
  b->set_body(body);
  if (k.position) to_proto(*k.position, b->mutable_position());
  if (k.velocity) to_proto(*k.velocity, b->mutable_velocity());
  if (k.angular_velocity) to_proto(*k.angular_velocity, b->mutable_angular_velocity());
  if (k.attitude) {
    auto* q = b->mutable_attitude();
    q->set_w(k.attitude->w());
    q->set_x(k.attitude->x());
    q->set_y(k.attitude->y());
    q->set_z(k.attitude->z());
  }
  for (const auto& [name, a] : k.mode_amplitudes) (*b->mutable_mode_amplitudes())[name] = a;
  for (const auto& x : k.node_positions) to_proto(x, b->add_node_positions());
  for (const auto& [name, r] : k.mode_rates) (*b->mutable_mode_rates())[name] = r;
  for (const auto& v : k.node_velocities) to_proto(v, b->add_node_velocities());
}

}  // namespace

void Session::set_body(const std::string& body, const BodyKinematics& k) {
  auto& c = conn();
  v1::SetStateRequest req;
  req.set_session_id(id_);
  to_proto(body, k, req.add_bodies());
  auto r = c.call<v1::SetStateResponse>("SetState", true, [&](auto* ctx, auto* reply) {
    return c.stub->SetState(with_session(ctx, id_), req, reply);
  });
  time_ = r.session().time_s();
}

StepResult Session::step(double dt) { return step(dt, {}); }

StepResult Session::step(double dt, const std::map<std::string, BodyKinematics>& bodies,
                         const std::optional<Eigen::Vector3d>& wind) {
  return advance(dt, false, bodies, wind);
}

StepResult Session::solve_steady(const std::map<std::string, BodyKinematics>& bodies,
                                 const std::optional<Eigen::Vector3d>& wind) {
  return advance(0.0, true, bodies, wind);
}

StepResult Session::advance(double dt, bool steady,
                            const std::map<std::string, BodyKinematics>& bodies,
                            const std::optional<Eigen::Vector3d>& wind) {
  auto& c = conn();
  v1::StepRequest req;
  req.set_session_id(id_);
  req.set_dt(dt);
  req.set_steady(steady);
  req.set_step_index(step_index_);
  for (const auto& [name, k] : bodies) to_proto(name, k, req.add_bodies());
  if (wind) to_proto(*wind, req.mutable_wind());
  auto r = c.call<v1::StepResponse>("Step", true, [&](auto* ctx, auto* reply) {
    return c.stub->Step(with_session(ctx, id_), req, reply);
  });
  StepResult s;
  s.time = r.time_s();
  s.step_index = r.step_index();
  s.loads = from_proto(r.loads());
  s.iterations = r.summary().iterations();
  s.residual = r.summary().residual();
  s.converged = r.summary().converged();
  s.wall_time = r.summary().wall_time_s();
  s.replayed = r.replayed();
  time_ = s.time;
  step_index_ = s.step_index;
  return s;
}

std::vector<Loads> Session::loads() {
  auto& c = conn();
  v1::GetLoadsRequest req;
  req.set_session_id(id_);
  auto r = c.call<v1::GetLoadsResponse>("GetLoads", true, [&](auto* ctx, auto* reply) {
    return c.stub->GetLoads(with_session(ctx, id_), req, reply);
  });
  return from_proto(r.loads());
}

Fields Session::fields() {
  auto& c = conn();
  v1::GetLoadsRequest req;
  req.set_session_id(id_);
  req.set_panel_fields(true);
  req.set_wake_geometry(true);
  auto r = c.call<v1::GetLoadsResponse>("GetLoads", true, [&](auto* ctx, auto* reply) {
    return c.stub->GetLoads(with_session(ctx, id_), req, reply);
  });
  Fields out;
  out.time = r.time_s();
  out.step_index = r.step_index();
  for (const auto& f : r.fields()) {
    BodyFields b;
    b.body = f.body();
    for (const auto& x : f.nodes()) b.nodes.push_back(from_proto(x));
    for (int i = 0; i + 3 < f.corners_size(); i += 4)
      b.corners.push_back({f.corners(i), f.corners(i + 1), f.corners(i + 2), f.corners(i + 3)});
    b.cp.assign(f.cp().begin(), f.cp().end());
    b.pressure.assign(f.pressure().begin(), f.pressure().end());
    for (const auto& v : f.velocity()) b.velocity.push_back(from_proto(v));
    b.doublet.assign(f.doublet().begin(), f.doublet().end());
    b.source.assign(f.source().begin(), f.source().end());
    out.bodies.push_back(std::move(b));
  }
  for (const auto& w : r.wakes()) {
    WakeFields k;
    k.body = w.body();
    k.slots = static_cast<int>(w.slots());
    for (const auto& x : w.nodes()) k.nodes.push_back(from_proto(x));
    k.strength.assign(w.strength().begin(), w.strength().end());
    k.segment_slots.assign(w.segment_slots().begin(), w.segment_slots().end());
    out.wakes.push_back(std::move(k));
  }
  return out;
}

std::string Session::save() {
  auto& c = conn();
  v1::SaveStateRequest req;
  req.set_session_id(id_);
  auto r = c.call<v1::SaveStateResponse>("SaveState", false, [&](auto* ctx, auto* reply) {
    return c.stub->SaveState(with_session(ctx, id_), req, reply);
  });
  return r.checkpoint_id();
}

void Session::restore(const std::string& checkpoint, bool discard) {
  auto& c = conn();
  v1::RestoreStateRequest req;
  req.set_session_id(id_);
  req.set_checkpoint_id(checkpoint);
  req.set_discard(discard);
  auto r = c.call<v1::RestoreStateResponse>("RestoreState", !discard, [&](auto* ctx, auto* reply) {
    return c.stub->RestoreState(with_session(ctx, id_), req, reply);
  });
  time_ = r.session().time_s();
  step_index_ = r.session().step_index();
}

void Session::restore_before_step(std::uint64_t index) {
  auto& c = conn();
  v1::RestoreStateRequest req;
  req.set_session_id(id_);
  req.set_before_step(index);
  auto r = c.call<v1::RestoreStateResponse>("RestoreState", true, [&](auto* ctx, auto* reply) {
    return c.stub->RestoreState(with_session(ctx, id_), req, reply);
  });
  time_ = r.session().time_s();
  step_index_ = r.session().step_index();
}

// ---------------------------------------------------------------------------------------------
// Client

Client::Client(ClientOptions options)
    : conn_(std::make_shared<detail::Connection>(std::move(options))) {}

std::shared_ptr<grpc::Channel> Client::channel() { return conn_->channel; }

const ClientOptions& Client::options() const { return conn_->options; }

Session Client::create_session(const v1::CreateSessionRequest& request) {
  auto r = conn_->call<v1::CreateSessionResponse>(
      "CreateSession", false, [&](auto* ctx, auto* reply) {
        return conn_->stub->CreateSession(ctx, request, reply);
      });
  return Session(conn_, r.session());
}

std::vector<v1::SessionInfo> Client::list_sessions() {
  v1::ListSessionsRequest req;
  auto r = conn_->call<v1::ListSessionsResponse>("ListSessions", true, [&](auto* ctx, auto* reply) {
    return conn_->stub->ListSessions(ctx, req, reply);
  });
  return {r.sessions().begin(), r.sessions().end()};
}

v1::ServerInfoResponse Client::server_info() {
  v1::ServerInfoRequest req;
  return conn_->call<v1::ServerInfoResponse>("ServerInfo", true, [&](auto* ctx, auto* reply) {
    return conn_->stub->ServerInfo(ctx, req, reply);
  });
}

}  // namespace vortexd::client
