// tests/vm_guest/daemon_test.cpp — the real boothscand on real kernel
// devices: vivid as the depth ('Y16 ') and colour (YUYV) cameras, a gpio-sim
// line as the button and another as the LED; status asked with the real
// `boothscan` CLI over the control socket.
//
// vivid's depth stand-in shows its test pattern, not a person: a press must
// give either a complete scan or a failed-scan record (<id>.failed.json)
// saying why — never nothing. Unbinding vivid's platform device removes both
// cameras under the streaming daemon (the path of a USB unplug): the daemon
// must say `degraded`, and once the device is bound again, `ready`.
//
// The daemon opens the cameras through symlinks in its scratch directory, as
// a booth uses /dev/v4l/by-id links: when the rebound device gets other node
// numbers the test moves the links, as udev would.
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "tests/vm_guest/guest_devices.h"

namespace {

using namespace boothscan;
using vm_guest::read_text;
using vm_guest::sleep_ms;
using vm_guest::write_text;
namespace fs = std::filesystem;

constexpr const char* kSimConfig = "/sys/kernel/config/gpio-sim/boothscand";
constexpr const char* kSimLabel = "boothscand-sim";
constexpr const char* kVividDriver = "/sys/bus/platform/drivers/vivid";

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class DaemonOnVivid : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_FALSE(dir_.path().empty()) << "mkdtemp failed";
    // gpio-sim: one bank, line 0 "button", line 1 "led".
    const std::string c = kSimConfig;
    ASSERT_EQ(::access("/sys/kernel/config/gpio-sim", F_OK), 0) << "gpio-sim not loaded (run through tests/vm/run.sh)";
    for (const std::string& d : {c, c + "/bank0", c + "/bank0/line0", c + "/bank0/line1"})
      ASSERT_EQ(::mkdir(d.c_str(), 0755), 0) << d << ": " << std::strerror(errno);
    sim_made_ = true;
    for (const auto& [file, value] : {std::pair<std::string, std::string>{c + "/bank0/num_lines", "2"},
                                      {c + "/bank0/label", kSimLabel},
                                      {c + "/bank0/line0/name", "button"},
                                      {c + "/bank0/line1/name", "led"},
                                      {c + "/live", "1"}})
      ASSERT_EQ(write_text(file, value), "");
    const auto dev = read_text(c + "/dev_name");
    const auto chip = read_text(c + "/bank0/chip_name");
    ASSERT_TRUE(dev && chip);
    sim_ = "/sys/devices/platform/" + *dev + "/" + *chip;
    // The line idles high (released, pull-up), as a button to ground does.
    ASSERT_EQ(write_text(sim_ + "/sim_gpio0/pull", "pull-up"), "");
    ASSERT_TRUE(link_cameras());
  }
  void TearDown() override {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    write_text(std::string(kVividDriver) + "/bind", "vivid.0");  // in case a failure left it unbound
    if (!sim_made_) return;
    const std::string c = kSimConfig;
    write_text(c + "/live", "0");
    for (const std::string& d : {c + "/bank0/line1", c + "/bank0/line0", c + "/bank0", c}) ::rmdir(d.c_str());
  }

  // (Re)points depth and colour links at vivid's current nodes.
  bool link_cameras() {
    for (const auto& [link, name] : {std::pair<const char*, const char*>{"depth-video", "vivid-000-vid-cap"},
                                     {"colour-video", "vivid-001-vid-cap"}}) {
      const std::string node = vm_guest::video_node_named(name);
      if (node.empty()) return false;
      std::error_code ec;
      fs::remove(dir_.path() / link, ec);
      fs::create_symlink(node, dir_.path() / link, ec);
      if (ec) return false;
    }
    return true;
  }

  void start() {
    const fs::path d = dir_.path();
    const std::string extra =
        "[trigger]\ngpio_chip = \"" + std::string(kSimLabel) + "\"\ngpio_line = \"button\"\nled_chip = \"" +
        kSimLabel + "\"\nled_line = \"led\"\n"
        "[ring]\nframes = 4\ncapture_frames = 2\n"
        "[storage]\nscans_dir = \"" + (d / "scans").string() + "\"\nstate_dir = \"" + (d / "state").string() +
        "\"\nmin_free_mb = 0\n"
        "[control]\nsocket = \"" + socket().string() + "\"\ngroup = \"\"\nmode = 0o600\n"
        "[daemon]\nreopen_interval_ms = 500\n";
    ASSERT_TRUE(vm_guest::write_private_file(d / "boothscan.toml",
                                             vm_guest::vivid_config((d / "depth-video").string(),
                                                                    (d / "colour-video").string(), "Y16", extra)));
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      const int log = ::open((d / "boothscand.log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
      ::dup2(log, 1);
      ::dup2(log, 2);
      ::unsetenv("NOTIFY_SOCKET");
      const std::string bin = (vm_guest::bin_dir() / "boothscand").string();
      ::execl(bin.c_str(), bin.c_str(), "--config", (d / "boothscan.toml").c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }

  // SIGTERM, then the daemon must exit 0 within 30 s.
  void stop_expecting_exit_zero() {
    ASSERT_GT(pid_, 0) << "boothscand exited; log:\n" << log();
    ::kill(pid_, SIGTERM);
    int wstatus = 0;
    for (int i = 0; i < 300 && ::waitpid(pid_, &wstatus, WNOHANG) != pid_; ++i) sleep_ms(100);
    pid_ = -1;
    EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "exit after SIGTERM; log:\n" << log();
  }

  fs::path socket() const { return dir_.path() / "control.sock"; }
  std::string log() const { return read_all(dir_.path() / "boothscand.log"); }

  // `boothscan status --json` through the real CLI; null when it fails.
  nlohmann::json status() const {
    int rc = 0;
    const std::string out = vm_guest::run_command(
        (vm_guest::bin_dir() / "boothscan").string() + " status --json --socket " + socket().string(), 30, &rc);
    auto j = nlohmann::json::parse(out, nullptr, false);
    return j.is_discarded() ? nlohmann::json() : j;
  }

  // Waits until status says `state`; the last status seen in *last.
  bool wait_state(const std::string& state, int timeout_s, nlohmann::json* last) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      *last = status();
      if (last->is_object() && last->value("state", "") == state) return true;
      int wstatus = 0;
      if (::waitpid(pid_, &wstatus, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
      }
      sleep_ms(250);
    }
    return false;
  }

  // Complete scans and failed-scan records in the scans directory.
  std::pair<std::vector<std::string>, std::vector<std::string>> outcomes() const {
    std::vector<std::string> complete, failed;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir_.path() / "scans", ec)) {
      const std::string name = e.path().filename().string();
      if (name.ends_with(".failed.json")) failed.push_back(name);
      else if (e.is_directory() && !e.is_symlink() && name.find('.') == std::string::npos) complete.push_back(name);
    }
    return {complete, failed};
  }

  vm_guest::ScratchDir dir_{"daemon"};
  std::string sim_;
  bool sim_made_ = false;
  pid_t pid_ = -1;
};

TEST_F(DaemonOnVivid, APressGivesAScanOrAFailedRecordAndUnbindingGoesDegradedAndBack) {
  ASSERT_NO_FATAL_FAILURE(start());
  nlohmann::json s;
  ASSERT_TRUE(wait_state("ready", 120, &s)) << "not ready; last status " << s.dump() << "\nlog:\n" << log();
  // LED: Ready is steady on.
  sleep_ms(300);
  EXPECT_EQ(read_text(sim_ + "/sim_gpio1/value"), std::optional<std::string>("1")) << "the LED in state ready";

  // A press: the line pulled to ground for 200 ms, then released.
  ASSERT_EQ(write_text(sim_ + "/sim_gpio0/pull", "pull-down"), "");
  sleep_ms(200);
  ASSERT_EQ(write_text(sim_ + "/sim_gpio0/pull", "pull-up"), "");
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  std::pair<std::vector<std::string>, std::vector<std::string>> got;
  while (std::chrono::steady_clock::now() < end) {
    got = outcomes();
    if (!got.first.empty() || !got.second.empty()) break;
    sleep_ms(250);
  }
  ASSERT_TRUE(!got.first.empty() || !got.second.empty()) << "a press produced no scan and no failed record; log:\n" << log();
  EXPECT_EQ(got.first.size() + got.second.size(), 1u) << "one press, one outcome";
  if (!got.first.empty()) {
    const fs::path scan = dir_.path() / "scans" / got.first.front();
    std::cout << "[   INFO   ] the press gave a complete scan " << scan << "\n";
    EXPECT_TRUE(fs::exists(scan / "scan.json") && fs::exists(scan / "model.obj")) << scan;
  } else {
    const auto record = nlohmann::json::parse(read_all(dir_.path() / "scans" / got.second.front()), nullptr, false);
    std::cout << "[   INFO   ] the press gave a failed scan: " << record.dump() << "\n";
    ASSERT_TRUE(record.is_object()) << got.second.front() << " is not JSON";
    EXPECT_FALSE(record.value("error", "").empty()) << record.dump();
    EXPECT_FALSE(record.value("message", "").empty()) << record.dump();
    EXPECT_NE(log().find("failed"), std::string::npos) << "the failure must be logged:\n" << log();
  }
  EXPECT_NE(log().find("button: scan"), std::string::npos) << "the press must be logged as the trigger:\n" << log();
  ASSERT_TRUE(wait_state("ready", 120, &s)) << "not ready after the scan: " << s.dump() << "\nlog:\n" << log();

  // Unplug both cameras.
  ASSERT_EQ(write_text(std::string(kVividDriver) + "/unbind", "vivid.0"), "");
  EXPECT_TRUE(wait_state("degraded", 60, &s)) << "not degraded after unbind: " << s.dump() << "\nlog:\n" << log();
  EXPECT_NE(s.value("detail", "").find("video"), std::string::npos) << "degraded says which device: " << s.dump();
  sleep_ms(2000);  // a few reopen attempts while the device is gone
  ASSERT_EQ(write_text(std::string(kVividDriver) + "/bind", "vivid.0"), "");
  bool linked = false;
  for (int i = 0; i < 100 && !linked; ++i) {
    linked = link_cameras();
    if (!linked) sleep_ms(100);
  }
  ASSERT_TRUE(linked) << "vivid's nodes did not come back after bind";
  EXPECT_TRUE(wait_state("ready", 120, &s)) << "not ready after rebind: " << s.dump() << "\nlog:\n" << log();
  // Each distinct error is logged once, however many reopen attempts failed.
  const std::string l = log();
  int lost = 0;
  for (auto at = l.find("device lost"); at != std::string::npos; at = l.find("device lost", at + 1)) ++lost;
  EXPECT_LE(lost, 2) << "one loss line per camera:\n" << l;

  ASSERT_NO_FATAL_FAILURE(stop_expecting_exit_zero());
  std::cout << "---- boothscand log\n" << log() << "----\n";
}

// vivid's "Percentage of Dropped Buffers" at 100 on the depth camera: the
// kernel driver keeps streaming but returns no buffer, the hal's stall
// timeout fires, and the daemon must report the fault (status, log), refuse
// captures saying why, and once buffers flow again recover to a clean ready.
TEST_F(DaemonOnVivid, ADepthCameraDroppingEveryBufferIsAStallThatRefusesScansUntilItRecovers) {
  ASSERT_NO_FATAL_FAILURE(start());
  nlohmann::json s;
  ASSERT_TRUE(wait_state("ready", 120, &s)) << "not ready; last status " << s.dump() << "\nlog:\n" << log();
  const std::string node = vm_guest::video_node_named("vivid-000-vid-cap");
  ASSERT_FALSE(node.empty());
  struct Restore {
    std::string node;
    ~Restore() { vm_guest::set_v4l2_control(node, "Percentage of Dropped Buffers", 0); }
  } restore{node};
  ASSERT_EQ(vm_guest::set_v4l2_control(node, "Percentage of Dropped Buffers", 100), "");

  // camera.depth.timeout_ms is 15 s in the guest's config (emulated frame periods are long).
  bool stalled = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!stalled && std::chrono::steady_clock::now() < end) {
    s = status();
    stalled = s.is_object() && s["camera_faults"].dump().find("depth: stalled") != std::string::npos;
    if (!stalled) sleep_ms(500);
  }
  ASSERT_TRUE(stalled) << "status never listed the depth stall: " << s.dump() << "\nlog:\n" << log();
  EXPECT_NE(log().find("camera fault"), std::string::npos) << log();
  EXPECT_NE(log().find("no frame for"), std::string::npos) << "the hal's reason:\n" << log();

  int rc = 0;
  const std::string refused = vm_guest::run_command(
      (vm_guest::bin_dir() / "boothscan").string() + " capture --socket " + socket().string(), 30, &rc);
  EXPECT_NE(rc, 0) << "a capture during the stall was accepted: " << refused;
  EXPECT_NE(refused.find("stalled"), std::string::npos) << "the refusal says why: " << refused;
  EXPECT_TRUE(outcomes().first.empty() && outcomes().second.empty()) << "a refused capture left a scan or record";

  ASSERT_EQ(vm_guest::set_v4l2_control(node, "Percentage of Dropped Buffers", 0), "");
  bool clean = false;
  const auto back = std::chrono::steady_clock::now() + std::chrono::seconds(180);
  while (!clean && std::chrono::steady_clock::now() < back) {
    s = status();
    clean = s.is_object() && s["camera_faults"].empty() && s.value("state", "") == "ready";
    if (!clean) sleep_ms(500);
  }
  EXPECT_TRUE(clean) << "not a clean ready after the buffers came back: " << s.dump() << "\nlog:\n" << log();
  EXPECT_NE(log().find("recovered from a camera fault"), std::string::npos) << log();

  ASSERT_NO_FATAL_FAILURE(stop_expecting_exit_zero());
}

}  // namespace
