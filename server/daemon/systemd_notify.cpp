#include "systemd_notify.h"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace vortexd::daemon {

namespace {

/// The sockaddr_un for `name` and its length, or 0 when `name` is not a usable address.
socklen_t to_address(const std::string& name, sockaddr_un* address) {
  std::memset(address, 0, sizeof *address);
  address->sun_family = AF_UNIX;
  if (name.size() < 2 || name.size() > sizeof address->sun_path - 1) return 0;
  if (name[0] != '/' && name[0] != '@') return 0;
  std::memcpy(address->sun_path, name.data(), name.size());
  if (name[0] == '@') address->sun_path[0] = '\0';  // abstract namespace: no trailing NUL counted
  return static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size() + (name[0] == '/' ? 1 : 0));
}

}  // namespace

SystemdNotifier::SystemdNotifier() {
  if (const char* s = std::getenv("NOTIFY_SOCKET")) name_ = s;
  sockaddr_un address;
  enabled_ = to_address(name_, &address) != 0;

  const char* usec = std::getenv("WATCHDOG_USEC");
  const char* pid = std::getenv("WATCHDOG_PID");
  if (usec && *usec) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(usec, &end, 10);
    bool ours = true;
    if (pid && *pid) ours = std::strtoll(pid, nullptr, 10) == static_cast<long long>(getpid());
    if (end && *end == '\0' && v > 0 && ours) watchdog_ = std::chrono::microseconds(v);
  }
}

bool SystemdNotifier::notify(const std::string& state) const noexcept {
  if (!enabled_) return false;
  sockaddr_un address;
  const socklen_t length = to_address(name_, &address);
  if (length == 0) return false;
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  const ssize_t sent = sendto(fd, state.data(), state.size(), MSG_NOSIGNAL | MSG_DONTWAIT,
                              reinterpret_cast<const sockaddr*>(&address), length);
  const int saved = errno;
  const bool closed = close(fd) == 0;
  if (closed) errno = saved;  // else errno says why close failed
  return sent == static_cast<ssize_t>(state.size()) && closed;
}

}  // namespace vortexd::daemon
