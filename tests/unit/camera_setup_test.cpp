// daemon/camera_setup: the configuration mapped onto hal's parameters, as
// both boothscand and boothscan hal-probe open the devices.
#include "daemon/camera_setup.h"

#include <gtest/gtest.h>

namespace boothscan::daemon {
namespace {

config::Config live_config() {
  config::Config c;
  c.camera.depth.backend = config::Backend::V4l2;
  c.camera.depth.device = "/dev/v4l/by-id/depth-video-index0";
  c.camera.depth.format = config::DepthPixelFormat::Grey;
  c.camera.depth.width = 320;
  c.camera.depth.height = 240;
  c.camera.depth.fps = 15;
  c.camera.depth.buffers = 6;
  c.camera.depth.timeout_ms = 1500;
  c.camera.depth.scale_mm = 0.5;
  c.camera.depth.offset_mm = 12;
  c.camera.depth.grey_near_mm = 600;
  c.camera.depth.grey_far_mm = 3500;
  c.camera.color.backend = config::Backend::Libcamera;
  c.camera.color.device = "/base/soc/i2c0mux/i2c@1/imx219@10";
  c.camera.color.width = 1280;
  c.camera.color.height = 720;
  c.camera.color.buffers = 32;
  return c;
}

TEST(CameraSetup, LiveCamerasGetEveryConfiguredParameter) {
  const hal::CameraSetup s = camera_setup(live_config());
  EXPECT_EQ(s.depth_backend, hal::DepthBackend::V4L2);
  EXPECT_EQ(s.color_backend, hal::ColorBackend::Libcamera);
  const auto& d = s.v4l2_depth;
  EXPECT_EQ(d.device.device, "/dev/v4l/by-id/depth-video-index0");
  EXPECT_EQ(d.device.width, 320);
  EXPECT_EQ(d.device.height, 240);
  EXPECT_EQ(d.device.fps, 15);
  EXPECT_EQ(d.device.buffer_count, 6);
  EXPECT_EQ(d.device.stall_timeout_ms, 1500);
  EXPECT_EQ(d.format, hal::DepthFormat::Grey);
  EXPECT_DOUBLE_EQ(d.scale.scale, 0.5);
  EXPECT_DOUBLE_EQ(d.scale.offset_mm, 12);
  EXPECT_EQ(d.scale.near_mm, 600);
  EXPECT_EQ(d.scale.far_mm, 3500);
  EXPECT_EQ(s.libcamera_color.camera_id, "/base/soc/i2c0mux/i2c@1/imx219@10");
  EXPECT_EQ(s.libcamera_color.width, 1280);
  EXPECT_EQ(s.libcamera_color.height, 720);
  EXPECT_EQ(s.libcamera_color.buffer_count, 16) << "libcamera takes at most 16 requests in flight";
}

TEST(CameraSetup, EveryDepthAndColourFormatMapsToItsHalFormat) {
  config::Config c = live_config();
  const std::pair<config::DepthPixelFormat, hal::DepthFormat> depth[] = {
      {config::DepthPixelFormat::Z16, hal::DepthFormat::Z16},
      {config::DepthPixelFormat::Y16, hal::DepthFormat::Y16},
      {config::DepthPixelFormat::Y16Be, hal::DepthFormat::Y16Be},
      {config::DepthPixelFormat::Y10BPack, hal::DepthFormat::Y10BPack},
      {config::DepthPixelFormat::Y14, hal::DepthFormat::Y14Packed},
      {config::DepthPixelFormat::Grey, hal::DepthFormat::Grey}};
  for (const auto& [from, to] : depth) {
    c.camera.depth.format = from;
    EXPECT_EQ(camera_setup(c).v4l2_depth.format, to) << config::format_name(from);
  }
  c.camera.color.backend = config::Backend::V4l2;
  const std::pair<config::ColorPixelFormat, hal::ColorPixelFormat> color[] = {
      {config::ColorPixelFormat::Yuyv, hal::ColorPixelFormat::Yuyv},
      {config::ColorPixelFormat::Mjpg, hal::ColorPixelFormat::Mjpg},
      {config::ColorPixelFormat::Rgb3, hal::ColorPixelFormat::Rgb3},
      {config::ColorPixelFormat::Bgr3, hal::ColorPixelFormat::Bgr3}};
  for (const auto& [from, to] : color) {
    c.camera.color.format = from;
    const hal::CameraSetup s = camera_setup(c);
    EXPECT_EQ(s.color_backend, hal::ColorBackend::V4L2);
    EXPECT_EQ(s.v4l2_color.format, to) << config::format_name(from);
  }
}

TEST(CameraSetup, ReplayTakesTheRecordingAndItsModes) {
  config::Config c;
  c.camera.depth.backend = c.camera.color.backend = config::Backend::Replay;
  c.replay.recording = "/srv/booth/demo-recording";
  c.replay.realtime = false;
  c.replay.loop = true;
  const hal::CameraSetup s = camera_setup(c);
  EXPECT_EQ(s.depth_backend, hal::DepthBackend::Replay);
  EXPECT_EQ(s.color_backend, hal::ColorBackend::Replay);
  EXPECT_EQ(s.replay.dir, "/srv/booth/demo-recording");
  EXPECT_FALSE(s.replay.realtime);
  EXPECT_TRUE(s.replay.loop);
}

TEST(CameraSetup, ButtonAndLedLinesByOffsetOrNameAndNoneWithoutAChip) {
  config::Config c;
  EXPECT_FALSE(button_params(c).has_value()) << "no trigger.gpio_chip, no button";
  EXPECT_FALSE(led_params(c).has_value()) << "no trigger.led_chip, no LED";
  c.trigger.gpio_chip = "pinctrl-rp1";
  c.trigger.gpio_line.offset = 17;
  c.trigger.debounce_ms = 45;
  c.trigger.led_chip = "/dev/gpiochip4";
  c.trigger.led_line.name = "STATUS_LED";
  const auto b = button_params(c);
  ASSERT_TRUE(b.has_value());
  EXPECT_EQ(b->chip, "pinctrl-rp1");
  EXPECT_EQ(b->line, "17");
  EXPECT_EQ(b->debounce.debounce_ms, 45);
  EXPECT_TRUE(b->active_low && b->pull_up) << "a button to ground";
  const auto l = led_params(c);
  ASSERT_TRUE(l.has_value());
  EXPECT_EQ(l->chip, "/dev/gpiochip4");
  EXPECT_EQ(l->line, "STATUS_LED");
}

TEST(CameraSetup, PairingToleranceIsInMicroseconds) {
  config::Config c;
  c.registration.pair_tolerance_ms = 35;
  EXPECT_EQ(pairing_params(c).tolerance_us, 35'000);
}

}  // namespace
}  // namespace boothscan::daemon
