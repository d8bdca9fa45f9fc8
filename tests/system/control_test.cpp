// tests/system/control_test.cpp — the real boothscand's control socket and
// the real CLI: many clients at once, bad requests, peer credentials, idle
// clients, list/get/tar of a real scan; countdown and post-trigger frames,
// a kept recording and the post-scan hook.
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <regex>

#include "tests/system/booth.h"

namespace {

using namespace boothscan::system_test;

// One connection kept open: lines out, lines back.
class Conn {
 public:
  explicit Conn(const fs::path& socket) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket.c_str(), sizeof a.sun_path - 1);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Conn() { ::close(fd_); }
  bool connected() const { return connected_; }
  bool send(const std::string& text) {
    return ::send(fd_, text.data(), text.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(text.size());
  }
  // The next line as JSON; null on timeout, end of stream or bad JSON.
  json line(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto end = Clock::now() + timeout;
    while (buf_.find('\n') == std::string::npos && Clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char b[4096];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) {
        eof_ = true;
        break;
      }
      buf_.append(b, static_cast<std::size_t>(n));
    }
    const auto nl = buf_.find('\n');
    if (nl == std::string::npos) return nullptr;
    json j = json::parse(buf_.substr(0, nl), nullptr, false);
    buf_.erase(0, nl + 1);
    return j.is_discarded() ? json() : j;
  }
  json ask(const std::string& request) { return send(request + "\n") ? line() : json(); }
  bool eof() const { return eof_; }

 private:
  int fd_ = -1;
  bool connected_ = false;
  bool eof_ = false;
  std::string buf_;
};

TEST(Control, TwentyClientsAtOnceAllGetTheirAnswer) {
  Booth b(Keys{{"control.max_clients", "32"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  std::vector<std::unique_ptr<Conn>> conns;
  for (int i = 0; i < 20; ++i) {
    conns.push_back(std::make_unique<Conn>(b.socket()));
    ASSERT_TRUE(conns.back()->connected()) << "client " << i;
  }
  for (auto& c : conns) ASSERT_TRUE(c->send(R"({"cmd":"status"})" "\n"));
  int answered = 0;
  for (auto& c : conns) {
    const json r = c->line();
    EXPECT_TRUE(r.value("ok", false)) << r.dump();
    answered += r.value("ok", false);
  }
  EXPECT_EQ(answered, 20);
  // All twenty still usable, in the other order.
  for (auto it = conns.rbegin(); it != conns.rend(); ++it) EXPECT_TRUE((*it)->ask(R"({"cmd":"list"})").value("ok", false));
  EXPECT_EQ(b.stop(), 0);
}

TEST(Control, BeyondMaxClientsTheNextIsToldAndClosed) {
  Booth b(Keys{{"control.max_clients", "4"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  std::vector<std::unique_ptr<Conn>> conns;
  for (int i = 0; i < 4; ++i) {
    conns.push_back(std::make_unique<Conn>(b.socket()));
    ASSERT_TRUE(conns.back()->ask(R"({"cmd":"status"})").value("ok", false)) << "client " << i;
  }
  Conn extra(b.socket());
  const json r = extra.line();
  EXPECT_EQ(r.value("error", ""), "too_many_clients") << r.dump();
  extra.line(std::chrono::milliseconds(2000));
  EXPECT_TRUE(extra.eof()) << "the extra client must be closed";
  EXPECT_TRUE(conns.front()->ask(R"({"cmd":"status"})").value("ok", false)) << "the others keep working";
  EXPECT_EQ(b.stop(), 0);
}

TEST(Control, BadRequestsGetTheirErrorCodeAndTheConnectionStaysUsable) {
  Booth b(Keys{{"control.max_line_bytes", "1024"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  Conn c(b.socket());
  ASSERT_TRUE(c.connected());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"this is not json", "bad_json"},
      {"[1,2,3]", "bad_json"},
      {R"({"cmd":"fly"})", "unknown_command"},
      {R"({"nocmd":true})", "bad_request"},
      {R"({"cmd":"get","id":5})", "bad_request"},
      {R"({"cmd":"capture","wait":"yes"})", "bad_request"},
      {R"({"cmd":"get","id":"../../etc"})", "bad_request"},
      {R"({"cmd":"get","id":"20990101-000000-000"})", "not_found"},
      {std::string(5000, 'x'), "too_long"},
  };
  for (const auto& [request, code] : cases) {
    SCOPED_TRACE(request.substr(0, 60));
    const json r = c.ask(request);
    ASSERT_TRUE(r.is_object()) << "no answer; log:\n" << b.log();
    EXPECT_FALSE(r.value("ok", true)) << r.dump();
    EXPECT_EQ(r.value("error", ""), code) << r.dump();
    EXPECT_FALSE(r.value("message", "").empty()) << "every error says why: " << r.dump();
    EXPECT_TRUE(c.ask(R"({"cmd":"status"})").value("ok", false)) << "the connection must stay usable";
  }
  EXPECT_EQ(b.stop(), 0);
}

TEST(Control, ThePeersPidAndUidAreLogged) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  Conn c(b.socket());
  ASSERT_TRUE(c.ask(R"({"cmd":"status"})").value("ok", false));
  const std::string want = "pid " + std::to_string(::getpid()) + " uid " + std::to_string(::getuid());
  EXPECT_NE(b.log().find(want), std::string::npos) << "SO_PEERCRED of this process (" << want << ") in:\n" << b.log();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Control, AnIdleClientIsToldAndClosed) {
  Booth b(Keys{{"control.idle_timeout_ms", "300"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  Conn c(b.socket());
  ASSERT_TRUE(c.connected());
  const json r = c.line(std::chrono::seconds(10));
  EXPECT_EQ(r.value("error", ""), "timeout") << r.dump();
  c.line(std::chrono::seconds(2));
  EXPECT_TRUE(c.eof()) << "the idle client must be closed";
  EXPECT_EQ(b.stop(), 0);
}

TEST(Control, ASocketPassedBySystemdIsServed) {
  Booth b;
  b.pass_listen_socket();
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  EXPECT_NE(b.log().find("the socket passed by systemd"), std::string::npos) << b.log();
  Conn c(b.socket());
  EXPECT_TRUE(c.ask(R"({"cmd":"status"})").value("ok", false)) << b.log();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Cli, ListGetAndTarOfARealScan) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const std::string cli = cli_bin().string() + " ";
  const std::string sock = " --socket " + b.socket().string();
  CommandResult r;
  for (int i = 0; i < 100; ++i) {  // not_ready (exit 1) until the ring has pairs
    r = run_command(cli + "capture --wait --json" + sock);
    if (r.rc == 0 || r.output.find("not_ready") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(r.rc, 0) << r.output << "\nlog:\n" << b.log();
  const std::string id = json::parse(r.output, nullptr, false).value("scan", "");
  ASSERT_FALSE(id.empty()) << r.output;

  r = run_command(cli + "list" + sock);
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find(id), std::string::npos) << r.output;
  r = run_command(cli + "get latest" + sock);
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find((b.scans() / id).string()), std::string::npos) << r.output;
  r = run_command(cli + "get latest --tar" + sock + " | tar -tf -");
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find("model.obj"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("scan.json"), std::string::npos) << r.output;
  r = run_command(cli + "get 20990101-000000-000" + sock);
  EXPECT_EQ(r.rc, 1) << "an unknown scan: " << r.output;
  EXPECT_EQ(b.stop(), 0);
  r = run_command(cli + "status" + sock);
  EXPECT_EQ(r.rc, 4) << "daemon stopped: unreachable: " << r.output;
}

TEST(Logging, EveryLineHasAPriorityAndAModulePrefixAndNoColour) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  ASSERT_TRUE(capture_wait(b).value("ok", false)) << b.log();
  ASSERT_TRUE(b.request(R"({"cmd":"fly"})").is_object());
  EXPECT_EQ(b.stop(), 0);
  const std::regex line_re("<[0-7]>[a-z][a-z0-9_-]*: .+");
  std::istringstream in(b.log());
  int lines = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    EXPECT_TRUE(std::regex_match(line, line_re)) << "not '<priority>module: text': " << line;
    EXPECT_EQ(line.find('\x1b'), std::string::npos) << "colour escape in a log that is not a tty: " << line;
  }
  EXPECT_GT(lines, 5) << b.log();
}

// Where the post-scan hook of the trigger test copies the scan.
const fs::path& hook_dir() {
  static boothscan::test::TempDir dir("hook");
  return dir.path();
}

TEST(Trigger, CountdownAndPostFramesKeptRecordingAndHook) {
  Booth b(Keys{{"trigger.countdown_s", "2"},
               {"trigger.post_frames", "4"},
               {"storage.keep_recording", "true"},
               {"storage.on_scan", "[\"/usr/bin/cp\", \"-r\", \"{path}\", \"" + hook_dir().string() + "\"]"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = capture_wait(b);
  ASSERT_TRUE(r.value("ok", false)) << r.dump() << "\nlog:\n" << b.log();
  const std::string id = r.value("scan", "");
  const std::string log = b.log();
  // The countdown is said, in order, before the scan is written.
  const auto two = log.find("trigger: 2\n"), one = log.find("trigger: 1\n"), written = log.find("written to");
  EXPECT_TRUE(two != std::string::npos && one != std::string::npos && two < one && one < written) << log;
  // Post-trigger frames: the kept recording's capture frame has 4 frames after it.
  const fs::path rec = b.scans() / id / "recording";
  const json meta = json::parse(read_file(rec / "recording.json"), nullptr, false);
  ASSERT_TRUE(meta.is_object()) << "no kept recording at " << rec;
  const auto& frames = meta["frames"];
  ASSERT_EQ(frames.size(), 10u) << "ring.capture_frames pairs kept";
  EXPECT_EQ(meta.value("capture_frame", -1), frames[frames.size() - 5].value("index", -2))
      << "capture frame with 4 post-trigger frames after it: " << meta.dump();
  // The kept recording re-runs offline.
  const CommandResult re = run_command(cli_bin().string() + " reconstruct " + rec.string() + " -o " +
                                       (b.dir() / "offline").string() + kReconstructThreadArgs);
  EXPECT_EQ(re.rc, 0) << re.output;
  // The hook ran with {id} substituted and its exit status was logged.
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < end && b.log().find("hook: finished") == std::string::npos)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_TRUE(fs::exists(hook_dir() / id / "scan.json")) << "the hook copies {path} into " << hook_dir() << "\n" << b.log();
  EXPECT_NE(b.log().find("exit 0"), std::string::npos) << b.log();
  EXPECT_EQ(b.stop(), 0);
}

}  // namespace
