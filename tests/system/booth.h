// tests/system/booth.h — the system tests' harness: the real boothscand
// started as a process on a temporary state directory, replaying a small
// synthetic recording, spoken to over its real control socket (and with the
// real CLI). Every wait has a timeout, so a hung daemon fails a test instead
// of hanging it.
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
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/temp_dir.h"
#include "tools/synth/writer.h"

namespace boothscan::system_test {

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

// False under ThreadSanitizer: libtbb and OpenCV are not instrumented, so
// TSan cannot see their synchronisation and reports OpenCV's own buffers
// handed between TBB workers as races. The programs the tests start then run
// OpenCV on the calling thread (daemon.reconstruct_threads = 0, --threads 0).
#if defined(__SANITIZE_THREAD__)
inline constexpr bool kOpenCvPoolAllowed = false;
#else
inline constexpr bool kOpenCvPoolAllowed = true;
#endif
// Arguments for a `boothscan reconstruct` a test runs through a shell.
inline constexpr const char* kReconstructThreadArgs = kOpenCvPoolAllowed ? "" : " --threads 0";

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
#if defined(__SANITIZE_THREAD__)
    // ThreadSanitizer slows the replay and the daemon's threads several
    // times over, so the newest frame pair at a freeze is often older than
    // the production limits (400 ms / 1 s) with no camera fault at all; the
    // faults themselves are still reported by the stall and loss checks.
    keys["ring.warn_age_ms"] = "5000";
    keys["ring.max_age_ms"] = "10000";
#endif
    // With the reconstruction on the worker thread alone, every thread TSan
    // watches is one of ours (kOpenCvPoolAllowed).
    if (!kOpenCvPoolAllowed) keys["daemon.reconstruct_threads"] = "0";
    for (auto& [k, v] : extra) keys[k] = v;
    // A test may move the scans elsewhere (e.g. onto a tiny filesystem).
    const std::string& scans = keys["storage.scans_dir"];
    scans_ = scans.size() >= 2 && scans.front() == '"' ? scans.substr(1, scans.size() - 2) : scans;
    write_config(keys);
  }
  ~Booth() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (notify_fd_ >= 0) ::close(notify_fd_);
    if (listen_fd_ >= 0) ::close(listen_fd_);
  }

  const fs::path& dir() const { return dir_.path(); }
  const fs::path& socket() const { return socket_; }
  const fs::path& scans() const { return scans_; }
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

  // A listening socket at control.socket, passed to the next start() as
  // systemd's socket activation passes one (LISTEN_FDS=1, fd 3).
  void pass_listen_socket() {
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket_.c_str(), sizeof a.sun_path - 1);
    EXPECT_EQ(::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0) << std::strerror(errno);
    EXPECT_EQ(::listen(listen_fd_, 16), 0) << std::strerror(errno);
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
      ::unsetenv("BOOTHSCAN_TEST_STORE_FAULT");
      for (auto& [k, v] : env_) ::setenv(k.c_str(), v.c_str(), 1);
      if (listen_fd_ >= 0) {  // socket activation: the listening socket as fd 3 (SD_LISTEN_FDS_START)
        if (listen_fd_ != 3) ::dup2(listen_fd_, 3);
        ::fcntl(3, F_SETFD, 0);
        ::setenv("LISTEN_FDS", "1", 1);
        ::setenv("LISTEN_PID", std::to_string(::getpid()).c_str(), 1);
      }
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
    // A daemon that refuses the peer answers at once and closes: the send may
    // then fail (EPIPE) while the answer already waits to be read.
    (void)::send(fd, out.data(), out.size(), MSG_NOSIGNAL);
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
  fs::path scans_;
  std::map<std::string, std::string> env_;
  fs::path notify_path_;
  int notify_fd_ = -1;
  int listen_fd_ = -1;
  std::vector<std::string> notes_;
  pid_t pid_ = -1;
};

// A capture that waits for its scan. `not_ready` is a legitimate answer while
// the ring has no frame pairs (just after start, or refilling after a freeze):
// retry it until kScanTimeout, as an operator would.
inline json capture_wait(Booth& b) {
  const auto end = Clock::now() + kScanTimeout;
  for (;;) {
    json r = b.request(R"({"cmd":"capture","wait":true})", kScanTimeout);
    if (!r.is_object() || r.value("error", "") != "not_ready" || Clock::now() > end) return r;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}


inline fs::path cli_bin() { return build_dir() / "bin" / "boothscan"; }

struct CommandResult {
  int rc = -1;         // exit code, -1 when killed (e.g. by the timeout)
  std::string output;  // stdout and stderr
};

// Runs `command` (a shell command line) under `timeout`, stdout and stderr captured.
inline CommandResult run_command(const std::string& command, int timeout_s = 120) {
  CommandResult r;
  const std::string line = "timeout " + std::to_string(timeout_s) + " " + command + " 2>&1";
  FILE* p = ::popen(line.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Polls status until its state is `state` (true) or `timeout` passes (false).
inline bool wait_for_state(const Booth& b, const std::string& state, std::chrono::milliseconds timeout,
                           json* last = nullptr) {
  const auto end = Clock::now() + timeout;
  json s;
  while (Clock::now() < end) {
    s = b.request(R"({"cmd":"status"})", std::chrono::milliseconds(2000));
    if (s.is_object() && s.value("state", "") == state) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (last) *last = s;
  return s.is_object() && s.value("state", "") == state;
}

// How often `needle` occurs in `haystack`.
inline int count_of(const std::string& haystack, const std::string& needle) {
  int n = 0;
  for (auto at = haystack.find(needle); at != std::string::npos; at = haystack.find(needle, at + needle.size())) ++n;
  return n;
}

}  // namespace boothscan::system_test
