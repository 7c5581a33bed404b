#include "metrics.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <spdlog/spdlog.h>

namespace vortexd::daemon {

namespace {

/// "<function>: <strerror(errno)>", for the message of a failed POSIX call.
std::string failed(const char* function) { return std::string(function) + ": " + std::strerror(errno); }

/// A failed POSIX call that cannot be acted on (closing a socket): logged, not thrown.
void report(const char* function) { spdlog::warn("event=metrics_socket_error error=\"{}\"", failed(function)); }

/// close(2), checked (a failure is reported: the descriptor is gone either way).
void close_checked(int fd) {
  if (close(fd) != 0) report("close");
}

std::string escape_label(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\') out += "\\\\";
    else if (c == '"') out += "\\\"";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  if (std::isnan(v)) return "NaN";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest text that reads back as v
  return std::string(buf, r.ptr);
}

void header(std::string& out, const std::string& name, const char* type, const std::string& help) {
  out += "# HELP " + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
}

}  // namespace

Metrics::Metrics(std::string version, std::string replica, std::function<double()> sessions_open)
    : version_(std::move(version)), replica_(std::move(replica)), sessions_open_(std::move(sessions_open)) {
  step_seconds_.counts.assign(step_seconds_buckets().size() + 1, 0);
  iterations_.counts.assign(iteration_buckets().size() + 1, 0);
}

const std::vector<double>& Metrics::step_seconds_buckets() {
  static const std::vector<double> b = {0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1,
                                        0.25,  0.5,    1,     2.5,  5,     10,   30};
  return b;
}

const std::vector<double>& Metrics::iteration_buckets() {
  static const std::vector<double> b = {0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 5000, 20000};
  return b;
}

void Metrics::observe(Histogram& h, const std::vector<double>& bounds, double value) {
  const auto it = std::lower_bound(bounds.begin(), bounds.end(), value);  // first le >= value
  ++h.counts[static_cast<std::size_t>(it - bounds.begin())];
  ++h.count;
  h.sum += value;
}

void Metrics::record_call(const std::string& method, const std::string& code) {
  const std::lock_guard lock(mutex_);
  ++rpcs_[{method, code}];
  if (code != "OK") ++errors_[code];
}

void Metrics::record_step(double seconds, int iterations) {
  const std::lock_guard lock(mutex_);
  ++steps_;
  observe(step_seconds_, step_seconds_buckets(), seconds);
  observe(iterations_, iteration_buckets(), static_cast<double>(iterations));
}

void Metrics::record_replay() {
  const std::lock_guard lock(mutex_);
  ++replays_;
}

void Metrics::render_histogram(std::string& out, const std::string& name, const std::string& help,
                               const Histogram& h, const std::vector<double>& bounds) {
  header(out, name, "histogram", help);
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i <= bounds.size(); ++i) {
    cumulative += h.counts[i];
    const std::string le = i < bounds.size() ? number(bounds[i]) : std::string("+Inf");
    out += name + "_bucket{le=\"" + le + "\"} " + std::to_string(cumulative) + "\n";
  }
  out += name + "_sum " + number(h.sum) + "\n";
  out += name + "_count " + std::to_string(h.count) + "\n";
}

std::string Metrics::render() const {
  const double sessions = sessions_open_ ? sessions_open_() : 0.0;
  std::string out;
  header(out, "vortexd_build_info", "gauge", "Version and replica id of this daemon (always 1).");
  out += "vortexd_build_info{version=\"" + escape_label(version_) + "\",replica=\"" + escape_label(replica_) +
         "\"} 1\n";
  header(out, "vortexd_sessions_open", "gauge", "Open sessions.");
  out += "vortexd_sessions_open " + number(sessions) + "\n";

  const std::lock_guard lock(mutex_);
  header(out, "vortexd_rpcs_total", "counter", "Finished vortexd.v1.Aerodynamics calls by method and gRPC code.");
  for (const auto& [key, n] : rpcs_)
    out += "vortexd_rpcs_total{method=\"" + escape_label(key.first) + "\",code=\"" + escape_label(key.second) +
           "\"} " + std::to_string(n) + "\n";
  header(out, "vortexd_rpc_errors_total", "counter", "Calls that did not end OK, by gRPC code.");
  for (const auto& [code, n] : errors_)
    out += "vortexd_rpc_errors_total{code=\"" + escape_label(code) + "\"} " + std::to_string(n) + "\n";
  header(out, "vortexd_steps_total", "counter", "Computed steps.");
  out += "vortexd_steps_total " + std::to_string(steps_) + "\n";
  header(out, "vortexd_step_replays_total", "counter", "Step calls answered from the stored result (retries).");
  out += "vortexd_step_replays_total " + std::to_string(replays_) + "\n";
  render_histogram(out, "vortexd_step_duration_seconds", "Wall time of a computed step, seconds.", step_seconds_,
                   step_seconds_buckets());
  render_histogram(out, "vortexd_solver_iterations", "Linear solver (BiCGSTAB) iterations of a computed step.",
                   iterations_, iteration_buckets());
  return out;
}

MetricsServer::MetricsServer(const std::string& address, const Metrics& metrics) : metrics_(metrics) {
  const auto colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 >= address.size())
    throw std::runtime_error("metrics address '" + address + "' is not host:port");
  std::string host = address.substr(0, colon);
  const std::string port = address.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  if (const int rc = getaddrinfo(host.empty() ? nullptr : host.c_str(), port.c_str(), &hints, &found); rc != 0)
    throw std::runtime_error("metrics address '" + address + "': " + gai_strerror(rc));
  std::string error = "no address";
  for (addrinfo* a = found; a && fd_ < 0; a = a->ai_next) {
    // Non-blocking: serve() accepts until EAGAIN.
    const int fd =
        socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) {
      error = failed("socket");
      continue;
    }
    const int one = 1;
    if (setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one) != 0)
      error = failed("setsockopt(SO_REUSEADDR)");
    else if (bind(fd, a->ai_addr, a->ai_addrlen) != 0)
      error = failed("bind");
    else if (listen(fd, 64) != 0) error = failed("listen");
    else
      fd_ = fd;
    if (fd_ != fd) close_checked(fd);
  }
  freeaddrinfo(found);
  if (fd_ < 0) throw std::runtime_error("cannot listen on metrics address '" + address + "': " + error);
  sockaddr_storage bound{};
  socklen_t length = sizeof bound;
  if (getsockname(fd_, reinterpret_cast<sockaddr*>(&bound), &length) != 0) {
    error = failed("getsockname");
    close_checked(fd_);
    throw std::runtime_error("metrics address '" + address + "': " + error);
  }
  port_ = bound.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port)
                                      : ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  thread_ = std::thread([this] { serve(); });
}

MetricsServer::~MetricsServer() {
  stopping_ = true;
  if (shutdown(fd_, SHUT_RDWR) != 0) report("shutdown");  // ends a blocking accept()
  if (thread_.joinable()) thread_.join();
  close_checked(fd_);
}

namespace {

constexpr std::size_t kMaxConnections = 64;
constexpr std::size_t kMaxPerPeer = 16;  // connections from one IP address
constexpr std::size_t kMaxRequestBytes = 16384;
constexpr auto kConnectionDeadline = std::chrono::seconds(2);

/// The IP address of a peer, as text ("127.0.0.1", "::1"); "" when it is neither family.
std::string peer_address(const sockaddr_storage& a) {
  char text[INET6_ADDRSTRLEN] = {};
  if (a.ss_family == AF_INET)
    inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in&>(a).sin_addr, text, sizeof text);
  else if (a.ss_family == AF_INET6)
    inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6&>(a).sin6_addr, text, sizeof text);
  return text;
}

bool request_complete(const std::string& r) {
  return r.find("\r\n\r\n") != std::string::npos || r.find("\n\n") != std::string::npos ||
         r.size() >= kMaxRequestBytes;
}

}  // namespace

// One thread, every connection at once: poll(2) over the listening socket and up to
// kMaxConnections non-blocking connections, each closed after its answer or kConnectionDeadline
// after it was accepted, whichever comes first. A client that trickles its request (a byte a
// second) or never reads the answer holds one slot for at most that long, never the endpoint.
// A new connection is always accepted: when the slots are full (or its peer already holds
// kMaxPerPeer), the oldest connection still sending its request (of that peer) is closed for it,
// so silent connections renewed as fast as they expire cannot keep a scraper out.
void MetricsServer::serve() {
  struct Connection {
    int fd;
    std::string peer;  ///< the client's IP address
    std::string in, out;
    std::size_t sent = 0;
    bool answering = false;
    std::chrono::steady_clock::time_point deadline;
  };
  std::vector<Connection> open;
  std::vector<pollfd> fds;
  while (!stopping_) {
    fds.clear();
    fds.push_back({fd_, POLLIN, 0});
    const auto now = std::chrono::steady_clock::now();
    auto wake = now + std::chrono::milliseconds(200);  // to see stopping_
    for (const Connection& c : open) {
      fds.push_back({c.fd, static_cast<short>(c.answering ? POLLOUT : POLLIN), 0});
      wake = std::min(wake, c.deadline);
    }
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(wake - now).count();
    const int ready = poll(fds.data(), fds.size(), static_cast<int>(std::max<long long>(0, wait)));
    if (stopping_) break;
    if (ready < 0 && errno != EINTR) {
      report("poll");
      usleep(10000);
      continue;
    }
    // Existing connections first (their pollfd follows the listening socket's, in order).
    const auto after = std::chrono::steady_clock::now();
    std::vector<Connection> kept;
    kept.reserve(open.size() + 1);
    for (std::size_t k = 0; k < open.size(); ++k) {
      Connection& c = open[k];
      const short events = fds[k + 1].revents;
      bool done = false;
      if (!c.answering && (events & (POLLIN | POLLHUP | POLLERR))) {
        char buf[2048];
        const ssize_t n = recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n > 0) c.in.append(buf, static_cast<std::size_t>(n));
        const bool reset = n < 0 && errno != EAGAIN && errno != EINTR;
        const bool silent_close = n == 0 && c.in.empty();
        if (reset || silent_close) {
          done = true;
        } else if (n == 0 || (n > 0 && request_complete(c.in))) {
          c.out = reply(c.in);  // complete, or half-closed after part of a request
          c.answering = true;
        }
      } else if (c.answering && (events & (POLLOUT | POLLHUP | POLLERR))) {
        const ssize_t n =
            send(c.fd, c.out.data() + c.sent, c.out.size() - c.sent, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n > 0) c.sent += static_cast<std::size_t>(n);
        else if (errno != EAGAIN && errno != EINTR) done = true;
        if (c.sent == c.out.size()) done = true;
      }
      if (done || after >= c.deadline) {
        close_checked(c.fd);
        continue;
      }
      kept.push_back(std::move(c));
    }
    open = std::move(kept);
    if (fds[0].revents & POLLIN) {
      for (int accepted = 0; accepted < static_cast<int>(kMaxConnections); ++accepted) {
        sockaddr_storage addr{};
        socklen_t len = sizeof addr;
        const int fd =
            accept4(fd_, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_CLOEXEC | SOCK_NONBLOCK);
        if (fd < 0) break;  // EAGAIN: none left; EMFILE and friends: next round
        std::string peer = peer_address(addr);
        std::size_t same = 0;
        for (const Connection& c : open) same += c.peer == peer ? 1 : 0;
        if (open.size() >= kMaxConnections || same >= kMaxPerPeer) {
          // The oldest connection still sending its request (of this peer, when it is the peer
          // that is over its share) makes room; if every one is answering, the new one waits.
          const bool own = same >= kMaxPerPeer;
          auto oldest = open.end();
          for (auto it = open.begin(); it != open.end(); ++it)
            if (!it->answering && (!own || it->peer == peer) &&
                (oldest == open.end() || it->deadline < oldest->deadline))
              oldest = it;
          if (oldest == open.end()) {
            close_checked(fd);
            continue;
          }
          close_checked(oldest->fd);
          open.erase(oldest);
        }
        open.push_back({fd, std::move(peer), {}, {}, 0, false, after + kConnectionDeadline});
      }
    }
  }
  for (const Connection& c : open) close_checked(c.fd);
}

std::string MetricsServer::reply(const std::string& request) const {
  const auto line_end = request.find_first_of("\r\n");
  const std::string line = request.substr(0, line_end);
  const auto sp1 = line.find(' ');
  const auto sp2 = sp1 == std::string::npos ? std::string::npos : line.find(' ', sp1 + 1);
  const std::string method = line.substr(0, sp1);
  std::string path = sp1 == std::string::npos ? "" : line.substr(sp1 + 1, sp2 - sp1 - 1);
  if (const auto q = path.find('?'); q != std::string::npos) path.resize(q);

  std::string status = "200 OK", type = "text/plain; version=0.0.4; charset=utf-8", body;
  if (method != "GET" && method != "HEAD") {
    status = "405 Method Not Allowed";
    type = "text/plain";
    body = "only GET\n";
  } else if (path == "/metrics") {
    body = metrics_.render();
  } else if (path == "/") {
    type = "text/plain";
    body = "vortexd: metrics at /metrics\n";
  } else {
    status = "404 Not Found";
    type = "text/plain";
    body = "not found; metrics at /metrics\n";
  }
  std::string out = "HTTP/1.1 " + status + "\r\nContent-Type: " + type +
                    "\r\nContent-Length: " + std::to_string(body.size()) +
                    "\r\nConnection: close\r\n\r\n";
  if (method != "HEAD") out += body;
  return out;
}

}  // namespace vortexd::daemon
