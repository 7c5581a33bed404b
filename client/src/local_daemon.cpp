// See vortexd/client/local_daemon.h.
#include "vortexd/client/local_daemon.h"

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

namespace vortexd::client {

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

/// A failed call that cannot be acted on (cleaning up a temporary file, killing a child in a
/// destructor): reported on stderr, not thrown.
void report(const std::string& what) {
  std::fprintf(stderr, "vortexd::client::LocalDaemon: %s: %s\n", what.c_str(), std::strerror(errno));
}

/// Removes a file of the temporary directory; one that is not there is fine.
void remove_file(const std::string& path) {
  if (std::remove(path.c_str()) != 0 && errno != ENOENT) report("remove(" + path + ")");
}

void remove_dir(const std::string& path) {
  if (!path.empty() && ::rmdir(path.c_str()) != 0 && errno != ENOENT) report("rmdir(" + path + ")");
}

/// In the child between fork() and exec(): async-signal-safe only. Writes why and exits 126.
template <std::size_t N>
[[noreturn]] void child_failed(const char (&message)[N]) {
  [[maybe_unused]] const auto n = ::write(2, message, N - 1);
  ::_exit(126);
}

/// The child's side of the fork: stdin /dev/null, stdout and stderr to the log (or stderr),
/// PR_SET_PDEATHSIG, exec. Every call is checked; a failure exits 126 (127: exec failed).
[[noreturn]] void exec_child(char* const* argv, const char* log_file, pid_t parent, bool log_to_stderr) {
  if (::prctl(PR_SET_PDEATHSIG, SIGKILL) != 0) child_failed("LocalDaemon: prctl(PR_SET_PDEATHSIG) failed\n");
  if (::getppid() != parent) ::_exit(126);  // the parent died before prctl
  const int null_fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (null_fd < 0 || ::dup2(null_fd, 0) < 0) child_failed("LocalDaemon: open(/dev/null) or dup2 failed\n");
  if (log_to_stderr) {
    // the daemon's stdout must not mix with the parent's (it may be data)
    if (::dup2(2, 1) < 0) child_failed("LocalDaemon: dup2(2, 1) failed\n");
  } else {
    const int log_fd = ::open(log_file, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0) child_failed("LocalDaemon: open(log file) failed\n");
    if (::dup2(log_fd, 1) < 0 || ::dup2(log_fd, 2) < 0) child_failed("LocalDaemon: dup2(log) failed\n");
  }
  ::execvp(argv[0], argv);
  static const char msg[] = "LocalDaemon: execvp failed\n";
  [[maybe_unused]] const auto n = ::write(2, msg, sizeof msg - 1);
  ::_exit(127);
}

gpr_timespec deadline_in(std::chrono::milliseconds timeout) {
  return gpr_time_add(gpr_now(GPR_CLOCK_MONOTONIC),
                      gpr_time_from_millis(static_cast<int64_t>(timeout.count()), GPR_TIMESPAN));
}

}  // namespace


LocalDaemon::LocalDaemon(std::string binary, std::vector<std::string> extra_args, Options options) {
  // An idle client channel reads the server's GOAWAY only when gRPC's backup poller runs, every
  // 5 s by default: each graceful shutdown would then take 5 s. Read when gRPC initialises (the
  // first channel), so set before any; an explicit setting in the environment wins.
  if (::setenv("GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS", "50", /*overwrite=*/0) != 0)
    throw std::runtime_error(std::string("setenv: ") + std::strerror(errno));
  char tmpl[] = "/tmp/vortexd-daemon-XXXXXX";
  if (!::mkdtemp(tmpl)) throw std::runtime_error(std::string("mkdtemp: ") + std::strerror(errno));
  dir_ = tmpl;
  port_file_ = dir_ + "/port";
  log_file_ = dir_ + "/vortexd.log";

  // Everything the child needs is prepared before fork(): after it, only async-signal-safe calls.
  if (options.unix_socket) socket_ = dir_ + "/vortexd.sock";
  std::vector<std::string> args = {binary, "--listen",
                                   socket_.empty() ? "127.0.0.1:0" : "unix:" + socket_,
                                   "--port-file", port_file_};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const bool log_to_stderr = options.log_to_stderr;

  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid_ == 0) exec_child(argv.data(), log_file_.c_str(), parent, log_to_stderr);

  try {
    // 1. The port file (bounded, 20 s); read it until two reads 10 ms apart agree, so that a
    //    write in progress is never taken for the port.
    const auto port_deadline = Clock::now() + options.start_timeout;
    int last = 0;
    for (;;) {
      if (reap(false))
        throw std::runtime_error("vortexd exited before listening (status " +
                                 std::to_string(exit_status_) + ")");
      const int p = parse_port(read_file(port_file_));
      if (p != 0 && p == last) {
        port_ = socket_.empty() ? p : 0;  // a unix socket has no port (gRPC reports 1)
        break;
      }
      last = p;
      if (Clock::now() > port_deadline)
        throw std::runtime_error("no port in " + port_file_ + " after " + std::to_string(options.start_timeout.count()) + " ms");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // 2. The channel, ready (bounded, 20 s).
    grpc::ChannelArguments channel_args;
    channel_args.SetMaxReceiveMessageSize(64 << 20);
    channel_args.SetMaxSendMessageSize(64 << 20);
    // A channel of its own per daemon (no subchannel shared with an earlier daemon's port).
    channel_args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    channel_ = grpc::CreateCustomChannel(address(), grpc::InsecureChannelCredentials(), channel_args);
    if (!channel_->WaitForConnected(deadline_in(options.start_timeout)))
      throw std::runtime_error("channel to " + address() + " not ready after " + std::to_string(options.start_timeout.count()) + " ms");
  } catch (const std::exception& e) {
    kill_and_reap();
    const std::string message =
        std::string("LocalDaemon(") + binary + "): " + e.what() + "\n--- log ---\n" + tail(log());
    remove_file(port_file_);
    remove_file(log_file_);
    if (!socket_.empty()) remove_file(socket_);
    remove_dir(dir_);
    throw std::runtime_error(message);
  }
}

LocalDaemon::~LocalDaemon() {
  stop();
  channel_.reset();
  remove_file(port_file_);
  remove_file(log_file_);
  if (!socket_.empty()) remove_file(socket_);
  remove_dir(dir_);
}

bool LocalDaemon::reap(bool block) {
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

bool LocalDaemon::running() { return pid_ > 0 && !reap(false); }

void LocalDaemon::kill_and_reap() {
  if (pid_ <= 0 || reap(false)) return;
  // Our own unreaped child can always be signalled; should kill fail anyway, waiting would hang.
  if (::kill(pid_, SIGKILL) != 0) {
    report("kill(" + std::to_string(pid_) + ", SIGKILL)");
    return;
  }
  reap(true);
}

int LocalDaemon::stop(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return exit_status_;
  if (reap(false)) return exit_status_;
  if (::kill(pid_, SIGTERM) != 0) {
    report("kill(" + std::to_string(pid_) + ", SIGTERM)");
    timeout = std::chrono::milliseconds(0);  // straight to SIGKILL
  }
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    if (reap(false)) return exit_status_;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill_and_reap();
  return exit_status_;
}

std::string LocalDaemon::log() const { return read_file(log_file_); }

std::string LocalDaemon::sibling_binary(const std::string& name) {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n > 0) {
    std::string self(buf, static_cast<std::size_t>(n));
    const auto slash = self.rfind('/');
    if (slash != std::string::npos) {
      const std::string candidate = self.substr(0, slash + 1) + name;
      if (::access(candidate.c_str(), X_OK) == 0) return candidate;
    }
  }
  return name;
}

}  // namespace vortexd::client
