// daemon/control_server.h — the control socket: a Unix stream listener and its
// clients, driven by the daemon's single epoll loop. No threads; nothing here
// blocks.
//
// Wire format: daemon/control_protocol.h. The server itself answers protocol
// errors (bad_json, bad_request, unknown_command, too_long), refuses extra
// clients (too_many_clients) and unauthorised peers (permission_denied), and
// drops idle clients (timeout); valid requests go to ControlHandler.
//
// Per client: one request at a time. While a request is deferred (the handler
// returned std::nullopt) the client's further lines wait in its input buffer;
// a client that sends faster than it reads is paused, never buffered without
// bound. Memory: max_clients slots, each with an input buffer of
// max_line_bytes + 1 and an output buffer of max_response_bytes, allocated
// once at construction; serving requests allocates only what the handler's
// response strings and the JSON parser need.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "daemon/control_protocol.h"

namespace boothscan::daemon {

// Unique per connection for the server's lifetime (never reused); 0 is never
// a valid id.
using ClientId = std::uint64_t;

// The connecting process, from SO_PEERCRED at accept time.
struct Peer {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
};

// Implemented by the daemon. Called only from inside ControlServer::handle(),
// on the loop's thread. Must not block and must not call back into the server
// except reply() for another client (a reply to the calling client goes in the
// return value).
class ControlHandler {
 public:
  virtual ~ControlHandler() = default;

  // A valid request. Return the response line (from the builders in
  // control_protocol.h), or std::nullopt to answer later with
  // ControlServer::reply(client, ...) — capture with wait=true and calibrate.
  virtual std::optional<std::string> on_request(const Request& request, const Peer& peer, ClientId client) = 0;

  // The client is gone (closed, timed out, error, server shutting down). A
  // deferred reply owed to it can be dropped; reply() would return false.
  virtual void on_disconnect(ClientId /*client*/) {}

  // Server log lines; priority is a syslog level (LOG_ERR=3 .. LOG_DEBUG=7).
  // Default: "<priority>control: message\n" on stderr (journald's prefix).
  virtual void log(int priority, std::string_view message);
};

struct ControlServerParams {
  std::filesystem::path socket = "/run/boothscan/control.sock";  // config: control.socket (listen() only)
  std::string group = "boothscan";  // config: control.group; "" = keep the creating process's group
  int mode = 0660;                  // config: control.mode (listen() only)
  int max_clients = 8;              // config: control.max_clients, 1..256
  int max_line_bytes = 4096;        // config: control.max_line_bytes
  int idle_timeout_ms = 30000;      // config: control.idle_timeout_ms; a client with a deferred request is never idle
  int max_response_bytes = 256 * 1024;  // output buffer per client; a longer response becomes an internal error
  // Peer check: accept root, the daemon's own uid, and members (primary or
  // supplementary) of the socket's group; refuse others with
  // permission_denied. false = accept anyone who can open the socket.
  bool check_peer = true;
};

class ControlServer {
 public:
  // Binds a new socket at params.socket: removes a stale socket there (one
  // nobody listens on), refuses to replace a live one or a non-socket file,
  // sets group and mode before the socket appears under its name (bound at a
  // temporary name in the same directory, then renamed), and unlinks it on
  // destruction. Errors: InvalidInput (path too long for sun_path; the group
  // does not exist: "control.group: no group 'boothscan' on this system ..."),
  // Busy (another process listens there), Io (anything else, with errno text).
  static core::Result<std::unique_ptr<ControlServer>> listen(const ControlServerParams& params,
                                                             ControlHandler& handler);

  // Takes ownership of an already-listening AF_UNIX stream socket (systemd
  // socket activation: SD_LISTEN_FDS_START, found with sd_listen_fds). Sets it
  // non-blocking; mode and group stay as systemd made them (SocketMode=,
  // SocketGroup=); the socket's group for the peer check is read from the
  // socket file. The file is not unlinked on destruction.
  // Errors: InvalidInput (not a listening AF_UNIX stream socket), Io.
  static core::Result<std::unique_ptr<ControlServer>> adopt(int listen_fd, const ControlServerParams& params,
                                                            ControlHandler& handler);

  ~ControlServer();  // closes every client (no goodbye line) and the listener
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Registers the server's fds (listener, idle timerfd, later each client)
  // with `epoll_fd`, level-triggered, with epoll_event.data.fd = the fd. The
  // daemon's loop must use data.fd for its own fds too, and pass every event
  // whose fd satisfies owns() to handle(). Call once. Errors: Io.
  core::Result<void> add_to(int epoll_fd);

  // True when `fd` is one of the server's (listener, timer, a client).
  bool owns(int fd) const noexcept;

  // Handles one epoll event for an owned fd: accept, read + dispatch, write,
  // idle sweep. Never blocks, never throws; failures are logged and cost at
  // most that one client.
  void handle(int fd, std::uint32_t events) noexcept;

  // Sends a deferred response to `client`. Returns false when the client is
  // gone or has no deferred request (the response is dropped). The client's
  // next buffered request, if any, is dispatched after the reply is queued.
  bool reply(ClientId client, std::string_view response) noexcept;

  // Stopping: sends `{"ok":false,"error":"shutting_down",...}` with `message`
  // to every client with a deferred request (best effort, no waiting), closes
  // all clients and stops accepting. handle() ignores later events.
  void close_all(std::string_view message) noexcept;

  // Currently connected clients.
  int client_count() const noexcept;

  // The socket's path ("" for an adopted socket without a filesystem name).
  const std::filesystem::path& path() const noexcept { return path_; }

  struct Impl;

 private:
  ControlServer(std::unique_ptr<Impl> impl, std::filesystem::path path);
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
};

}  // namespace boothscan::daemon
