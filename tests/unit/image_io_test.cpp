#include "core/image_io.h"

#include <gtest/gtest.h>
#include <png.h>

#include <csetjmp>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tests/support/temp_dir.h"

namespace boothscan::core {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::vector<std::uint8_t> read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// Writes a PNG whose rows are given exactly as they are on disk (16-bit
// samples big-endian), so the reader is checked against libpng, not against
// our own writer.
struct RawPng {
  int width = 0, height = 0, bit_depth = 8, color_type = PNG_COLOR_TYPE_GRAY;
  bool interlaced = false;
  std::vector<std::vector<std::uint8_t>> rows;
  std::vector<png_color> palette;
  std::vector<std::uint8_t> palette_alpha;
};

void write_raw_png(const fs::path& path, const RawPng& spec) {
  std::FILE* fp = std::fopen(path.c_str(), "wb");
  ASSERT_NE(fp, nullptr) << path;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(fp);
    FAIL() << "libpng failed writing the test input " << path;
  }
  png_init_io(png, fp);
  png_set_IHDR(png, info, spec.width, spec.height, spec.bit_depth, spec.color_type,
               spec.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (!spec.palette.empty())
    png_set_PLTE(png, info, spec.palette.data(), static_cast<int>(spec.palette.size()));
  if (!spec.palette_alpha.empty())
    png_set_tRNS(png, info, spec.palette_alpha.data(), static_cast<int>(spec.palette_alpha.size()), nullptr);
  png_write_info(png, info);
  std::vector<png_bytep> pointers;
  for (const auto& row : spec.rows) pointers.push_back(const_cast<png_bytep>(row.data()));
  png_write_image(png, pointers.data());
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  std::fclose(fp);
}

// Pixels in a buffer with padding at the end of each row, to prove writers
// honour the view's stride.
template <class Pixel>
struct PaddedImage {
  PaddedImage(int w, int h, int padding_pixels) : width(w), height(h), stride_pixels(w + padding_pixels) {
    pixels.resize(static_cast<std::size_t>(stride_pixels) * h);
  }
  Pixel& at(int x, int y) { return pixels[static_cast<std::size_t>(y) * stride_pixels + x]; }
  ImageView<const Pixel> view() const {
    return {pixels.data(), width, height, static_cast<std::ptrdiff_t>(stride_pixels * sizeof(Pixel))};
  }
  int width, height, stride_pixels;
  std::vector<Pixel> pixels;
};

PaddedImage<std::uint16_t> depth_pattern(int w, int h) {
  PaddedImage<std::uint16_t> image(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) image.at(x, y) = static_cast<std::uint16_t>((x * 977 + y * 4099 + 0x0102) & 0xFFFF);
  image.at(0, 0) = 0;
  image.at(1, 0) = 65535;
  return image;
}

PaddedImage<Bgr8> color_pattern(int w, int h) {
  PaddedImage<Bgr8> image(w, h, 1);  // 3-byte padding: rows not 4-byte aligned
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      image.at(x, y) = {static_cast<std::uint8_t>(x * 8), static_cast<std::uint8_t>(y * 8),
                        static_cast<std::uint8_t>(128 + x - y)};
  return image;
}

bool names(const Error& error, const std::string& what) { return error.message.find(what) != std::string::npos; }

// ---------------------------------------------------------------- round trips

TEST(ImageIo, Png16RoundTripIsBitExactFromAStridedView) {
  TempDir dir("image_io");
  const auto source = depth_pattern(37, 23);
  ASSERT_TRUE(write_png16(dir / "d.png", source.view()));
  DepthImage back;
  auto read = read_png16(dir / "d.png", back);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(back.width(), 37);
  ASSERT_EQ(back.height(), 23);
  for (int y = 0; y < 23; ++y)
    for (int x = 0; x < 37; ++x) ASSERT_EQ(back.at(x, y), source.view().at(x, y)) << "at " << x << "," << y;
}

TEST(ImageIo, Png16IsBigEndianOnDisk) {
  TempDir dir("image_io");
  RawPng spec{2, 1, 16, PNG_COLOR_TYPE_GRAY, false, {{0x01, 0x02, 0xFF, 0x00}}, {}, {}};
  write_raw_png(dir / "be.png", spec);
  DepthImage back;
  ASSERT_TRUE(read_png16(dir / "be.png", back));
  EXPECT_EQ(back.at(0, 0), 0x0102);
  EXPECT_EQ(back.at(1, 0), 0xFF00);
}

TEST(ImageIo, Png8RoundTripIsBitExact) {
  TempDir dir("image_io");
  PaddedImage<std::uint8_t> source(19, 7, 5);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 19; ++x) source.at(x, y) = static_cast<std::uint8_t>(x * 13 + y * 31);
  ASSERT_TRUE(write_png8(dir / "g.png", source.view()));
  GreyImage back;
  ASSERT_TRUE(read_png8(dir / "g.png", back));
  ASSERT_EQ(back.width(), 19);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 19; ++x) ASSERT_EQ(back.at(x, y), source.view().at(x, y));
}

TEST(ImageIo, ColorPngRoundTripIsBitExactFromAStridedView) {
  TempDir dir("image_io");
  const auto source = color_pattern(21, 11);
  ASSERT_TRUE(write_png_color(dir / "c.png", source.view()));
  ColorImage back;
  auto read = read_color(dir / "c.png", back);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(back.width(), 21);
  ASSERT_EQ(back.height(), 11);
  for (int y = 0; y < 11; ++y)
    for (int x = 0; x < 21; ++x) ASSERT_EQ(back.at(x, y), source.view().at(x, y)) << "at " << x << "," << y;
}

TEST(ImageIo, ColorPngStoresRgbOrder) {
  TempDir dir("image_io");
  const Bgr8 pixel{10, 20, 30};
  ASSERT_TRUE(write_png_color(dir / "c.png", ColorView{&pixel, 1, 1, 3}));
  // An RGB PNG read as written by libpng: compare against a raw RGB file.
  RawPng spec{1, 1, 8, PNG_COLOR_TYPE_RGB, false, {{30, 20, 10}}, {}, {}};
  write_raw_png(dir / "raw.png", spec);
  ColorImage ours, theirs;
  ASSERT_TRUE(read_color(dir / "c.png", ours));
  ASSERT_TRUE(read_color(dir / "raw.png", theirs));
  EXPECT_EQ(ours.at(0, 0), pixel);
  EXPECT_EQ(theirs.at(0, 0), pixel);
}

double mean_abs_difference(const ColorImage& a, ColorView b) {
  double sum = 0;
  for (int y = 0; y < b.height; ++y)
    for (int x = 0; x < b.width; ++x) {
      const Bgr8 p = a.at(x, y), q = b.at(x, y);
      sum += std::abs(p.b - q.b) + std::abs(p.g - q.g) + std::abs(p.r - q.r);
    }
  return sum / (3.0 * b.width * b.height);
}

TEST(ImageIo, JpegRoundTripIsClose) {
  TempDir dir("image_io");
  const auto source = color_pattern(32, 24);
  ASSERT_TRUE(write_jpeg_color(dir / "c.jpg", source.view(), 95));
  ColorImage back;
  auto read = read_color(dir / "c.jpg", back);
  ASSERT_TRUE(read) << read.error().message;
  ASSERT_EQ(back.width(), 32);
  ASSERT_EQ(back.height(), 24);
  const double error = mean_abs_difference(back, source.view());
  EXPECT_LT(error, 4.0) << "mean absolute error per channel";
  EXPECT_GT(error, 0.0) << "a lossy JPEG cannot be bit exact on this pattern; was PNG written?";
}

TEST(ImageIo, ReadColorTellsFormatsApartByMagicNotName) {
  TempDir dir("image_io");
  const auto source = color_pattern(16, 8);
  ASSERT_TRUE(write_jpeg_color(dir / "looks_like.png", source.view()));
  ASSERT_TRUE(write_png_color(dir / "looks_like.jpg", source.view()));
  ColorImage jpeg, png;
  auto a = read_color(dir / "looks_like.png", jpeg);
  auto b = read_color(dir / "looks_like.jpg", png);
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(mean_abs_difference(png, source.view()), 0.0);
}

TEST(ImageIo, DecodersFromMemoryMatchFiles) {
  TempDir dir("image_io");
  const auto depth = depth_pattern(9, 5);
  ASSERT_TRUE(write_png16(dir / "d.png", depth.view()));
  DepthImage from_memory;
  auto ok = decode_png16(read_bytes(dir / "d.png"), from_memory);
  ASSERT_TRUE(ok) << ok.error().message;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 9; ++x) ASSERT_EQ(from_memory.at(x, y), depth.view().at(x, y));

  const auto color = color_pattern(9, 5);
  ASSERT_TRUE(write_png_color(dir / "c.png", color.view()));
  ColorImage color_back;
  ASSERT_TRUE(decode_color(read_bytes(dir / "c.png"), color_back));
  EXPECT_EQ(mean_abs_difference(color_back, color.view()), 0.0);
}

TEST(ImageIo, DecodeJpegIntoAStridedViewFillsOnlyThePixels) {
  TempDir dir("image_io");
  const auto source = color_pattern(16, 8);
  ASSERT_TRUE(write_jpeg_color(dir / "c.jpg", source.view()));
  const auto bytes = read_bytes(dir / "c.jpg");
  ColorImage reference;
  ASSERT_TRUE(decode_color(bytes, reference));
  const int stride_pixels = 19;
  std::vector<Bgr8> buffer(static_cast<std::size_t>(stride_pixels) * 8, Bgr8{1, 2, 3});
  ColorMutView view{buffer.data(), 16, 8, stride_pixels * 3};
  auto ok = decode_jpeg_into(bytes, view, "frame 7");
  ASSERT_TRUE(ok) << ok.error().message;
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 16; ++x) ASSERT_EQ(view.at(x, y), reference.at(x, y));
    for (int x = 16; x < stride_pixels; ++x) ASSERT_EQ(view.at(x, y), (Bgr8{1, 2, 3})) << "padding overwritten";
  }
}

TEST(ImageIo, DecodeJpegIntoAViewOfAnotherSizeIsInvalidInput) {
  TempDir dir("image_io");
  const auto source = color_pattern(16, 8);
  ASSERT_TRUE(write_jpeg_color(dir / "c.jpg", source.view()));
  std::vector<Bgr8> buffer(16 * 9);
  auto ok = decode_jpeg_into(read_bytes(dir / "c.jpg"), ColorMutView{buffer.data(), 16, 9, 48}, "frame 7");
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "frame 7") && names(ok.error(), "16x8") && names(ok.error(), "16x9"))
      << ok.error().message;
}

TEST(ImageIo, WritersAreDeterministic) {
  TempDir dir("image_io");
  const auto depth = depth_pattern(13, 9);
  const auto color = color_pattern(13, 9);
  ASSERT_TRUE(write_png16(dir / "a.png", depth.view()));
  ASSERT_TRUE(write_png16(dir / "b.png", depth.view()));
  ASSERT_TRUE(write_jpeg_color(dir / "a.jpg", color.view()));
  ASSERT_TRUE(write_jpeg_color(dir / "b.jpg", color.view()));
  EXPECT_EQ(read_bytes(dir / "a.png"), read_bytes(dir / "b.png"));
  EXPECT_EQ(read_bytes(dir / "a.jpg"), read_bytes(dir / "b.jpg"));
}

TEST(ImageIo, WriterLeavesNoTmpFileBehind) {
  TempDir dir("image_io");
  const auto depth = depth_pattern(4, 4);
  ASSERT_TRUE(write_png16(dir / "d.png", depth.view()));
  EXPECT_TRUE(fs::exists(dir / "d.png"));
  EXPECT_FALSE(fs::exists(dir / "d.png.tmp"));
}

TEST(ImageIo, WriteIntoAMissingDirectoryIsIo) {
  TempDir dir("image_io");
  const auto depth = depth_pattern(4, 4);
  auto ok = write_png16(dir / "missing" / "d.png", depth.view());
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::Io);
  EXPECT_TRUE(names(ok.error(), "d.png.tmp")) << ok.error().message;
}

TEST(ImageIo, WriteOverADirectoryIsIoAndRemovesTheTmpFile) {
  TempDir dir("image_io");
  fs::create_directories(dir / "taken" / "inside");  // rename onto a non-empty directory fails
  const auto depth = depth_pattern(4, 4);
  auto ok = write_png16(dir / "taken", depth.view());
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::Io);
  EXPECT_FALSE(fs::exists(dir / "taken.tmp")) << "the tmp file must be removed on failure";
}

TEST(ImageIo, WritingAnEmptyImageIsInvalidInput) {
  TempDir dir("image_io");
  auto ok = write_png16(dir / "d.png", DepthView{});
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
}

// ---------------------------------------------------------------- colour expansion

TEST(ImageIo, GreyPngExpandsToEqualChannels) {
  TempDir dir("image_io");
  write_raw_png(dir / "g.png", RawPng{3, 1, 8, PNG_COLOR_TYPE_GRAY, false, {{0, 100, 255}}, {}, {}});
  ColorImage back;
  ASSERT_TRUE(read_color(dir / "g.png", back));
  EXPECT_EQ(back.at(0, 0), (Bgr8{0, 0, 0}));
  EXPECT_EQ(back.at(1, 0), (Bgr8{100, 100, 100}));
  EXPECT_EQ(back.at(2, 0), (Bgr8{255, 255, 255}));
}

TEST(ImageIo, TwoBitGreyPngWidensToFullRange) {
  TempDir dir("image_io");
  // Four 2-bit samples 0,1,2,3 packed into one byte: 00 01 10 11.
  write_raw_png(dir / "g2.png", RawPng{4, 1, 2, PNG_COLOR_TYPE_GRAY, false, {{0b00011011}}, {}, {}});
  ColorImage color;
  ASSERT_TRUE(read_color(dir / "g2.png", color));
  EXPECT_EQ(color.at(1, 0), (Bgr8{85, 85, 85}));
  EXPECT_EQ(color.at(3, 0), (Bgr8{255, 255, 255}));
  GreyImage grey;
  ASSERT_TRUE(read_png8(dir / "g2.png", grey));
  EXPECT_EQ(grey.at(2, 0), 170);
}

TEST(ImageIo, RgbaPngDropsAlpha) {
  TempDir dir("image_io");
  write_raw_png(dir / "a.png", RawPng{2, 1, 8, PNG_COLOR_TYPE_RGBA, false, {{1, 2, 3, 0, 4, 5, 6, 255}}, {}, {}});
  ColorImage back;
  ASSERT_TRUE(read_color(dir / "a.png", back));
  EXPECT_EQ(back.at(0, 0), (Bgr8{3, 2, 1})) << "fully transparent pixel keeps its colour";
  EXPECT_EQ(back.at(1, 0), (Bgr8{6, 5, 4}));
}

TEST(ImageIo, GreyAlphaPngExpands) {
  TempDir dir("image_io");
  write_raw_png(dir / "ga.png", RawPng{1, 1, 8, PNG_COLOR_TYPE_GRAY_ALPHA, false, {{77, 10}}, {}, {}});
  ColorImage back;
  ASSERT_TRUE(read_color(dir / "ga.png", back));
  EXPECT_EQ(back.at(0, 0), (Bgr8{77, 77, 77}));
}

TEST(ImageIo, PalettePngIsLookedUp) {
  TempDir dir("image_io");
  RawPng spec{3, 1, 8, PNG_COLOR_TYPE_PALETTE, false, {{2, 0, 1}}, {{10, 20, 30}, {40, 50, 60}, {70, 80, 90}}, {0}};
  write_raw_png(dir / "p.png", spec);
  ColorImage back;
  auto ok = read_color(dir / "p.png", back);
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(back.at(0, 0), (Bgr8{90, 80, 70}));
  EXPECT_EQ(back.at(1, 0), (Bgr8{30, 20, 10})) << "a transparent palette entry keeps its colour";
  EXPECT_EQ(back.at(2, 0), (Bgr8{60, 50, 40}));
}

TEST(ImageIo, SixteenBitRgbPngScalesToEightBits) {
  TempDir dir("image_io");
  RawPng spec{1, 1, 16, PNG_COLOR_TYPE_RGB, false, {{0xFF, 0xFF, 0x80, 0x00, 0x00, 0x00}}, {}, {}};
  write_raw_png(dir / "c16.png", spec);
  ColorImage back;
  ASSERT_TRUE(read_color(dir / "c16.png", back));
  EXPECT_EQ(back.at(0, 0).r, 255);
  EXPECT_EQ(back.at(0, 0).g, 128);
  EXPECT_EQ(back.at(0, 0).b, 0);
}

TEST(ImageIo, InterlacedPngReadsLikeAPlainOne) {
  TempDir dir("image_io");
  RawPng plain{9, 9, 16, PNG_COLOR_TYPE_GRAY, false, {}, {}, {}};
  for (int y = 0; y < 9; ++y) {
    std::vector<std::uint8_t> row;
    for (int x = 0; x < 9; ++x) {
      row.push_back(static_cast<std::uint8_t>(y));
      row.push_back(static_cast<std::uint8_t>(x * 7));
    }
    plain.rows.push_back(row);
  }
  RawPng interlaced = plain;
  interlaced.interlaced = true;
  write_raw_png(dir / "plain.png", plain);
  write_raw_png(dir / "adam7.png", interlaced);
  DepthImage a, b;
  ASSERT_TRUE(read_png16(dir / "plain.png", a));
  ASSERT_TRUE(read_png16(dir / "adam7.png", b));
  for (int y = 0; y < 9; ++y)
    for (int x = 0; x < 9; ++x) ASSERT_EQ(a.at(x, y), b.at(x, y)) << "at " << x << "," << y;
  EXPECT_EQ(b.at(8, 8), 8 * 256 + 56);
}

// ---------------------------------------------------------------- destination rule

TEST(ImageIo, EmptyDestinationIsAllocatedToFit) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(12, 5).view()));
  DepthImage into;
  ASSERT_TRUE(read_png16(dir / "d.png", into));
  EXPECT_EQ(into.capacity(), 60u);
  EXPECT_EQ(into.width(), 12);
  EXPECT_EQ(into.height(), 5);
}

TEST(ImageIo, PreallocatedDestinationIsReshapedWithoutReallocating) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(12, 5).view()));
  DepthImage into(20, 20);
  const std::uint16_t* storage = into.data();
  ASSERT_TRUE(read_png16(dir / "d.png", into));
  EXPECT_EQ(into.data(), storage);
  EXPECT_EQ(into.capacity(), 400u);
  EXPECT_EQ(into.width(), 12);
  EXPECT_EQ(into.height(), 5);
}

TEST(ImageIo, FileLargerThanTheDestinationIsLimitExceeded) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(12, 5).view()));
  ASSERT_TRUE(write_jpeg_color(dir / "c.jpg", color_pattern(16, 8).view()));
  DepthImage depth(10, 5);
  auto a = read_png16(dir / "d.png", depth);
  ASSERT_FALSE(a);
  EXPECT_EQ(a.error().code, Errc::LimitExceeded);
  EXPECT_TRUE(names(a.error(), "d.png") && names(a.error(), "12x5")) << a.error().message;
  EXPECT_EQ(depth.capacity(), 50u) << "the destination must not grow";
  ColorImage color(8, 8);
  auto b = read_color(dir / "c.jpg", color);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().code, Errc::LimitExceeded);
  EXPECT_EQ(color.capacity(), 64u);
}

TEST(ImageIo, SizeOtherThanExpectedIsInvalidInputNamingBothSizes) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(12, 5).view()));
  DepthImage into;
  auto ok = read_png16(dir / "d.png", into, ExpectedSize{640, 480, "the depth intrinsics"});
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "d.png: image is 12x5 but the depth intrinsics say 640x480")) << ok.error().message;
}

// ---------------------------------------------------------------- bad input

TEST(ImageIo, MissingFileIsIoNamingTheFile) {
  TempDir dir("image_io");
  DepthImage into;
  auto ok = read_png16(dir / "nope.png", into);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::Io);
  EXPECT_TRUE(names(ok.error(), "nope.png") && names(ok.error(), "No such file")) << ok.error().message;
  ColorImage color;
  EXPECT_EQ(read_color(dir / "nope.jpg", color).error().code, Errc::Io);
}

TEST(ImageIo, EightBitPngWhereDepthIsExpectedIsInvalidInput) {
  TempDir dir("image_io");
  PaddedImage<std::uint8_t> grey(4, 4, 0);
  ASSERT_TRUE(write_png8(dir / "000012.png", grey.view()));
  DepthImage into;
  auto ok = read_png16(dir / "000012.png", into);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "000012.png: 8-bit PNG where 16-bit depth is expected")) << ok.error().message;
}

TEST(ImageIo, ColourPngWhereDepthIsExpectedIsInvalidInput) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png_color(dir / "c.png", color_pattern(4, 4).view()));
  DepthImage into;
  auto ok = read_png16(dir / "c.png", into);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "c.png") && names(ok.error(), "RGB")) << ok.error().message;
}

TEST(ImageIo, SixteenBitPngWhereEightBitGreyIsExpectedIsInvalidInput) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(4, 4).view()));
  GreyImage into;
  auto ok = read_png8(dir / "d.png", into);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "d.png: 16-bit")) << ok.error().message;
}

TEST(ImageIo, TruncatedPngIsInvalidInputAtEveryCut) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(40, 30).view()));
  const auto bytes = read_bytes(dir / "d.png");
  // Every cut from inside the signature to just before the last byte of IEND.
  for (std::size_t cut = 0; cut < bytes.size(); cut += (cut < 64 ? 1 : 13)) {
    write_bytes(dir / "cut.png", std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + cut));
    DepthImage into;
    auto ok = read_png16(dir / "cut.png", into);
    ASSERT_FALSE(ok) << "a PNG cut at byte " << cut << " of " << bytes.size() << " was accepted";
    EXPECT_EQ(ok.error().code, Errc::InvalidInput) << ok.error().message;
    EXPECT_TRUE(names(ok.error(), "cut.png")) << ok.error().message;
    auto from_memory = decode_png16(std::span(bytes.data(), cut), into, "frame 3");
    ASSERT_FALSE(from_memory) << "cut at " << cut;
    EXPECT_TRUE(names(from_memory.error(), "frame 3")) << from_memory.error().message;
  }
}

TEST(ImageIo, CorruptPngCrcIsInvalidInput) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_png16(dir / "d.png", depth_pattern(8, 8).view()));
  auto bytes = read_bytes(dir / "d.png");
  bytes[20] ^= 0x01;  // inside IHDR's width field: its CRC no longer matches
  write_bytes(dir / "bad.png", bytes);
  DepthImage into;
  auto ok = read_png16(dir / "bad.png", into);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "bad.png: corrupt or truncated PNG")) << ok.error().message;
}

TEST(ImageIo, NotAnImageIsInvalidInput) {
  TempDir dir("image_io");
  write_bytes(dir / "text.png", {'h', 'e', 'l', 'l', 'o', '\n'});
  DepthImage depth;
  auto a = read_png16(dir / "text.png", depth);
  ASSERT_FALSE(a);
  EXPECT_EQ(a.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(a.error(), "text.png: not a PNG")) << a.error().message;
  ColorImage color;
  auto b = read_color(dir / "text.png", color);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(b.error(), "neither a PNG nor a JPEG")) << b.error().message;
}

TEST(ImageIo, TruncatedJpegIsInvalidInput) {
  TempDir dir("image_io");
  ASSERT_TRUE(write_jpeg_color(dir / "c.jpg", color_pattern(64, 48).view()));
  const auto bytes = read_bytes(dir / "c.jpg");
  for (std::size_t cut : {std::size_t{3}, std::size_t{40}, bytes.size() / 2, bytes.size() - 2}) {
    write_bytes(dir / "cut.jpg", std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + cut));
    ColorImage into;
    auto ok = read_color(dir / "cut.jpg", into);
    ASSERT_FALSE(ok) << "a JPEG cut at byte " << cut << " of " << bytes.size() << " was accepted";
    EXPECT_EQ(ok.error().code, Errc::InvalidInput);
    EXPECT_TRUE(names(ok.error(), "cut.jpg")) << ok.error().message;
  }
}

}  // namespace
}  // namespace boothscan::core
