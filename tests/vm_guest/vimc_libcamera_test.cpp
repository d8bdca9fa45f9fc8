// tests/vm_guest/vimc_libcamera_test.cpp — hal's libcamera colour camera
// against the kernel's vimc driver (built out of tree by
// tests/vm/build_modules.sh): libcamera's vimc pipeline handler drives its
// sensor -> debayer -> scaler -> capture graph, as on a board whose CSI
// camera needs a media-controller pipeline. libcamera finds the camera only
// through udev, which tests/vm/guest_init.sh starts.
//
// vimc's sensor draws the same 75% colour bars as vivid (white at the left,
// black at the right), in Bayer, so after the debayer the left columns are
// far brighter than the right ones.
#include <gtest/gtest.h>

#include <cstdlib>

#include "hal/clock.h"
#include "hal/libcamera_color_camera.h"
#include "tests/vm_guest/guest_devices.h"

namespace {

using namespace boothscan;

// libcamera 0.0.3's vimc handler adjusts 640x480 to 636x480 (it sizes the
// sensor for a x3 scaler and aligns it); hal takes only the size it asked
// for, so ask for one the handler keeps.
constexpr int kWidth = 636;
constexpr int kHeight = 480;
// libcamera's first request waits for the whole pipeline under emulation.
constexpr int kFrameTimeoutMs = 30000;

int mean_luma(const core::ColorImage& img, int x0, int x1, int y0, int y1) {
  long sum = 0, n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const core::Bgr8 p = img.at(x, y);
      sum += (p.r * 77 + p.g * 150 + p.b * 29) >> 8;
      ++n;
    }
  return n > 0 ? static_cast<int>(sum / n) : 0;
}

TEST(VimcLibcamera, DeliversTenColourFramesOfTheConfiguredSizeInOrder) {
  hal::LibcameraColorCamera cam({.camera_id = "", .width = kWidth, .height = kHeight, .buffer_count = 4,
                                 .stall_timeout_ms = kFrameTimeoutMs});
  auto opened = cam.open();
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_NE(cam.name().find("vimc"), std::string_view::npos) << "the first camera should be vimc's: " << cam.name();
  auto started = cam.start();
  ASSERT_TRUE(started) << started.error().message;

  core::ColorFrame frame;
  frame.bgr.allocate(kWidth, kHeight);
  int got = 0;
  std::int64_t last_t_us = -1;
  while (got < 10) {
    ASSERT_TRUE(vm_guest::wait_readable(cam.fd(), kFrameTimeoutMs))
        << cam.name() << ": no frame within " << kFrameTimeoutMs << " ms after " << got;
    const hal::FrameStatus s = cam.read(frame);
    if (s == hal::FrameStatus::Again) continue;
    ASSERT_EQ(s, hal::FrameStatus::Ok) << hal::frame_status_name(s) << " after " << got << " frames: " << cam.last_error();
    ++got;
    EXPECT_EQ(frame.bgr.width(), kWidth);
    EXPECT_EQ(frame.bgr.height(), kHeight);
    EXPECT_GT(frame.t_us, last_t_us) << "frame " << got << ": timestamp did not increase";
    EXPECT_LT(std::llabs(hal::monotonic_now_us() - frame.t_us), 10'000'000) << "frame " << got << ": not on CLOCK_MONOTONIC";
    last_t_us = frame.t_us;
  }
  EXPECT_EQ(cam.stats().frames, 10u);
  EXPECT_EQ(cam.check_stall(hal::monotonic_now_us()), hal::FrameStatus::Ok);

  // White bar (left eighth) against black bar (right eighth), away from edges.
  const int white = mean_luma(frame.bgr, kWidth / 64, kWidth / 8 - kWidth / 64, kHeight / 4, kHeight * 3 / 4);
  const int black = mean_luma(frame.bgr, kWidth * 7 / 8 + kWidth / 64, kWidth - kWidth / 64, kHeight / 4, kHeight * 3 / 4);
  EXPECT_GT(white, black + 80) << "left (white bar) luma " << white << ", right (black bar) luma " << black;
  cam.stop();
  cam.close();
}

}  // namespace
