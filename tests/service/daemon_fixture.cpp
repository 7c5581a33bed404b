// See daemon_fixture.h.
#include "daemon_fixture.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <grpcpp/generic/generic_stub.h>

#ifndef VORTEXD_DAEMON
#define VORTEXD_DAEMON "vortexd"
#endif

namespace vortexd::testing {

namespace {

using Clock = std::chrono::steady_clock;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The port in the file's text, or 0 while it is missing, incomplete or not a port.
int parse_port(const std::string& text) {
  std::size_t i = 0;
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  long value = 0;
  std::size_t digits = 0;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9' && digits < 6) {
    value = value * 10 + (text[i] - '0');
    ++i;
    ++digits;
  }
  if (digits == 0) return 0;
  while (i < text.size() && (text[i] == ' ' || text[i] == '\t' || text[i] == '\n' || text[i] == '\r'))
    ++i;
  if (i != text.size() || value <= 0 || value > 65535) return 0;
  return static_cast<int>(value);
}

std::string tail(const std::string& text, std::size_t n = 4000) {
  return text.size() <= n ? text : "..." + text.substr(text.size() - n);
}

gpr_timespec deadline_in(std::chrono::milliseconds timeout) {
  return gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC),
                      gpr_time_from_millis(static_cast<int64_t>(timeout.count()), GPR_TIMESPAN));
}

}  // namespace

std::unique_ptr<grpc::ClientContext> context(std::chrono::milliseconds timeout) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + timeout);
  return ctx;
}

Daemon::Daemon(std::vector<std::string> extra_args, std::string binary) {
  if (binary.empty()) binary = VORTEXD_DAEMON;
  // An idle client channel reads the server's GOAWAY only when gRPC's backup poller runs, every
  // 5 s by default: each graceful shutdown would then take 5 s. Read when gRPC initialises (the
  // first channel), so set before any; an explicit setting in the environment wins.
  ::setenv("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50", /*overwrite=*/0);
  char tmpl[] = "/tmp/vortexd-daemon-XXXXXX";
  if (!::mkdtemp(tmpl)) throw std::runtime_error(std::string("mkdtemp: ") + std::strerror(errno));
  dir_ = tmpl;
  port_file_ = dir_ + "/port";
  log_file_ = dir_ + "/vortexd.log";

  // Everything the child needs is prepared before fork(): after it, only async-signal-safe calls.
  std::vector<std::string> args = {binary, "--listen", "127.0.0.1:0", "--port-file", port_file_};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();

  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid_ == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(126);  // the parent died before prctl
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    const int log_fd = ::open(log_file_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd >= 0) {
      ::dup2(log_fd, 1);
      ::dup2(log_fd, 2);
    }
    ::execv(argv[0], argv.data());
    static const char msg[] = "daemon_fixture: execv failed\n";
    [[maybe_unused]] const auto n = ::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }

  try {
    // 1. The port file (bounded, 20 s); read it until two reads 10 ms apart agree, so that a
    //    write in progress is never taken for the port.
    const auto port_deadline = Clock::now() + std::chrono::seconds(20);
    int last = 0;
    for (;;) {
      if (reap(false))
        throw std::runtime_error("vortexd exited before listening (status " +
                                 std::to_string(exit_status_) + ")");
      const int p = parse_port(read_file(port_file_));
      if (p != 0 && p == last) {
        port_ = p;
        break;
      }
      last = p;
      if (Clock::now() > port_deadline)
        throw std::runtime_error("no port in " + port_file_ + " after 20 s");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // 2. The channel, ready (bounded, 20 s).
    grpc::ChannelArguments channel_args;
    channel_args.SetMaxReceiveMessageSize(64 << 20);
    channel_args.SetMaxSendMessageSize(64 << 20);
    // A channel of its own per daemon (no subchannel shared with an earlier daemon's port).
    channel_args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    channel_ = grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), channel_args);
    if (!channel_->WaitForConnected(deadline_in(std::chrono::seconds(20))))
      throw std::runtime_error("channel to " + address() + " not ready after 20 s");
  } catch (const std::exception& e) {
    kill_and_reap();
    const std::string message =
        std::string("Daemon(") + binary + "): " + e.what() + "\n--- log ---\n" + tail(log());
    std::remove(port_file_.c_str());
    std::remove(log_file_.c_str());
    ::rmdir(dir_.c_str());
    throw std::runtime_error(message);
  }
}

Daemon::~Daemon() {
  stop();
  channel_.reset();
  std::remove(port_file_.c_str());
  std::remove(log_file_.c_str());
  ::rmdir(dir_.c_str());
}

std::unique_ptr<vortexd::v1::Aerodynamics::Stub> Daemon::stub() const {
  return vortexd::v1::Aerodynamics::NewStub(channel_);
}

bool Daemon::reap(bool block) {
  if (reaped_) return true;
  if (pid_ <= 0) return false;
  int status = 0;
  pid_t r;
  do {
    r = ::waitpid(pid_, &status, block ? 0 : WNOHANG);
  } while (r < 0 && errno == EINTR);
  if (r != pid_) return false;
  reaped_ = true;
  if (WIFEXITED(status))
    exit_status_ = WEXITSTATUS(status);
  else if (WIFSIGNALED(status))
    exit_status_ = -WTERMSIG(status);
  else
    exit_status_ = -1000;
  return true;
}

bool Daemon::running() { return pid_ > 0 && !reap(false); }

void Daemon::kill_and_reap() {
  if (pid_ <= 0 || reap(false)) return;
  ::kill(pid_, SIGKILL);
  reap(true);
}

int Daemon::stop(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return exit_status_;
  if (reap(false)) return exit_status_;
  ::kill(pid_, SIGTERM);
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (reap(false)) return exit_status_;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill_and_reap();
  return exit_status_;
}

std::string Daemon::log() const { return read_file(log_file_); }

grpc::Status health_check(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                          int* serving_status, std::chrono::milliseconds timeout) {
  *serving_status = -1;
  // HealthCheckRequest { string service = 1; }: tag 0x0a, varint length, bytes (nothing if empty).
  std::string request;
  if (!service.empty()) {
    request.push_back('\x0a');
    std::size_t n = service.size();
    while (n >= 0x80) {
      request.push_back(static_cast<char>((n & 0x7f) | 0x80));
      n >>= 7;
    }
    request.push_back(static_cast<char>(n));
    request += service;
  }
  grpc::Slice slice(request);
  grpc::ByteBuffer request_buffer(&slice, 1);

  grpc::GenericStub stub(channel);
  grpc::CompletionQueue cq;
  auto ctx = context(timeout);
  auto call = stub.PrepareUnaryCall(ctx.get(), "/grpc.health.v1.Health/Check", request_buffer, &cq);
  call->StartCall();
  grpc::ByteBuffer response_buffer;
  grpc::Status status;
  call->Finish(&response_buffer, &status, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  if (!cq.Next(&tag, &ok) || !ok) status = grpc::Status(grpc::StatusCode::UNKNOWN, "completion queue failed");
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  if (!status.ok()) return status;

  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (response_buffer.Valid() && response_buffer.Dump(&slices).ok())
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  // HealthCheckResponse { ServingStatus status = 1; }: tag 0x08, varint. Absent = 0 (UNKNOWN).
  int value = 0;
  std::size_t i = 0;
  while (i < bytes.size()) {
    const auto key = static_cast<unsigned char>(bytes[i++]);
    if (key == 0x08) {
      std::uint64_t v = 0;
      int shift = 0;
      while (i < bytes.size()) {
        const auto b = static_cast<unsigned char>(bytes[i++]);
        v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
        shift += 7;
        if (!(b & 0x80)) break;
      }
      value = static_cast<int>(v);
    } else {
      return grpc::Status(grpc::StatusCode::INTERNAL, "unexpected HealthCheckResponse bytes");
    }
  }
  *serving_status = value;
  return status;
}

}  // namespace vortexd::testing
