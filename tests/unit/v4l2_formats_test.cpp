// Pixel-format converters, byte-exact on hand-built buffers, with padded
// strides and truncated buffers for every format.
#include "hal/pixel_formats.h"

#include <gtest/gtest.h>
#include <turbojpeg.h>

#include <cstdint>
#include <vector>

namespace boothscan::hal {
namespace {

using Bytes = std::vector<std::uint8_t>;

// A destination with a sentinel-filled padded stride, so writes past a row's width show.
struct DepthOut {
  int width, height, stride_px;
  std::vector<std::uint16_t> pixels;
  DepthOut(int w, int h, int pad = 2) : width(w), height(h), stride_px(w + pad), pixels((w + pad) * h, 0xBEEF) {}
  core::DepthMutView view() { return {pixels.data(), width, height, stride_px * 2}; }
  std::uint16_t at(int x, int y) const { return pixels[y * stride_px + x]; }
  bool padding_untouched() const {
    for (int y = 0; y < height; ++y)
      for (int x = width; x < stride_px; ++x)
        if (pixels[y * stride_px + x] != 0xBEEF) return false;
    return true;
  }
};

struct ColorOut {
  int width, height, stride_px;
  std::vector<core::Bgr8> pixels;
  ColorOut(int w, int h, int pad = 1)
      : width(w), height(h), stride_px(w + pad), pixels((w + pad) * h, core::Bgr8{0xAA, 0xBB, 0xCC}) {}
  core::ColorMutView view() { return {pixels.data(), width, height, stride_px * 3}; }
  core::Bgr8 at(int x, int y) const { return pixels[y * stride_px + x]; }
};

// Rows of `row_bytes` payload followed by `pad` bytes of 0xEE.
Bytes with_padding(const std::vector<Bytes>& rows, int pad) {
  Bytes out;
  for (const auto& r : rows) {
    out.insert(out.end(), r.begin(), r.end());
    out.insert(out.end(), pad, 0xEE);
  }
  return out;
}

FrameLayout layout(int w, int h, std::size_t stride) { return {w, h, static_cast<std::ptrdiff_t>(stride)}; }

TEST(Z16, ReadsLittleEndianMillimetresAndSkipsRowPadding) {
  const Bytes buf = with_padding({{0x34, 0x12, 0x00, 0x00, 0xff, 0xff}, {0x01, 0x00, 0xe8, 0x03, 0x00, 0x80}}, 3);
  DepthOut out(3, 2);
  ASSERT_EQ(convert_depth(DepthFormat::Z16, buf, layout(3, 2, 9), {}, out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), 0x1234);
  EXPECT_EQ(out.at(1, 0), 0) << "0 stays 0 (no data)";
  EXPECT_EQ(out.at(2, 0), 0xffff);
  EXPECT_EQ(out.at(0, 1), 1);
  EXPECT_EQ(out.at(1, 1), 1000);
  EXPECT_EQ(out.at(2, 1), 0x8000);
  EXPECT_TRUE(out.padding_untouched());
}

TEST(Y16, AppliesScaleAndOffsetRoundingAndClamping) {
  // raw 0, 10, 1000, 60000 with mm = raw*0.25 + 2 -> 0 (no data), 4.5 -> 5, 252, 15002; and scale 2 clamps.
  const Bytes buf = {0x00, 0x00, 0x0a, 0x00, 0xe8, 0x03, 0x60, 0xea};
  DepthOut out(4, 1);
  ASSERT_EQ(convert_depth(DepthFormat::Y16, buf, layout(4, 1, 8), {.scale = 0.25, .offset_mm = 2}, out.view()),
            FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), 0);
  EXPECT_EQ(out.at(1, 0), 5);
  EXPECT_EQ(out.at(2, 0), 252);
  EXPECT_EQ(out.at(3, 0), 15002);
  ASSERT_EQ(convert_depth(DepthFormat::Y16, buf, layout(4, 1, 8), {.scale = 2.0}, out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(3, 0), 65535) << "120000 mm must clamp to 65535";
  ASSERT_EQ(convert_depth(DepthFormat::Y16, buf, layout(4, 1, 8), {.scale = 1.0, .offset_mm = -100}, out.view()),
            FrameStatus::Ok);
  EXPECT_EQ(out.at(1, 0), 0) << "a non-zero raw mapping below 0 mm is no data";
  EXPECT_EQ(out.at(2, 0), 900);
}

TEST(Y16Be, ReadsBigEndian) {
  const Bytes buf = with_padding({{0x12, 0x34, 0x00, 0x07}}, 1);
  DepthOut out(2, 1);
  ASSERT_EQ(convert_depth(DepthFormat::Y16Be, buf, layout(2, 1, 5), {}, out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), 0x1234);
  EXPECT_EQ(out.at(1, 0), 7);
}

TEST(Y10BPack, UnpacksFourPixelsFromFiveBytes) {
  // p0=0x3FF p1=0x001 p2=0x2AA p3=0x155: bits 1111111111 0000000001 1010101010 0101010101
  // -> 11111111 11000000 00011010 10101001 01010101
  const Bytes row = {0xff, 0xc0, 0x1a, 0xa9, 0x55};
  DepthOut out(4, 2);
  const Bytes buf = with_padding({row, row}, 3);
  ASSERT_EQ(convert_depth(DepthFormat::Y10BPack, buf, layout(4, 2, 8), {}, out.view()), FrameStatus::Ok);
  for (int y = 0; y < 2; ++y) {
    EXPECT_EQ(out.at(0, y), 0x3ff);
    EXPECT_EQ(out.at(1, y), 0x001);
    EXPECT_EQ(out.at(2, y), 0x2aa);
    EXPECT_EQ(out.at(3, y), 0x155);
  }
  EXPECT_TRUE(out.padding_untouched());
}

TEST(Y10BPack, HandlesAWidthThatIsNotAMultipleOfFour) {
  // 6 pixels = 60 bits = 8 bytes (4 padding bits). p4 = 0x200, p5 = 0x003.
  // 5 bytes as above then 1000000000 0000000011 0000 -> 10000000 00000000 00110000
  const Bytes row = {0xff, 0xc0, 0x1a, 0xa9, 0x55, 0x80, 0x00, 0x30};
  DepthOut out(6, 1);
  ASSERT_EQ(min_row_bytes(DepthFormat::Y10BPack, 6), 8);
  ASSERT_EQ(convert_depth(DepthFormat::Y10BPack, row, layout(6, 1, 8), {}, out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(3, 0), 0x155);
  EXPECT_EQ(out.at(4, 0), 0x200);
  EXPECT_EQ(out.at(5, 0), 0x003);
}

TEST(Y14Packed, UnpacksFourPixelsFromSevenBytesLittleEndian) {
  // p0=0x3FFF p1=0x0001 p2=0x2AAA p3=0x1555 as a 56-bit little-endian integer:
  // v = p0 | p1<<14 | p2<<28 | p3<<42
  const std::uint64_t v = 0x3fffull | (0x0001ull << 14) | (0x2aaaull << 28) | (0x1555ull << 42);
  Bytes row(7);
  for (int i = 0; i < 7; ++i) row[i] = static_cast<std::uint8_t>(v >> (8 * i));
  // The header's formulas, spelled out by hand for the same bytes.
  EXPECT_EQ((row[0] | (row[1] & 0x3f) << 8), 0x3fff);
  EXPECT_EQ((row[5] >> 2 | row[6] << 6), 0x1555);
  DepthOut out(4, 2);
  const Bytes buf = with_padding({row, row}, 1);
  ASSERT_EQ(convert_depth(DepthFormat::Y14Packed, buf, layout(4, 2, 8), {}, out.view()), FrameStatus::Ok);
  for (int y = 0; y < 2; ++y) {
    EXPECT_EQ(out.at(0, y), 0x3fff);
    EXPECT_EQ(out.at(1, y), 0x0001);
    EXPECT_EQ(out.at(2, y), 0x2aaa);
    EXPECT_EQ(out.at(3, y), 0x1555);
  }
  EXPECT_TRUE(out.padding_untouched());
}

TEST(Y14Packed, ReadsTheLastPixelOfAnOddWidthWithoutTheByteBeyondTheRow) {
  // 5 pixels = 70 bits = 9 bytes; p4 = 0x2001 in bits 56..69.
  const std::uint64_t v = 0x0005ull | (0x0006ull << 14) | (0x0007ull << 28) | (0x0008ull << 42);
  Bytes row(9);
  for (int i = 0; i < 7; ++i) row[i] = static_cast<std::uint8_t>(v >> (8 * i));
  row[7] = 0x01;
  row[8] = 0x20;  // 0x2001 = bits 0..13 of row[7] | row[8]<<8
  // A buffer of exactly stride*height with stride == min row: a third byte would be out of bounds.
  DepthOut out(5, 1);
  ASSERT_EQ(convert_depth(DepthFormat::Y14Packed, row, layout(5, 1, 9), {}, out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), 5);
  EXPECT_EQ(out.at(3, 0), 8);
  EXPECT_EQ(out.at(4, 0), 0x2001);
}

TEST(Grey, MapsBrightToNearAndZeroToNoData) {
  const Bytes buf = with_padding({{0, 1, 255, 128}}, 2);
  DepthOut out(4, 1);
  ASSERT_EQ(convert_depth(DepthFormat::Grey, buf, layout(4, 1, 6), {.near_mm = 500, .far_mm = 3040}, out.view()),
            FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), 0);
  EXPECT_EQ(out.at(1, 0), 3040);
  EXPECT_EQ(out.at(2, 0), 500);
  EXPECT_EQ(out.at(3, 0), 3040 - 127 * 10) << "linear: 10 mm per step between 1 and 255";
}

TEST(DepthFormats, EveryFormatRefusesTruncatedBuffersAndShortStrides) {
  for (DepthFormat f : {DepthFormat::Z16, DepthFormat::Y16, DepthFormat::Y16Be, DepthFormat::Y10BPack,
                        DepthFormat::Y14Packed, DepthFormat::Grey}) {
    const int w = 5, h = 3;
    const std::ptrdiff_t row = min_row_bytes(f, w);
    const std::size_t stride = static_cast<std::size_t>(row) + 3;
    DepthOut out(w, h);
    Bytes full(stride * h, 0x11);
    EXPECT_EQ(convert_depth(f, full, layout(w, h, stride), {}, out.view()), FrameStatus::Ok) << format_name(f);
    // One byte short: the converter must refuse before reading (ASan/valgrind would see a read past the end).
    Bytes shorter(full.begin(), full.end() - 1);
    EXPECT_EQ(convert_depth(f, std::span(shorter), layout(w, h, stride), {}, out.view()), FrameStatus::BadFrame)
        << format_name(f) << ": expected BadFrame for " << shorter.size() << " bytes < " << full.size();
    EXPECT_EQ(convert_depth(f, full, layout(w, h, static_cast<std::size_t>(row) - 1), {}, out.view()),
              FrameStatus::BadFrame)
        << format_name(f) << ": stride below the minimal row bytes";
    EXPECT_EQ(convert_depth(f, full, layout(w + 1, h, stride), {}, out.view()), FrameStatus::BadFrame)
        << format_name(f) << ": layout size differs from the destination";
    EXPECT_EQ(convert_depth(f, {}, layout(w, h, stride), {}, out.view()), FrameStatus::BadFrame) << format_name(f);
  }
}

TEST(Yuyv, ConvertsBt601LimitedRangeToBgr) {
  // Y=16 black, Y=235 white (neutral chroma); pure red in BT.601 limited: Y=81 U=90 V=240.
  const Bytes buf = with_padding({{16, 128, 235, 128}, {81, 90, 81, 240}}, 4);
  ColorOut out(2, 2);
  ASSERT_EQ(convert_color(ColorPixelFormat::Yuyv, buf, layout(2, 2, 8), out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), (core::Bgr8{0, 0, 0}));
  EXPECT_EQ(out.at(1, 0), (core::Bgr8{255, 255, 255}));
  // C=65 D=-38 E=112: R=(19370+45808+128)>>8=255, G=(19370+3800-23296+128)>>8=0, B=(19370-19608+128)>>8 -> 0
  EXPECT_EQ(out.at(0, 1), (core::Bgr8{0, 0, 255}));
  EXPECT_EQ(out.at(1, 1), (core::Bgr8{0, 0, 255}));
  EXPECT_EQ(out.pixels[2], (core::Bgr8{0xAA, 0xBB, 0xCC})) << "destination padding written";
}

TEST(Yuyv, GivesEachPixelOfAPairItsOwnLuma) {
  // Y0=100 Y1=200, U=V=128: grey (298*84+128)>>8=98 and (298*184+128)>>8=214.
  const Bytes buf = {100, 128, 200, 128};
  ColorOut out(2, 1);
  ASSERT_EQ(convert_color(ColorPixelFormat::Yuyv, buf, layout(2, 1, 4), out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), (core::Bgr8{98, 98, 98}));
  EXPECT_EQ(out.at(1, 0), (core::Bgr8{214, 214, 214}));
}

TEST(Yuyv, OddWidthUsesTheLastPairsFirstSample) {
  const Bytes buf = {16, 128, 235, 128, 235, 128, 16, 128};  // 3 pixels need 8 bytes
  ColorOut out(3, 1);
  ASSERT_EQ(convert_color(ColorPixelFormat::Yuyv, buf, layout(3, 1, 8), out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(2, 0), (core::Bgr8{255, 255, 255}));
  EXPECT_EQ(out.pixels[3], (core::Bgr8{0xAA, 0xBB, 0xCC}));
}

TEST(Rgb3, SwapsToBgrAndSkipsPadding) {
  const Bytes buf = with_padding({{1, 2, 3, 4, 5, 6}, {7, 8, 9, 10, 11, 12}}, 2);
  ColorOut out(2, 2);
  ASSERT_EQ(convert_color(ColorPixelFormat::Rgb3, buf, layout(2, 2, 8), out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), (core::Bgr8{3, 2, 1}));
  EXPECT_EQ(out.at(1, 1), (core::Bgr8{12, 11, 10}));
}

TEST(Bgr3, CopiesBytesAsTheyAre) {
  const Bytes buf = with_padding({{1, 2, 3, 4, 5, 6}, {7, 8, 9, 10, 11, 12}}, 1);
  ColorOut out(2, 2);
  ASSERT_EQ(convert_color(ColorPixelFormat::Bgr3, buf, layout(2, 2, 7), out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), (core::Bgr8{1, 2, 3}));
  EXPECT_EQ(out.at(1, 1), (core::Bgr8{10, 11, 12}));
}

TEST(ColorFormats, EveryRowFormatRefusesTruncatedBuffersAndShortStrides) {
  for (ColorPixelFormat f : {ColorPixelFormat::Yuyv, ColorPixelFormat::Rgb3, ColorPixelFormat::Bgr3}) {
    const int w = 3, h = 2;
    const std::ptrdiff_t row = min_row_bytes(f, w);
    const std::size_t stride = static_cast<std::size_t>(row) + 2;
    ColorOut out(w, h);
    Bytes full(stride * h, 0x80);
    EXPECT_EQ(convert_color(f, full, layout(w, h, stride), out.view()), FrameStatus::Ok) << format_name(f);
    Bytes shorter(full.begin(), full.end() - 1);
    EXPECT_EQ(convert_color(f, std::span(shorter), layout(w, h, stride), out.view()), FrameStatus::BadFrame)
        << format_name(f);
    EXPECT_EQ(convert_color(f, full, layout(w, h, static_cast<std::size_t>(row) - 1), out.view()),
              FrameStatus::BadFrame)
        << format_name(f);
  }
  ColorOut out(2, 2);
  Bytes any(64, 0);
  EXPECT_EQ(convert_color(ColorPixelFormat::Mjpg, any, layout(2, 2, 8), out.view()), FrameStatus::Unsupported);
}

TEST(Nv12, SharesEachChromaPairAcrossATwoByTwoBlock) {
  // 3x3 image, stride 5: Y rows, then 2 chroma rows (U V U V pad).
  const Bytes y_plane = with_padding({{16, 235, 16}, {235, 16, 235}, {81, 81, 81}}, 2);
  // Block (0,0): neutral; block (2,0): neutral; block (0,2) and (2,2): red chroma.
  const Bytes uv_plane = with_padding({{128, 128, 128, 128}, {90, 240, 90, 240}}, 1);
  ColorOut out(3, 3);
  ASSERT_EQ(convert_nv12(y_plane, uv_plane, layout(3, 3, 5), out.view()), FrameStatus::Ok);
  EXPECT_EQ(out.at(0, 0), (core::Bgr8{0, 0, 0}));
  EXPECT_EQ(out.at(1, 0), (core::Bgr8{255, 255, 255}));
  EXPECT_EQ(out.at(0, 1), (core::Bgr8{255, 255, 255}));
  EXPECT_EQ(out.at(2, 1), (core::Bgr8{255, 255, 255})) << "odd last column uses the last pair";
  EXPECT_EQ(out.at(0, 2), (core::Bgr8{0, 0, 255}));
  EXPECT_EQ(out.at(2, 2), (core::Bgr8{0, 0, 255}));
  EXPECT_EQ(out.pixels[3], (core::Bgr8{0xAA, 0xBB, 0xCC}));
}

TEST(Nv12, RefusesAShortChromaPlaneOrStride) {
  const Bytes y_plane(4 * 4, 100), uv_plane(4 * 2, 128);
  ColorOut out(4, 4);
  EXPECT_EQ(convert_nv12(y_plane, uv_plane, layout(4, 4, 4), out.view()), FrameStatus::Ok);
  const Bytes short_uv(4 * 2 - 1, 128);
  EXPECT_EQ(convert_nv12(y_plane, short_uv, layout(4, 4, 4), out.view()), FrameStatus::BadFrame);
  const Bytes short_y(4 * 4 - 1, 100);
  EXPECT_EQ(convert_nv12(short_y, uv_plane, layout(4, 4, 4), out.view()), FrameStatus::BadFrame);
  EXPECT_EQ(convert_nv12(y_plane, uv_plane, layout(4, 4, 3), out.view()), FrameStatus::BadFrame);
}

// A JPEG of a w x h BGR image, made with libturbojpeg (test-only encoder).
Bytes encode_jpeg(const std::vector<core::Bgr8>& bgr, int w, int h) {
  tjhandle enc = tjInitCompress();
  unsigned char* jpeg = nullptr;
  unsigned long size = 0;
  EXPECT_EQ(tjCompress2(enc, reinterpret_cast<const unsigned char*>(bgr.data()), w, w * 3, h, TJPF_BGR, &jpeg, &size,
                        TJSAMP_444, 100, 0),
            0);
  Bytes out(jpeg, jpeg + size);
  tjFree(jpeg);
  tjDestroy(enc);
  return out;
}

TEST(Mjpg, DecodesIntoAPaddedViewLikeAReferenceDecode) {
  const int w = 16, h = 8;
  std::vector<core::Bgr8> src(w * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      src[y * w + x] = core::Bgr8{static_cast<std::uint8_t>(x * 16), static_cast<std::uint8_t>(y * 32), 200};
  Bytes jpeg = encode_jpeg(src, w, h);
  jpeg.insert(jpeg.end(), 32, 0x00);  // UVC-style padding after EOI

  // Reference: libturbojpeg straight into a tight buffer.
  std::vector<core::Bgr8> ref(w * h);
  tjhandle dec = tjInitDecompress();
  ASSERT_EQ(tjDecompress2(dec, jpeg.data(), jpeg.size(), reinterpret_cast<unsigned char*>(ref.data()), w, w * 3, h,
                          TJPF_BGR, 0),
            0);
  tjDestroy(dec);

  MjpegDecoder decoder;
  ASSERT_TRUE(decoder.valid());
  ColorOut out(w, h, 3);
  ASSERT_EQ(decoder.decode(jpeg, out.view()), FrameStatus::Ok);
  int worst = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      ASSERT_EQ(out.at(x, y), ref[y * w + x]) << "pixel " << x << "," << y;
      worst = std::max(worst, std::abs(out.at(x, y).b - src[y * w + x].b));
    }
  EXPECT_LE(worst, 8) << "quality-100 JPEG should stay near the source";
  EXPECT_EQ(out.pixels[w], (core::Bgr8{0xAA, 0xBB, 0xCC})) << "destination padding written";
}

TEST(Mjpg, RefusesTruncatedGarbageAndWrongSizeFrames) {
  const int w = 16, h = 16;
  std::vector<core::Bgr8> src(w * h, core::Bgr8{10, 20, 30});
  const Bytes jpeg = encode_jpeg(src, w, h);
  MjpegDecoder decoder;
  ColorOut out(w, h);
  const Bytes cut(jpeg.begin(), jpeg.begin() + static_cast<std::ptrdiff_t>(jpeg.size() / 2));
  EXPECT_EQ(decoder.decode(cut, out.view()), FrameStatus::BadFrame) << "a frame cut short has no EOI";
  const Bytes garbage(200, 0x5a);
  EXPECT_EQ(decoder.decode(garbage, out.view()), FrameStatus::BadFrame);
  EXPECT_EQ(decoder.decode({}, out.view()), FrameStatus::BadFrame);
  ColorOut other(8, 16);
  EXPECT_EQ(decoder.decode(jpeg, other.view()), FrameStatus::BadFrame) << "16x16 JPEG into an 8x16 view";
  EXPECT_EQ(decoder.decode(jpeg, out.view()), FrameStatus::Ok) << "the decoder recovers after errors";
}

TEST(FormatNames, RoundTripAndFourccs) {
  for (DepthFormat f : {DepthFormat::Z16, DepthFormat::Y16, DepthFormat::Y16Be, DepthFormat::Y10BPack,
                        DepthFormat::Y14Packed, DepthFormat::Grey})
    EXPECT_EQ(depth_format_from_name(format_name(f)), f);
  for (ColorPixelFormat f : {ColorPixelFormat::Yuyv, ColorPixelFormat::Mjpg, ColorPixelFormat::Rgb3,
                             ColorPixelFormat::Bgr3})
    EXPECT_EQ(color_format_from_name(format_name(f)), f);
  EXPECT_FALSE(depth_format_from_name("Z32"));
  EXPECT_STREQ(fourcc_text(default_fourcc(DepthFormat::Z16)).text, "Z16 ");
  EXPECT_STREQ(fourcc_text(default_fourcc(DepthFormat::Y16Be)).text, "Y16 -BE");
  EXPECT_STREQ(fourcc_text(default_fourcc(ColorPixelFormat::Mjpg)).text, "MJPG");
}

}  // namespace
}  // namespace boothscan::hal
