// tests/bench/daemon_bench — figures of the real boothscand on the demo
// recording (printed, not asserted):
//   trigger-to-scan-complete latency, median/min/max of the first L captures
//   (the daemon's own trigger_to_scan, and the client's round trip);
//   the daemon's resident memory after L and after N captures, and its peak.
//
// usage: daemon_bench [--captures N] [--latency L] [--recording DIR]
// Defaults: N = 500, L = 50, DIR = <build>/demo-recording (written with
// `boothscan synth --scenario arm-across --seed 1` when missing, as make demo
// does). The daemon runs config/boothscan.toml (replay at the recording's
// timestamps, looping) with state, scans and socket in a temporary
// directory and storage.keep_last = 5, so N scans do not fill the disk.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/temp_dir.h"

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

fs::path build_dir() { return fs::read_symlink("/proc/self/exe").parent_path().parent_path(); }

// One request on a fresh connection; null on any failure.
json request(const fs::path& socket, const std::string& line, int timeout_ms) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, socket.c_str(), sizeof a.sun_path - 1);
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
  const auto end = Clock::now() + std::chrono::milliseconds(timeout_ms);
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

// A field of /proc/PID/status in KiB ("VmRSS", "VmHWM"), or -1.
long status_kib(pid_t pid, const char* field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(std::string(field) + ":", 0) == 0) return std::atol(line.c_str() + std::strlen(field) + 1);
  return -1;
}

struct Stats {
  double median = 0, min = 0, max = 0;
};
Stats stats_of(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.median = v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  int captures = 500, latency_runs = 50;
  fs::path recording = build_dir() / "demo-recording";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--captures" && i + 1 < argc) captures = std::atoi(argv[++i]);
    else if (a == "--latency" && i + 1 < argc) latency_runs = std::atoi(argv[++i]);
    else if (a == "--recording" && i + 1 < argc) recording = argv[++i];
    else {
      std::fprintf(stderr, "usage: daemon_bench [--captures N] [--latency L] [--recording DIR]\n");
      return 2;
    }
  }
  latency_runs = std::max(1, std::min(latency_runs, captures));
  const fs::path bin = build_dir() / "bin";
  const fs::path repo = build_dir().parent_path();
  if (!fs::exists(recording / "recording.json")) {
    const std::string synth = (bin / "boothscan").string() + " synth --scenario arm-across --seed 1 -o " +
                              recording.string() + " > /dev/null";
    std::printf("daemon_bench: writing the demo recording: %s\n", synth.c_str());
    if (std::system(synth.c_str()) != 0) return 1;
  }
  boothscan::test::TempDir dir("daemon-bench");
  const fs::path config = dir / "boothscan.toml";
  fs::copy_file(repo / "config" / "boothscan.toml", config);
  fs::permissions(config, fs::perms::owner_read | fs::perms::owner_write);
  const fs::path socket = dir / "control.sock";
  const std::vector<std::string> sets = {
      "replay.recording=\"" + fs::absolute(recording).string() + "\"",
      "storage.scans_dir=\"" + (dir / "scans").string() + "\"",
      "storage.state_dir=\"" + dir.path().string() + "\"",
      "storage.keep_last=5",
      "control.socket=\"" + socket.string() + "\"",
      "control.group=\"\"",
      "logging.level=\"warning\"",
  };
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int log = ::open((dir / "boothscand.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
    ::dup2(log, 2);
    ::unsetenv("NOTIFY_SOCKET");
    std::vector<std::string> args = {(bin / "boothscand").string(), "--config", config.string()};
    for (const auto& s : sets) {
      args.push_back("--set");
      args.push_back(s);
    }
    std::vector<char*> cargs;
    for (auto& s : args) cargs.push_back(s.data());
    cargs.push_back(nullptr);
    ::execv(cargs[0], cargs.data());
    ::_exit(127);
  }
  auto fail = [&](const std::string& why) {
    std::fprintf(stderr, "daemon_bench: %s; daemon log %s\n", why.c_str(), (dir / "boothscand.log").c_str());
    std::ifstream in(dir / "boothscand.log");
    std::fprintf(stderr, "%s", std::string(std::istreambuf_iterator<char>(in), {}).c_str());
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    return 1;
  };
  const auto ready_by = Clock::now() + std::chrono::seconds(60);
  for (;;) {
    const json s = request(socket, R"({"cmd":"status"})", 1000);
    if (s.is_object() && s.value("state", "") == "ready") break;
    if (Clock::now() > ready_by) return fail("not ready within 60 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));  // a full ring, as at a booth
  const long rss_ready = status_kib(pid, "VmRSS");

  std::vector<double> daemon_ms, client_ms;
  long rss_at_latency = -1;
  const auto t_start = Clock::now();
  for (int i = 0; i < captures; ++i) {
    json r;
    Clock::time_point sent;
    for (;;) {  // not_ready: the ring is refilling after the last freeze
      sent = Clock::now();
      r = request(socket, R"({"cmd":"capture","wait":true})", 120000);
      if (!r.is_object() || r.value("error", "") != "not_ready") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const double round_trip = std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
    if (!r.is_object() || !r.value("ok", false))
      return fail("capture " + std::to_string(i + 1) + " failed: " + (r.is_object() ? r.dump() : "no answer"));
    if (i < latency_runs) {
      daemon_ms.push_back(r["timings_ms"].value("trigger_to_scan", 0.0));
      client_ms.push_back(round_trip);
    }
    if (i + 1 == latency_runs) rss_at_latency = status_kib(pid, "VmRSS");
    if ((i + 1) % 100 == 0) std::fprintf(stderr, "daemon_bench: %d captures\n", i + 1);
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  const long rss_end = status_kib(pid, "VmRSS");
  const long hwm = status_kib(pid, "VmHWM");
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);

  const Stats d = stats_of(daemon_ms), c = stats_of(client_ms);
  std::printf("daemon_bench: %d captures of %s in %.1f s (640x480, ring.capture_frames from config/boothscan.toml)\n",
              captures, recording.c_str(), wall_s);
  std::printf("trigger to scan complete, first %d: median %.1f ms, min %.1f, max %.1f (daemon's trigger_to_scan)\n",
              latency_runs, d.median, d.min, d.max);
  std::printf("capture --wait round trip, first %d: median %.1f ms, min %.1f, max %.1f\n", latency_runs, c.median,
              c.min, c.max);
  std::printf("RSS: ready %ld KiB, after %d captures %ld KiB, after %d captures %ld KiB (%+ld KiB), peak %ld KiB\n",
              rss_ready, latency_runs, rss_at_latency, captures, rss_end, rss_end - rss_at_latency, hwm);
  std::printf("daemon exit: %d\n", WIFEXITED(status) ? WEXITSTATUS(status) : -1);
  return 0;
}
