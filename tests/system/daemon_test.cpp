// tests/system/daemon_test.cpp — the real boothscand, started as a process on
// a temporary state directory, replaying a small synthetic recording, spoken
// to over its real control socket. Every wait has a timeout, so a hung daemon
// fails a test instead of hanging it.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/temp_dir.h"
#include "tools/synth/writer.h"

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using Keys = std::map<std::string, std::string>;

namespace {

constexpr auto kStartTimeout = std::chrono::seconds(30);
constexpr auto kScanTimeout = std::chrono::seconds(60);
constexpr auto kStopTimeout = std::chrono::seconds(30);

fs::path build_dir() {
  // This binary is <build>/tests/system_tests.
  return fs::read_symlink("/proc/self/exe").parent_path().parent_path();
}
fs::path daemon_bin() { return build_dir() / "bin" / "boothscand"; }

// The recording every test replays: 160x120, one second at 30 fps.
const fs::path& recording() {
  static boothscan::test::TempDir dir("daemon-recording");
  static bool written = [] {
    boothscan::synth::SynthParams p;
    p.width = 160;
    p.height = 120;
    p.frames = 30;
    auto r = boothscan::synth::write_synth_recording(p, dir.path());
    if (!r) ADD_FAILURE() << "synth recording: " << r.error().message;
    return r.has_value();
  }();
  (void)written;
  return dir.path();
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class Booth {
 public:
  explicit Booth(Keys extra = Keys{}) : dir_("daemon") {
    socket_ = dir_ / "control.sock";
    std::map<std::string, std::string> keys = {
        {"replay.recording", "\"" + recording().string() + "\""},
        {"replay.realtime", "true"},
        {"camera.depth.backend", "\"replay\""},
        {"camera.color.backend", "\"replay\""},
        {"camera.depth.width", "160"},
        {"camera.depth.height", "120"},
        {"camera.color.width", "160"},
        {"camera.color.height", "120"},
        {"replay.loop", "true"},
        {"ring.frames", "20"},
        {"ring.capture_frames", "10"},
        {"core.limits.max_width", "320"},
        {"core.limits.max_height", "240"},
        {"core.limits.max_frames", "16"},
        {"storage.scans_dir", "\"" + (dir_ / "scans").string() + "\""},
        {"storage.state_dir", "\"" + (dir_ / "state").string() + "\""},
        {"storage.min_free_mb", "0"},
        {"control.socket", "\"" + socket_.string() + "\""},
        {"control.group", "\"\""},
        {"control.mode", "0o600"},
        {"daemon.reopen_interval_ms", "500"},
    };
    for (auto& [k, v] : extra) keys[k] = v;
    write_config(keys);
  }
  ~Booth() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (notify_fd_ >= 0) ::close(notify_fd_);
  }

  const fs::path& dir() const { return dir_.path(); }
  fs::path scans() const { return dir_ / "scans"; }
  fs::path config_path() const { return dir_ / "boothscan.toml"; }
  fs::path log_path() const { return dir_ / "boothscand.log"; }
  std::string log() const { return read_file(log_path()); }
  pid_t pid() const { return pid_; }

  // Writes the config as one TOML table per section (keys "a.b.c" -> [a.b] c).
  void write_config(const std::map<std::string, std::string>& keys) {
    std::map<std::string, std::vector<std::string>> tables;
    for (auto& [k, v] : keys) {
      const auto dot = k.rfind('.');
      tables[k.substr(0, dot)].push_back(k.substr(dot + 1) + " = " + v);
    }
    std::ofstream out(config_path());
    for (auto& [t, lines] : tables) {
      out << "[" << t << "]\n";
      for (auto& l : lines) out << l << "\n";
    }
    out.close();
    fs::permissions(config_path(), fs::perms::owner_read | fs::perms::owner_write);
  }

  // A NOTIFY_SOCKET for the next start().
  fs::path listen_notify() {
    notify_path_ = dir_ / "notify.sock";
    notify_fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, notify_path_.c_str(), sizeof a.sun_path - 1);
    EXPECT_EQ(::bind(notify_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << std::strerror(errno);
    return notify_path_;
  }
  // Datagrams received so far (each split into its lines).
  std::vector<std::string> notifications(std::chrono::milliseconds wait) {
    const auto end = Clock::now() + wait;
    while (Clock::now() < end) {
      pollfd p{notify_fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(notify_fd_, buf, sizeof buf, 0);
      if (n <= 0) continue;
      std::stringstream s(std::string(buf, static_cast<std::size_t>(n)));
      for (std::string line; std::getline(s, line);) notes_.push_back(line);
    }
    return notes_;
  }

  void start(std::vector<std::string> args = {}, std::int64_t watchdog_usec = 0) {
    std::vector<std::string> argv = {daemon_bin().string(), "--config", config_path().string()};
    for (auto& a : args) argv.push_back(a);
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      const int log = ::open(log_path().c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
      ::dup2(log, 2);
      ::dup2(log, 1);
      if (!notify_path_.empty()) ::setenv("NOTIFY_SOCKET", notify_path_.c_str(), 1);
      else ::unsetenv("NOTIFY_SOCKET");
      ::unsetenv("LISTEN_FDS");
      ::unsetenv("LISTEN_PID");
      if (watchdog_usec > 0) {
        ::setenv("WATCHDOG_USEC", std::to_string(watchdog_usec).c_str(), 1);
        ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
      }
      std::vector<char*> cargv;
      for (auto& a : argv) cargv.push_back(a.data());
      cargv.push_back(nullptr);
      ::execv(cargv[0], cargv.data());
      ::_exit(127);
    }
  }

  // Starts and waits until status says ready.
  void start_ready(std::vector<std::string> args = {}, std::int64_t watchdog_usec = 0) {
    start(std::move(args), watchdog_usec);
    const auto end = Clock::now() + kStartTimeout;
    while (Clock::now() < end) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        FAIL() << "boothscand exited during start-up (status " << status << "); log:\n" << log();
      }
      auto s = request(R"({"cmd":"status"})", std::chrono::milliseconds(1000));
      if (!s.is_null() && s.value("state", "") == "ready") return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    FAIL() << "boothscand not ready within " << kStartTimeout.count() << " s; log:\n" << log();
  }

  // One request on a fresh connection; null on any failure (connect, timeout, bad JSON).
  json request(const std::string& line, std::chrono::milliseconds timeout = std::chrono::seconds(60)) const {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket_.c_str(), sizeof a.sun_path - 1);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      return nullptr;
    }
    const std::string out = line + "\n";
    if (::send(fd, out.data(), out.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(out.size())) {
      ::close(fd);
      return nullptr;
    }
    std::string in;
    const auto end = Clock::now() + timeout;
    while (in.find('\n') == std::string::npos && Clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      in.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    if (in.find('\n') == std::string::npos) return nullptr;
    return json::parse(in.substr(0, in.find('\n')), nullptr, false);
  }

  // Signals the daemon and waits for its exit; returns the exit code, or -1 on timeout/abnormal exit.
  int stop(int sig = SIGTERM) {
    ::kill(pid_, sig);
    const auto end = Clock::now() + kStopTimeout;
    while (Clock::now() < end) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }

  // Waits until the daemon exits by itself; exit code, or -1 on timeout.
  int wait_exit(std::chrono::seconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }

  // Complete scan directories, *.partial and the latest link's target.
  std::vector<std::string> entries(const std::string& suffix) const {
    std::vector<std::string> out;
    std::error_code ec;
    for (auto& e : fs::directory_iterator(scans(), ec)) {
      const std::string name = e.path().filename().string();
      if (suffix.empty() ? (e.is_directory() && !e.is_symlink() && name.find('.') == std::string::npos)
                         : name.size() > suffix.size() && name.ends_with(suffix))
        out.push_back(name);
    }
    return out;
  }

 private:
  boothscan::test::TempDir dir_;
  fs::path socket_;
  fs::path notify_path_;
  int notify_fd_ = -1;
  std::vector<std::string> notes_;
  pid_t pid_ = -1;
};

// A capture that waits for its scan. `not_ready` is a legitimate answer while
// the ring has no frame pairs (just after start, or refilling after a freeze):
// retry it until kScanTimeout, as an operator would.
json capture_wait(Booth& b) {
  const auto end = Clock::now() + kScanTimeout;
  for (;;) {
    json r = b.request(R"({"cmd":"capture","wait":true})", kScanTimeout);
    if (r.value("error", "") != "not_ready" || Clock::now() > end) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// ---------------------------------------------------------------- tests

TEST(Daemon, CaptureBySocketWritesACompleteScanAndLatest) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = capture_wait(b);
  ASSERT_TRUE(r.is_object()) << "no answer to capture; log:\n" << b.log();
  ASSERT_TRUE(r.value("ok", false)) << "capture failed: " << r.dump() << "\nlog:\n" << b.log();
  const fs::path path = r.value("path", "");
  EXPECT_TRUE(fs::exists(path / "model.obj")) << path << " has no model.obj";
  EXPECT_TRUE(fs::exists(path / "scan.json")) << path << " has no scan.json";
  const json meta = json::parse(read_file(path / "scan.json"), nullptr, false);
  EXPECT_EQ(meta.value("id", ""), r.value("scan", "")) << "scan.json id vs the reply's scan id";
  EXPECT_EQ(fs::read_symlink(b.scans() / "latest").string(), r.value("scan", "")) << "latest must name the new scan";
  EXPECT_TRUE(r["timings_ms"].contains("filter")) << r.dump();
  EXPECT_EQ(b.stop(), 0) << b.log();
}

TEST(Daemon, Sigusr1TriggersAScan) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  ::kill(b.pid(), SIGUSR1);
  const auto end = Clock::now() + kScanTimeout;
  json s;
  while (Clock::now() < end) {
    s = b.request(R"({"cmd":"status"})");
    if (s.is_object() && s.value("scans", 0) >= 1 && s.value("state", "") == "ready") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(s.value("scans", 0), 1) << "expected one scan after SIGUSR1, status " << s.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(b.entries("").size(), 1u);
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, SecondTriggerDuringAScanIsBusyWithAReason) {
  // A one-second countdown keeps the first scan in progress for certain.
  Booth b(Keys{{"trigger.countdown_s", "1"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json first = b.request(R"({"cmd":"capture"})");
  ASSERT_TRUE(first.value("ok", false)) << first.dump() << "\nlog:\n" << b.log();
  EXPECT_TRUE(first.value("accepted", false)) << first.dump();
  const json status = b.request(R"({"cmd":"status"})");
  EXPECT_TRUE(status.value("busy", false)) << "status during the countdown: " << status.dump();
  EXPECT_EQ(status.value("state", ""), "capturing") << status.dump();
  const json second = b.request(R"({"cmd":"capture"})");
  EXPECT_FALSE(second.value("ok", true)) << "second trigger: " << second.dump();
  EXPECT_EQ(second.value("error", ""), "busy") << second.dump();
  EXPECT_NE(second.value("message", "").find(first.value("scan", "?")), std::string::npos)
      << "the busy message should name the scan in progress: " << second.dump();
  // The busy state covers reconstructing/writing too: poll until it ends, seeing a worker state on the way or not.
  std::string current = first.value("scan", "");
  std::set<std::string> seen;
  const auto end = Clock::now() + kScanTimeout;
  while (Clock::now() < end) {
    const json s = b.request(R"({"cmd":"status"})");
    seen.insert(s.value("state", ""));
    if (s.value("state", "") == "ready") break;
    if (s.value("busy", false)) {
      const json again = b.request(R"({"cmd":"capture"})");
      if (again.value("ok", false)) {
        // The scan can finish between the status answer and this trigger;
        // then the trigger is rightly accepted — and the earlier scan must be
        // complete by now.
        const json done = b.request(R"({"cmd":"get","id":")" + current + R"("})");
        EXPECT_TRUE(done.value("ok", false))
            << "a trigger was accepted while scan " << current << " was not complete: " << done.dump();
        current = again.value("scan", current);
      } else {
        EXPECT_EQ(again.value("error", ""), "busy") << "trigger in state " << s.value("state", "") << ": "
                                                    << again.dump();
      }
    }
  }
  EXPECT_TRUE(seen.count("ready")) << "the scan never finished; log:\n" << b.log();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, StatusReportsStateBackgroundScansAndVersion) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json s = b.request(R"({"cmd":"status"})");
  EXPECT_EQ(s.value("state", ""), "ready") << s.dump();
  EXPECT_FALSE(s.value("busy", true)) << s.dump();
  ASSERT_TRUE(s.contains("background")) << s.dump();
  EXPECT_FALSE(s["background"].value("set", true)) << "a fresh state dir has no background: " << s.dump();
  EXPECT_EQ(s.value("scans", -1), 0) << s.dump();
  EXPECT_TRUE(s["last_scan"].is_null()) << s.dump();
  EXPECT_FALSE(s.value("version", "").empty()) << s.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, SigtermDuringScanLeavesNoPartialScan) {
  for (const char* grace : {"0", "10000"}) {
    SCOPED_TRACE(std::string("daemon.shutdown_grace_ms = ") + grace);
    Booth b(Keys{{"daemon.shutdown_grace_ms", grace}});
    ASSERT_NO_FATAL_FAILURE(b.start_ready());
    const json r = b.request(R"({"cmd":"capture"})");
    ASSERT_TRUE(r.value("ok", false)) << r.dump();
    EXPECT_EQ(b.stop(SIGTERM), 0) << "exit code after SIGTERM during a scan; log:\n" << b.log();
    EXPECT_TRUE(b.entries(".partial").empty()) << "a .partial directory was left behind";
    std::error_code ec;
    if (fs::is_symlink(b.scans() / "latest", ec)) {
      EXPECT_TRUE(fs::is_directory(b.scans() / "latest")) << "latest dangles";
    }
    for (auto& id : b.entries("")) EXPECT_TRUE(fs::exists(b.scans() / id / "scan.json")) << id << " is incomplete";
  }
}

TEST(Daemon, SighupWithABadConfigKeepsTheOldOne) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  {
    std::ofstream out(b.config_path(), std::ios::app);
    out << "[ring]\nframes = 0\n";  // invalid (and a duplicate table)
  }
  ::kill(b.pid(), SIGHUP);
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < end && b.log().find("keeping the running configuration") == std::string::npos)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NE(b.log().find("keeping the running configuration"), std::string::npos) << b.log();
  const json s = b.request(R"({"cmd":"status"})");
  EXPECT_EQ(s.value("state", ""), "ready") << "after a bad reload: " << s.dump();
  const json r = capture_wait(b);
  EXPECT_TRUE(r.value("ok", false)) << "capture after a bad reload: " << r.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, NotifiesReadyWatchdogAndStopping) {
  Booth b;
  b.listen_notify();
  ASSERT_NO_FATAL_FAILURE(b.start_ready({}, 200'000));
  auto notes = b.notifications(std::chrono::milliseconds(600));
  auto has = [&](const std::string& s) { return std::find(notes.begin(), notes.end(), s) != notes.end(); };
  EXPECT_TRUE(has("READY=1")) << "no READY=1 on NOTIFY_SOCKET";
  EXPECT_TRUE(has("WATCHDOG=1")) << "no WATCHDOG=1 within 0.6 s at WATCHDOG_USEC = 200 ms";
  EXPECT_TRUE(std::any_of(notes.begin(), notes.end(), [](auto& n) { return n.starts_with("STATUS=ready"); }));
  EXPECT_EQ(b.stop(), 0);
  notes = b.notifications(std::chrono::milliseconds(100));
  EXPECT_TRUE(has("STOPPING=1")) << "no STOPPING=1 after SIGTERM";
}

TEST(Daemon, RetentionKeepsExactlyKeepLast) {
  Booth b(Keys{{"storage.keep_last", "2"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) {
    const json r = capture_wait(b);
    ASSERT_TRUE(r.value("ok", false)) << "capture " << i << ": " << r.dump();
    ids.push_back(r.value("scan", ""));
  }
  auto kept = b.entries("");
  std::sort(kept.begin(), kept.end());
  EXPECT_EQ(kept, (std::vector<std::string>{ids[2], ids[3]})) << "keep_last = 2 keeps the two newest";
  const json list = b.request(R"({"cmd":"list"})");
  EXPECT_EQ(list["scans"].size(), 2u) << list.dump();
  EXPECT_EQ(b.request(R"({"cmd":"status"})").value("scans", -1), 2);
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, CalibrateSetsABackgroundThatSurvivesARestart) {
  Booth b;
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  const json r = b.request(R"({"cmd":"calibrate"})", std::chrono::seconds(20));
  ASSERT_TRUE(r.value("ok", false)) << r.dump() << "\nlog:\n" << b.log();
  EXPECT_GT(r["background"].value("frames", 0), 0) << r.dump();
  EXPECT_TRUE(fs::exists(b.dir() / "state" / "background.png"));
  json s = b.request(R"({"cmd":"status"})");
  EXPECT_TRUE(s["background"].value("set", false)) << s.dump();
  EXPECT_GE(s["background"].value("age_s", -1.0), 0.0) << s.dump();
  EXPECT_EQ(b.stop(), 0);
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  s = b.request(R"({"cmd":"status"})");
  EXPECT_TRUE(s["background"].value("set", false)) << "background not loaded at start: " << s.dump();
  EXPECT_EQ(b.stop(), 0);
}

TEST(Daemon, RefusesAConfigFileOthersMayWrite) {
  Booth b;
  fs::permissions(b.config_path(), fs::perms::group_write | fs::perms::others_write, fs::perm_options::add);
  b.start();
  EXPECT_EQ(b.wait_exit(std::chrono::seconds(10)), 3) << b.log();
  EXPECT_NE(b.log().find("chmod go-w"), std::string::npos) << b.log();
}

TEST(Daemon, CheckConfigPrintsTheEffectiveConfigOrFails) {
  Booth b;
  const std::string cmd = daemon_bin().string() + " --check-config " + b.config_path().string() +
                          " --set ring.frames=25 > " + (b.dir() / "out").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(cmd.c_str())), 0) << read_file(b.dir() / "out");
  EXPECT_NE(read_file(b.dir() / "out").find("frames = 25"), std::string::npos) << read_file(b.dir() / "out");
  const std::string bad = daemon_bin().string() + " --check-config " + b.config_path().string() +
                          " --set ring.frames=0 > " + (b.dir() / "out").string() + " 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), 1) << read_file(b.dir() / "out");
  EXPECT_NE(read_file(b.dir() / "out").find("ring.frames"), std::string::npos) << read_file(b.dir() / "out");
}

}  // namespace
