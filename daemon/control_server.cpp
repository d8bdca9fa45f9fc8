#include "daemon/control_server.h"

#include <fcntl.h>
#include <grp.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/timerfd.h>
#include <sys/un.h>
#include <syslog.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>

namespace boothscan::daemon {

namespace {

using core::Errc;
using core::fail;

std::int64_t now_ms() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1000000;
}

std::string errno_text(int err) { return std::strerror(err); }

// When accept() fails for lack of descriptors the listener stays readable; a
// level-triggered loop would spin on it. The listener is muted this long.
constexpr std::int64_t kAcceptBackoffMs = 1000;

// SO_PEERGROUPS answers with the peer's supplementary groups; more than this
// many is unheard of, and a peer with more is judged on the ones that fit.
constexpr int kMaxPeerGroups = 256;

constexpr int kListenBacklog = 64;

core::Result<gid_t> lookup_group(const std::string& name) {
  long hint = sysconf(_SC_GETGR_R_SIZE_MAX);
  std::vector<char> buffer(hint > 0 ? static_cast<std::size_t>(hint) : 16384);
  for (;;) {
    group entry{};
    group* found = nullptr;
    const int rc = getgrnam_r(name.c_str(), &entry, buffer.data(), buffer.size(), &found);
    if (rc == ERANGE && buffer.size() < (1u << 20)) {
      buffer.resize(buffer.size() * 2);
      continue;
    }
    if (rc != 0) return fail(Errc::Io, "control.group: cannot look up group '" + name + "': " + errno_text(rc));
    if (!found)
      return fail(Errc::InvalidInput, "control.group: no group '" + name +
                                          "' on this system (create it, e.g. with systemd-sysusers or groupadd, "
                                          "or set control.group = \"\")");
    return entry.gr_gid;
  }
}

bool fill_sockaddr(const std::filesystem::path& path, sockaddr_un& addr) {
  addr = {};
  addr.sun_family = AF_UNIX;
  const std::string& s = path.native();
  if (s.empty() || s.size() >= sizeof(addr.sun_path)) return false;
  std::memcpy(addr.sun_path, s.c_str(), s.size() + 1);
  return true;
}

}  // namespace

void ControlHandler::log(int priority, std::string_view message) {
  std::fprintf(stderr, "<%d>control: %.*s\n", priority, static_cast<int>(message.size()), message.data());
}

struct Client {
  int fd = -1;
  ClientId id = 0;
  Peer peer;
  std::unique_ptr<char[]> in;
  std::size_t in_len = 0;
  std::unique_ptr<char[]> out;
  std::size_t out_len = 0;
  std::size_t out_off = 0;
  bool discarding = false;   // inside an over-long line: drop bytes up to the next '\n'
  bool pending = false;      // a deferred request awaits reply()
  bool read_closed = false;  // the peer shut down its writing side
  std::uint32_t interest = 0;
  std::int64_t last_activity_ms = 0;

  bool open() const { return fd >= 0; }
  bool out_empty() const { return out_off == out_len; }
};

struct ControlServer::Impl {
  ControlServerParams params;
  ControlHandler& handler;
  int listen_fd = -1;
  int timer_fd = -1;
  int epoll_fd = -1;
  bool closed = false;
  bool unlink_on_close = false;
  std::filesystem::path path;
  dev_t socket_dev = 0;
  ino_t socket_ino = 0;
  bool have_socket_gid = false;
  gid_t socket_gid = 0;
  uid_t own_uid = geteuid();
  std::size_t in_capacity = 0;
  std::size_t out_capacity = 0;
  std::vector<Client> clients;  // max_clients slots, never resized
  ClientId next_id = 1;
  std::int64_t listener_muted_until_ms = 0;
  bool listener_muted = false;
  bool last_accept_error_logged = false;

  Impl(const ControlServerParams& p, ControlHandler& h) : params(p), handler(h) {
    in_capacity = static_cast<std::size_t>(std::max(1, params.max_line_bytes)) + 1;  // + '\n'
    out_capacity = static_cast<std::size_t>(std::max(256, params.max_response_bytes));
    clients.resize(static_cast<std::size_t>(std::clamp(params.max_clients, 1, 256)));
    for (auto& c : clients) {
      c.in = std::make_unique<char[]>(in_capacity);
      c.out = std::make_unique<char[]>(out_capacity);
    }
  }

  ~Impl() {
    for (auto& c : clients)
      if (c.open()) ::close(c.fd);
    if (listen_fd >= 0) ::close(listen_fd);
    if (timer_fd >= 0) ::close(timer_fd);
    if (unlink_on_close && !path.empty()) {
      // Only our own socket: a successor may already have bound the name.
      struct stat st{};
      if (::lstat(path.c_str(), &st) == 0 && st.st_dev == socket_dev && st.st_ino == socket_ino)
        ::unlink(path.c_str());
    }
  }

  void log(int priority, const std::string& message) noexcept {
    try {
      handler.log(priority, message);
    } catch (...) {
    }
  }

  static std::string describe(const Client& c) {
    return "client " + std::to_string(c.id) + " (pid " + std::to_string(c.peer.pid) + " uid " +
           std::to_string(c.peer.uid) + ")";
  }

  Client* find_fd(int fd) {
    for (auto& c : clients)
      if (c.fd == fd) return &c;
    return nullptr;
  }

  Client* find_id(ClientId id) {
    if (id == 0) return nullptr;
    for (auto& c : clients)
      if (c.open() && c.id == id) return &c;
    return nullptr;
  }

  void epoll_update(int fd, std::uint32_t events, int op) {
    if (epoll_fd < 0) return;
    epoll_event ev{};
    ev.events = events;
    ev.data.fd = fd;
    if (::epoll_ctl(epoll_fd, op, fd, &ev) != 0 && op != EPOLL_CTL_DEL)
      log(LOG_ERR, "epoll_ctl on fd " + std::to_string(fd) + ": " + errno_text(errno));
  }

  bool has_complete_line(const Client& c) const {
    return std::memchr(c.in.get(), '\n', c.in_len) != nullptr;
  }

  void set_interest(Client& c) {
    if (!c.open()) return;
    std::uint32_t want = 0;
    const bool can_take_input = !c.pending && !c.read_closed && c.out_empty() && c.in_len < in_capacity;
    if (can_take_input) want |= EPOLLIN;
    if (!c.out_empty()) want |= EPOLLOUT;
    if (want != c.interest) {
      c.interest = want;
      epoll_update(c.fd, want, EPOLL_CTL_MOD);
    }
  }

  void close_client(Client& c, const std::string& reason) {
    if (!c.open()) return;
    epoll_update(c.fd, 0, EPOLL_CTL_DEL);
    ::close(c.fd);
    const ClientId id = c.id;
    log(LOG_INFO, describe(c) + " disconnected: " + reason);
    c.fd = -1;
    c.id = 0;
    c.in_len = c.out_len = c.out_off = 0;
    c.discarding = c.pending = c.read_closed = false;
    c.interest = 0;
    try {
      handler.on_disconnect(id);
    } catch (...) {
      log(LOG_ERR, "on_disconnect threw for client " + std::to_string(id));
    }
  }

  // Sends what is queued; false when the client had to be closed.
  bool flush(Client& c) {
    while (c.open() && !c.out_empty()) {
      const ssize_t n = ::send(c.fd, c.out.get() + c.out_off, c.out_len - c.out_off, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) {
        c.out_off += static_cast<std::size_t>(n);
        c.last_activity_ms = now_ms();
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
      close_client(c, n < 0 ? "send: " + errno_text(errno) : "send returned 0");
      return false;
    }
    if (c.open()) c.out_off = c.out_len = 0;
    return c.open();
  }

  // Appends one response line and tries to send it.
  bool queue(Client& c, std::string_view response) {
    if (!c.open()) return false;
    const bool needs_newline = response.empty() || response.back() != '\n';
    const std::size_t size = response.size() + (needs_newline ? 1 : 0);
    if (c.out_off > 0 && c.out_off == c.out_len) c.out_off = c.out_len = 0;
    if (size > out_capacity - c.out_len) {
      if (c.out_len == 0) {
        const std::string error =
            error_response(ErrorCode::Internal, "response of " + std::to_string(size) +
                                                    " bytes exceeds the control server's output buffer (" +
                                                    std::to_string(out_capacity) + " bytes)");
        log(LOG_ERR, describe(c) + ": response of " + std::to_string(size) + " bytes dropped: output buffer too small");
        return queue(c, error);
      }
      log(LOG_WARNING, describe(c) + ": output buffer full; response dropped");
      return true;
    }
    std::memcpy(c.out.get() + c.out_len, response.data(), response.size());
    c.out_len += response.size();
    if (needs_newline) c.out[c.out_len++] = '\n';
    return flush(c);
  }

  void dispatch_line(Client& c, std::string_view line) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find_first_not_of(" \t") == std::string_view::npos) return;  // blank lines are ignored
    auto request = parse_request(line, ParseLimits{static_cast<std::size_t>(params.max_line_bytes)});
    if (!request) {
      log(LOG_DEBUG, describe(c) + ": " + error_code_name(request.error().code) + ": " + request.error().message);
      queue(c, error_response(request.error()));
      return;
    }
    const bool acts = request->cmd == Command::Capture || request->cmd == Command::Calibrate;
    log(acts ? LOG_INFO : LOG_DEBUG,
        describe(c) + ": " + command_name(request->cmd) + (request->wait ? " (wait)" : "") +
            (request->id.empty() ? "" : " " + request->id));
    std::optional<std::string> response;
    try {
      response = handler.on_request(*request, c.peer, c.id);
    } catch (const std::exception& e) {
      response = error_response(ErrorCode::Internal, std::string("request handler failed: ") + e.what());
    } catch (...) {
      response = error_response(ErrorCode::Internal, "request handler failed");
    }
    if (!c.open()) return;
    if (response)
      queue(c, *response);
    else
      c.pending = true;
  }

  // Dispatches buffered lines while the client can take an answer, then
  // decides whether the connection is finished.
  void process(Client& c) {
    while (c.open() && !c.pending && c.out_empty()) {
      char* nl = static_cast<char*>(std::memchr(c.in.get(), '\n', c.in_len));
      if (nl) {
        const std::size_t line_len = static_cast<std::size_t>(nl - c.in.get());
        if (c.discarding)
          c.discarding = false;  // the end of the over-long line: the next one counts again
        else
          dispatch_line(c, std::string_view(c.in.get(), line_len));
        if (!c.open()) return;
        const std::size_t consumed = line_len + 1;
        std::memmove(c.in.get(), c.in.get() + consumed, c.in_len - consumed);
        c.in_len -= consumed;
        continue;
      }
      if (c.in_len == in_capacity) {
        // Full without a newline: this line is too long. Answer once, forget
        // what came, and skip the rest of the line as it arrives.
        if (!c.discarding) {
          c.discarding = true;
          queue(c, error_response(ErrorCode::TooLong,
                                  "request line longer than control.max_line_bytes = " +
                                      std::to_string(params.max_line_bytes) + "; line dropped"));
        }
        c.in_len = 0;
        continue;
      }
      if (c.read_closed && c.in_len > 0) {
        // The peer will send nothing more: its last line may lack the '\n'.
        const std::size_t len = c.in_len;
        c.in_len = 0;
        if (!c.discarding) dispatch_line(c, std::string_view(c.in.get(), len));
        c.discarding = false;
        continue;
      }
      break;
    }
    if (!c.open()) return;
    if (c.read_closed && !c.pending && c.out_empty() && c.in_len == 0) {
      close_client(c, "end of input");
      return;
    }
    set_interest(c);
  }

  // One read: level-triggered epoll calls again while data remains, which
  // keeps one chatty client from starving the others.
  void on_readable(Client& c) {
    if (c.pending || c.read_closed || !c.out_empty() || c.in_len >= in_capacity) return;
    const ssize_t n = ::recv(c.fd, c.in.get() + c.in_len, in_capacity - c.in_len, MSG_DONTWAIT);
    if (n > 0) {
      c.in_len += static_cast<std::size_t>(n);
      c.last_activity_ms = now_ms();
    } else if (n == 0) {
      c.read_closed = true;
    } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      close_client(c, "recv: " + errno_text(errno));
      return;
    }
    process(c);
  }

  bool peer_allowed(int fd, const Peer& peer) {
    if (!params.check_peer || peer.uid == 0 || peer.uid == own_uid) return true;
    if (!have_socket_gid) return false;
    if (peer.gid == socket_gid) return true;
    gid_t groups[kMaxPeerGroups];
    socklen_t len = sizeof(groups);
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &len) != 0 && errno != ERANGE) return false;
    const std::size_t count = std::min<std::size_t>(len / sizeof(gid_t), kMaxPeerGroups);
    return std::find(groups, groups + count, socket_gid) != groups + count;
  }

  // Best effort, for a connection about to be closed: never waits.
  static void send_line_now(int fd, const std::string& line) {
    [[maybe_unused]] const ssize_t n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  }

  void mute_listener(std::int64_t until_ms) {
    listener_muted = true;
    listener_muted_until_ms = until_ms;
    epoll_update(listen_fd, 0, EPOLL_CTL_MOD);
  }

  void unmute_listener() {
    if (!listener_muted || closed) return;
    listener_muted = false;
    epoll_update(listen_fd, EPOLLIN, EPOLL_CTL_MOD);
  }

  void on_accept() {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        if (errno == EINTR || errno == ECONNABORTED) continue;
        if (errno == EAGAIN || errno == EWOULDBLOCK) return;
        if (!last_accept_error_logged) log(LOG_ERR, "accept: " + errno_text(errno));
        last_accept_error_logged = true;
        if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM)
          mute_listener(now_ms() + kAcceptBackoffMs);
        return;
      }
      last_accept_error_logged = false;
      ucred cred{};
      socklen_t len = sizeof(cred);
      if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) {
        log(LOG_WARNING, "SO_PEERCRED: " + errno_text(errno) + "; connection closed");
        ::close(fd);
        continue;
      }
      const Peer peer{cred.pid, cred.uid, cred.gid};
      const std::string who =
          "pid " + std::to_string(peer.pid) + " uid " + std::to_string(peer.uid) + " gid " + std::to_string(peer.gid);
      if (!peer_allowed(fd, peer)) {
        log(LOG_WARNING, "refused connection from " + who + ": not root, not the daemon's user, not in the socket's group");
        send_line_now(fd, error_response(ErrorCode::PermissionDenied,
                                         "uid " + std::to_string(peer.uid) +
                                             " may not use this socket: be root, the daemon's user or a member of "
                                             "the socket's group"));
        ::close(fd);
        continue;
      }
      auto slot = std::find_if(clients.begin(), clients.end(), [](const Client& c) { return !c.open(); });
      if (slot == clients.end()) {
        log(LOG_WARNING, "refused connection from " + who + ": " + std::to_string(clients.size()) +
                             " clients connected (control.max_clients)");
        send_line_now(fd, error_response(ErrorCode::TooManyClients,
                                         std::to_string(clients.size()) +
                                             " clients are connected (control.max_clients); try again later"));
        ::close(fd);
        continue;
      }
      Client& c = *slot;
      c.fd = fd;
      c.id = next_id++;
      c.peer = peer;
      c.in_len = c.out_len = c.out_off = 0;
      c.discarding = c.pending = c.read_closed = false;
      c.interest = EPOLLIN;
      c.last_activity_ms = now_ms();
      epoll_update(fd, EPOLLIN, EPOLL_CTL_ADD);
      log(LOG_INFO, "client " + std::to_string(c.id) + " connected: " + who);
    }
  }

  void on_timer() {
    std::uint64_t expirations = 0;
    [[maybe_unused]] const ssize_t n = ::read(timer_fd, &expirations, sizeof(expirations));
    const std::int64_t now = now_ms();
    if (listener_muted && now >= listener_muted_until_ms) unmute_listener();
    for (auto& c : clients) {
      if (!c.open() || c.pending) continue;
      if (now - c.last_activity_ms < params.idle_timeout_ms) continue;
      send_line_now(c.fd, error_response(ErrorCode::Timeout, "no request for " + std::to_string(params.idle_timeout_ms) +
                                                                 " ms (control.idle_timeout_ms); closing"));
      close_client(c, "idle for " + std::to_string(now - c.last_activity_ms) + " ms");
    }
  }

  // The timer fires at the earliest idle deadline (or the listener's unmute).
  void rearm_timer() {
    if (timer_fd < 0) return;
    std::int64_t deadline = -1;
    for (const auto& c : clients)
      if (c.open() && !c.pending) {
        const std::int64_t d = c.last_activity_ms + params.idle_timeout_ms;
        if (deadline < 0 || d < deadline) deadline = d;
      }
    if (listener_muted && (deadline < 0 || listener_muted_until_ms < deadline)) deadline = listener_muted_until_ms;
    itimerspec spec{};
    if (deadline >= 0) {
      const std::int64_t wait = std::max<std::int64_t>(1, deadline - now_ms());
      spec.it_value.tv_sec = static_cast<time_t>(wait / 1000);
      spec.it_value.tv_nsec = static_cast<long>((wait % 1000) * 1000000);
    }
    ::timerfd_settime(timer_fd, 0, &spec, nullptr);
  }
};

ControlServer::ControlServer(std::unique_ptr<Impl> impl, std::filesystem::path path)
    : impl_(std::move(impl)), path_(std::move(path)) {}

ControlServer::~ControlServer() = default;

core::Result<std::unique_ptr<ControlServer>> ControlServer::listen(const ControlServerParams& params,
                                                                   ControlHandler& handler) {
  const std::filesystem::path& path = params.socket;
  sockaddr_un addr{};
  const std::filesystem::path temp = path.string() + ".new-" + std::to_string(::getpid());
  if (!fill_sockaddr(path, addr) || !fill_sockaddr(temp, addr))
    return fail(Errc::InvalidInput, "control.socket: '" + path.string() + "' is empty or too long for a Unix socket (at most " +
                                        std::to_string(sizeof(addr.sun_path) - 1 - (temp.string().size() - path.string().size())) +
                                        " bytes here)");
  gid_t gid = static_cast<gid_t>(-1);
  if (!params.group.empty()) {
    auto found = lookup_group(params.group);
    if (!found) return std::unexpected(found.error());
    gid = *found;
  }

  struct stat st{};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      return fail(Errc::Io, "control.socket: '" + path.string() + "' exists and is not a socket; not replacing it");
    // A socket file outlives a crashed daemon. Connecting tells a live one
    // (accepts, or its backlog is full) from a stale one (refused).
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (probe < 0) return fail(Errc::Io, "control socket: socket(): " + errno_text(errno));
    fill_sockaddr(path, addr);
    const int rc = ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr));
    const int err = errno;
    ::close(probe);
    if (rc == 0 || err == EAGAIN || err == EINPROGRESS)
      return fail(Errc::Busy, "control.socket: another process is listening on '" + path.string() + "'");
    if (err != ECONNREFUSED)
      return fail(Errc::Io, "control.socket: cannot probe '" + path.string() + "': " + errno_text(err));
    if (::unlink(path.c_str()) != 0 && errno != ENOENT)
      return fail(Errc::Io, "control.socket: cannot remove stale socket '" + path.string() + "': " + errno_text(errno));
  }

  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(Errc::Io, "control socket: socket(): " + errno_text(errno));
  auto cleanup = [&](core::Error error) -> core::Result<std::unique_ptr<ControlServer>> {
    ::close(fd);
    ::unlink(temp.c_str());
    return std::unexpected(std::move(error));
  };
  // Bound under a temporary name, given its group and mode, and only then
  // renamed into place: no moment where the socket is reachable with the
  // umask's permissions.
  ::unlink(temp.c_str());
  fill_sockaddr(temp, addr);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0)
    return cleanup({Errc::Io, "control.socket: cannot bind '" + temp.string() + "': " + errno_text(errno)});
  if (gid != static_cast<gid_t>(-1) && ::chown(temp.c_str(), static_cast<uid_t>(-1), gid) != 0)
    return cleanup({Errc::Io, "control.group: cannot give the socket to group '" + params.group +
                                  "': " + errno_text(errno) + " (the daemon's user must be root or a member of it)"});
  if (::chmod(temp.c_str(), static_cast<mode_t>(params.mode & 0777)) != 0)
    return cleanup({Errc::Io, "control.mode: chmod '" + temp.string() + "': " + errno_text(errno)});
  if (::listen(fd, kListenBacklog) != 0)
    return cleanup({Errc::Io, "control socket: listen: " + errno_text(errno)});
  if (::rename(temp.c_str(), path.c_str()) != 0)
    return cleanup({Errc::Io, "control.socket: cannot rename '" + temp.string() + "' to '" + path.string() +
                                  "': " + errno_text(errno)});
  if (::lstat(path.c_str(), &st) != 0) return cleanup({Errc::Io, "control.socket: stat '" + path.string() + "': " + errno_text(errno)});

  auto impl = std::make_unique<Impl>(params, handler);
  impl->listen_fd = fd;
  impl->unlink_on_close = true;
  impl->path = path;
  impl->socket_dev = st.st_dev;
  impl->socket_ino = st.st_ino;
  impl->have_socket_gid = true;
  impl->socket_gid = st.st_gid;
  impl->timer_fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (impl->timer_fd < 0) return fail(Errc::Io, "control socket: timerfd_create: " + errno_text(errno));  // impl closes fd
  return std::unique_ptr<ControlServer>(new ControlServer(std::move(impl), path));
}

core::Result<std::unique_ptr<ControlServer>> ControlServer::adopt(int listen_fd, const ControlServerParams& params,
                                                                  ControlHandler& handler) {
  int value = 0;
  socklen_t len = sizeof(value);
  if (::getsockopt(listen_fd, SOL_SOCKET, SO_DOMAIN, &value, &len) != 0 || value != AF_UNIX)
    return fail(Errc::InvalidInput, "control socket: fd " + std::to_string(listen_fd) + " is not an AF_UNIX socket");
  len = sizeof(value);
  if (::getsockopt(listen_fd, SOL_SOCKET, SO_TYPE, &value, &len) != 0 || value != SOCK_STREAM)
    return fail(Errc::InvalidInput, "control socket: fd " + std::to_string(listen_fd) + " is not a stream socket");
  len = sizeof(value);
  if (::getsockopt(listen_fd, SOL_SOCKET, SO_ACCEPTCONN, &value, &len) != 0 || value != 1)
    return fail(Errc::InvalidInput, "control socket: fd " + std::to_string(listen_fd) + " is not listening");
  const int flags = ::fcntl(listen_fd, F_GETFL);
  if (flags < 0 || ::fcntl(listen_fd, F_SETFL, flags | O_NONBLOCK) != 0 || ::fcntl(listen_fd, F_SETFD, FD_CLOEXEC) != 0)
    return fail(Errc::Io, "control socket: fcntl on fd " + std::to_string(listen_fd) + ": " + errno_text(errno));

  auto impl = std::make_unique<Impl>(params, handler);
  impl->listen_fd = listen_fd;
  impl->unlink_on_close = false;
  sockaddr_un addr{};
  socklen_t addr_len = sizeof(addr);
  std::filesystem::path path;
  if (::getsockname(listen_fd, reinterpret_cast<sockaddr*>(&addr), &addr_len) == 0 &&
      addr_len > offsetof(sockaddr_un, sun_path) && addr.sun_path[0] != '\0') {
    path = std::string(addr.sun_path, strnlen(addr.sun_path, sizeof(addr.sun_path)));
    struct stat st{};
    if (::stat(path.c_str(), &st) == 0) {
      impl->have_socket_gid = true;
      impl->socket_gid = st.st_gid;
    }
  }
  if (!impl->have_socket_gid && !params.group.empty()) {
    auto gid = lookup_group(params.group);
    if (!gid) return std::unexpected(gid.error());
    impl->have_socket_gid = true;
    impl->socket_gid = *gid;
  }
  impl->path = path;
  impl->timer_fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (impl->timer_fd < 0) return fail(Errc::Io, "control socket: timerfd_create: " + errno_text(errno));
  return std::unique_ptr<ControlServer>(new ControlServer(std::move(impl), path));
}

core::Result<void> ControlServer::add_to(int epoll_fd) {
  Impl& s = *impl_;
  if (s.epoll_fd >= 0) return fail(Errc::Internal, "control server: add_to called twice");
  for (int fd : {s.listen_fd, s.timer_fd}) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    if (::epoll_ctl(epoll_fd, EPOLL_CTL_ADD, fd, &ev) != 0)
      return fail(Errc::Io, "control server: epoll_ctl ADD fd " + std::to_string(fd) + ": " + errno_text(errno));
  }
  s.epoll_fd = epoll_fd;
  return {};
}

bool ControlServer::owns(int fd) const noexcept {
  const Impl& s = *impl_;
  if (fd < 0) return false;
  if (fd == s.listen_fd || fd == s.timer_fd) return true;
  return std::any_of(s.clients.begin(), s.clients.end(), [fd](const Client& c) { return c.fd == fd; });
}

void ControlServer::handle(int fd, std::uint32_t events) noexcept {
  Impl& s = *impl_;
  if (s.closed || fd < 0) return;
  try {
    if (fd == s.listen_fd) {
      s.on_accept();
    } else if (fd == s.timer_fd) {
      s.on_timer();
    } else if (Client* c = s.find_fd(fd)) {
      if (events & EPOLLERR) {
        s.close_client(*c, "socket error");
      } else {
        if (events & EPOLLOUT) {
          if (s.flush(*c)) s.process(*c);
        }
        if (c->open() && (events & (EPOLLIN | EPOLLHUP))) s.on_readable(*c);
        // Hung up both ways: nothing can be delivered any more.
        if (c->open() && (events & EPOLLHUP)) s.close_client(*c, "hung up");
      }
    }
  } catch (const std::exception& e) {
    s.log(LOG_ERR, std::string("control server: ") + e.what());
  } catch (...) {
    s.log(LOG_ERR, "control server: unknown exception");
  }
  s.rearm_timer();
}

bool ControlServer::reply(ClientId client, std::string_view response) noexcept {
  Impl& s = *impl_;
  if (s.closed) return false;
  Client* c = s.find_id(client);
  if (!c || !c->pending) return false;
  bool delivered = false;
  try {
    c->pending = false;
    c->last_activity_ms = now_ms();
    delivered = s.queue(*c, response);
    if (c->open()) s.process(*c);
  } catch (...) {
    s.log(LOG_ERR, "control server: reply failed");
  }
  s.rearm_timer();
  return delivered;
}

void ControlServer::close_all(std::string_view message) noexcept {
  Impl& s = *impl_;
  if (s.closed) return;
  try {
    for (auto& c : s.clients) {
      if (!c.open()) continue;
      if (c.pending) Impl::send_line_now(c.fd, error_response(ErrorCode::ShuttingDown, message));
      s.close_client(c, "daemon stopping");
    }
    if (s.listen_fd >= 0) s.epoll_update(s.listen_fd, 0, EPOLL_CTL_DEL);
    if (s.timer_fd >= 0) s.epoll_update(s.timer_fd, 0, EPOLL_CTL_DEL);
  } catch (...) {
  }
  s.closed = true;
}

int ControlServer::client_count() const noexcept {
  const Impl& s = *impl_;
  return static_cast<int>(std::count_if(s.clients.begin(), s.clients.end(), [](const Client& c) { return c.open(); }));
}

}  // namespace boothscan::daemon
