// tests/fuzz/config_fuzz.cpp — arbitrary text as boothscan.toml: parsed and
// validated (parse_config); an accepted configuration is printed and read
// back, which must give the same configuration (print.h's round trip).
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "config/load.h"
#include "config/print.h"

using namespace boothscan;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto config = config::parse_config(text, "fuzz.toml", "/etc/boothscan");
  if (!config) {
    if (config.error().message.empty()) std::abort();
    return 0;
  }
  const std::string printed = config::print_config(*config);
  auto again = config::parse_config(printed, "printed.toml");
  if (!again || !(*again == *config)) std::abort();  // what we print we must read back unchanged
  return 0;
}
