// Replay cameras on a tiny recording written by the test.
#include "hal/replay_camera.h"

#include <gtest/gtest.h>
#include <poll.h>

#include "hal/frame_pairing.h"
#include "tests/support/temp_dir.h"

namespace boothscan::hal {
namespace {

constexpr int kW = 8, kH = 6;

// Frames: depth value 1000+i everywhere, colour (i, 2i, 3i); frame 1 has no colour.
void write_recording(const std::filesystem::path& dir, std::int64_t spacing_us) {
  core::Recording header;
  header.depth_intrinsics = {10, 10, 3.5, 2.5, kW, kH};
  header.color_intrinsics = {10, 10, 3.5, 2.5, kW, kH};
  header.capture_frame = 0;
  auto writer = core::RecordingWriter::create(dir, header);
  ASSERT_TRUE(writer.has_value()) << writer.error().message;
  for (int i = 0; i < 3; ++i) {
    core::DepthImage depth(kW, kH);
    core::ColorImage color(kW, kH);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        depth.at(x, y) = static_cast<std::uint16_t>(1000 + i);
        color.at(x, y) = core::Bgr8{static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(2 * i),
                                    static_cast<std::uint8_t>(3 * i)};
      }
    const auto ok = writer->add_frame(i, 500 + i * spacing_us, depth.view(),
                                      i == 1 ? core::ColorView{} : core::ColorView(color.view()));
    ASSERT_TRUE(ok.has_value()) << ok.error().message;
  }
  const auto done = writer->finish();
  ASSERT_TRUE(done.has_value()) << done.error().message;
}

core::DepthFrame depth_slot() {
  core::DepthFrame f;
  f.depth_mm.allocate(kW, kH);
  return f;
}
core::ColorFrame color_slot() {
  core::ColorFrame f;
  f.bgr.allocate(kW, kH);
  return f;
}

bool readable(int fd) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
}

TEST(ReplayCamera, FastModePlaysEveryDepthFrameInOrderThenFinishes) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 33'333);
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = dir.path(), .realtime = false});
  ReplayDepthCamera cam(source);
  ASSERT_TRUE(cam.open().has_value());
  ASSERT_TRUE(cam.start().has_value());
  core::DepthFrame slot = depth_slot();
  std::int64_t first_t = 0;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(readable(cam.fd())) << "fast mode keeps the fd readable (frame " << i << ")";
    ASSERT_EQ(cam.read(slot), FrameStatus::Ok) << "frame " << i << ": " << cam.last_error();
    EXPECT_EQ(slot.depth_mm.at(3, 2), 1000 + i);
    EXPECT_EQ(slot.sequence, static_cast<std::uint32_t>(i));
    if (i == 0) first_t = slot.t_us;
    EXPECT_EQ(slot.t_us - first_t, i * 33'333) << "timestamps keep the recorded spacing";
  }
  EXPECT_EQ(cam.read(slot), FrameStatus::Again);
  EXPECT_TRUE(cam.finished());
  EXPECT_FALSE(readable(cam.fd())) << "a finished replay must not wake the loop";
  EXPECT_EQ(cam.stats().frames, 3u);
}

TEST(ReplayCamera, ColourSkipsFramesWithoutColourAndLoops) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 33'333);
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = dir.path(), .realtime = false, .loop = true});
  ReplayColorCamera cam(source);
  ASSERT_TRUE(cam.open().has_value());
  ASSERT_TRUE(cam.start().has_value());
  core::ColorFrame slot = color_slot();
  const int expected_frames[] = {0, 2, 0, 2, 0};
  std::int64_t prev_t = -1;
  for (int i = 0; i < 5; ++i) {
    ASSERT_EQ(cam.read(slot), FrameStatus::Ok) << cam.last_error();
    const int f = expected_frames[i];
    EXPECT_EQ(slot.bgr.at(1, 1), (core::Bgr8{static_cast<std::uint8_t>(f), static_cast<std::uint8_t>(2 * f),
                                             static_cast<std::uint8_t>(3 * f)}))
        << "read " << i << " should be frame " << f;
    EXPECT_GT(slot.t_us, prev_t) << "timestamps keep increasing across laps";
    prev_t = slot.t_us;
    EXPECT_EQ(slot.sequence, static_cast<std::uint32_t>(i));
  }
  EXPECT_FALSE(cam.finished());
}

TEST(ReplayCamera, RealtimeWaitsForTheNextFramesTime) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 60'000'000);  // a minute apart: the second frame is never due during the test
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = dir.path()});
  ReplayDepthCamera cam(source);
  ASSERT_TRUE(cam.open().has_value());
  ASSERT_TRUE(cam.start().has_value());
  core::DepthFrame slot = depth_slot();
  pollfd p{cam.fd(), POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 5000), 1) << "the first frame is due at start";
  ASSERT_EQ(cam.read(slot), FrameStatus::Ok) << cam.last_error();
  EXPECT_EQ(slot.depth_mm.at(0, 0), 1000);
  EXPECT_FALSE(readable(cam.fd()));
  EXPECT_EQ(cam.read(slot), FrameStatus::Again) << "frame 1 is not due for a minute";
  EXPECT_EQ(cam.check_stall(slot.t_us + 3'600'000'000), FrameStatus::Ok) << "a replay never stalls";
}

TEST(ReplayCamera, DepthAndColourShareOneClockAndPair) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 33'333);
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = dir.path(), .realtime = false});
  ReplayDepthCamera depth(source);
  ReplayColorCamera color(source);
  ASSERT_TRUE(depth.open().has_value());
  ASSERT_TRUE(color.open().has_value());
  ASSERT_TRUE(depth.start().has_value());
  ASSERT_TRUE(color.start().has_value());
  FramePairer pairer({.tolerance_us = 5'000});
  core::DepthFrame d = depth_slot();
  core::ColorFrame c = color_slot();
  int slot = 0;
  while (depth.read(d) == FrameStatus::Ok) pairer.add_depth(slot++, d.t_us);
  while (color.read(c) == FrameStatus::Ok) pairer.add_color(100 + slot++, c.t_us);
  pairer.flush();
  int pairs = 0;
  for (PairEvent e = pairer.next(); e.kind != PairEvent::Kind::None; e = pairer.next()) {
    if (e.kind == PairEvent::Kind::Pair) {
      ++pairs;
      EXPECT_EQ(e.depth_t_us, e.color_t_us) << "same recording frame, same clock";
    }
  }
  EXPECT_EQ(pairs, 2);
  EXPECT_EQ(pairer.stats().unmatched_depth, 1u) << "frame 1 has no colour";
}

TEST(ReplayCamera, ASlotSmallerThanTheRecordingIsUnsupported) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 33'333);
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = dir.path(), .realtime = false});
  ReplayDepthCamera cam(source);
  ASSERT_TRUE(cam.open().has_value());
  ASSERT_TRUE(cam.start().has_value());
  core::DepthFrame small;
  small.depth_mm.allocate(4, 4);
  EXPECT_EQ(cam.read(small), FrameStatus::Unsupported);
  EXPECT_EQ(small.depth_mm.capacity(), 16u) << "the slot must not grow";
}

TEST(ReplayCamera, AMissingImageIsABadFrameNamingTheFileAndPlayGoesOn) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 33'333);
  std::filesystem::remove(dir / "depth/000001.png");
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = dir.path(), .realtime = false});
  ReplayDepthCamera cam(source);
  ASSERT_TRUE(cam.open().has_value());
  ASSERT_TRUE(cam.start().has_value());
  core::DepthFrame slot = depth_slot();
  EXPECT_EQ(cam.read(slot), FrameStatus::Ok);
  EXPECT_EQ(cam.read(slot), FrameStatus::BadFrame);
  EXPECT_NE(std::string(cam.last_error()).find("000001.png"), std::string::npos) << cam.last_error();
  EXPECT_EQ(cam.read(slot), FrameStatus::Ok);
  EXPECT_EQ(slot.depth_mm.at(0, 0), 1002);
  EXPECT_EQ(cam.stats().bad_frames, 1u);
}

TEST(ReplayCamera, AMissingRecordingIsAnIoErrorNamingIt) {
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = "/nonexistent/boothscan-recording"});
  ReplayDepthCamera cam(source);
  const auto r = cam.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Io);
  EXPECT_NE(r.error().message.find("boothscan-recording"), std::string::npos) << r.error().message;
  core::DepthFrame slot = depth_slot();
  EXPECT_EQ(cam.read(slot), FrameStatus::Unsupported);
}

}  // namespace
}  // namespace boothscan::hal

#include "hal/camera_factory.h"

namespace boothscan::hal {
namespace {

TEST(CameraFactory, ReplayForBothStreamsSharesOneClock) {
  test::TempDir dir("replay");
  write_recording(dir.path(), 33'333);
  CameraSetup setup;
  setup.replay = {.dir = dir.path(), .realtime = false};
  auto cams = make_cameras(setup);
  ASSERT_TRUE(cams.has_value()) << cams.error().message;
  ASSERT_TRUE(cams->depth->open().has_value());
  ASSERT_TRUE(cams->color->open().has_value());
  ASSERT_TRUE(cams->depth->start().has_value());
  ASSERT_TRUE(cams->color->start().has_value());
  core::DepthFrame d = depth_slot();
  core::ColorFrame c = color_slot();
  ASSERT_EQ(cams->depth->read(d), FrameStatus::Ok);
  ASSERT_EQ(cams->color->read(c), FrameStatus::Ok);
  EXPECT_EQ(d.t_us, c.t_us) << "frame 0 of both streams on one clock";
  EXPECT_EQ(cams->depth->name(), dir.path().string());
}

TEST(CameraFactory, V4L2BackendsAreBuiltUnopened) {
  CameraSetup setup;
  setup.depth_backend = DepthBackend::V4L2;
  setup.color_backend = ColorBackend::V4L2;
  setup.v4l2_depth.device.device = "/dev/boothscan-no-such-depth";
  auto cams = make_cameras(setup);
  ASSERT_TRUE(cams.has_value());
  EXPECT_EQ(cams->depth->fd(), -1);
  EXPECT_EQ(cams->depth->name(), "/dev/boothscan-no-such-depth");
  const auto r = cams->depth->open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Io);
}

}  // namespace
}  // namespace boothscan::hal

namespace boothscan::hal {
namespace {

TEST(ReplayCamera, ARemovedRecordingIsNoDeviceOnceAndReopensWhenItIsBack) {
  test::TempDir dir("replay");
  const auto rec = dir / "rec";
  const auto away = dir / "away";
  write_recording(rec, 33'333);
  auto source = std::make_shared<ReplaySource>(ReplayParams{.dir = rec, .realtime = false, .loop = true});
  ReplayDepthCamera depth(source);
  ReplayColorCamera color(source);
  ASSERT_TRUE(depth.open().has_value());
  ASSERT_TRUE(color.open().has_value());
  ASSERT_TRUE(depth.start().has_value());
  ASSERT_TRUE(color.start().has_value());
  core::DepthFrame d = depth_slot();
  core::ColorFrame c = color_slot();
  ASSERT_EQ(depth.read(d), FrameStatus::Ok);

  std::filesystem::rename(rec, away);
  EXPECT_EQ(depth.read(d), FrameStatus::NoDevice);
  EXPECT_NE(std::string(depth.last_error()).find("recording gone"), std::string::npos) << depth.last_error();
  EXPECT_EQ(depth.read(d), FrameStatus::Unsupported) << "NoDevice is reported once";
  depth.close();
  // The colour stream still holds the old recording: no reload under it.
  const auto early = depth.open();
  ASSERT_FALSE(early.has_value());
  EXPECT_EQ(early.error().code, core::Errc::Device) << early.error().message;
  EXPECT_EQ(color.read(c), FrameStatus::NoDevice);
  color.close();
  // Both closed, the recording still gone: open() says what is missing.
  const auto gone = depth.open();
  ASSERT_FALSE(gone.has_value());
  EXPECT_NE(gone.error().message.find("rec"), std::string::npos) << gone.error().message;

  std::filesystem::rename(away, rec);
  ASSERT_TRUE(depth.open().has_value());
  ASSERT_TRUE(color.open().has_value());
  ASSERT_TRUE(depth.start().has_value());
  ASSERT_TRUE(color.start().has_value());
  EXPECT_EQ(depth.read(d), FrameStatus::Ok);
  EXPECT_EQ(d.depth_mm.at(0, 0), 1000) << "play starts over from the first frame";
  EXPECT_EQ(color.read(c), FrameStatus::Ok);
}

}  // namespace
}  // namespace boothscan::hal
