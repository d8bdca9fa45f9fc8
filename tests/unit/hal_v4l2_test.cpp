// V4L2 error paths that need no device. Streaming itself is tested in the VM with vivid.
#include "hal/v4l2_camera.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/support/temp_dir.h"

namespace boothscan::hal {
namespace {

V4L2DepthParams depth_at(const std::string& path) {
  V4L2DepthParams p;
  p.device.device = path;
  return p;
}

TEST(V4L2Camera, AMissingPathIsAnIoErrorNamingThePath) {
  V4L2DepthCamera cam(depth_at("/dev/boothscan-no-such-video"));
  const auto r = cam.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Io);
  EXPECT_NE(r.error().message.find("/dev/boothscan-no-such-video"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("No such file"), std::string::npos) << r.error().message;
  EXPECT_EQ(cam.fd(), -1);
}

TEST(V4L2Camera, ARegularFileIsRefusedAsNotAV4L2Device) {
  test::TempDir dir("v4l2");
  const auto file = dir / "video0";
  std::ofstream(file) << "not a camera";
  V4L2ColorParams p;
  p.device.device = file.string();
  V4L2ColorCamera cam(p);
  const auto r = cam.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Device);
  EXPECT_NE(r.error().message.find(file.string() + ": not a V4L2 device"), std::string::npos) << r.error().message;
  EXPECT_EQ(cam.fd(), -1) << "a refused device must not keep its fd";
}

TEST(V4L2Camera, ACharacterDeviceThatIsNotVideoIsRefused) {
  V4L2DepthCamera cam(depth_at("/dev/null"));
  const auto r = cam.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::Device);
  EXPECT_NE(r.error().message.find("/dev/null: not a V4L2 device (VIDIOC_QUERYCAP"), std::string::npos)
      << r.error().message;
}

TEST(V4L2Camera, PackedY14WithoutAFourccIsAConfigurationError) {
  V4L2DepthParams p = depth_at("/dev/null");
  p.format = DepthFormat::Y14Packed;
  V4L2DepthCamera cam(p);
  const auto r = cam.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::InvalidInput);
  EXPECT_NE(r.error().message.find("Y14_PACKED"), std::string::npos) << r.error().message;
}

TEST(V4L2Camera, BufferCountOutOfRangeIsRefusedBeforeOpening) {
  V4L2DepthParams p = depth_at("/dev/boothscan-no-such-video");
  p.device.buffer_count = 1;
  V4L2DepthCamera cam(p);
  const auto r = cam.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, core::Errc::InvalidInput);
  EXPECT_NE(r.error().message.find("buffer_count 1"), std::string::npos) << r.error().message;
}

TEST(V4L2Camera, FramePathBeforeOpenSaysUnsupportedWithoutCrashing) {
  V4L2DepthCamera cam(depth_at("/dev/boothscan-no-such-video"));
  core::DepthFrame frame;
  frame.depth_mm.allocate(640, 480);
  EXPECT_EQ(cam.read(frame), FrameStatus::Unsupported);
  EXPECT_EQ(cam.check_stall(1'000'000'000), FrameStatus::Ok) << "not streaming: no stall";
  EXPECT_FALSE(cam.start().has_value());
  cam.stop();
  cam.close();
  cam.close();
}

}  // namespace
}  // namespace boothscan::hal
