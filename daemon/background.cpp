#include "daemon/background.h"

#include <sys/stat.h>

#include <algorithm>
#include <system_error>

#include "core/image_io.h"

namespace boothscan::daemon {

Background::Background(int width, int height) {
  image_.allocate(width, height);
  const auto n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  sum_.assign(n, 0);
  count_.assign(n, 0);
}

std::filesystem::path Background::file_in(const std::filesystem::path& state_dir) {
  return state_dir / "background.png";
}

core::Result<bool> Background::load(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) return false;
  auto read = core::read_png16(file, image_, {image_.width(), image_.height(), "the depth camera"});
  if (!read) {
    set_ = false;
    return std::unexpected(read.error());
  }
  struct stat st {};
  recorded_wall_s_ = ::stat(file.c_str(), &st) == 0 ? static_cast<std::int64_t>(st.st_mtime) : 0;
  set_ = true;
  frames_used_ = 0;
  return true;
}

void Background::begin(int frames) {
  want_ = std::max(frames, 1);
  got_ = 0;
  std::fill(sum_.begin(), sum_.end(), 0u);
  std::fill(count_.begin(), count_.end(), std::uint16_t{0});
}

bool Background::add(core::DepthView depth_mm) noexcept {
  if (want_ <= 0) return false;
  const int w = image_.width(), h = image_.height();
  if (depth_mm.width != w || depth_mm.height != h) return false;
  for (int y = 0; y < h; ++y) {
    const std::uint16_t* row = depth_mm.row(y);
    const std::size_t base = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
    for (int x = 0; x < w; ++x) {
      // Mean of the pixels that had depth: dropouts (0) must not pull the wall nearer.
      if (row[x] == 0) continue;
      sum_[base + static_cast<std::size_t>(x)] += row[x];
      ++count_[base + static_cast<std::size_t>(x)];
    }
  }
  return ++got_ >= want_;
}

core::Result<void> Background::finish(const std::filesystem::path& file, std::int64_t now_wall_s) {
  const int frames = got_;
  want_ = 0;
  const bool any = std::any_of(count_.begin(), count_.end(), [](std::uint16_t c) { return c > 0; });
  if (!any)
    return core::fail(core::Errc::InvalidInput, "calibrate: none of the " + std::to_string(frames) +
                                                    " depth frames had any depth; background unchanged");
  std::uint16_t* out = image_.data();
  for (std::size_t i = 0; i < sum_.size(); ++i)
    out[i] = count_[i] ? static_cast<std::uint16_t>((sum_[i] + count_[i] / 2) / count_[i]) : 0;
  set_ = true;
  recorded_wall_s_ = now_wall_s;
  frames_used_ = frames;
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  return core::write_png16(file, image_.view());
}

core::DepthView Background::view() const noexcept {
  if (!set_) return {};
  return image_.view();
}

}  // namespace boothscan::daemon
