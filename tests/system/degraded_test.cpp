// tests/system/degraded_test.cpp — the real boothscand losing its cameras:
// the replayed recording is moved away under the streaming daemon (as a
// recording on an unplugged USB disk vanishes) and later put back.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "tests/system/booth.h"

namespace {

using namespace boothscan::system_test;

// A booth replaying its own copy of the test recording, which the test may move.
class MovableRecording {
 public:
  MovableRecording() : dir_("degraded-recording") {
    fs::copy(recording(), path(), fs::copy_options::recursive);
  }
  fs::path path() const { return dir_ / "rec"; }
  void take_away() { fs::rename(path(), dir_ / "away"); }
  void put_back() { fs::rename(dir_ / "away", path()); }

 private:
  boothscan::test::TempDir dir_;
};

// The camera module's lines of the log ("<3>camera: depth: ..."), minus the
// ones that say a camera works.
std::vector<std::string> camera_errors(const std::string& log) {
  std::vector<std::string> out;
  std::istringstream in(log);
  for (std::string line; std::getline(in, line);) {
    if (line.find("camera: ") == std::string::npos) continue;
    if (line.find("streaming") != std::string::npos || line.find("cameras back") != std::string::npos) continue;
    out.push_back(line);
  }
  return out;
}

TEST(DaemonDegraded, ALostRecordingIsDegradedLogsEachErrorOnceReopensAndIsReadyAgain) {
  MovableRecording rec;
  Booth b(Keys{{"replay.recording", "\"" + rec.path().string() + "\""}, {"daemon.reopen_interval_ms", "300"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());

  rec.take_away();
  json s;
  ASSERT_TRUE(wait_for_state(b, "degraded", std::chrono::seconds(10), &s))
      << "not degraded after the recording went away: " << s.dump() << "\nlog:\n" << b.log();
  EXPECT_NE(s.value("detail", "").find("recording gone"), std::string::npos) << s.dump();
  // The operator's view, through the real CLI.
  const CommandResult cli = run_command(cli_bin().string() + " status --socket " + b.socket().string());
  EXPECT_EQ(cli.rc, 0) << cli.output;
  EXPECT_NE(cli.output.find("degraded"), std::string::npos) << cli.output;
  const json refused = b.request(R"({"cmd":"capture"})");
  EXPECT_EQ(refused.value("error", ""), "not_ready") << "a trigger while degraded: " << refused.dump();

  // Ten reopen attempts at 300 ms while the recording stays away.
  std::this_thread::sleep_for(std::chrono::seconds(3));
  EXPECT_TRUE(wait_for_state(b, "degraded", std::chrono::seconds(1), &s)) << s.dump();
  const auto errors = camera_errors(b.log());
  std::set<std::string> distinct(errors.begin(), errors.end());
  EXPECT_EQ(distinct.size(), errors.size()) << "an error was logged more than once:\n" << b.log();
  EXPECT_GE(errors.size(), 2u) << "the loss and the failing reopen are logged:\n" << b.log();
  EXPECT_LE(errors.size(), 8u) << "a few lines per camera, not one per attempt:\n" << b.log();

  rec.put_back();
  ASSERT_TRUE(wait_for_state(b, "ready", std::chrono::seconds(10), &s))
      << "not ready after the recording came back: " << s.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(count_of(b.log(), "cameras back"), 1) << b.log();
  const json r = capture_wait(b);
  EXPECT_TRUE(r.value("ok", false)) << "a capture after the reopen: " << r.dump() << "\nlog:\n" << b.log();
  EXPECT_EQ(b.stop(), 0) << b.log();
}

TEST(DaemonDegraded, ExitOnDeviceErrorExitsWithTheDeviceCodeForARestart) {
  MovableRecording rec;
  Booth b(Keys{{"replay.recording", "\"" + rec.path().string() + "\""}, {"daemon.exit_on_device_error", "true"}});
  ASSERT_NO_FATAL_FAILURE(b.start_ready());
  rec.take_away();
  EXPECT_EQ(b.wait_exit(std::chrono::seconds(15)), 4) << "boothscand's exit code for a device error; log:\n" << b.log();
  EXPECT_NE(b.log().find("exit_on_device_error"), std::string::npos) << b.log();
}

TEST(DaemonDegraded, ExitOnDeviceErrorRefusesToStartWithoutTheCameras) {
  Booth b(Keys{{"replay.recording", "\"/nonexistent/boothscan-recording\""}, {"daemon.exit_on_device_error", "true"}});
  b.start();
  const int code = b.wait_exit(std::chrono::seconds(15));
  EXPECT_NE(code, 0) << b.log();
  EXPECT_NE(b.log().find("/nonexistent/boothscan-recording"), std::string::npos) << b.log();
}

}  // namespace
