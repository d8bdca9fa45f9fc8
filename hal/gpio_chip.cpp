#include "hal/gpio_chip.h"

#include <gpiod.h>

#include <cerrno>
#include <charconv>
#include <cstring>

namespace boothscan::hal {
namespace {

bool parse_uint(const std::string& s, unsigned& out) {
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size();
}

}  // namespace

void GpioChipCloser::operator()(gpiod_chip* chip) const noexcept {
  if (chip != nullptr) gpiod_chip_close(chip);
}

core::Result<GpioChipHandle> open_gpio_chip(const std::string& chip) {
  if (chip.empty()) return core::fail(core::Errc::InvalidInput, "GPIO chip not configured");
  unsigned number = 0;
  gpiod_chip* c = nullptr;
  if (chip.front() == '/') {
    c = gpiod_chip_open(chip.c_str());
    if (c == nullptr) {
      const int err = errno;
      return core::fail(core::Errc::Io, chip + ": cannot open GPIO chip: " + std::strerror(err));
    }
    return GpioChipHandle(c);
  }
  if (parse_uint(chip, number)) {
    c = gpiod_chip_open_by_number(number);
  } else if (chip.rfind("gpiochip", 0) == 0) {
    c = gpiod_chip_open_by_name(chip.c_str());
  }
  if (c != nullptr) return GpioChipHandle(c);

  // By label, listing what exists for the error message.
  std::string found;
  gpiod_chip_iter* iter = gpiod_chip_iter_new();
  if (iter != nullptr) {
    for (gpiod_chip* it = gpiod_chip_iter_next_noclose(iter); it != nullptr; it = gpiod_chip_iter_next_noclose(iter)) {
      if (chip == gpiod_chip_label(it)) {
        gpiod_chip_iter_free_noclose(iter);  // closes only chips not yet handed out
        return GpioChipHandle(it);
      }
      if (!found.empty()) found += ", ";
      found += std::string(gpiod_chip_name(it)) + " [" + gpiod_chip_label(it) + "]";
      gpiod_chip_close(it);
    }
    gpiod_chip_iter_free_noclose(iter);  // closes only chips not yet handed out
  }
  return core::fail(core::Errc::Device,
                    "no GPIO chip matches '" + chip + "' (chips: " + (found.empty() ? "none" : found) + ")");
}

core::Result<gpiod_line*> find_gpio_line(gpiod_chip* chip, const std::string& chip_name, const std::string& line) {
  unsigned offset = 0;
  gpiod_line* l = nullptr;
  if (parse_uint(line, offset)) {
    if (offset >= gpiod_chip_num_lines(chip))
      return core::fail(core::Errc::Device, chip_name + ": line " + line + " out of range (the chip has " +
                                                std::to_string(gpiod_chip_num_lines(chip)) + " lines)");
    l = gpiod_chip_get_line(chip, offset);
  } else {
    l = gpiod_chip_find_line(chip, line.c_str());
  }
  if (l == nullptr) return core::fail(core::Errc::Device, chip_name + ": no GPIO line '" + line + "'");
  return l;
}

}  // namespace boothscan::hal
