// tests/vm_guest/vivid_camera_test.cpp — hal's V4L2 cameras against the
// kernel's vivid driver (two instances, one video capture node each, loaded
// by tests/vm/initramfs_init.sh with n_devs=2 node_types=0x1,0x1).
//
// vivid has no depth format; its 16-bit grey 'Y16 ' stands in for one (the
// same little-endian layout as 'Z16 '). Its default test pattern is the ITU-R
// 75% colour bar sequence (white, yellow, cyan, green, magenta, red, blue,
// black across eight equal columns), which gives known colours to check the
// YUYV conversion against.
//
// The stall test uses vivid's "Percentage of Dropped Buffers" control: at
// 100 the driver keeps every queued buffer, as a camera whose sensor stopped
// would. The device-loss test unbinds vivid's platform device from its
// driver, which unregisters the video nodes under an open, streaming handle
// (the path a USB unplug takes), then binds it again.
#include <gtest/gtest.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "hal/clock.h"
#include "hal/v4l2_camera.h"
#include "tests/vm_guest/guest_devices.h"

namespace {

using namespace boothscan;
using vm_guest::sleep_ms;
using vm_guest::video_node_named;
using vm_guest::wait_readable;

constexpr int kWidth = 640;
constexpr int kHeight = 480;
// Software emulation runs vivid at a few frames per second.
constexpr int kFrameTimeoutMs = 15000;
constexpr const char* kDriver = "/sys/bus/platform/drivers/vivid";
constexpr const char* kPlatformDevice = "vivid.0";  // the one device all instances hang off

std::string vivid_node(int instance) {
  const std::string name = "vivid-00" + std::to_string(instance) + "-vid-cap";
  return video_node_named(name);
}

hal::V4L2DeviceParams device_params(const std::string& node, int stall_timeout_ms = kFrameTimeoutMs) {
  hal::V4L2DeviceParams p;
  p.device = node;
  p.width = kWidth;
  p.height = kHeight;
  p.buffer_count = 4;
  p.stall_timeout_ms = stall_timeout_ms;
  return p;
}

// Polls the camera's fd and reads until `count` frames came back Ok, calling
// on_frame for each. Fails on the first status other than Ok/Again, or when
// no frame arrives within kFrameTimeoutMs.
template <class Cam, class Frame, class OnFrame>
::testing::AssertionResult stream(Cam& cam, Frame& frame, int count, OnFrame on_frame) {
  int got = 0;
  while (got < count) {
    if (!wait_readable(cam.fd(), kFrameTimeoutMs))
      return ::testing::AssertionFailure() << cam.name() << ": no frame within " << kFrameTimeoutMs << " ms after "
                                           << got << " of " << count;
    const hal::FrameStatus s = cam.read(frame);
    if (s == hal::FrameStatus::Again) continue;
    if (s != hal::FrameStatus::Ok)
      return ::testing::AssertionFailure() << cam.name() << ": read() gave " << hal::frame_status_name(s)
                                           << " after " << got << " frames: " << cam.last_error();
    on_frame(frame);
    ++got;
  }
  return ::testing::AssertionSuccess();
}

// Checks what every stream must keep: the configured size, timestamps on
// CLOCK_MONOTONIC that increase, sequence numbers that increase.
struct OrderCheck {
  std::int64_t last_t_us = -1;
  std::int64_t last_sequence = -1;
  int frames = 0;
  void operator()(int width, int height, std::int64_t t_us, std::uint32_t sequence) {
    ++frames;
    EXPECT_EQ(width, kWidth) << "frame " << frames;
    EXPECT_EQ(height, kHeight) << "frame " << frames;
    EXPECT_GT(t_us, last_t_us) << "frame " << frames << ": timestamp did not increase";
    EXPECT_GT(static_cast<std::int64_t>(sequence), last_sequence) << "frame " << frames << ": sequence did not increase";
    EXPECT_LT(std::llabs(hal::monotonic_now_us() - t_us), 10'000'000) << "frame " << frames << ": t_us " << t_us
                                                                      << " is not on CLOCK_MONOTONIC";
    last_t_us = t_us;
    last_sequence = sequence;
  }
};

// The eight 75% bars as R, G, B (vivid's tpg_colors: 191 = 75% of 255).
struct Rgb {
  int r, g, b;
  const char* name;
};
constexpr Rgb kBars[8] = {{191, 191, 191, "white"}, {191, 191, 0, "yellow"}, {0, 191, 191, "cyan"},
                          {0, 191, 0, "green"},     {191, 0, 191, "magenta"}, {191, 0, 0, "red"},
                          {0, 0, 191, "blue"},      {0, 0, 0, "black"}};
// BT.601 limited-range round trip through 8-bit YUYV loses a few levels.
constexpr int kColourTolerance = 10;

TEST(VividDepth, StreamsThirtyY16FramesOfTheConfiguredSizeInOrder) {
  const std::string node = vivid_node(0);
  ASSERT_FALSE(node.empty()) << "no vivid-000-vid-cap node: vivid not loaded (run through tests/vm/run.sh)";
  hal::V4L2DepthCamera cam({.device = device_params(node), .format = hal::DepthFormat::Y16});
  auto opened = cam.open();
  ASSERT_TRUE(opened) << opened.error().message;
  auto started = cam.start();
  ASSERT_TRUE(started) << started.error().message;

  core::DepthFrame frame;
  frame.depth_mm.allocate(kWidth, kHeight);
  OrderCheck order;
  ASSERT_TRUE(stream(cam, frame, 30, [&](const core::DepthFrame& f) {
    order(f.depth_mm.width(), f.depth_mm.height(), f.t_us, f.sequence);
  }));
  EXPECT_EQ(cam.stats().frames, 30u);
  EXPECT_EQ(cam.stats().bad_frames, 0u);

  // Y16 is the bars' luma: it falls from white to black, bar by bar.
  const int y = kHeight * 3 / 4;
  int previous = 65536;
  for (int bar = 0; bar < 8; ++bar) {
    const int x = (2 * bar + 1) * kWidth / 16;
    const int v = frame.depth_mm.at(x, y);
    EXPECT_LT(v, previous) << kBars[bar].name << " bar at x=" << x << ": luma " << v
                           << " not below the previous bar's " << previous;
    previous = v;
  }
  cam.stop();
  cam.close();
}

TEST(VividColor, StreamsThirtyYuyvFramesWithTheColourBarsRight) {
  const std::string node = vivid_node(1);
  ASSERT_FALSE(node.empty()) << "no vivid-001-vid-cap node: vivid not loaded (run through tests/vm/run.sh)";
  hal::V4L2ColorCamera cam({.device = device_params(node), .format = hal::ColorPixelFormat::Yuyv});
  auto opened = cam.open();
  ASSERT_TRUE(opened) << opened.error().message;
  auto started = cam.start();
  ASSERT_TRUE(started) << started.error().message;

  core::ColorFrame frame;
  frame.bgr.allocate(kWidth, kHeight);
  OrderCheck order;
  ASSERT_TRUE(stream(cam, frame, 30, [&](const core::ColorFrame& f) {
    order(f.bgr.width(), f.bgr.height(), f.t_us, f.sequence);
  }));
  EXPECT_EQ(cam.stats().frames, 30u);

  // Two rows below vivid's text overlay (top left), at each bar's centre.
  for (const int y : {kHeight / 2, kHeight * 3 / 4}) {
    for (int bar = 0; bar < 8; ++bar) {
      const int x = (2 * bar + 1) * kWidth / 16;
      const core::Bgr8 got = frame.bgr.at(x, y);
      const Rgb& want = kBars[bar];
      EXPECT_NEAR(got.r, want.r, kColourTolerance) << want.name << " bar at (" << x << "," << y << "): R";
      EXPECT_NEAR(got.g, want.g, kColourTolerance) << want.name << " bar at (" << x << "," << y << "): G";
      EXPECT_NEAR(got.b, want.b, kColourTolerance) << want.name << " bar at (" << x << "," << y << "): B";
    }
  }
  cam.stop();
  cam.close();
}

// Sets vivid's drop percentage back to 0 however the test ends.
struct DropPercentage {
  std::string node;
  std::string set(int percent) const { return vm_guest::set_v4l2_control(node, "Percentage of Dropped Buffers", percent); }
  ~DropPercentage() { set(0); }
};

TEST(VividStall, DroppingEveryBufferGivesOneTimeoutAndRestartStreamsAgain) {
  const std::string node = vivid_node(1);
  ASSERT_FALSE(node.empty()) << "no vivid-001-vid-cap node";
  constexpr int kStallMs = 1500;
  hal::V4L2ColorCamera cam({.device = device_params(node, kStallMs), .format = hal::ColorPixelFormat::Yuyv});
  auto opened = cam.open();
  ASSERT_TRUE(opened) << opened.error().message;
  ASSERT_TRUE(cam.start());
  core::ColorFrame frame;
  frame.bgr.allocate(kWidth, kHeight);
  ASSERT_TRUE(stream(cam, frame, 3, [](const core::ColorFrame&) {}));

  DropPercentage drop{node};
  const std::string err = drop.set(100);
  ASSERT_EQ(err, "") << err;

  // A daemon-like loop: read whatever is readable (frames in flight before
  // the control took effect), ask check_stall() every 100 ms.
  int timeouts = 0;
  std::int64_t first_timeout_us = -1;
  const std::int64_t start_us = hal::monotonic_now_us();
  for (;;) {
    const std::int64_t now = hal::monotonic_now_us();
    if (first_timeout_us >= 0 && now - first_timeout_us > 2 * kStallMs * 1000) break;  // long enough to see a repeat
    if (now - start_us > 30'000'000) break;
    if (wait_readable(cam.fd(), 100)) {
      const hal::FrameStatus s = cam.read(frame);
      ASSERT_TRUE(s == hal::FrameStatus::Ok || s == hal::FrameStatus::Again)
          << "read() while stalled gave " << hal::frame_status_name(s) << ": " << cam.last_error();
    }
    if (cam.check_stall(hal::monotonic_now_us()) == hal::FrameStatus::Timeout) {
      ++timeouts;
      if (first_timeout_us < 0) first_timeout_us = hal::monotonic_now_us();
    }
  }
  ASSERT_GE(first_timeout_us, 0) << "no Timeout within 30 s with every buffer dropped";
  EXPECT_EQ(timeouts, 1) << "Timeout must be reported once per stall";
  EXPECT_EQ(cam.stats().stalls, 1u);
  EXPECT_NE(cam.last_error().find("no frame for"), std::string_view::npos) << cam.last_error();

  ASSERT_EQ(drop.set(0), "");
  auto restarted = cam.restart();
  ASSERT_TRUE(restarted) << restarted.error().message;
  const std::uint64_t before = cam.stats().frames;
  ASSERT_TRUE(stream(cam, frame, 3, [](const core::ColorFrame&) {}));
  EXPECT_EQ(cam.stats().frames, before + 3);
  EXPECT_EQ(cam.check_stall(hal::monotonic_now_us()), hal::FrameStatus::Ok);
  EXPECT_EQ(cam.stats().stalls, 1u) << "restart() must keep the counters";
  cam.stop();
  cam.close();
}

// Last in this file: it takes every vivid node away for a moment.
TEST(VividDeviceLoss, UnbindReportsNoDeviceOnceWithoutSpinningAndRebindStreamsAgain) {
  const std::string node = vivid_node(0);
  ASSERT_FALSE(node.empty()) << "no vivid-000-vid-cap node";
  auto cam = std::make_unique<hal::V4L2ColorCamera>(
      hal::V4L2ColorParams{.device = device_params(node), .format = hal::ColorPixelFormat::Yuyv});
  auto opened = cam->open();
  ASSERT_TRUE(opened) << opened.error().message;
  ASSERT_TRUE(cam->start());
  core::ColorFrame frame;
  frame.bgr.allocate(kWidth, kHeight);
  ASSERT_TRUE(stream(*cam, frame, 3, [](const core::ColorFrame&) {}));

  const std::string unbound = vm_guest::write_text(std::string(kDriver) + "/unbind", kPlatformDevice);
  ASSERT_EQ(unbound, "") << unbound;

  // One second of a daemon-like loop: poll the fd while it is open; on
  // NoDevice ask once more (must not repeat NoDevice), then close() as the
  // contract says. Every poll wakeup and read() is counted: a loop that keeps
  // waking on a dead fd would show here.
  int wakeups = 0, reads = 0, no_device = 0, unsupported_after = 0;
  const std::int64_t end_us = hal::monotonic_now_us() + 1'000'000;
  while (hal::monotonic_now_us() < end_us) {
    if (cam->fd() < 0) {
      sleep_ms(50);
      continue;
    }
    if (!wait_readable(cam->fd(), 100)) continue;
    ++wakeups;
    ++reads;
    const hal::FrameStatus s = cam->read(frame);
    if (s == hal::FrameStatus::NoDevice) {
      ++no_device;
      EXPECT_NE(cam->last_error().find(node), std::string_view::npos)
          << "last_error() must name the device: " << cam->last_error();
      ++reads;
      if (cam->read(frame) == hal::FrameStatus::Unsupported) ++unsupported_after;
      cam->close();
      EXPECT_EQ(cam->fd(), -1);
    }
  }
  EXPECT_EQ(no_device, 1) << "NoDevice must be reported exactly once";
  EXPECT_EQ(unsupported_after, 1) << "after NoDevice, read() must give Unsupported until close()+open()";
  EXPECT_LE(wakeups, 5) << "poll woke " << wakeups << " times in the second after the loss";
  EXPECT_LE(reads, 6);

  // While unbound the node is gone: open() fails and says where.
  auto gone = cam->open();
  EXPECT_FALSE(gone) << "open() succeeded on an unbound device";
  if (!gone) {
    EXPECT_NE(gone.error().message.find(node), std::string::npos) << gone.error().message;
  }

  const std::string bound = vm_guest::write_text(std::string(kDriver) + "/bind", kPlatformDevice);
  ASSERT_EQ(bound, "") << bound;
  // The node comes back through devtmpfs; give udev a moment to settle too.
  std::string again;
  for (int i = 0; i < 100 && again.empty(); ++i) {
    again = vivid_node(0);
    if (again.empty()) sleep_ms(100);
  }
  ASSERT_FALSE(again.empty()) << "vivid-000-vid-cap did not come back after bind";
  if (again != node) {
    // A new minor number is the driver's choice, not hal's: follow it.
    std::cout << "[   INFO   ] vivid-000-vid-cap came back as " << again << " (was " << node << ")\n";
    cam = std::make_unique<hal::V4L2ColorCamera>(
        hal::V4L2ColorParams{.device = device_params(again), .format = hal::ColorPixelFormat::Yuyv});
  }
  core::Result<void> reopened = core::fail(core::Errc::Io, "not tried");
  for (int i = 0; i < 50; ++i) {
    reopened = cam->open();
    if (reopened) break;
    sleep_ms(100);
  }
  ASSERT_TRUE(reopened) << reopened.error().message;
  auto restarted = cam->start();
  ASSERT_TRUE(restarted) << restarted.error().message;
  OrderCheck order;
  EXPECT_TRUE(stream(*cam, frame, 5, [&](const core::ColorFrame& f) {
    order(f.bgr.width(), f.bgr.height(), f.t_us, f.sequence);
  }));
  cam->stop();
  cam->close();
}

}  // namespace
