// tests/fuzz/reconstruct_fuzz.cpp — the whole reconstruction (stages 1-12 and
// the OBJ writer's input) on arbitrary depth images of any size within small
// limits, with arbitrary intrinsics and registration. The depth is either
// the input's raw bytes or a person-like blob edited at input-chosen pixels,
// so the deeper stages (triangulation, curtain, hole fill, texture) are
// reached too. Errors are fine; crashes, hangs and sanitizer reports are not.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "core/reconstructor.h"
#include "tests/fuzz/fuzz_input.h"

using namespace boothscan;

namespace {

constexpr int kMaxW = 96, kMaxH = 72;

core::Limits limits() {
  core::Limits l;
  l.max_width = kMaxW;
  l.max_height = kMaxH;
  l.max_frames = 3;
  l.max_samples = 3000;
  l.max_contour_points = 1500;
  l.max_triangles = 12000;
  l.max_loop_vertices = 300;
  l.max_holes = 8;
  return l;
}

double plausible_or_any(fuzz::FuzzInput& in, double lo, double hi) {
  const int mode = in.take_int(0, 7);
  if (mode == 0) return in.take_double();  // anything: NaN, inf, negative, 0
  return lo + (hi - lo) * in.take_int(0, 1000) / 1000.0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static core::Reconstructor reconstructor(limits());
  fuzz::FuzzInput in(data, size);
  // Sizes up to one past the limit, so LimitExceeded is exercised too.
  const int w = in.take_int(0, kMaxW + 1);
  const int h = in.take_int(0, kMaxH + 1);
  core::Intrinsics k;
  k.width = in.take_int(0, 12) == 0 ? in.take_int(-1, kMaxW + 2) : w;
  k.height = in.take_int(0, 12) == 0 ? in.take_int(-1, kMaxH + 2) : h;
  k.fx = plausible_or_any(in, 20, 400);
  k.fy = plausible_or_any(in, 20, 400);
  k.cx = plausible_or_any(in, 0, w);
  k.cy = plausible_or_any(in, 0, h);
  core::Registration reg;
  if (in.take_int(0, 3) == 0) {
    reg.registered = false;
    for (double& r : reg.rotation) r = plausible_or_any(in, -1, 1);
    for (double& t : reg.translation_m) t = plausible_or_any(in, -0.1, 0.1);
  }
  const int frames = in.take_int(1, 3);
  const bool blob = in.take_int(0, 3) != 0;

  core::DepthImage depth(w, h);
  if (blob) {
    // A body-sized ellipse at 1.2-2.5 m in front of a far wall, then edits.
    const double z = 1200 + in.take_int(0, 1300);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double dx = (x - w / 2.0) / (w / 5.0 + 1), dy = (y - h / 2.0) / (h / 2.5 + 1);
        depth.at(x, y) = dx * dx + dy * dy < 1 ? static_cast<std::uint16_t>(z + 40 * dx * dx) : 4000;
      }
    while (in.rest().size() >= 4 && w > 0 && h > 0) {
      const auto at = in.take<std::uint16_t>();
      const auto value = in.take<std::uint16_t>();
      depth.data()[at % (static_cast<std::size_t>(w) * static_cast<std::size_t>(h))] = value;
    }
  } else {
    const auto raw = in.rest();
    for (std::size_t i = 0; i < depth.capacity() && 2 * i + 1 < raw.size(); ++i)
      depth.data()[i] = static_cast<std::uint16_t>(raw[2 * i] | raw[2 * i + 1] << 8);
  }

  std::vector<core::ColorImage> colors;
  std::vector<core::ColorView> color_views;
  std::vector<core::DepthView> depth_views;
  std::vector<std::int64_t> t_us;
  for (int f = 0; f < frames; ++f) {
    colors.emplace_back(w, h);
    for (int i = 0; i < w * h; ++i) {
      const auto v = static_cast<std::uint8_t>(depth.data()[i] >> 4);
      colors.back().data()[i] = {v, static_cast<std::uint8_t>(v + 40 * f), static_cast<std::uint8_t>(255 - v)};
    }
  }
  for (int f = 0; f < frames; ++f) {
    color_views.push_back(colors[static_cast<std::size_t>(f)].view());
    depth_views.push_back(depth.view());
    t_us.push_back(f * 33'333);
  }
  core::CaptureView view;
  view.depth_intrinsics = k;
  view.color_intrinsics = k;
  view.registration = reg;
  view.depth_mm = depth.view();
  view.colors = color_views;
  view.depths = depth_views;
  view.t_us = t_us;
  view.capture_index = frames / 2;
  auto model = reconstructor.run(view);
  if (model && (!model->mesh || !model->stats)) std::abort();
  return 0;
}
