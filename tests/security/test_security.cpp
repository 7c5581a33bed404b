// Authentication and isolation against the daemon: bearer tokens (missing / wrong ->
// UNAUTHENTICATED), N owners x M sessions with every cross access refused PERMISSION_DENIED with
// the same message as for an id that does not exist (and nothing changed), ListSessions and
// ServerInfo per owner, the per-owner session limit, TLS and mutual TLS with certificates made
// by openssl in the test (C++ client options), and the refusal of non-loopback plaintext.
// The flags, TLS and the exit codes are tested on the real binary; the token checks that need
// no process run on the daemon library in process (tests/service/in_process_daemon.h).
// Unit part: the token file parser and the loopback test (server/daemon/auth.h).
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "auth.h"
#include "daemon_fixture.h"
#include "in_process_daemon.h"
#include "vortexd/client/client.h"

extern char** environ;

namespace {

namespace v1 = vortexd::v1;
using vortexd::testing::Daemon;
using vortexd::testing::InProcessDaemon;
namespace fs = std::filesystem;

struct TempDir {
  std::string path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "vortexd-security-XXXXXX").string();
    path = mkdtemp(t.data());
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name, const std::string& text) const {
    const std::string p = path + "/" + name;
    std::ofstream(p) << text;
    return p;
  }
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::vector<std::string> kOwners = {"alice", "bob", "carol"};
std::string token_of(const std::string& owner) { return owner + "-token-0123456789abcdef"; }

std::string token_file(const TempDir& dir) {
  std::string text = "# owner token\n";
  for (const auto& o : kOwners) text += o + " " + token_of(o) + "\n";
  return dir.file("tokens", text);
}

std::unique_ptr<grpc::ClientContext> ctx(const std::string& token) {
  auto c = vortexd::testing::context();
  if (!token.empty()) c->AddMetadata("authorization", "Bearer " + token);
  return c;
}

v1::CreateSessionRequest small_wing(const std::string& label) {
  v1::CreateSessionRequest r;
  auto* w = r.add_bodies()->add_surfaces()->mutable_wing();
  r.mutable_bodies(0)->set_name("wing");
  w->mutable_airfoil()->set_naca("0012");
  w->set_airfoil_panels(8);
  w->set_spanwise_panels(4);
  w->set_span(4);
  w->set_root_chord(1);
  r.mutable_wake()->set_max_rows(8);
  r.set_label(label);
  return r;
}

/// Every session RPC on `id` as `token`: name -> status.
std::map<std::string, grpc::Status> every_call(v1::Aerodynamics::Stub& stub, const std::string& token,
                                               const std::string& id, const std::string& checkpoint) {
  std::map<std::string, grpc::Status> out;
  {
    v1::SetStateRequest q;
    q.set_session_id(id);
    q.mutable_wind()->set_x(30);
    v1::SetStateResponse r;
    out["SetState"] = stub.SetState(ctx(token).get(), q, &r);
  }
  {
    v1::StepRequest q;
    q.set_session_id(id);
    q.set_dt(0.01);
    q.set_step_index(1);
    v1::StepResponse r;
    out["Step"] = stub.Step(ctx(token).get(), q, &r);
  }
  {
    v1::GetLoadsRequest q;
    q.set_session_id(id);
    q.set_panel_fields(true);
    v1::GetLoadsResponse r;
    out["GetLoads"] = stub.GetLoads(ctx(token).get(), q, &r);
  }
  {
    v1::SaveStateRequest q;
    q.set_session_id(id);
    v1::SaveStateResponse r;
    out["SaveState"] = stub.SaveState(ctx(token).get(), q, &r);
  }
  {
    v1::RestoreStateRequest q;
    q.set_session_id(id);
    q.set_checkpoint_id(checkpoint);
    v1::RestoreStateResponse r;
    out["RestoreState"] = stub.RestoreState(ctx(token).get(), q, &r);
  }
  {
    v1::CloseSessionRequest q;
    q.set_session_id(id);
    v1::CloseSessionResponse r;
    out["CloseSession"] = stub.CloseSession(ctx(token).get(), q, &r);
  }
  return out;
}

std::string without(std::string message, const std::string& id) {
  for (auto at = message.find(id); at != std::string::npos; at = message.find(id)) message.replace(at, id.size(), "<id>");
  return message;
}

/// A vortexd child on 127.0.0.1:0 (or `listen`) without waiting for a channel (TLS daemons
/// cannot be probed with LocalDaemon's insecure channel). port() waits for the port file;
/// exit_code() waits for the exit.
class Child {
 public:
  Child(const TempDir& dir, std::vector<std::string> args, const std::string& listen = "127.0.0.1:0")
      : port_file_(dir.path + "/port-" + std::to_string(counter_++)), log_(port_file_ + ".log") {
    std::vector<std::string> argv = {VORTEXD_DAEMON, "--listen", listen, "--port-file", port_file_, "--log-level", "warn"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> c;
    for (auto& a : argv) c.push_back(a.data());
    c.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    EXPECT_EQ(posix_spawn(&pid_, c[0], &fa, nullptr, c.data(), environ), 0);
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Child() {
    if (pid_ > 0 && status_ < -1000) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  int port() {
    for (int i = 0; i < 2000; ++i) {
      const std::string text = slurp(port_file_);
      if (!text.empty() && text.back() == '\n') return std::stoi(text);
      if (exited()) return 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return 0;
  }
  bool exited() {
    if (status_ > -1000) return true;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
      return true;
    }
    return false;
  }
  int exit_code() {
    for (int i = 0; i < 3000 && !exited(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return status_;
  }
  int stop() {
    if (!exited()) kill(pid_, SIGTERM);
    return exit_code();
  }
  std::string log() const { return slurp(log_); }

 private:
  static inline int counter_ = 0;
  std::string port_file_, log_;
  pid_t pid_ = -1;
  int status_ = -100000;
};

}  // namespace

TEST(Security, TokenFileAndLoopbackRules) {
  using vortexd::daemon::TokenTable;
  const TokenTable t = TokenTable::parse("# c\n\nalice aaaaaaaaaaaaaaaa\r\nbob  bbbbbbbbbbbbbbbbbbbb\nalice cccccccccccccccc\n", "f");
  EXPECT_EQ(t.size(), 3u);
  EXPECT_EQ(t.owners(), (std::vector<std::string>{"alice", "bob"}));
  EXPECT_EQ(t.owner_of("Bearer aaaaaaaaaaaaaaaa"), "alice");
  EXPECT_EQ(t.owner_of("bearer cccccccccccccccc"), "alice");
  EXPECT_EQ(t.owner_of("Bearer bbbbbbbbbbbbbbbbbbbb"), "bob");
  EXPECT_EQ(t.owner_of("Bearer aaaaaaaaaaaaaaa"), std::nullopt);   // a prefix
  EXPECT_EQ(t.owner_of("Bearer aaaaaaaaaaaaaaaaa"), std::nullopt);  // longer
  EXPECT_EQ(t.owner_of("Basic aaaaaaaaaaaaaaaa"), std::nullopt);
  EXPECT_EQ(t.owner_of("aaaaaaaaaaaaaaaa"), std::nullopt);
  EXPECT_EQ(t.owner_of(""), std::nullopt);
  for (const char* bad : {"", "# only comments\n", "alice short\n", "alice\n", "al ice aaaaaaaaaaaaaaaa\n",
                          "a/b aaaaaaaaaaaaaaaa\n", "a aaaaaaaaaaaaaaaa\nb aaaaaaaaaaaaaaaa\n"})
    EXPECT_THROW(TokenTable::parse(bad, "f"), std::runtime_error) << bad;
  try {
    TokenTable::parse("alice aaaaaaaaaaaaaaaa\nbob x\n", "tokens.txt");
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("tokens.txt:2"), std::string::npos) << e.what();
  }
  using vortexd::daemon::is_loopback;
  for (const char* a : {"127.0.0.1:50051", "localhost:1", "[::1]:5", "127.1.2.3:0", "::1",
                        "unix:/tmp/d/vortexd.sock", "unix-abstract:vortexd"})
    EXPECT_TRUE(is_loopback(a)) << a;
  for (const char* a : {"0.0.0.0:50051", "[::]:1", "10.0.0.1:5", "example.org:1", "127.0.0.1.evil:1",
                        "1127.0.0.1:1", "127.0.0.256:1", ":50051", "127.0.0:1"})
    EXPECT_FALSE(is_loopback(a)) << a;
}

TEST(Security, MissingOrWrongTokenIsUnauthenticated) {
  TempDir dir;
  auto options = InProcessDaemon::options();
  options.auth_tokens = token_file(dir);
  InProcessDaemon daemon(options);
  auto stub = daemon.stub();
  for (const std::string& token : {std::string(), std::string("nobody-token-0123456789abcdef")}) {
    v1::CreateSessionResponse created;
    EXPECT_EQ(stub->CreateSession(ctx(token).get(), small_wing("x"), &created).error_code(),
              grpc::StatusCode::UNAUTHENTICATED);
    v1::ListSessionsResponse listed;
    EXPECT_EQ(stub->ListSessions(ctx(token).get(), {}, &listed).error_code(), grpc::StatusCode::UNAUTHENTICATED);
    v1::ServerInfoResponse info;
    EXPECT_EQ(stub->ServerInfo(ctx(token).get(), {}, &info).error_code(), grpc::StatusCode::UNAUTHENTICATED);
    for (const auto& [rpc, status] : every_call(*stub, token, "s-1-0000000000000000", "cp-1"))
      EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED) << rpc << ": " << status.error_message();
  }
  auto c = vortexd::testing::context();
  c->AddMetadata("authorization", "Basic " + token_of("alice"));
  v1::ServerInfoResponse info;
  EXPECT_EQ(stub->ServerInfo(c.get(), {}, &info).error_code(), grpc::StatusCode::UNAUTHENTICATED);
}

TEST(Security, CrossOwnerAccessIsRefusedAndIndistinguishableFromNoSession) {
  constexpr int kPerOwner = 3;
  TempDir dir;
  Daemon daemon({"--auth-tokens", token_file(dir), "--data-dir", dir.path + "/data"});
  auto stub = daemon.stub();
  std::map<std::string, std::vector<std::string>> ids;  // owner -> sessions
  std::map<std::string, std::string> checkpoint;         // session -> its checkpoint
  for (const auto& owner : kOwners) {
    vortexd::client::ClientOptions options;
    options.address = daemon.address();
    options.token = token_of(owner);
    vortexd::client::Client client(options);
    for (int m = 0; m < kPerOwner; ++m) {
      v1::CreateSessionResponse created;
      ASSERT_TRUE(stub->CreateSession(ctx(token_of(owner)).get(), small_wing(owner), &created).ok());
      const std::string id = created.session().session_id();
      ids[owner].push_back(id);
      v1::SetStateRequest set;
      set.set_session_id(id);
      set.mutable_wind()->set_x(20);
      v1::SetStateResponse set_r;
      ASSERT_TRUE(stub->SetState(ctx(token_of(owner)).get(), set, &set_r).ok());
      v1::StepRequest step;
      step.set_session_id(id);
      step.set_dt(0.01);
      v1::StepResponse step_r;
      ASSERT_TRUE(stub->Step(ctx(token_of(owner)).get(), step, &step_r).ok());
      v1::SaveStateRequest save;
      save.set_session_id(id);
      v1::SaveStateResponse save_r;
      ASSERT_TRUE(stub->SaveState(ctx(token_of(owner)).get(), save, &save_r).ok());
      checkpoint[id] = save_r.checkpoint_id();
    }
    // The C++ client with a token sees exactly its owner's sessions.
    std::vector<std::string> seen;
    for (const auto& s : client.list_sessions()) seen.push_back(s.session_id());
    std::sort(seen.begin(), seen.end());
    auto mine = ids[owner];
    std::sort(mine.begin(), mine.end());
    EXPECT_EQ(seen, mine);
  }
  // The answer for ids that do not exist (same shape as real ones).
  const auto none = every_call(*stub, token_of("alice"), "s-999-0123456789abcdef", "cp-1");
  int refused = 0;
  for (const auto& caller : kOwners) {
    for (const auto& [owner, sessions] : ids) {
      if (owner == caller) continue;
      for (const auto& id : sessions) {
        for (const auto& [rpc, status] : every_call(*stub, token_of(caller), id, checkpoint[id])) {
          EXPECT_EQ(status.error_code(), grpc::StatusCode::PERMISSION_DENIED) << caller << " " << rpc << " on " << owner;
          EXPECT_EQ(none.at(rpc).error_code(), grpc::StatusCode::PERMISSION_DENIED) << rpc;
          EXPECT_EQ(without(status.error_message(), id), without(none.at(rpc).error_message(), "s-999-0123456789abcdef"))
              << rpc << ": a foreign session must look like one that does not exist";
          ++refused;
        }
      }
    }
  }
  EXPECT_EQ(refused, 3 * 2 * kPerOwner * 6);
  // Nothing changed; each owner lists exactly its sessions, ServerInfo counts them.
  for (const auto& owner : kOwners) {
    v1::ListSessionsResponse listed;
    ASSERT_TRUE(stub->ListSessions(ctx(token_of(owner)).get(), {}, &listed).ok());
    std::vector<std::string> got;
    for (const auto& s : listed.sessions()) {
      got.push_back(s.session_id());
      EXPECT_EQ(s.step_index(), 1u) << "a refused call changed " << s.session_id();
      EXPECT_EQ(s.saved_states(), 1u);
      EXPECT_EQ(s.label(), owner);
    }
    std::sort(got.begin(), got.end());
    auto want = ids[owner];
    std::sort(want.begin(), want.end());
    EXPECT_EQ(got, want);
    v1::ServerInfoResponse info;
    ASSERT_TRUE(stub->ServerInfo(ctx(token_of(owner)).get(), {}, &info).ok());
    EXPECT_EQ(info.sessions(), static_cast<std::uint32_t>(kPerOwner));
  }
  // And the owner's own calls work (every_call's Step index 1 is the next one).
  for (const auto& [rpc, status] : every_call(*stub, token_of("bob"), ids["bob"][0], checkpoint[ids["bob"][0]]))
    EXPECT_TRUE(status.ok()) << rpc << ": " << status.error_message();
}

TEST(Security, PerOwnerSessionLimit) {
  TempDir dir;
  auto options = InProcessDaemon::options();
  options.auth_tokens = token_file(dir);
  options.max_sessions_per_owner = 2;
  InProcessDaemon daemon(options);
  auto stub = daemon.stub();
  v1::CreateSessionResponse r;
  ASSERT_TRUE(stub->CreateSession(ctx(token_of("alice")).get(), small_wing("a"), &r).ok());
  ASSERT_TRUE(stub->CreateSession(ctx(token_of("alice")).get(), small_wing("a"), &r).ok());
  const grpc::Status third = stub->CreateSession(ctx(token_of("alice")).get(), small_wing("a"), &r);
  EXPECT_EQ(third.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(third.error_message().find("max_sessions_per_owner = 2"), std::string::npos) << third.error_message();
  EXPECT_TRUE(stub->CreateSession(ctx(token_of("bob")).get(), small_wing("b"), &r).ok());
}

TEST(Security, TlsAndMutualTlsWithTheCppClient) {
  TempDir dir;
  const std::string d = dir.path;
  const std::string script =
      "cd '" + d + "' && "
      "openssl req -x509 -newkey rsa:2048 -nodes -days 2 -subj /CN=vortexd-test-ca -keyout ca.key -out ca.pem && "
      "openssl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout server.key -out server.csr && "
      "printf 'subjectAltName=IP:127.0.0.1,DNS:localhost\\n' > san.ext && "
      "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -extfile san.ext -out server.pem && "
      "openssl req -newkey rsa:2048 -nodes -subj /CN=client -keyout client.key -out client.csr && "
      "openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 -out client.pem";
  ASSERT_EQ(std::system(("(" + script + ") > '" + d + "/openssl.log' 2>&1").c_str()), 0) << slurp(d + "/openssl.log");
  auto run = [&](vortexd::client::ClientOptions o) -> grpc::StatusCode {
    o.deadline = std::chrono::milliseconds(5000);
    o.retries = 0;
    try {
      vortexd::client::Client client(o);
      auto s = client.create_session(small_wing("tls"));
      s.set_wind({20, 0, 2});
      s.step(0.01);
      return grpc::StatusCode::OK;
    } catch (const vortexd::client::Error& e) {
      return e.code();
    }
  };
  {
    Child tls(dir, {"--tls-cert", d + "/server.pem", "--tls-key", d + "/server.key", "--auth-tokens", token_file(dir)});
    const int port = tls.port();
    ASSERT_GT(port, 0) << tls.log();
    vortexd::client::ClientOptions o;
    o.address = "127.0.0.1:" + std::to_string(port);
    o.token = token_of("carol");
    EXPECT_EQ(run(o), grpc::StatusCode::UNAVAILABLE) << "plaintext to a TLS daemon";
    o.root_certificates = slurp(d + "/ca.pem");
    EXPECT_EQ(run(o), grpc::StatusCode::OK) << tls.log();
    o.token.clear();
    EXPECT_EQ(run(o), grpc::StatusCode::UNAUTHENTICATED);
    o.root_certificates = slurp(d + "/client.pem");  // not the CA: the server is not trusted
    o.token = token_of("carol");
    EXPECT_EQ(run(o), grpc::StatusCode::UNAVAILABLE);
    EXPECT_EQ(tls.stop(), 0);
  }
  {
    Child mtls(dir, {"--tls-cert", d + "/server.pem", "--tls-key", d + "/server.key", "--tls-client-ca", d + "/ca.pem"});
    const int port = mtls.port();
    ASSERT_GT(port, 0) << mtls.log();
    vortexd::client::ClientOptions o;
    o.address = "127.0.0.1:" + std::to_string(port);
    o.root_certificates = slurp(d + "/ca.pem");
    EXPECT_EQ(run(o), grpc::StatusCode::UNAVAILABLE) << "no client certificate";
    o.client_certificate = slurp(d + "/client.pem");
    o.client_key = slurp(d + "/client.key");
    EXPECT_EQ(run(o), grpc::StatusCode::OK) << mtls.log();
    EXPECT_EQ(mtls.stop(), 0);
  }
  vortexd::client::ClientOptions half;
  half.client_certificate = "x";
  EXPECT_THROW(vortexd::client::Client{half}, std::invalid_argument);
}

TEST(Security, NonLoopbackPlaintextIsRefusedUnlessAskedFor) {
  TempDir dir;
  {
    Child c(dir, {}, "0.0.0.0:0");
    EXPECT_EQ(c.exit_code(), 1);
    EXPECT_NE(c.log().find("--allow-insecure-remote"), std::string::npos) << c.log();
  }
  {
    Child c(dir, {"--auth-tokens", token_file(dir)}, "[::]:0");  // tokens without TLS: still refused
    EXPECT_EQ(c.exit_code(), 1);
  }
  {
    Child c(dir, {"--allow-insecure-remote"}, "0.0.0.0:0");
    EXPECT_GT(c.port(), 0) << c.log();
    EXPECT_EQ(c.stop(), 0);
  }
  {
    Child c(dir, {"--tls-cert", dir.path + "/missing.pem"});  // cert without key
    EXPECT_EQ(c.exit_code(), 1);
  }
}
