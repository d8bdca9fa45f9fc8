// tests/fuzz/make_seeds.cpp — seed corpora for the fuzz targets, from real
// files: make_seeds OUT RECORDING CONFIG README writes OUT/<target>/ with
//   control_protocol  every request line of the README's protocol examples
//   config            the example boothscan.toml
//   recording_json    the synth recording's recording.json
//   image_decode      its depth and colour PNGs and a JPEG of a colour frame
//   pixel_formats     a colour and a depth frame in every format's layout
//   reconstruct       its capture-frame depth, subsampled to fit the target's limits
// Each seed carries the header the target reads first (tests/fuzz/fuzz_input.h).
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "core/image_io.h"
#include "core/recording.h"

namespace fs = std::filesystem;
using namespace boothscan;
using Bytes = std::vector<std::uint8_t>;

namespace {

Bytes read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}
void write_bytes(const fs::path& p, const Bytes& b) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}
// take_int(lo, hi) reads a uint32 v and gives lo + v % (hi - lo + 1).
void put_int(Bytes& b, int value, int lo) {
  const auto v = static_cast<std::uint32_t>(value - lo);
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void append(Bytes& b, const Bytes& tail) { b.insert(b.end(), tail.begin(), tail.end()); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: make_seeds OUT RECORDING CONFIG README\n");
    return 2;
  }
  const fs::path out = argv[1], rec_dir = argv[2], config = argv[3], readme = argv[4];
  int n = 0;

  std::ifstream md(readme);
  for (std::string line; std::getline(md, line);)
    if (line.starts_with("> {")) {
      const std::string req = line.substr(2);
      write_bytes(out / "control_protocol" / ("readme-" + std::to_string(n++)), Bytes(req.begin(), req.end()));
    }
  write_bytes(out / "config" / "boothscan.toml", read_bytes(config));
  write_bytes(out / "recording_json" / "recording.json", read_bytes(rec_dir / "recording.json"));

  auto rec = core::read_recording(rec_dir);
  if (!rec) {
    std::fprintf(stderr, "make_seeds: %s\n", rec.error().message.c_str());
    return 1;
  }
  const auto& frame = *rec->find(rec->capture_frame);
  core::ColorImage color;
  core::DepthImage depth;
  if (!core::read_color(rec_dir / frame.color, color) || !core::read_png16(rec_dir / frame.depth, depth)) {
    std::fprintf(stderr, "make_seeds: cannot read the capture frame\n");
    return 1;
  }
  const int w = color.width(), h = color.height();

  // image_decode: header w (1..256), h (1..256), pad (0..16), then the file.
  auto image_seed = [&](const std::string& name, const Bytes& file, int iw, int ih) {
    Bytes b;
    put_int(b, std::min(iw, 256), 1);
    put_int(b, std::min(ih, 256), 1);
    put_int(b, 4, 0);
    append(b, file);
    write_bytes(out / "image_decode" / name, b);
  };
  image_seed("depth.png", read_bytes(rec_dir / frame.depth), w, h);
  image_seed("color.png", read_bytes(rec_dir / frame.color), w, h);
  const fs::path jpg = out / "color.jpg.tmp";
  if (core::write_jpeg_color(jpg, color.view(), 80)) {
    image_seed("color.jpg", read_bytes(jpg), w, h);
    fs::remove(jpg);
  }

  // pixel_formats: which (0..10), width (-2..128), height (-2..64), stride
  // (-4..1024), mismatch (0..15; nonzero = sizes agree), scale, offset,
  // near, far, then the frame. A 64x48 crop keeps seeds small.
  const int pw = 64, ph = 48;
  auto pixel_seed = [&](int which, std::ptrdiff_t stride, const Bytes& frame_bytes) {
    Bytes b;
    put_int(b, which, 0);
    put_int(b, pw, -2);
    put_int(b, ph, -2);
    put_int(b, static_cast<int>(stride), -4);
    put_int(b, 1, 0);
    const double scale = 1.0, offset = 0.0;
    b.insert(b.end(), reinterpret_cast<const std::uint8_t*>(&scale), reinterpret_cast<const std::uint8_t*>(&scale) + 8);
    b.insert(b.end(), reinterpret_cast<const std::uint8_t*>(&offset), reinterpret_cast<const std::uint8_t*>(&offset) + 8);
    put_int(b, 500, -10);
    put_int(b, 4000, -10);
    append(b, frame_bytes);
    write_bytes(out / "pixel_formats" / ("format-" + std::to_string(which)), b);
  };
  for (int which = 0; which < 6; ++which) {
    // Z16/Y16 little-endian, Y16_BE, Y10BPACK, Y14_PACKED, GREY: the same
    // depth crop in each format's row layout (packings approximated by the
    // low bytes; the converters' own tests check exact bit layouts).
    const int bits[] = {16, 16, 16, 10, 14, 8};
    const std::ptrdiff_t stride = (static_cast<std::ptrdiff_t>(pw) * bits[which] + 7) / 8;
    Bytes f;
    for (int y = 0; y < ph; ++y)
      for (std::ptrdiff_t x = 0; x < stride; ++x) {
        const std::uint16_t d = depth.at(static_cast<int>(x * 8 / bits[which]) % w, y % h);
        f.push_back(static_cast<std::uint8_t>(which == 2 && x % 2 == 0 ? d >> 8 : d));
      }
    pixel_seed(which, stride, f);
  }
  for (int which = 6; which < 11; ++which) {
    Bytes f;
    std::ptrdiff_t stride = pw * 3;
    if (which == 6) stride = pw * 2;  // YUYV
    if (which == 10) stride = pw;     // NV12's Y plane row
    for (int y = 0; y < (which == 10 ? ph * 3 / 2 : ph); ++y)
      for (std::ptrdiff_t x = 0; x < stride; ++x) {
        const core::Bgr8 c = color.at(static_cast<int>(x / 3) % w, y % h);
        f.push_back(x % 3 == 0 ? c.b : x % 3 == 1 ? c.g : c.r);
      }
    if (which == 9 && fs::exists(out / "image_decode" / "color.jpg")) {
      // MJPG: the JPEG itself, but of the crop's size is not needed: a wrong size is a BadFrame path.
      const Bytes j = read_bytes(out / "image_decode" / "color.jpg");
      f.assign(j.begin() + 12, j.end());
    }
    pixel_seed(which, stride, f);
  }

  // reconstruct: w (0..97), h (0..73), two "sizes agree" picks, fx fy cx cy
  // (mode 1..7 = plausible, then a 0..1000 fraction), registration pick
  // (nonzero = registered), frames (1..3), blob pick (0 = raw), then depth.
  const int rw = 80, rh = 60;
  Bytes b;
  put_int(b, rw, 0);
  put_int(b, rh, 0);
  put_int(b, 1, 0);
  put_int(b, 1, 0);
  const double fx = rec->depth_intrinsics.fx * rw / rec->depth_intrinsics.width;
  const double fy = rec->depth_intrinsics.fy * rh / rec->depth_intrinsics.height;
  auto plausible = [&](double v, double lo, double hi) {
    put_int(b, 1, 0);
    put_int(b, static_cast<int>((v - lo) / (hi - lo) * 1000), 0);
  };
  plausible(fx, 20, 400);
  plausible(fy, 20, 400);
  plausible(rw / 2.0, 0, rw);
  plausible(rh / 2.0, 0, rh);
  put_int(b, 1, 0);
  put_int(b, 2, 1);
  put_int(b, 0, 0);
  for (int y = 0; y < rh; ++y)
    for (int x = 0; x < rw; ++x) {
      const std::uint16_t d = depth.at(x * w / rw, y * h / rh);
      b.push_back(static_cast<std::uint8_t>(d));
      b.push_back(static_cast<std::uint8_t>(d >> 8));
    }
  write_bytes(out / "reconstruct" / "synth-capture", b);
  std::printf("make_seeds: seeds under %s\n", out.c_str());
  return 0;
}
