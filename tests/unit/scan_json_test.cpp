// scan.json: every stage's timing under its stage name, the counts, the
// software version, and the ISO 8601 time.
#include "core/scan_json.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/stage.h"
#include "tests/support/temp_dir.h"

namespace boothscan::daemon {
using core::iso8601_utc;
using core::ScanMeta;
using core::scan_json_text;
using core::write_scan_json;
using core::CameraInfo;
using core::CameraStreamInfo;
namespace {

ScanMeta sample_meta() {
  ScanMeta m;
  m.id = "20261214-223015-042";
  m.time = std::chrono::system_clock::time_point(std::chrono::milliseconds(1797287415042LL));
  m.config_digest = "sha256:abc";
  m.camera.depth = {"v4l2", "/dev/v4l/by-id/depth", 640, 480};
  m.camera.color = {"replay", "/srv/rec", 1280, 720};
  for (std::size_t i = 0; i < core::kStageCount; ++i) m.stats.timings.ms[i] = 1.5 * static_cast<double>(i + 1);
  m.stats.vertices = 1234;
  m.stats.faces = 2345;
  m.stats.curtain_edges = 56;
  m.stats.holes = 4;
  m.stats.holes_filled = 2;
  m.stats.holes_partly_filled = 1;
  m.stats.holes_left_open = 1;
  m.stats.holes_too_long = 1;
  m.occlusion_frame = 7;
  return m;
}

TEST(ScanJson, HasEveryStageTimingCountsVersionAndTime) {
  const ScanMeta m = sample_meta();
  const auto j = nlohmann::json::parse(scan_json_text(m));
  EXPECT_EQ(j["id"], m.id);
  EXPECT_EQ(j["time"], "2026-12-14T22:30:15.042Z");
  EXPECT_EQ(j["software"]["version"], BOOTHSCAN_VERSION);
  EXPECT_EQ(j["config_digest"], "sha256:abc");
  EXPECT_EQ(j["camera"]["depth"]["device"], "/dev/v4l/by-id/depth");
  EXPECT_EQ(j["camera"]["color"]["width"], 1280);
  const auto& t = j["timings_ms"];
  EXPECT_EQ(t.size(), core::kStageCount + 1) << t.dump();
  for (std::size_t i = 0; i < core::kStageCount; ++i) {
    const char* name = core::stage_name(static_cast<core::Stage>(i));
    ASSERT_TRUE(t.contains(name)) << "no timing for stage " << name << " in " << t.dump();
    EXPECT_DOUBLE_EQ(t[name].get<double>(), m.stats.timings.ms[i]) << name;
  }
  EXPECT_DOUBLE_EQ(t["total"].get<double>(), m.stats.timings.total_ms());
  EXPECT_EQ(j["counts"]["vertices"], 1234);
  EXPECT_EQ(j["counts"]["faces"], 2345);
  EXPECT_EQ(j["counts"]["curtain_edges"], 56);
  EXPECT_EQ(j["counts"]["holes"], 4);
  EXPECT_EQ(j["counts"]["holes_filled"], 2);
  EXPECT_EQ(j["counts"]["holes_partly_filled"], 1) << "a hole filled only in part says so";
  EXPECT_EQ(j["counts"]["holes_left_open"], 1);
  EXPECT_EQ(j["counts"]["holes_too_long"], 1);
  EXPECT_EQ(j["counts"]["occlusion_frame"], 7);
}

TEST(ScanJson, NoOcclusionIsNull) {
  ScanMeta m = sample_meta();
  m.occlusion_frame = -1;
  const auto j = nlohmann::json::parse(scan_json_text(m));
  EXPECT_TRUE(j["counts"]["occlusion_frame"].is_null()) << j["counts"].dump();
}

TEST(ScanJson, ARegionBehindTwoPartsListsEachPartsOnset) {
  ScanMeta m = sample_meta();
  core::TextureRecoveryStats& tex = m.stats.texture;
  tex.recovered = true;
  tex.regions = 2;
  tex.region[0].region = 1;
  tex.region[0].onset_frame = 11;
  tex.region[0].parts = 2;
  tex.region[0].part_onset_frame[0] = 14;
  tex.region[0].part_onset_frame[1] = -1;
  tex.region[0].part_faces[0] = 96;
  tex.region[0].part_faces[1] = 93;
  tex.region[1].region = 2;
  tex.region[1].onset_frame = 19;
  const auto j = nlohmann::json::parse(scan_json_text(m));
  const auto& regions = j["occlusion"]["regions"];
  ASSERT_EQ(regions.size(), 2u) << j["occlusion"].dump();
  ASSERT_TRUE(regions[0].contains("parts")) << regions[0].dump();
  ASSERT_EQ(regions[0]["parts"].size(), 2u);
  EXPECT_EQ(regions[0]["parts"][0]["onset_frame"], 14);
  EXPECT_EQ(regions[0]["parts"][0]["faces"], 96);
  EXPECT_TRUE(regions[0]["parts"][1]["onset_frame"].is_null()) << "no onset found is null";
  EXPECT_EQ(regions[0]["parts"][1]["faces"], 93);
  EXPECT_FALSE(regions[1].contains("parts")) << "a region of one part has no parts list: " << regions[1].dump();
}

TEST(ScanJson, WritesTheFileAtomically) {
  test::TempDir tmp("scanjson");
  ASSERT_TRUE(write_scan_json(tmp.path(), sample_meta()));
  std::ifstream in(tmp / "scan.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["format"], "boothscan-scan");
  EXPECT_FALSE(std::filesystem::exists(tmp / "scan.json.tmp"));
  auto bad = write_scan_json(tmp / "missing-dir", sample_meta());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, core::Errc::Io);
}

}  // namespace
}  // namespace boothscan::daemon
