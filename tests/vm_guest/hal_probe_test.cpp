// tests/vm_guest/hal_probe_test.cpp — `boothscan hal-probe` (the real
// binary) against the kernel's vivid: the driver's identity, the formats and
// sizes it enumerates, the configured one found (or not), frames streamed.
#include <gtest/gtest.h>

#include <regex>
#include <string>

#include "tests/vm_guest/guest_devices.h"

namespace {

using namespace boothscan;

struct Probe {
  int rc = -1;
  std::string output;
};

Probe probe(const std::string& depth_format, int frames) {
  const std::string depth = vm_guest::video_node_named("vivid-000-vid-cap");
  const std::string color = vm_guest::video_node_named("vivid-001-vid-cap");
  if (depth.empty() || color.empty()) return {-1, "no vivid-000/001-vid-cap nodes (run through tests/vm/run.sh)"};
  vm_guest::ScratchDir dir("probe");
  const auto config = dir.path() / "boothscan.toml";
  if (!vm_guest::write_private_file(config, vm_guest::vivid_config(depth, color, depth_format)))
    return {-1, "cannot write " + config.string()};
  Probe p;
  p.output = vm_guest::run_command((vm_guest::bin_dir() / "boothscan").string() + " hal-probe --config " +
                                       config.string() + " --frames " + std::to_string(frames),
                                   120, &p.rc);
  return p;
}

TEST(HalProbeVivid, ListsTheDriverItsFormatsAndStreamsFramesOfBothCameras) {
  const Probe p = probe("Y16", 5);
  ASSERT_EQ(p.rc, 0) << p.output;
  EXPECT_NE(p.output.find("driver vivid"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("bus platform:vivid-000"), std::string::npos) << p.output;
  // vivid enumerates both formats the configuration names, with their sizes.
  EXPECT_TRUE(std::regex_search(p.output, std::regex("\\n    Y16 +\\(.*\\) +.*640x480"))) << p.output;
  EXPECT_TRUE(std::regex_search(p.output, std::regex("\\n    YUYV +\\(.*\\) +.*640x480"))) << p.output;
  EXPECT_NE(p.output.find("configured Y16 ('Y16 ') 640x480: supported"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("configured YUYV ('YUYV') 640x480: supported"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("depth: 5 of 5 frames"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("colour: 5 of 5 frames"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("pairing (tolerance 1000.0 ms)"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("result: ok"), std::string::npos) << p.output;
}

TEST(HalProbeVivid, AFormatTheDeviceDoesNotOfferIsAProblemThatNamesIt) {
  const Probe p = probe("Z16", 2);  // vivid has no 'Z16 '
  EXPECT_EQ(p.rc, 1) << p.output;
  EXPECT_NE(p.output.find("configured Z16 ('Z16 ') 640x480 is not offered"), std::string::npos) << p.output;
  EXPECT_NE(p.output.find("colour: 2 of 2 frames"), std::string::npos)
      << "the colour camera still streams: " << p.output;
}

}  // namespace
