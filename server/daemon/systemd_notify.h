// systemd service notification (sd_notify(3)) without libsystemd: the datagram protocol itself.
//
// Contract
// - SystemdNotifier reads NOTIFY_SOCKET once, at construction. Unset or empty: every call is a
//   no-op that returns false (a daemon run by hand, in a container, in a test). A path starting
//   with '/' is a filesystem unix socket, one starting with '@' an abstract-namespace socket (the
//   '@' becomes a leading NUL byte); anything else is ignored (logged by the caller, no error).
// - notify(state) sends `state` (newline-separated VAR=value assignments, e.g. "READY=1") as one
//   datagram on an AF_UNIX SOCK_DGRAM socket; returns true when the whole datagram was sent and
//   the socket closed (every call's return code is checked; on false, errno says which failed).
//   Never throws, never blocks (MSG_DONTWAIT), safe to call from any thread.
// - The environment is left as is (unlike sd_notify(unset_environment = 1)): child processes are
//   not started by the daemon.
// - watchdog_interval() is WATCHDOG_USEC as a duration when it is set, positive and (when
//   WATCHDOG_PID is set) addressed to this process; zero otherwise. systemd expects a
//   "WATCHDOG=1" at least that often; the daemon pings at half the interval.
#pragma once

#include <chrono>
#include <string>

namespace vortexd::daemon {

class SystemdNotifier {
 public:
  SystemdNotifier();

  /// True when NOTIFY_SOCKET names a usable socket address.
  bool enabled() const { return enabled_; }
  /// The socket address as given in NOTIFY_SOCKET ("" when unset).
  const std::string& socket_name() const { return name_; }

  bool notify(const std::string& state) const noexcept;

  std::chrono::microseconds watchdog_interval() const { return watchdog_; }

 private:
  std::string name_;
  bool enabled_ = false;
  std::chrono::microseconds watchdog_{0};
};

}  // namespace vortexd::daemon
