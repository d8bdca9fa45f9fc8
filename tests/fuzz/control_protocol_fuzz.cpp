// tests/fuzz/control_protocol_fuzz.cpp — the control socket's protocol, two
// ways per input:
//  1. the whole input as one line through the parser, answered the way the
//     daemon's dispatcher answers each command (every response builder);
//  2. the whole input as a byte stream from a client of a real ControlServer
//     on a Unix socket (many lines, over-long lines, a last line without a
//     newline, then end of input), written in chunks of a size the input
//     picks, with calibrate answered later (a deferred reply).
// The server's answers must be exactly what a model of the protocol says:
// one answer per non-blank line in order, too_long for a line over
// max_line_bytes (once, the line dropped), otherwise the parser's verdict on
// the line; every answer one JSON object line; the server closes the client
// after its last answer.
//
// Input: byte 0 picks the server (bit 7: max_line_bytes 4096, else 64) and
// the chunk size (1 << (bits 0-3)); the rest is the stream.
#include <fcntl.h>
#include <stdlib.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/control_protocol.h"
#include "daemon/control_server.h"

using namespace boothscan::daemon;

namespace {

[[noreturn]] void die(const char* what) {
  std::fprintf(stderr, "control_protocol_fuzz: %s\n", what);
  std::abort();
}

nlohmann::json check_line(const std::string& response) {
  if (response.empty() || response.back() != '\n' || response.find('\n') != response.size() - 1)
    die("a response is not exactly one line");
  auto j = nlohmann::json::parse(response, nullptr, false);
  if (!j.is_object() || !j.contains("ok")) die("a response is not a JSON object with \"ok\"");
  return j;
}

std::string dispatch(const Request& r) {
  ScanReply scan;
  scan.id = r.id.empty() ? "20261214-223015-042" : r.id;
  scan.path = "/var/lib/boothscan/scans/" + scan.id;
  switch (r.cmd) {
    case Command::Capture:
      if (!r.wait) return capture_accepted_response(scan.id);
      scan.timings_ms = {{"filter", 1.5}, {"segment", 2.0}};
      scan.vertices = 10;
      scan.faces = 12;
      return capture_done_response(scan);
    case Command::Status: {
      StatusInfo s;
      s.state = "ready";
      s.detail = r.id;
      s.last_scan = r.id;
      return status_response(s);
    }
    case Command::List: return list_response({scan, scan});
    case Command::Get:
      if (!is_valid_scan_id(r.id) && r.id != "latest") die("the parser accepted a bad id");
      return get_response(scan);
    case Command::Calibrate: return calibrate_response({10, 0.5, "/var/lib/boothscan/background.png", 0.9});
  }
  return error_response(ErrorCode::Internal, "unreachable");
}

// ------------------------------------------------------------------ the stream

class FuzzHandler : public ControlHandler {
 public:
  std::optional<std::string> on_request(const Request& request, const Peer&, ClientId client) override {
    if (request.cmd == Command::Calibrate) {
      deferred.push_back(client);
      return std::nullopt;
    }
    return dispatch(request);
  }
  void log(int, std::string_view) override {}
  std::vector<ClientId> deferred;
};

struct Rig {
  static constexpr int kSmall = 64, kLarge = 4096;
  FuzzHandler handler;
  std::unique_ptr<ControlServer> small, large;
  int epoll_fd = -1;
  std::string dir;

  Rig() {
    char tmpl[] = "/tmp/boothscan-fuzz-control-XXXXXX";
    if (!::mkdtemp(tmpl)) die("mkdtemp");
    dir = tmpl;
    epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
    small = make(kSmall, dir + "/small.sock");
    large = make(kLarge, dir + "/large.sock");
  }
  std::unique_ptr<ControlServer> make(int max_line_bytes, const std::string& path) {
    ControlServerParams params;
    params.socket = path;
    params.group = "";
    params.max_line_bytes = max_line_bytes;
    auto server = ControlServer::listen(params, handler);
    if (!server) die("listen");
    if (!(*server)->add_to(epoll_fd)) die("add_to");
    return std::move(*server);
  }
  // One round of the loop, then the deferred replies.
  void pump(int timeout_ms) {
    epoll_event events[8];
    const int n = ::epoll_wait(epoll_fd, events, 8, timeout_ms);
    for (int i = 0; i < n; ++i)
      for (ControlServer* s : {small.get(), large.get()})
        if (s->owns(events[i].data.fd)) s->handle(events[i].data.fd, events[i].events);
    // A reply dispatches the client's next buffered line, which may be
    // another calibrate: take the list before replying.
    while (!handler.deferred.empty()) {
      std::vector<ClientId> now;
      now.swap(handler.deferred);
      for (ClientId id : now)
        for (ControlServer* s : {small.get(), large.get()})
          s->reply(id, calibrate_response({10, 0.5, "/var/lib/boothscan/background.png", 0.9}));
    }
  }
};

Rig& rig() {
  static Rig* r = new Rig;  // lives for the whole run; the socket files go with the temporary directory
  return *r;
}

// What the server must answer to `stream`: one entry per answer, "" for a
// too_long (its wording is the server's), else the exact line.
std::vector<std::string> model(std::string_view stream, std::size_t max_line_bytes) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < stream.size()) {
    std::size_t nl = stream.find('\n', start);
    const std::size_t end = nl == std::string_view::npos ? stream.size() : nl;
    std::string_view line = stream.substr(start, end - start);
    start = nl == std::string_view::npos ? stream.size() : nl + 1;
    if (line.size() > max_line_bytes) {
      out.emplace_back();
      continue;
    }
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.find_first_not_of(" \t") == std::string_view::npos) continue;  // blank lines get no answer
    auto r = parse_request(line, ParseLimits{max_line_bytes});
    out.push_back(r ? dispatch(*r) : error_response(r.error()));
  }
  return out;
}

void run_stream(std::string_view stream, bool large, std::size_t chunk) {
  Rig& s = rig();
  const std::string path = s.dir + (large ? "/large.sock" : "/small.sock");
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) die("connect");
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);

  std::string received;
  std::size_t off = 0;
  bool shut = false, eof = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!eof) {
    if (std::chrono::steady_clock::now() > deadline) die("the server neither answered nor closed within 5 s");
    bool progress = false;
    if (off < stream.size()) {
      const std::size_t n = std::min(chunk, stream.size() - off);
      const ssize_t sent = ::send(fd, stream.data() + off, n, MSG_NOSIGNAL);
      if (sent > 0) {
        off += static_cast<std::size_t>(sent);
        progress = true;
      } else if (sent < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        die("send failed: the server closed a client that was still sending");
      }
    } else if (!shut) {
      ::shutdown(fd, SHUT_WR);
      shut = true;
    }
    s.pump(progress ? 0 : 1);
    char buffer[65536];
    for (;;) {
      const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
      if (n > 0) {
        received.append(buffer, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0) eof = true;
      break;
    }
  }
  ::close(fd);
  // Let the server see the close before the next input connects.
  for (int i = 0; i < 100 && s.small->client_count() + s.large->client_count() > 0; ++i) s.pump(1);
  if (s.small->client_count() + s.large->client_count() != 0) die("a finished client is still connected");

  const auto expected = model(stream, large ? Rig::kLarge : Rig::kSmall);
  std::size_t pos = 0, index = 0;
  while (pos < received.size()) {
    const std::size_t nl = received.find('\n', pos);
    if (nl == std::string::npos) die("the last answer has no newline");
    const std::string line = received.substr(pos, nl + 1 - pos);
    pos = nl + 1;
    const auto j = check_line(line);
    if (index >= expected.size()) die("more answers than non-blank lines");
    const std::string& want = expected[index++];
    if (want.empty()) {
      if (j.value("error", "") != "too_long") die("an over-long line was not answered too_long");
    } else if (line != want) {
      die("an answer differs from the parser's verdict on its line");
    }
  }
  if (index != expected.size()) die("fewer answers than non-blank lines");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view line(reinterpret_cast<const char*>(data), size);
  ParseLimits limits;
  limits.max_line_bytes = 4096;
  auto r = parse_request(line, limits);
  check_line(r ? dispatch(*r) : error_response(r.error()));

  if (size == 0) return 0;
  const std::uint8_t mode = data[0];
  run_stream(line.substr(1), (mode & 0x80) != 0, std::size_t{1} << (mode & 0x0f));
  return 0;
}
