#include "core/frame.h"

#include <gtest/gtest.h>

#include <limits>

namespace boothscan::core {
namespace {

TEST(Image, ReshapeWithinCapacityKeepsStorage) {
  DepthImage image(64, 48);
  const std::uint16_t* before = image.data();
  ASSERT_TRUE(image.reshape(32, 24));
  EXPECT_EQ(image.data(), before);
  EXPECT_EQ(image.view().stride_bytes, 32 * 2);
  EXPECT_FALSE(image.reshape(65, 48)) << "reshape past capacity must refuse, not allocate";
  EXPECT_EQ(image.width(), 32);
}

TEST(ImageView, RowHonoursStride) {
  std::uint16_t pixels[3 * 5] = {};
  DepthMutView view{pixels, 3, 3, 5 * 2};
  view.at(2, 1) = 7;
  EXPECT_EQ(pixels[5 + 2], 7);
  DepthView read_only = view;
  EXPECT_EQ(read_only.at(2, 1), 7);
}

TEST(Intrinsics, RejectsZeroAndNan) {
  Intrinsics k{525, 525, 319.5, 239.5, 640, 480};
  EXPECT_TRUE(k.valid());
  k.fx = 0;
  EXPECT_FALSE(k.valid());
  k.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(k.valid());
}

}  // namespace
}  // namespace boothscan::core
