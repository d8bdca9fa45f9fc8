#include "core/recording.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "tests/support/temp_dir.h"

namespace boothscan::core {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::TempDir;

constexpr int kW = 8, kH = 6;

Recording header() {
  Recording rec;
  rec.depth_intrinsics = Intrinsics{5.25, 5.5, 3.5, 2.5, kW, kH};
  rec.color_intrinsics = Intrinsics{6.0, 6.0, 3.25, 2.75, kW, kH, {0.1, -0.2, 0.001, 0.002, 0.0}};
  rec.capture_frame = 1;
  return rec;
}

DepthImage depth_frame(int seed) {
  DepthImage image(kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) image.at(x, y) = static_cast<std::uint16_t>(seed * 1000 + y * 300 + x * 7 + 1);
  image.at(0, 0) = 0;
  image.at(1, 0) = 65535;
  return image;
}

ColorImage color_frame(int seed) {
  ColorImage image(kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      image.at(x, y) = {static_cast<std::uint8_t>(seed * 40 + x * 9), static_cast<std::uint8_t>(y * 30),
                        static_cast<std::uint8_t>(200 - x * 5)};
  return image;
}

// Frames 0..2, all with depth and colour, plus a background.
void write_recording(const fs::path& dir, const Recording& head = header(), ColorFormat format = ColorFormat::Png) {
  auto writer = RecordingWriter::create(dir, head, format);
  ASSERT_TRUE(writer) << writer.error().message;
  for (int i = 0; i < 3; ++i) {
    const DepthImage depth = depth_frame(i);
    const ColorImage color = color_frame(i);
    auto ok = writer->add_frame(i, 33'333 * i, depth.view(), color.view());
    ASSERT_TRUE(ok) << ok.error().message;
  }
  ASSERT_TRUE(writer->set_background(depth_frame(9).view()));
  auto done = writer->finish();
  ASSERT_TRUE(done) << done.error().message;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

json read_json(const fs::path& dir) { return json::parse(read_text(dir / "recording.json")); }

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

void write_json(const fs::path& dir, const json& j) { write_text(dir / "recording.json", j.dump(2)); }

bool names(const Error& error, const std::string& what) { return error.message.find(what) != std::string::npos; }

// read_recording must fail with InvalidInput naming recording.json and every
// fragment in `fragments`.
void expect_rejected(const fs::path& dir, std::initializer_list<const char*> fragments) {
  auto rec = read_recording(dir);
  ASSERT_FALSE(rec) << "an invalid recording.json was accepted";
  EXPECT_EQ(rec.error().code, Errc::InvalidInput) << rec.error().message;
  EXPECT_TRUE(names(rec.error(), (dir / "recording.json").string())) << rec.error().message;
  for (const char* fragment : fragments) EXPECT_TRUE(names(rec.error(), fragment)) << "expected \"" << fragment << "\" in: " << rec.error().message;
}

// A valid recording, then `edit` applied to its JSON.
template <class Edit>
void write_edited(const fs::path& dir, Edit edit) {
  write_recording(dir);
  json j = read_json(dir);
  edit(j);
  write_json(dir, j);
}

// ---------------------------------------------------------------- round trip

TEST(Recording, RoundTripKeepsHeaderAndPixels) {
  TempDir dir("recording");
  Recording head = header();
  head.depth_scale_mm = 1.0;
  head.registration.registered = false;
  head.registration.rotation = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  head.registration.translation_m = {0.025, -0.001, 0.0003};
  write_recording(dir.path(), head);

  auto rec = read_recording(dir.path());
  ASSERT_TRUE(rec) << rec.error().message;
  EXPECT_EQ(rec->dir, dir.path());
  EXPECT_EQ(rec->depth_intrinsics.fx, 5.25);
  EXPECT_EQ(rec->depth_intrinsics.cy, 2.5);
  EXPECT_EQ(rec->color_intrinsics.distortion, head.color_intrinsics.distortion);
  EXPECT_FALSE(rec->registration.registered);
  EXPECT_EQ(rec->registration.rotation, head.registration.rotation);
  EXPECT_EQ(rec->registration.translation_m, head.registration.translation_m);
  EXPECT_EQ(rec->capture_frame, 1);
  EXPECT_EQ(rec->background, "depth/background.png");
  ASSERT_EQ(rec->frames.size(), 3u);
  EXPECT_EQ(rec->frames[2].t_us, 66'666);
  EXPECT_EQ(rec->frames[2].depth, "depth/000002.png");
  EXPECT_EQ(rec->frames[2].color, "color/000002.png");

  for (int i = 0; i < 3; ++i) {
    DepthImage depth;
    ColorImage color;
    ASSERT_TRUE(load_depth(*rec, i, depth));
    ASSERT_TRUE(load_color(*rec, i, color));
    const DepthImage want_depth = depth_frame(i);
    const ColorImage want_color = color_frame(i);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        ASSERT_EQ(depth.at(x, y), want_depth.at(x, y)) << "frame " << i << " at " << x << "," << y;
        ASSERT_EQ(color.at(x, y), want_color.at(x, y)) << "frame " << i << " at " << x << "," << y;
      }
  }
  DepthImage background;
  ASSERT_TRUE(load_background(*rec, background));
  EXPECT_EQ(background.at(3, 3), depth_frame(9).at(3, 3));
}

TEST(Recording, JpegColourRoundTripIsClose) {
  TempDir dir("recording");
  write_recording(dir.path(), header(), ColorFormat::Jpeg);
  auto rec = read_recording(dir.path());
  ASSERT_TRUE(rec) << rec.error().message;
  EXPECT_EQ(rec->frames[0].color, "color/000000.jpg");
  EXPECT_TRUE(fs::exists(dir / "color/000000.jpg"));
  ColorImage color;
  auto ok = load_color(*rec, 0, color);
  ASSERT_TRUE(ok) << ok.error().message;
  const ColorImage want = color_frame(0);
  double sum = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      sum += std::abs(color.at(x, y).g - want.at(x, y).g) + std::abs(color.at(x, y).r - want.at(x, y).r);
  EXPECT_LT(sum / (2 * kW * kH), 12.0) << "mean absolute error per channel of an 8x6 JPEG";
}

TEST(Recording, WriterNamesFilesWithSixDigitsAndLeavesNoTmp) {
  TempDir dir("recording");
  write_recording(dir.path());
  EXPECT_TRUE(fs::exists(dir / "depth/000000.png"));
  EXPECT_TRUE(fs::exists(dir / "color/000002.png"));
  EXPECT_TRUE(fs::exists(dir / "depth/background.png"));
  EXPECT_FALSE(fs::exists(dir / "recording.json.tmp"));
}

TEST(Recording, WriterOutputIsByteIdenticalForTheSameInput) {
  TempDir a("recording"), b("recording");
  write_recording(a.path());
  write_recording(b.path());
  const std::string json_a = read_text(a / "recording.json");
  EXPECT_FALSE(json_a.empty());
  EXPECT_EQ(json_a, read_text(b / "recording.json"));
  EXPECT_EQ(read_text(a / "depth/000001.png"), read_text(b / "depth/000001.png"));
  EXPECT_EQ(read_text(a / "color/000001.png"), read_text(b / "color/000001.png"));
  EXPECT_LT(json_a.find("\"format\""), json_a.find("\"frames\"")) << "keys keep the documented order";
}

TEST(Recording, WriterRejectsAFinishWithoutTheCaptureFrame) {
  TempDir dir("recording");
  auto writer = RecordingWriter::create(dir.path(), header());
  ASSERT_TRUE(writer);
  const ColorImage color = color_frame(0);
  ASSERT_TRUE(writer->add_frame(1, 0, DepthView{}, color.view()));
  auto done = writer->finish();
  ASSERT_FALSE(done);
  EXPECT_EQ(done.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(done.error(), "capture_frame 1")) << done.error().message;
  EXPECT_FALSE(fs::exists(dir / "recording.json"));
}

TEST(Recording, WriterRejectsADuplicateFrameIndex) {
  TempDir dir("recording");
  auto writer = RecordingWriter::create(dir.path(), header());
  ASSERT_TRUE(writer);
  const DepthImage depth = depth_frame(0);
  ASSERT_TRUE(writer->add_frame(4, 0, depth.view(), ColorView{}));
  auto again = writer->add_frame(4, 1, depth.view(), ColorView{});
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, Errc::InvalidInput);
}

TEST(Recording, WriterRejectsAnImageOfTheWrongSize) {
  TempDir dir("recording");
  auto writer = RecordingWriter::create(dir.path(), header());
  ASSERT_TRUE(writer);
  const DepthImage small(4, 4);
  auto ok = writer->add_frame(0, 0, small.view(), ColorView{});
  ASSERT_FALSE(ok);
  EXPECT_TRUE(names(ok.error(), "4x4") && names(ok.error(), "8x6")) << ok.error().message;
}

TEST(Recording, DepthScaleIsAppliedOnLoadAndClamped) {
  TempDir dir("recording");
  write_recording(dir.path());
  json j = read_json(dir.path());
  j["depth"]["scale_mm"] = 2.0;
  write_json(dir.path(), j);
  auto rec = read_recording(dir.path());
  ASSERT_TRUE(rec) << rec.error().message;
  DepthImage depth;
  ASSERT_TRUE(load_depth(*rec, 1, depth));
  const DepthImage stored = depth_frame(1);
  EXPECT_EQ(depth.at(0, 0), 0) << "no data stays no data";
  EXPECT_EQ(depth.at(1, 0), 65535) << "65535 * 2 clamps";
  EXPECT_EQ(depth.at(5, 3), 2 * stored.at(5, 3));
}

TEST(Recording, WriterDividesByTheScaleSoDepthReadsBackInMillimetres) {
  TempDir dir("recording");
  Recording head = header();
  head.depth_scale_mm = 0.25;
  auto writer = RecordingWriter::create(dir.path(), head);
  ASSERT_TRUE(writer);
  DepthImage depth(kW, kH);
  depth.at(2, 2) = 1000;
  ASSERT_TRUE(writer->add_frame(1, 0, depth.view(), ColorView{}));
  ASSERT_TRUE(writer->finish());
  DepthImage raw;
  ASSERT_TRUE(read_png16(dir / "depth/000001.png", raw));
  EXPECT_EQ(raw.at(2, 2), 4000);
  auto rec = read_recording(dir.path());
  ASSERT_TRUE(rec) << rec.error().message;
  DepthImage back;
  ASSERT_TRUE(load_depth(*rec, 1, back));
  EXPECT_EQ(back.at(2, 2), 1000);
}

TEST(Recording, LoadIntoPreallocatedImageKeepsItsStorage) {
  TempDir dir("recording");
  write_recording(dir.path());
  auto rec = read_recording(dir.path());
  ASSERT_TRUE(rec);
  DepthImage depth(16, 16);
  const std::uint16_t* storage = depth.data();
  ASSERT_TRUE(load_depth(*rec, 0, depth));
  EXPECT_EQ(depth.data(), storage);
  EXPECT_EQ(depth.width(), kW);
  DepthImage tiny(4, 4);
  auto ok = load_depth(*rec, 0, tiny);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::LimitExceeded);
}

// ---------------------------------------------------------------- bad recording.json

TEST(RecordingJson, MissingFileIsIo) {
  TempDir dir("recording");
  auto rec = read_recording(dir.path());
  ASSERT_FALSE(rec);
  EXPECT_EQ(rec.error().code, Errc::Io);
  EXPECT_TRUE(names(rec.error(), (dir / "recording.json").string())) << rec.error().message;
}

TEST(RecordingJson, BadJsonNamesTheBytePosition) {
  TempDir dir("recording");
  const std::string text = "{\"format\": \"boothscan-recording\", \"version\": }";
  write_text(dir / "recording.json", text);
  const std::string where = "not valid JSON at byte " + std::to_string(text.rfind('}') + 1);  // 1-based
  expect_rejected(dir.path(), {where.c_str()});
}

TEST(RecordingJson, WrongFormatIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["format"] = "something-else"; });
  expect_rejected(dir.path(), {"format", "something-else"});
}

TEST(RecordingJson, UnknownVersionIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["version"] = 2; });
  expect_rejected(dir.path(), {"unknown format version 2 (this build reads 1)"});
}

TEST(RecordingJson, MissingIntrinsicsAreRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["color"].erase("intrinsics"); });
  expect_rejected(dir.path(), {"color.intrinsics is missing"});
}

TEST(RecordingJson, MissingFocalLengthIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["depth"]["intrinsics"].erase("fy"); });
  expect_rejected(dir.path(), {"depth.intrinsics.fy is missing"});
}

TEST(RecordingJson, NonPositiveFocalLengthIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["depth"]["intrinsics"]["fx"] = 0; });
  expect_rejected(dir.path(), {"depth.intrinsics.fx must be a positive number (got 0)"});
}

TEST(RecordingJson, NullFocalLengthIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["depth"]["intrinsics"]["fx"] = nullptr; });
  expect_rejected(dir.path(), {"depth.intrinsics.fx", "got null"});
}

TEST(RecordingJson, StringFocalLengthIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["color"]["intrinsics"]["fy"] = "525"; });
  expect_rejected(dir.path(), {"color.intrinsics.fy", "\"525\""});
}

TEST(RecordingJson, OverflowingNumberIsRejected) {
  TempDir dir("recording");
  write_recording(dir.path());
  std::string text = read_text(dir / "recording.json");
  const std::size_t at = text.find("\"cx\": 3.5");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, 9, "\"cx\": 1e999");  // JSON has no NaN/inf literal; this is the nearest thing
  write_text(dir / "recording.json", text);
  expect_rejected(dir.path(), {"not valid JSON", "1e999"});
}

TEST(RecordingJson, NonPositiveWidthIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["depth"]["intrinsics"]["width"] = -8; });
  expect_rejected(dir.path(), {"depth.intrinsics.width must be an integer"});
}

TEST(RecordingJson, DuplicateFrameIndexIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["frames"][2]["index"] = 0; });
  expect_rejected(dir.path(), {"frames[2].index", "repeats frame index 0 (also frames[0])"});
}

TEST(RecordingJson, CaptureFrameNotAmongFramesIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["capture_frame"] = 7; });
  expect_rejected(dir.path(), {"capture_frame 7 is not the index of any frame"});
}

TEST(RecordingJson, CaptureFrameWithoutDepthIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["frames"][1].erase("depth"); });
  expect_rejected(dir.path(), {"capture_frame 1 names a frame without depth"});
}

TEST(RecordingJson, AbsolutePathIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["frames"][0]["depth"] = "/etc/passwd"; });
  expect_rejected(dir.path(), {"frames[0].depth must be relative", "/etc/passwd"});
}

TEST(RecordingJson, PathEscapingTheDirectoryIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["frames"][2]["color"] = "color/../../outside.png"; });
  expect_rejected(dir.path(), {"frames[2].color must stay inside the recording directory"});
}

TEST(RecordingJson, BackgroundEscapingTheDirectoryIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["background"] = "../background.png"; });
  expect_rejected(dir.path(), {"background must stay inside"});
}

TEST(RecordingJson, UnregisteredWithoutDepthToColorIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["registered"] = false; });
  expect_rejected(dir.path(), {"depth_to_color is missing but registered is false"});
}

TEST(RecordingJson, RotationOfEightNumbersIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) {
    j["registered"] = false;
    j["depth_to_color"] = {{"R", {1, 0, 0, 0, 1, 0, 0, 0}}, {"t_m", {0, 0, 0}}};
  });
  expect_rejected(dir.path(), {"depth_to_color.R must be an array of 9 numbers"});
}

TEST(RecordingJson, RotationWithAStringIsRejected) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) {
    j["registered"] = false;
    j["depth_to_color"] = {{"R", {1, 0, 0, 0, 1, 0, 0, 0, "1"}}, {"t_m", {0, 0, 0}}};
  });
  expect_rejected(dir.path(), {"depth_to_color.R[8] must be a finite number"});
}

// ---------------------------------------------------------------- bad frames

Recording read_valid(const fs::path& dir) {
  auto rec = read_recording(dir);
  EXPECT_TRUE(rec) << rec.error().message;
  return rec ? *rec : Recording{};
}

TEST(RecordingLoad, FrameIndexOutOfRangeIsInvalidInput) {
  TempDir dir("recording");
  write_recording(dir.path());
  const Recording rec = read_valid(dir.path());
  DepthImage depth;
  auto ok = load_depth(rec, 40, depth);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), dir.path().string() + ": frame index 40 out of range (frames 0..2)"))
      << ok.error().message;
}

TEST(RecordingLoad, MissingIndexInsideTheRangeIsInvalidInput) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["frames"][2]["index"] = 5; });
  const Recording rec = read_valid(dir.path());
  ColorImage color;
  auto ok = load_color(rec, 3, color);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "no frame with index 3")) << ok.error().message;
}

TEST(RecordingLoad, FrameWithoutDepthIsInvalidInput) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["frames"][2]["depth"] = ""; });
  const Recording rec = read_valid(dir.path());
  DepthImage depth;
  auto ok = load_depth(rec, 2, depth);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "frame 2 has no depth")) << ok.error().message;
}

TEST(RecordingLoad, ImageSizeDisagreeingWithIntrinsicsIsInvalidInput) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) {
    j["depth"]["intrinsics"]["width"] = 640;
    j["depth"]["intrinsics"]["height"] = 480;
  });
  const Recording rec = read_valid(dir.path());
  DepthImage depth;
  auto ok = load_depth(rec, 0, depth);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "depth/000000.png: image is 8x6 but the depth intrinsics say 640x480"))
      << ok.error().message;
}

TEST(RecordingLoad, ColourSizeDisagreeingWithIntrinsicsIsInvalidInput) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j["color"]["intrinsics"]["height"] = 7; });
  const Recording rec = read_valid(dir.path());
  ColorImage color;
  auto ok = load_color(rec, 1, color);
  ASSERT_FALSE(ok);
  EXPECT_TRUE(names(ok.error(), "color/000001.png: image is 8x6 but the colour intrinsics say 8x7"))
      << ok.error().message;
}

TEST(RecordingLoad, EightBitDepthPngIsInvalidInput) {
  TempDir dir("recording");
  write_recording(dir.path());
  GreyImage grey(kW, kH);
  ASSERT_TRUE(write_png8(dir / "depth/000001.png", grey.view()));
  const Recording rec = read_valid(dir.path());
  DepthImage depth;
  auto ok = load_depth(rec, 1, depth);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "depth/000001.png: 8-bit PNG where 16-bit depth is expected")) << ok.error().message;
}

TEST(RecordingLoad, TruncatedDepthPngIsInvalidInput) {
  TempDir dir("recording");
  write_recording(dir.path());
  const std::string bytes = read_text(dir / "depth/000002.png");
  write_text(dir / "depth/000002.png", bytes.substr(0, bytes.size() / 2));
  const Recording rec = read_valid(dir.path());
  DepthImage depth;
  auto ok = load_depth(rec, 2, depth);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "depth/000002.png: corrupt or truncated PNG")) << ok.error().message;
}

TEST(RecordingLoad, MissingImageFileIsIo) {
  TempDir dir("recording");
  write_recording(dir.path());
  fs::remove(dir / "color/000000.png");
  const Recording rec = read_valid(dir.path());
  ColorImage color;
  auto ok = load_color(rec, 0, color);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::Io);
  EXPECT_TRUE(names(ok.error(), "color/000000.png: cannot open")) << ok.error().message;
}

TEST(RecordingLoad, NoBackgroundIsInvalidInput) {
  TempDir dir("recording");
  write_edited(dir.path(), [](json& j) { j.erase("background"); });
  const Recording rec = read_valid(dir.path());
  DepthImage depth;
  auto ok = load_background(rec, depth);
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, Errc::InvalidInput);
  EXPECT_TRUE(names(ok.error(), "background is not set")) << ok.error().message;
}

}  // namespace
}  // namespace boothscan::core
