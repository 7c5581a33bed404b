// LocalDaemon: runs a vortexd binary as a child process on a free localhost port (for programs
// that need a daemon of their own, such as vortexd-kite without --address, and for the tests).
//
// Contract
// - The constructor fork/execs `<binary> --listen 127.0.0.1:0 --port-file <tmp>/port <args...>`
//   (with Options::unix_socket, --listen unix:<tmp>/vortexd.sock)
//   (stdout and stderr go to <tmp>/vortexd.log unless LocalDaemon::Options::log_to_stderr,
//   stdin is /dev/null), waits at most `start_timeout` for the port file, connects an insecure
//   channel to 127.0.0.1:PORT and waits at most `start_timeout` more for it to be ready. Any
//   failure throws std::runtime_error with the reason and the tail of the log; the child is then
//   killed and reaped.
// - stop() sends SIGTERM and waits at most `timeout` for the child to exit, then SIGKILLs it. It
//   returns the exit status: the exit code (0..255) for a normal exit, -signal for a child killed
//   by a signal (e.g. -9 after the SIGKILL). Idempotent: later calls return the same value. The
//   destructor calls stop() and removes the temporary directory.
// - The child gets PR_SET_PDEATHSIG = SIGKILL, so it cannot outlive the process (nor the thread
//   that constructed the LocalDaemon: construct it on the main thread).
// - The first LocalDaemon sets GRPC_CLIENT_CHANNEL_BACKUP_POLL_INTERVAL_MS=50 in the process
//   environment (unless already set): an idle client channel otherwise notices the server's
//   shutdown only at its next backup poll, 5 s later, and every stop() would take 5 s.
// - Every system call's return code is checked: before the child runs, a failure throws
//   std::runtime_error naming the call; in the child before exec, it exits 126 with the call's
//   name on its stderr; in stop() and the destructor (which must not throw) it is reported on
//   stderr ("vortexd::client::LocalDaemon: kill(...): ...").
// - Linux only (fork, prctl).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

namespace vortexd::client {

class LocalDaemon {
 public:
  struct Options {
    std::chrono::milliseconds start_timeout{20000};
    bool log_to_stderr = false;  ///< inherit stderr (and stdout) instead of the log file
    /// Listen on a unix domain socket in the private temporary directory (<tmp>/vortexd.sock)
    /// instead of a localhost port: less latency per call (vortexd-kite's flight: about 5%
    /// less wall time). port() is then 0 and address() "unix:<tmp>/vortexd.sock".
    bool unix_socket = false;
  };
  LocalDaemon(std::string binary, std::vector<std::string> extra_args, Options options);
  LocalDaemon(std::string binary, std::vector<std::string> extra_args = {})
      : LocalDaemon(std::move(binary), std::move(extra_args), Options{}) {}
  virtual ~LocalDaemon();
  LocalDaemon(const LocalDaemon&) = delete;
  LocalDaemon& operator=(const LocalDaemon&) = delete;

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  std::string address() const {
    return socket_.empty() ? "127.0.0.1:" + std::to_string(port_) : "unix:" + socket_;
  }
  const std::shared_ptr<grpc::Channel>& channel() const { return channel_; }

  /// True while the child has not been reaped (and has not exited on its own).
  bool running();
  /// SIGTERM, wait (bounded), SIGKILL after; see the header comment.
  int stop(std::chrono::milliseconds timeout = std::chrono::seconds(30));
  /// Everything the daemon wrote to its log so far (empty with log_to_stderr).
  std::string log() const;

  /// The vortexd binary next to the running program (/proc/self/exe's directory), if present;
  /// otherwise "vortexd" (looked up on PATH by execvp).
  static std::string sibling_binary(const std::string& name = "vortexd");

 private:
  void kill_and_reap();
  bool reap(bool block);

  std::string dir_, port_file_, log_file_, socket_;
  pid_t pid_ = -1;
  bool reaped_ = false;
  int exit_status_ = 0;  ///< see stop()
  int port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
};

}  // namespace vortexd::client
