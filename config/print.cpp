#include "config/print.h"

#include <cstdint>
#include <cstdio>

#include "config/schema.h"

namespace boothscan::config {

std::string print_config(const Config& config) {
  std::string out;
  std::string_view table = "\x01";  // no table yet
  for (const schema::Field& field : schema::fields()) {
    if (field.printed != nullptr && !field.printed(config)) continue;
    const std::string_view key = field.key;
    const auto dot = key.rfind('.');
    const std::string_view field_table = key.substr(0, dot);
    if (field_table != table) {
      out += out.empty() ? "[" : "\n[";
      out += field_table;
      out += "]\n";
      table = field_table;
    }
    out += key.substr(dot + 1);
    out += " = ";
    field.write(config, out);
    out += '\n';
  }
  return out;
}

std::string config_digest(const Config& config) {
  // FNV-1a 64: byte-order independent, so every platform agrees.
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (const char ch : print_config(config)) {
    hash ^= static_cast<unsigned char>(ch);
    hash *= 0x100000001b3ULL;
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

}  // namespace boothscan::config
