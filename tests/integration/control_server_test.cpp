// The control server on a real Unix socket in a temporary directory, driven by
// an epoll loop in this test. The daemon is not involved: a tiny fake handler
// defined here answers the requests, so what is proven is the server's and the
// CLI's behaviour (bounds, errors, deferred replies, credentials, exit codes).
#include "daemon/control_server.h"

#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/temp_dir.h"
#include "tools/commands.h"

namespace boothscan::daemon {
namespace {

using nlohmann::json;
using test::TempDir;
using Clock = std::chrono::steady_clock;

// The fake daemon: fixed answers, and a record of what it saw.
class FakeHandler : public ControlHandler {
 public:
  std::optional<std::string> on_request(const Request& request, const Peer& peer, ClientId client) override {
    peers.push_back(peer);
    commands.push_back(request.cmd);
    switch (request.cmd) {
      case Command::Status: {
        StatusInfo status;
        status.state = busy ? "reconstructing" : "ready";
        status.busy = busy;
        status.version = "test";
        return status_response(status);
      }
      case Command::List:
        return list_response({ScanReply{"scan-a", scan_dir + "/scan-a"}, ScanReply{"scan-b", scan_dir + "/scan-b"}});
      case Command::Get:
        if (request.id != "latest" && request.id != "scan-b") return error_response(ErrorCode::NotFound, "no scan " + request.id);
        return get_response(ScanReply{"scan-b", scan_dir + "/scan-b"});
      case Command::Capture:
        if (busy) return error_response(ErrorCode::Busy, "a scan is running");
        if (!request.wait) return capture_accepted_response("scan-c");
        waiting.push_back(client);
        return std::nullopt;
      case Command::Calibrate:
        waiting.push_back(client);
        return std::nullopt;
    }
    return error_response(ErrorCode::Internal, "unreachable");
  }
  void on_disconnect(ClientId client) override { disconnected.push_back(client); }
  void log(int priority, std::string_view message) override {
    log_lines.push_back(std::to_string(priority) + " " + std::string(message));
  }

  bool busy = false;
  std::string deferred_answer = capture_done_response(ScanReply{"scan-c", "/x/scan-c", "", {{"filter", 12}}});
  std::string scan_dir = "/nonexistent";
  std::vector<Peer> peers;
  std::vector<Command> commands;
  std::vector<ClientId> waiting;
  std::vector<ClientId> disconnected;
  std::vector<std::string> log_lines;
};

// A server plus the single-threaded loop that drives it, as the daemon would.
struct Harness {
  explicit Harness(ControlServerParams params_in = {}) : params(std::move(params_in)) {
    params.socket = dir / "control.sock";
    params.group = "";
    auto made = ControlServer::listen(params, handler);
    if (!made) {
      ADD_FAILURE() << "listen: " << made.error().message;
      return;
    }
    server = std::move(*made);
    epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
    auto added = server->add_to(epoll_fd);
    EXPECT_TRUE(added.has_value()) << added.error().message;
  }
  ~Harness() {
    server.reset();
    if (epoll_fd >= 0) ::close(epoll_fd);
  }

  // One round of the loop: waits up to timeout_ms for events.
  void pump_once(int timeout_ms) {
    epoll_event events[16];
    const int n = ::epoll_wait(epoll_fd, events, 16, timeout_ms);
    for (int i = 0; i < n; ++i)
      if (server->owns(events[i].data.fd)) server->handle(events[i].data.fd, events[i].events);
  }

  // Runs the loop until `done` holds or timeout_ms pass; returns done().
  bool pump_until(const std::function<bool()>& done, int timeout_ms = 5000) {
    const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
    while (!done()) {
      if (Clock::now() > end) return false;
      pump_once(10);
    }
    return true;
  }

  TempDir dir{"control"};
  ControlServerParams params;
  FakeHandler handler;
  std::unique_ptr<ControlServer> server;
  int epoll_fd = -1;
};

// A test's client: a non-blocking socket with its own line buffer.
struct TestClient {
  explicit TestClient(const std::filesystem::path& path) {
    fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
    connected = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  }
  ~TestClient() { close(); }
  void close() {
    if (fd >= 0) ::close(fd);
    fd = -1;
  }
  void send(const std::string& data) {
    std::size_t off = 0;
    while (off < data.size()) {
      const ssize_t n = ::send(fd, data.data() + off, data.size() - off, MSG_NOSIGNAL);
      if (n > 0) off += static_cast<std::size_t>(n);
      else break;  // tests send little; a full socket is a failure seen later
    }
  }
  // Reads what is available; true when a full line is buffered.
  bool poll_line() {
    char buffer[4096];
    for (;;) {
      const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
      if (n > 0) {
        pending.append(buffer, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0) eof = true;
      break;
    }
    return pending.find('\n') != std::string::npos;
  }
  std::string take_line() {
    const auto nl = pending.find('\n');
    std::string line = pending.substr(0, nl);
    pending.erase(0, nl + 1);
    return line;
  }
  int fd = -1;
  bool connected = false;
  bool eof = false;
  std::string pending;
};

// Sends one line and pumps the loop until the answer arrives.
json exchange(Harness& h, TestClient& c, const std::string& line) {
  c.send(line);
  if (!h.pump_until([&] { return c.poll_line() || c.eof; })) {
    ADD_FAILURE() << "no answer to " << line;
    return json();
  }
  if (c.pending.find('\n') == std::string::npos) {
    ADD_FAILURE() << "connection closed instead of answering " << line;
    return json();
  }
  json doc = json::parse(c.take_line(), nullptr, false);
  EXPECT_TRUE(doc.is_object()) << "answer to " << line << " is not a JSON object";
  return doc;
}

TEST(ControlServer, TwentyClientsAtOnceEachGetTheirAnswer) {
  ControlServerParams params;
  params.max_clients = 32;
  Harness h(params);
  ASSERT_TRUE(h.server);
  std::vector<std::unique_ptr<TestClient>> clients;
  for (int i = 0; i < 20; ++i) clients.push_back(std::make_unique<TestClient>(h.server->path()));
  for (auto& c : clients) {
    ASSERT_TRUE(c->connected);
    c->send("{\"cmd\":\"status\"}\n");
  }
  int answered = 0;
  ASSERT_TRUE(h.pump_until([&] {
    answered = 0;
    for (auto& c : clients) answered += c->poll_line() ? 1 : 0;
    return answered == 20;
  })) << "expected 20 answers, got " << answered;
  for (auto& c : clients) {
    json doc = json::parse(c->take_line());
    EXPECT_EQ(doc["ok"], true);
    EXPECT_EQ(doc["state"], "ready");
  }
  EXPECT_EQ(h.server->client_count(), 20);
}

TEST(ControlServer, PeerCredentialsAreReadAndLogged) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  json doc = exchange(h, c, "{\"cmd\":\"status\"}\n");
  ASSERT_EQ(doc["ok"], true);
  ASSERT_EQ(h.handler.peers.size(), 1u);
  EXPECT_EQ(h.handler.peers[0].pid, ::getpid());
  EXPECT_EQ(h.handler.peers[0].uid, ::geteuid());
  EXPECT_EQ(h.handler.peers[0].gid, ::getegid());
  const std::string uid_text = "uid " + std::to_string(::geteuid());
  bool logged = false;
  for (const auto& line : h.handler.log_lines)
    if (line.find("connected") != std::string::npos && line.find(uid_text) != std::string::npos) logged = true;
  EXPECT_TRUE(logged) << "no connect log line naming " << uid_text;
}

TEST(ControlServer, MalformedRequestsLeaveTheConnectionUsable) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  struct Case {
    const char* line;
    const char* error;
  } cases[] = {{"this is not json\n", "bad_json"},
               {"{\"cmd\":5}\n", "bad_request"},
               {"{\"cmd\":\"capture\",\"wait\":\"yes\"}\n", "bad_request"},
               {"{\"cmd\":\"explode\"}\n", "unknown_command"},
               {"[\"status\"]\n", "bad_json"}};
  for (const auto& k : cases) {
    json doc = exchange(h, c, k.line);
    EXPECT_EQ(doc["ok"], false) << k.line;
    EXPECT_EQ(doc["error"], k.error) << k.line;
    EXPECT_TRUE(doc["message"].is_string()) << k.line;
  }
  json doc = exchange(h, c, "{\"cmd\":\"status\"}\n");
  EXPECT_EQ(doc["ok"], true) << "the connection did not survive malformed requests";
}

TEST(ControlServer, OversizedLineIsRejectedOnceAndTheNextRequestWorks) {
  ControlServerParams params;
  params.max_line_bytes = 64;
  Harness h(params);
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  // 20000 bytes in pieces, far beyond the 65-byte buffer, then a request.
  for (int i = 0; i < 20; ++i) {
    c.send(std::string(1000, 'x'));
    h.pump_once(5);
  }
  c.send("\n{\"cmd\":\"list\"}\n");
  std::vector<json> answers;
  ASSERT_TRUE(h.pump_until([&] {
    while (c.poll_line()) answers.push_back(json::parse(c.take_line()));
    return answers.size() >= 2;
  })) << "expected too_long then the list, got " << answers.size() << " answers";
  EXPECT_EQ(answers[0]["error"], "too_long");
  EXPECT_EQ(answers[1]["ok"], true);
  EXPECT_TRUE(answers[1]["scans"].is_array());
  h.pump_until([] { return false; }, 50);
  EXPECT_FALSE(c.poll_line()) << "more than one answer to one oversized line";
  // A line of exactly max_line_bytes still fits.
  std::string at_limit = "{\"cmd\":\"status\"}";
  at_limit.append(64 - at_limit.size(), ' ');
  EXPECT_EQ(exchange(h, c, at_limit + "\n")["ok"], true);
}

TEST(ControlServer, IdleClientIsToldAndClosed) {
  ControlServerParams params;
  params.idle_timeout_ms = 150;
  Harness h(params);
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  ASSERT_TRUE(h.pump_until([&] { return h.server->client_count() == 1; }));
  ASSERT_TRUE(h.pump_until([&] { c.poll_line(); return c.eof; }, 10000)) << "idle client never closed";
  ASSERT_NE(c.pending.find('\n'), std::string::npos) << "closed without saying why";
  EXPECT_EQ(json::parse(c.take_line())["error"], "timeout");
  EXPECT_EQ(h.server->client_count(), 0);
  EXPECT_EQ(h.handler.disconnected.size(), 1u);
}

TEST(ControlServer, ClientWaitingForADeferredReplyIsNotIdle) {
  ControlServerParams params;
  params.idle_timeout_ms = 100;
  Harness h(params);
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  c.send("{\"cmd\":\"capture\",\"wait\":true}\n");
  ASSERT_TRUE(h.pump_until([&] { return h.handler.waiting.size() == 1; }));
  h.pump_until([] { return false; }, 400);  // four idle timeouts
  c.poll_line();
  ASSERT_FALSE(c.eof) << "a client waiting for its capture was dropped as idle";
  EXPECT_TRUE(h.server->reply(h.handler.waiting[0], capture_done_response(ScanReply{"scan-c", "/x/scan-c"})));
  ASSERT_TRUE(h.pump_until([&] { return c.poll_line(); }));
  EXPECT_EQ(json::parse(c.take_line())["scan"], "scan-c");
}

TEST(ControlServer, ExtraClientIsRefusedWithTooManyClients) {
  ControlServerParams params;
  params.max_clients = 2;
  Harness h(params);
  ASSERT_TRUE(h.server);
  TestClient a(h.server->path()), b(h.server->path());
  ASSERT_TRUE(h.pump_until([&] { return h.server->client_count() == 2; }));
  TestClient extra(h.server->path());
  ASSERT_TRUE(h.pump_until([&] { extra.poll_line(); return extra.eof; })) << "extra client not closed";
  ASSERT_NE(extra.pending.find('\n'), std::string::npos);
  EXPECT_EQ(json::parse(extra.take_line())["error"], "too_many_clients");
  EXPECT_EQ(h.server->client_count(), 2);
  // A slot freed is a slot usable again.
  a.close();
  ASSERT_TRUE(h.pump_until([&] { return h.server->client_count() == 1; }));
  TestClient later(h.server->path());
  EXPECT_EQ(exchange(h, later, "{\"cmd\":\"status\"}\n")["ok"], true);
  EXPECT_EQ(exchange(h, b, "{\"cmd\":\"status\"}\n")["ok"], true);
}

TEST(ControlServer, DeferredReplyToAClientThatLeftIsDropped) {
  Harness h;
  ASSERT_TRUE(h.server);
  auto c = std::make_unique<TestClient>(h.server->path());
  c->send("{\"cmd\":\"capture\",\"wait\":true}\n");
  ASSERT_TRUE(h.pump_until([&] { return h.handler.waiting.size() == 1; }));
  const ClientId gone = h.handler.waiting[0];
  c.reset();
  ASSERT_TRUE(h.pump_until([&] { return !h.handler.disconnected.empty(); })) << "disconnect not noticed";
  EXPECT_EQ(h.handler.disconnected[0], gone);
  EXPECT_FALSE(h.server->reply(gone, capture_done_response(ScanReply{"s", "/p"})));
  EXPECT_FALSE(h.server->reply(12345, capture_done_response(ScanReply{"s", "/p"})));
  TestClient next(h.server->path());
  EXPECT_EQ(exchange(h, next, "{\"cmd\":\"status\"}\n")["ok"], true);
}

TEST(ControlServer, RequestsSentDuringADeferredOneAreAnsweredInOrder) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  c.send("{\"cmd\":\"calibrate\"}\n{\"cmd\":\"status\"}\n");
  ASSERT_TRUE(h.pump_until([&] { return h.handler.waiting.size() == 1; }));
  h.pump_until([] { return false; }, 50);
  EXPECT_FALSE(c.poll_line()) << "status answered before the calibration it followed";
  ASSERT_TRUE(h.server->reply(h.handler.waiting[0], calibrate_response(CalibrationInfo{30, 1.0, "/bg.png", 0.9})));
  std::vector<json> answers;
  ASSERT_TRUE(h.pump_until([&] {
    while (c.poll_line()) answers.push_back(json::parse(c.take_line()));
    return answers.size() == 2;
  }));
  EXPECT_TRUE(answers[0].contains("background"));
  EXPECT_EQ(answers[1]["state"], "ready");
}

TEST(ControlServer, HalfClosedClientStillGetsItsAnswer) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  c.send("{\"cmd\":\"status\"}");  // no newline: the end of input ends the line
  ::shutdown(c.fd, SHUT_WR);
  ASSERT_TRUE(h.pump_until([&] { c.poll_line(); return c.eof; }));
  ASSERT_NE(c.pending.find('\n'), std::string::npos) << "no answer before the close";
  EXPECT_EQ(json::parse(c.take_line())["ok"], true);
}

// ---------------------------------------------------------------- hostile streams
// What a broken or hostile peer can send on the stream: far too long lines,
// no newline before the end, a burst of requests, a request a byte at a time,
// NUL bytes, bytes that are not UTF-8. Each gets the right answer or a clear
// error, and the server keeps serving everyone else.

// Every answer line available now, parsed; an answer that is not a JSON
// object (or not valid UTF-8, which nlohmann refuses) is a failure.
std::vector<json> drain_answers(TestClient& c) {
  std::vector<json> answers;
  while (c.poll_line()) {
    const std::string line = c.take_line();
    EXPECT_EQ(line.find('\0'), std::string::npos) << "raw NUL in an answer";
    json doc = json::parse(line, nullptr, false);
    EXPECT_TRUE(doc.is_object()) << "answer is not a JSON object in UTF-8: " << line.substr(0, 200);
    answers.push_back(std::move(doc));
  }
  return answers;
}

// Sends all of `data`, running the loop whenever the socket is full.
void send_all(Harness& h, TestClient& c, const std::string& data) {
  std::size_t off = 0;
  const auto end = Clock::now() + std::chrono::seconds(30);
  while (off < data.size() && Clock::now() < end) {
    const ssize_t n = ::send(c.fd, data.data() + off, data.size() - off, MSG_NOSIGNAL);
    if (n > 0) {
      off += static_cast<std::size_t>(n);
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      h.pump_once(1);
    } else {
      ADD_FAILURE() << "send: " << std::strerror(errno);
      return;
    }
  }
  EXPECT_EQ(off, data.size()) << "the server stopped reading";
}

TEST(ControlServer, AMegabyteLineIsOneTooLongWhileAnotherPeerIsServed) {
  Harness h;  // max_line_bytes 4096
  ASSERT_TRUE(h.server);
  TestClient flood(h.server->path()), other(h.server->path());
  const std::string chunk(64 * 1024, 'x');
  std::vector<json> flood_answers;
  for (int i = 0; i < 16; ++i) {  // 1 MiB without a newline
    send_all(h, flood, chunk);
    for (auto& a : drain_answers(flood)) flood_answers.push_back(std::move(a));
    // The other peer is answered while the flood goes on.
    EXPECT_EQ(exchange(h, other, "{\"cmd\":\"status\"}\n")["ok"], true) << "after " << (i + 1) * 64 << " KiB of flood";
  }
  send_all(h, flood, "\n{\"cmd\":\"list\"}\n");
  ASSERT_TRUE(h.pump_until([&] {
    for (auto& a : drain_answers(flood)) flood_answers.push_back(std::move(a));
    return flood_answers.size() >= 2;
  })) << "expected too_long then the list, got " << flood_answers.size() << " answers";
  h.pump_until([] { return false; }, 50);
  for (auto& a : drain_answers(flood)) flood_answers.push_back(std::move(a));
  ASSERT_EQ(flood_answers.size(), 2u) << "one over-long line must get exactly one answer";
  EXPECT_EQ(flood_answers[0]["error"], "too_long");
  EXPECT_NE(flood_answers[0]["message"].get<std::string>().find("control.max_line_bytes"), std::string::npos)
      << flood_answers[0].dump();
  EXPECT_TRUE(flood_answers[1]["scans"].is_array()) << flood_answers[1].dump();
  EXPECT_EQ(h.server->client_count(), 2);
}

TEST(ControlServer, ALastLineWithoutNewlineIsAnsweredBeforeTheClose) {
  ControlServerParams params;
  params.max_line_bytes = 64;
  Harness h(params);
  ASSERT_TRUE(h.server);
  struct Case {
    std::string data;
    const char* error;  // nullptr: ok
  } cases[] = {{"{\"cmd\":\"list\"}", nullptr},
               {"not json at all", "bad_json"},
               {"{\"cmd\":\"status\"}\n{\"cmd\":\"fly\"}", "unknown_command"},
               {std::string(64, ' ') + "x", "too_long"},       // one byte over, no newline
               {std::string(100000, 'x'), "too_long"}};        // far over, no newline
  for (const auto& k : cases) {
    SCOPED_TRACE(k.data.substr(0, 40));
    TestClient c(h.server->path());
    c.send(k.data);
    ::shutdown(c.fd, SHUT_WR);
    std::vector<json> answers;
    ASSERT_TRUE(h.pump_until([&] {
      for (auto& a : drain_answers(c)) answers.push_back(std::move(a));
      return c.eof;
    })) << "the server did not close after the end of input";
    ASSERT_FALSE(answers.empty()) << "closed without answering the last line";
    const json& last = answers.back();
    if (k.error) {
      EXPECT_EQ(last["ok"], false) << last.dump();
      EXPECT_EQ(last["error"], k.error) << last.dump();
    } else {
      EXPECT_EQ(last["ok"], true) << last.dump();
    }
    const std::size_t lines = static_cast<std::size_t>(std::count(k.data.begin(), k.data.end(), '\n')) + 1;
    EXPECT_EQ(answers.size(), lines) << "one answer per line";
    ASSERT_TRUE(h.pump_until([&] { return h.server->client_count() == 0; }));
  }
}

TEST(ControlServer, ThousandsOfRequestsInOneBurstAreAllAnsweredInOrder) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path()), other(h.server->path());
  // 4,000 requests, ~100 KB: many times the 4 KiB input buffer, and with
  // their answers (~300 KB) more than the socket buffers hold, so the server
  // must pause this client and resume it without losing or reordering a line.
  const char* kinds[] = {"{\"cmd\":\"status\"}\n", "{\"cmd\":\"list\"}\n", "{\"cmd\":\"get\",\"id\":\"scan-b\"}\n",
                         "{\"cmd\":\"get\",\"id\":\"nope\"}\n"};
  constexpr int kRequests = 4000;
  std::string burst;
  for (int i = 0; i < kRequests; ++i) burst += kinds[i % 4];
  std::size_t off = 0;
  std::vector<json> answers;
  const auto end = Clock::now() + std::chrono::seconds(60);
  int round = 0;
  while ((off < burst.size() || answers.size() < kRequests) && Clock::now() < end) {
    if (off < burst.size()) {
      const ssize_t n = ::send(c.fd, burst.data() + off, burst.size() - off, MSG_NOSIGNAL);
      if (n > 0) off += static_cast<std::size_t>(n);
    }
    h.pump_once(1);
    // Read only now and then: the client is slower than the server.
    if (++round % 4 == 0 || off == burst.size())
      for (auto& a : drain_answers(c)) answers.push_back(std::move(a));
  }
  ASSERT_EQ(answers.size(), static_cast<std::size_t>(kRequests)) << off << " of " << burst.size() << " bytes sent";
  for (int i = 0; i < kRequests; ++i) {
    const json& a = answers[static_cast<std::size_t>(i)];
    switch (i % 4) {
      case 0: ASSERT_EQ(a["state"], "ready") << "answer " << i << ": " << a.dump(); break;
      case 1: ASSERT_TRUE(a["scans"].is_array()) << "answer " << i << ": " << a.dump(); break;
      case 2: ASSERT_EQ(a["scan"], "scan-b") << "answer " << i << ": " << a.dump(); break;
      case 3: ASSERT_EQ(a["error"], "not_found") << "answer " << i << ": " << a.dump(); break;
    }
  }
  EXPECT_EQ(h.handler.commands.size(), static_cast<std::size_t>(kRequests));
  EXPECT_EQ(exchange(h, other, "{\"cmd\":\"status\"}\n")["ok"], true);
}

TEST(ControlServer, ARequestSentAByteAtATimeIsAnsweredOnceWhole) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient slow(h.server->path()), other(h.server->path());
  const std::string request = "{\"cmd\":\"get\",\"id\":\"scan-b\"}\r\n";
  for (std::size_t i = 0; i < request.size(); ++i) {
    slow.send(request.substr(i, 1));
    h.pump_once(1);
    if (i + 1 < request.size()) {
      ASSERT_FALSE(slow.poll_line()) << "answered after " << i + 1 << " of " << request.size() << " bytes";
      if (i % 8 == 0) {
        EXPECT_EQ(exchange(h, other, "{\"cmd\":\"list\"}\n")["ok"], true) << "other peer, byte " << i;
      }
    }
  }
  ASSERT_TRUE(h.pump_until([&] { return slow.poll_line(); }));
  const json a = json::parse(slow.take_line());
  EXPECT_EQ(a["ok"], true) << a.dump();
  EXPECT_EQ(a["scan"], "scan-b") << a.dump();
  h.pump_until([] { return false; }, 30);
  EXPECT_FALSE(slow.poll_line()) << "more than one answer";
  EXPECT_EQ(h.handler.commands.size(), 1u + (request.size() - 2) / 8 + 1);
}

TEST(ControlServer, NulBytesAreBadJsonAndTheConnectionStaysUsable) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  using namespace std::string_literals;
  const std::string cases[] = {"{\"cmd\":\"status\"}\0"s, "\0{\"cmd\":\"status\"}"s, "\0"s, "\0\0\0\0"s,
                               "{\"cmd\":\"sta\0tus\"}"s, "{\"cmd\":\"get\",\"id\":\"scan-b\0\"}"s,
                               "{\"cmd\"\0:\"list\"}"s};
  for (const auto& line : cases) {
    SCOPED_TRACE(::testing::PrintToString(line));
    ASSERT_NE(line.find('\0'), std::string::npos);
    c.send(line + "\n");
    std::vector<json> answers;
    ASSERT_TRUE(h.pump_until([&] {
      for (auto& a : drain_answers(c)) answers.push_back(std::move(a));
      return !answers.empty() || c.eof;
    }));
    ASSERT_EQ(answers.size(), 1u);
    EXPECT_EQ(answers[0]["error"], "bad_json") << answers[0].dump();
    EXPECT_TRUE(answers[0]["message"].is_string());
  }
  EXPECT_TRUE(h.handler.commands.empty()) << "a request with a NUL reached the handler";
  EXPECT_EQ(exchange(h, c, "{\"cmd\":\"status\"}\n")["ok"], true);
}

TEST(ControlServer, BytesThatAreNotUtf8AreRefusedAndEveryAnswerIsUtf8) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  const std::string accented = "x" + [] {
    std::string s;
    for (int i = 0; i < 30; ++i) s += "\xc3\xa4";  // "ä": the 40-byte quote cuts one in half
    return s;
  }();
  struct Case {
    std::string line;
    const char* error;
  } cases[] = {
      {"{\"cmd\":\"st\xff\"}", "bad_json"},                  // a byte never valid in UTF-8
      {"{\"cmd\":\"get\",\"id\":\"\xc3\x28\"}", "bad_json"},  // a lead byte without its continuation
      {"{\"cmd\":\"\xc0\xaf\"}", "bad_json"},                 // an over-long encoding of '/'
      {"{\"cmd\":\"\xed\xa0\x80\"}", "bad_json"},             // a UTF-16 surrogate
      {"\xfe\xff\xfe\xff", "bad_json"},                       // not even the start of JSON
      {"{\"cmd\":\"" + accented + "\"}", "unknown_command"},  // valid UTF-8, echoed cut short
      {"{\"cmd\":\"get\",\"id\":\"sc\xc3\xa4n\"}", "bad_request"},  // valid UTF-8, not an id
  };
  for (const auto& k : cases) {
    SCOPED_TRACE(::testing::PrintToString(k.line));
    c.send(k.line + "\n");
    std::vector<json> answers;
    ASSERT_TRUE(h.pump_until([&] {
      for (auto& a : drain_answers(c)) answers.push_back(std::move(a));
      return !answers.empty() || c.eof;
    }));
    ASSERT_EQ(answers.size(), 1u);
    EXPECT_EQ(answers[0]["error"], k.error) << answers[0].dump();
  }
  EXPECT_TRUE(h.handler.commands.empty());
  EXPECT_EQ(exchange(h, c, "{\"cmd\":\"status\"}\n")["ok"], true);
}

TEST(ControlServer, CloseAllTellsWaitingClientsTheDaemonIsStopping) {
  Harness h;
  ASSERT_TRUE(h.server);
  TestClient c(h.server->path());
  c.send("{\"cmd\":\"capture\",\"wait\":true}\n");
  ASSERT_TRUE(h.pump_until([&] { return h.handler.waiting.size() == 1; }));
  h.server->close_all("stopping for test");
  c.poll_line();
  ASSERT_NE(c.pending.find('\n'), std::string::npos);
  EXPECT_EQ(json::parse(c.take_line())["error"], "shutting_down");
  EXPECT_EQ(h.server->client_count(), 0);
}

TEST(ControlServer, SocketGetsModeAndGroupFromParams) {
  TempDir dir("control");
  FakeHandler handler;
  group* own = ::getgrgid(::getegid());
  ASSERT_NE(own, nullptr);
  ControlServerParams params;
  params.socket = dir / "s.sock";
  params.group = own->gr_name;
  params.mode = 0660;
  auto server = ControlServer::listen(params, handler);
  ASSERT_TRUE(server.has_value()) << server.error().message;
  struct stat st{};
  ASSERT_EQ(::stat(params.socket.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u) << "mode " << std::oct << (st.st_mode & 0777);
  EXPECT_EQ(st.st_gid, ::getegid());
  server->reset();
  EXPECT_NE(::access(params.socket.c_str(), F_OK), 0) << "socket file left behind";
}

TEST(ControlServer, MissingGroupIsAClearError) {
  TempDir dir("control");
  FakeHandler handler;
  ControlServerParams params;
  params.socket = dir / "s.sock";
  params.group = "no-such-group-boothscan-test";
  auto server = ControlServer::listen(params, handler);
  ASSERT_FALSE(server.has_value());
  EXPECT_EQ(server.error().code, core::Errc::InvalidInput);
  EXPECT_NE(server.error().message.find("no-such-group-boothscan-test"), std::string::npos) << server.error().message;
  EXPECT_NE(server.error().message.find("control.group"), std::string::npos) << server.error().message;
}

TEST(ControlServer, LiveSocketIsNotStolenStaleOneIsReplaced) {
  Harness h;
  ASSERT_TRUE(h.server);
  FakeHandler other;
  auto second = ControlServer::listen(h.params, other);
  ASSERT_FALSE(second.has_value()) << "a second server took over a live socket";
  EXPECT_EQ(second.error().code, core::Errc::Busy);

  // A socket file nobody listens on, as a crashed daemon leaves it.
  const auto stale_path = h.dir / "stale.sock";
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, stale_path.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ::close(fd);
  ControlServerParams params = h.params;
  params.socket = stale_path;
  auto replaced = ControlServer::listen(params, other);
  EXPECT_TRUE(replaced.has_value()) << replaced.error().message;

  // A regular file is never removed.
  const auto file_path = h.dir / "file.sock";
  std::ofstream(file_path) << "keep";
  params.socket = file_path;
  EXPECT_FALSE(ControlServer::listen(params, other).has_value());
  EXPECT_TRUE(std::filesystem::is_regular_file(file_path));
}

TEST(ControlServer, AdoptedListeningSocketServes) {
  TempDir dir("control");
  const auto path = dir / "activated.sock";
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  FakeHandler handler;
  // Not yet listening: refused.
  EXPECT_FALSE(ControlServer::adopt(fd, {}, handler).has_value());
  ASSERT_EQ(::listen(fd, 8), 0);
  auto server = ControlServer::adopt(fd, {}, handler);
  ASSERT_TRUE(server.has_value()) << server.error().message;
  EXPECT_EQ((*server)->path(), path);
  const int ep = ::epoll_create1(EPOLL_CLOEXEC);
  ASSERT_TRUE((*server)->add_to(ep).has_value());
  TestClient c(path);
  c.send("{\"cmd\":\"list\"}\n");
  const auto end = Clock::now() + std::chrono::seconds(5);
  while (!c.poll_line() && Clock::now() < end) {
    epoll_event events[8];
    const int n = ::epoll_wait(ep, events, 8, 10);
    for (int i = 0; i < n; ++i) (*server)->handle(events[i].data.fd, events[i].events);
  }
  ASSERT_NE(c.pending.find('\n'), std::string::npos);
  EXPECT_EQ(json::parse(c.take_line())["ok"], true);
  server->reset();
  ::close(ep);
  EXPECT_TRUE(std::filesystem::exists(path)) << "an adopted socket's file belongs to systemd";
}

TEST(ControlServer, PeerOutsideUserAndGroupIsRefused) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another user";
  ControlServerParams params;
  params.mode = 0666;  // the filesystem lets anyone in: only the peer check stands
  Harness h(params);
  ASSERT_TRUE(h.server);
  ::chmod(h.dir.path().c_str(), 0755);
  const auto path = h.server->path();
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(pipe_fds[0]);
    // nobody/nogroup on Debian; any uid other than root and ours will do.
    if (::setgroups(0, nullptr) != 0 || ::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    TestClient c(path);
    if (!c.connected) ::_exit(4);
    ::fcntl(c.fd, F_SETFL, ::fcntl(c.fd, F_GETFL) & ~O_NONBLOCK);
    char buffer[512] = {};
    const ssize_t n = ::recv(c.fd, buffer, sizeof(buffer) - 1, 0);
    if (n > 0 && ::write(pipe_fds[1], buffer, static_cast<std::size_t>(n)) != n) ::_exit(5);
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  int status = 0;
  ASSERT_TRUE(h.pump_until([&] { return ::waitpid(child, &status, WNOHANG) == child; }));
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  char buffer[512] = {};
  const ssize_t n = ::read(pipe_fds[0], buffer, sizeof(buffer) - 1);
  ::close(pipe_fds[0]);
  std::string line(buffer, n > 0 ? static_cast<std::size_t>(n) : 0);
  json doc = json::parse(line, nullptr, false);
  ASSERT_TRUE(doc.is_object()) << "child got: " << line;
  EXPECT_EQ(doc["error"], "permission_denied");
  EXPECT_EQ(h.handler.commands.size(), 0u);
}

// ---------------------------------------------------------------- the CLI

std::filesystem::path cli_path() {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return self.parent_path().parent_path() / "bin" / "boothscan";
}

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};

// BOOTHSCAN_EXEC_WRAPPER (e.g. "qemu-aarch64-static"
// under make test-arm64): words put before the program, which may be for
// another architecture than this machine's kernel runs by itself.
std::vector<std::string> exec_wrapper() {
  std::vector<std::string> words;
  const char* w = std::getenv("BOOTHSCAN_EXEC_WRAPPER");
  std::istringstream in(w ? w : "");
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

// Runs build/bin/boothscan with `args` while this thread keeps the server's
// loop turning.
CliResult run_cli(Harness& h, const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
  CliResult result;
  const auto out_path = h.dir / "cli.out";
  const auto err_path = h.dir / "cli.err";
  const std::string exe = cli_path();
  const std::vector<std::string> wrapper = exec_wrapper();
  const pid_t child = ::fork();
  if (child == 0) {
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::unsetenv("BOOTHSCAN_SOCKET");
    for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> argv;
    for (const auto& w : wrapper) argv.push_back(const_cast<char*>(w.c_str()));
    argv.push_back(const_cast<char*>(exe.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execvp(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  // Replies the fake owes (capture --wait) are sent as soon as they are owed.
  const bool finished = h.pump_until(
      [&] {
        for (ClientId id : h.handler.waiting) h.server->reply(id, h.handler.deferred_answer);
        h.handler.waiting.clear();
        return ::waitpid(child, &status, WNOHANG) == child;
      },
      20000);
  if (!finished) {
    ::kill(child, SIGKILL);
    ::waitpid(child, &status, 0);
    ADD_FAILURE() << "boothscan did not finish";
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::stringstream out, err;
  out << std::ifstream(out_path).rdbuf();
  err << std::ifstream(err_path).rdbuf();
  result.out = out.str();
  result.err = err.str();
  return result;
}

class ControlCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(cli_path())) GTEST_SKIP() << cli_path() << " not built (make)";
    ASSERT_TRUE(h.server);
  }
  std::vector<std::string> with_socket(std::vector<std::string> args) {
    args.push_back("--socket");
    args.push_back(h.server->path());
    return args;
  }
  Harness h;
};

TEST_F(ControlCli, StatusAndListExitZero) {
  auto status = run_cli(h, with_socket({"status"}));
  EXPECT_EQ(status.exit_code, tools::kExitOk) << status.err;
  EXPECT_NE(status.out.find("ready"), std::string::npos) << status.out;
  auto list = run_cli(h, with_socket({"list"}));
  EXPECT_EQ(list.exit_code, tools::kExitOk) << list.err;
  EXPECT_NE(list.out.find("scan-a"), std::string::npos) << list.out;
  EXPECT_NE(list.out.find("scan-b"), std::string::npos) << list.out;
}

TEST_F(ControlCli, SocketComesFromTheEnvironment) {
  const std::string env = "BOOTHSCAN_SOCKET=" + h.server->path().string();
  auto status = run_cli(h, {"status", "--json"}, {env});
  EXPECT_EQ(status.exit_code, tools::kExitOk) << status.err;
  EXPECT_EQ(json::parse(status.out, nullptr, false)["state"], "ready") << status.out;
}

TEST_F(ControlCli, CaptureExitCodes) {
  auto started = run_cli(h, with_socket({"capture"}));
  EXPECT_EQ(started.exit_code, tools::kExitOk) << started.err;
  auto waited = run_cli(h, with_socket({"capture", "--wait"}));
  EXPECT_EQ(waited.exit_code, tools::kExitOk) << waited.err;
  EXPECT_NE(waited.out.find("/x/scan-c"), std::string::npos) << waited.out;
  h.handler.busy = true;  // capture now answers busy
  auto busy = run_cli(h, with_socket({"capture"}));
  EXPECT_EQ(busy.exit_code, tools::kExitBusy) << busy.err;
  EXPECT_NE(busy.err.find("busy"), std::string::npos) << busy.err;
}

TEST_F(ControlCli, FailedScanExitsFive) {
  h.handler.deferred_answer = error_response(ErrorCode::ScanFailed, "segment: nobody in front of the camera");
  auto failed = run_cli(h, with_socket({"capture", "--wait"}));
  EXPECT_EQ(failed.exit_code, tools::kExitScanFailed) << failed.err;
  EXPECT_NE(failed.err.find("nobody in front"), std::string::npos) << failed.err;
}

TEST_F(ControlCli, CalibratePrintsTheBackground) {
  h.handler.deferred_answer = calibrate_response(CalibrationInfo{31, 1.03, "/state/background.png", 0.87});
  auto result = run_cli(h, with_socket({"calibrate"}));
  EXPECT_EQ(result.exit_code, tools::kExitOk) << result.err;
  EXPECT_NE(result.out.find("31 frames"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("/state/background.png"), std::string::npos) << result.out;
}

TEST_F(ControlCli, GetPrintsThePathAndNotFoundFails) {
  h.handler.scan_dir = "/somewhere";
  auto found = run_cli(h, with_socket({"get", "latest"}));
  EXPECT_EQ(found.exit_code, tools::kExitOk) << found.err;
  EXPECT_EQ(found.out, "/somewhere/scan-b\n");
  auto missing = run_cli(h, with_socket({"get", "nope"}));
  EXPECT_EQ(missing.exit_code, tools::kExitFailure) << missing.err;
  EXPECT_NE(missing.err.find("not_found"), std::string::npos) << missing.err;
}

// Writes a small scan directory: two files at the top, one in a subfolder.
void write_scan(const std::filesystem::path& scan) {
  std::filesystem::create_directories(scan / "recording" / "depth");
  std::ofstream(scan / "model.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  std::ofstream(scan / "scan.json") << "{\"id\":\"scan-b\"}";
  std::ofstream(scan / "recording" / "depth" / "000000.png") << std::string(1500, '\x7f');
}

std::string read_file(const std::filesystem::path& path) {
  std::stringstream s;
  s << std::ifstream(path, std::ios::binary).rdbuf();
  return s.str();
}

TEST_F(ControlCli, GetTarStreamsAnArchiveTarCanUnpack) {
  h.handler.scan_dir = (h.dir / "scans").string();
  write_scan(h.dir / "scans" / "scan-b");
  auto result = run_cli(h, with_socket({"get", "latest", "--tar"}));
  ASSERT_EQ(result.exit_code, tools::kExitOk) << result.err;
  ASSERT_EQ(result.out.size() % 512, 0u) << "archive not a whole number of blocks";
  const auto tar_path = h.dir / "scan.tar";
  std::ofstream(tar_path, std::ios::binary) << result.out;
  const auto unpacked = h.dir / "unpacked";
  std::filesystem::create_directories(unpacked);
  const std::string command = "tar -xf '" + tar_path.string() + "' -C '" + unpacked.string() + "' 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "GNU tar rejected the archive";
  for (const char* rel : {"model.obj", "scan.json", "recording/depth/000000.png"})
    EXPECT_EQ(read_file(unpacked / "scan-b" / rel), read_file(h.dir / "scans" / "scan-b" / rel)) << rel;
}

TEST_F(ControlCli, GetTarRefusesASymlinkAndWritesNothing) {
  h.handler.scan_dir = (h.dir / "scans").string();
  write_scan(h.dir / "scans" / "scan-b");
  std::filesystem::create_symlink("/etc/passwd", h.dir / "scans" / "scan-b" / "recording" / "leak");
  auto result = run_cli(h, with_socket({"get", "latest", "--tar"}));
  EXPECT_EQ(result.exit_code, tools::kExitFailure) << result.err;
  EXPECT_TRUE(result.out.empty()) << result.out.size() << " bytes written before the refusal";
  EXPECT_NE(result.err.find("leak"), std::string::npos) << result.err;
}

TEST_F(ControlCli, UnreachableSocketExitsFour) {
  auto result = run_cli(h, {"status", "--socket", (h.dir / "nothing-here.sock").string()});
  EXPECT_EQ(result.exit_code, tools::kExitUnreachable) << result.err;
  EXPECT_NE(result.err.find("nothing-here.sock"), std::string::npos) << result.err;
}

TEST_F(ControlCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run_cli(h, with_socket({"capture", "--bogus"})).exit_code, tools::kExitUsage);
  EXPECT_EQ(run_cli(h, with_socket({"get"})).exit_code, tools::kExitUsage);
  for (const char* command : {"capture", "status", "list", "get", "calibrate"}) {
    auto help = run_cli(h, {command, "--help"});
    EXPECT_EQ(help.exit_code, tools::kExitOk) << command;
    EXPECT_NE(help.out.find(std::string("boothscan ") + command), std::string::npos) << help.out;
  }
}

}  // namespace
}  // namespace boothscan::daemon
