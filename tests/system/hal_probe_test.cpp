// tests/system/hal_probe_test.cpp — `boothscan hal-probe` run as the real
// binary on a configuration replaying a small synthetic recording (the V4L2
// listing runs against vivid in tests/vm_guest/hal_probe_test.cpp).
#include <gtest/gtest.h>

#include <regex>

#include "tests/system/booth.h"

namespace {

using namespace boothscan::system_test;

// A configuration file like the daemon's tests use, in its own temporary directory.
class ProbeConfig {
 public:
  explicit ProbeConfig(Keys extra = Keys{}) : booth_(std::move(extra)) {}
  std::string path() const { return booth_.config_path().string(); }
  CommandResult probe(const std::string& args) const { return run_command(cli_bin().string() + " hal-probe --config " + path() + " " + args, 60); }

 private:
  Booth booth_;  // only for its configuration file; never started
};

// Lines of `text` that match `re`.
std::vector<std::smatch> lines_matching(const std::string& text, const std::regex& re) {
  std::vector<std::smatch> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back(*it);
  return out;
}

TEST(HalProbe, ListsTheReplayedRecordingAndStreamsPairedFramesInOrder) {
  const ProbeConfig c;
  const CommandResult r = c.probe("--frames 6");
  ASSERT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find("depth camera: replay"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("colour camera: replay"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("30 frames over"), std::string::npos) << "the recording's frame count: " << r.output;
  EXPECT_NE(r.output.find("160x120"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("button: none configured"), std::string::npos) << r.output;
  for (const char* stream : {"depth", "colour"}) {
    SCOPED_TRACE(stream);
    const std::regex frame(std::string("\\n  ") + stream + " +#(\\d+) +seq (\\d+) +t +(-?[0-9.]+) ms");
    const auto frames = lines_matching(r.output, frame);
    ASSERT_EQ(frames.size(), 6u) << "frame lines of " << stream << ":\n" << r.output;
    double last_t = -1e9;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      EXPECT_EQ(std::stoi(frames[i][1]), static_cast<int>(i) + 1) << r.output;
      const double t = std::stod(frames[i][3]);
      EXPECT_GT(t, last_t) << "timestamps must increase: frame " << i + 1 << "\n" << r.output;
      last_t = t;
    }
    EXPECT_NE(r.output.find(std::string(stream) + ": 6 of 6 frames"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("0 missing from sequence numbers"), std::string::npos) << r.output;
  }
  std::smatch pairs;
  ASSERT_TRUE(std::regex_search(r.output, pairs, std::regex("pairing \\(tolerance 20.0 ms\\): (\\d+) pairs")))
      << r.output;
  EXPECT_GE(std::stoi(pairs[1]), 4) << "six frames of each stream at the same timestamps pair up:\n" << r.output;
  EXPECT_NE(r.output.find("result: ok"), std::string::npos) << r.output;
}

TEST(HalProbe, FramesZeroListsWithoutStreaming) {
  const ProbeConfig c;
  const CommandResult r = c.probe("--frames 0");
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_EQ(r.output.find("streaming"), std::string::npos) << r.output;
}

TEST(HalProbe, AMissingV4L2DeviceIsNamedAndExitsOne) {
  const ProbeConfig c(Keys{{"camera.depth.backend", "\"v4l2\""},
                           {"camera.color.backend", "\"v4l2\""},
                           {"camera.depth.device", "\"/dev/boothscan-no-such-video\""},
                           {"camera.color.device", "\"/dev/null\""},
                           {"camera.depth.format", "\"Y16\""},
                           {"camera.depth.intrinsics.fx", "100.0"},
                           {"camera.depth.intrinsics.fy", "100.0"},
                           {"camera.depth.intrinsics.cx", "80.0"},
                           {"camera.depth.intrinsics.cy", "60.0"},
                           {"camera.color.intrinsics.fx", "100.0"},
                           {"camera.color.intrinsics.fy", "100.0"},
                           {"camera.color.intrinsics.cx", "80.0"},
                           {"camera.color.intrinsics.cy", "60.0"}});
  const CommandResult r = c.probe("--frames 3");
  EXPECT_EQ(r.rc, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/boothscan-no-such-video: cannot open"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("/dev/null: not a V4L2 device"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("result: 2 problems"), std::string::npos) << r.output;
}

TEST(HalProbe, AReplayThatEndsBeforeTheFramesAreInIsAProblemNotAHang) {
  const ProbeConfig c(Keys{{"replay.loop", "false"},
                           {"replay.realtime", "false"},
                           {"camera.depth.timeout_ms", "300"},
                           {"camera.color.timeout_ms", "300"}});
  const CommandResult r = c.probe("--frames 40");
  EXPECT_EQ(r.rc, 1) << r.output;
  EXPECT_NE(r.output.find("depth: no frame for 300 ms"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("depth: 30 of 40 frames"), std::string::npos) << r.output;
}

TEST(HalProbe, AMissingRecordingIsAProblem) {
  const ProbeConfig c(Keys{{"replay.recording", "\"/nonexistent/boothscan-recording\""}});
  const CommandResult r = c.probe("--frames 3");
  EXPECT_EQ(r.rc, 1) << r.output;
  EXPECT_NE(r.output.find("/nonexistent/boothscan-recording"), std::string::npos) << r.output;
}

TEST(HalProbe, BadCommandLineOrConfigurationExitsTwo) {
  const ProbeConfig c;
  CommandResult r = c.probe("--frames -1");
  EXPECT_EQ(r.rc, 2) << r.output;
  r = c.probe("--bogus");
  EXPECT_EQ(r.rc, 2) << r.output;
  r = c.probe("--set ring.frames=0");
  EXPECT_EQ(r.rc, 2) << r.output;
  EXPECT_NE(r.output.find("ring.frames"), std::string::npos) << r.output;
  r = run_command(cli_bin().string() + " hal-probe --help");
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find("exit codes"), std::string::npos) << r.output;
}

}  // namespace
