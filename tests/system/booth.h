// tests/system/booth.h — a real boothscand started as a process on a
// temporary state directory, replaying a small synthetic recording, spoken to
// over its real control socket (shared by the system tests). Every wait has a
// timeout, so a hung daemon fails a test instead of hanging it.
#pragma once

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

namespace boothscan::test::booth {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using Keys = std::map<std::string, std::string>;

constexpr auto kStartTimeout = std::chrono::seconds(30);
constexpr auto kScanTimeout = std::chrono::seconds(60);
constexpr auto kStopTimeout = std::chrono::seconds(30);

inline fs::path build_dir() {
  // This binary is <build>/tests/system_tests.
  return fs::read_symlink("/proc/self/exe").parent_path().parent_path();
}
inline fs::path daemon_bin() { return build_dir() / "bin" / "boothscand"; }

// The recording every test replays: 160x120, one second at 30 fps.
inline const fs::path& recording() {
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

inline std::string read_file(const fs::path& p) {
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
      ::unsetenv("BOOTHSCAN_TEST_STORE_FAULT");
      for (auto& [k, v] : env_) ::setenv(k.c_str(), v.c_str(), 1);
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

  // An environment variable for the next start()s ("" removes it again).
  void set_env(const std::string& name, const std::string& value) {
    if (value.empty()) env_.erase(name);
    else env_[name] = value;
  }

  // SIGKILL (a power cut, as far as the store can tell) and reap.
  void kill_now() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

  // True while the daemon process has not exited (reaps it when it has);
  // `signal` gets the terminating signal of a reaped daemon, 0 for an exit.
  bool alive(int* signal = nullptr) {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) != pid_) return true;
    pid_ = -1;
    if (signal) *signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
    return false;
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
  std::map<std::string, std::string> env_;
  pid_t pid_ = -1;
};

// A capture that waits for its scan. `not_ready` is a legitimate answer while
// the ring has no frame pairs (just after start, or refilling after a freeze):
// retry it until kScanTimeout, as an operator would.
inline json capture_wait(Booth& b) {
  const auto end = Clock::now() + kScanTimeout;
  for (;;) {
    json r = b.request(R"({"cmd":"capture","wait":true})", kScanTimeout);
    if (r.value("error", "") != "not_ready" || Clock::now() > end) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

}  // namespace boothscan::test::booth
