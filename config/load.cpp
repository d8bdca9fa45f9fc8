#include "config/load.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <span>
#include <sstream>
#include <string>

#include <toml++/toml.h>

#include "config/schema.h"

namespace boothscan::config {
namespace {

using core::Errc;
using core::fail;
using core::Result;

// A configuration is a page of text; anything larger is a wrong path.
constexpr std::uintmax_t kMaxFileBytes = 1 << 20;

constexpr std::string_view kExtrinsicsPrefix = "registration.depth_to_color.";

std::string position(std::string_view source, const toml::source_region& region) {
  if (region.begin.line == 0) return std::string(source);
  return std::string(source) + ":" + std::to_string(region.begin.line) + ":" + std::to_string(region.begin.column);
}

class Reader {
 public:
  Reader(std::string_view source, std::filesystem::path base_dir)
      : source_(source), base_dir_(std::move(base_dir)) {}

  Result<Config> read(const toml::table& root) {
    if (auto ok = walk(root, ""); !ok) return std::unexpected(ok.error());
    // Giving the extrinsics says the cameras are not registered.
    const bool has_extrinsics = std::any_of(seen_.begin(), seen_.end(), [](const auto& entry) {
      return std::string_view(entry.first).starts_with(kExtrinsicsPrefix);
    });
    if (has_extrinsics) {
      if (seen_.contains("registration.registered") && config_.registration.registered)
        return fail(Errc::InvalidInput,
                    where("registration.registered") +
                        ": true contradicts registration.depth_to_color (set registered = false, or remove "
                        "depth_to_color for cameras on one pixel grid)");
      config_.registration.registered = false;
    }
    schema::normalise(config_);
    if (auto ok = schema::check(config_, [this](std::string_view key) { return where(key); }); !ok)
      return std::unexpected(ok.error());
    return std::move(config_);
  }

 private:
  // "file:line:col: key" for a key read from the file, "file: key" for a default.
  std::string where(std::string_view key) const {
    const auto it = seen_.find(std::string(key));
    return (it == seen_.end() ? source_ : it->second) + ": " + std::string(key);
  }

  Result<void> walk(const toml::table& table, const std::string& prefix) {
    for (const auto& [name, value] : table) {
      const std::string key = prefix.empty() ? std::string(name.str()) : prefix + "." + std::string(name.str());
      const toml::source_region& region = name.source().begin.line != 0 ? name.source() : value.source();
      const std::string pos = position(source_, region);
      if (const schema::Field* field = schema::find_field(key)) {
        if (auto ok = field->read(config_, value, {pos + ": " + key, base_dir_}); !ok) return ok;
        seen_[key] = pos;
      } else if (schema::is_table(key)) {
        const toml::table* sub = value.as_table();
        if (sub == nullptr)
          return fail(Errc::InvalidInput, pos + ": " + key + ": expected a table ([" + key + "]) of " +
                                              schema::children_of(key));
        if (auto ok = walk(*sub, key); !ok) return ok;
      } else {
        return fail(Errc::InvalidInput, pos + ": " + key + ": unknown " + (value.is_table() ? "table" : "key") +
                                            " (allowed " + (prefix.empty() ? "tables" : "in [" + prefix + "]") +
                                            ": " + schema::children_of(prefix) + ")");
      }
    }
    return {};
  }

  std::string source_;
  std::filesystem::path base_dir_;
  Config config_;
  std::map<std::string, std::string> seen_;  // key -> "file:line:col"
};

Result<toml::table> parse_toml(std::string_view text, std::string_view source_name) {
  try {
    return toml::parse(text, source_name);
  } catch (const toml::parse_error& error) {
    std::string message = position(source_name, error.source()) + ": " + std::string(error.description());
    // The one TOML rule people trip over here: permission bits in C notation.
    if (message.find("leading zero") != std::string::npos)
      message += " (write permission bits as a TOML octal literal, e.g. mode = 0o660)";
    return fail(Errc::InvalidInput, std::move(message));
  }
}

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return text.substr(first, last - first + 1);
}

// Reads one "key=value" into `next` without the cross-key checks; returns the key.
Result<std::string> read_override(Config& next, std::string_view assignment) {
  const std::string prefix = "override '" + std::string(assignment) + "'";
  const auto eq = assignment.find('=');
  if (eq == std::string_view::npos)
    return fail(Errc::InvalidInput, prefix + ": expected section.key=value, e.g. ring.frames=120");
  const std::string key(trim(assignment.substr(0, eq)));
  const std::string_view raw = trim(assignment.substr(eq + 1));

  const schema::Field* field = schema::find_field(key);
  if (field == nullptr) {
    if (schema::is_table(key))
      return fail(Errc::InvalidInput, prefix + ": " + key + " is a table; set one of its keys (" +
                                          schema::children_of(key) + ")");
    std::string_view parent = key;  // the nearest enclosing table that exists
    do {
      const auto dot = parent.rfind('.');
      parent = dot == std::string_view::npos ? std::string_view{} : parent.substr(0, dot);
    } while (!schema::is_table(parent));
    return fail(Errc::InvalidInput, prefix + ": " + key + ": unknown key (allowed " +
                                        (parent.empty() ? "tables" : "in [" + std::string(parent) + "]") + ": " +
                                        schema::children_of(parent) + ")");
  }

  // The value is TOML; a bare word (logging.level=debug) is a string where one is wanted.
  std::optional<toml::table> parsed;
  std::string toml_error;
  try {
    const std::string doc = "v = " + std::string(raw);
    parsed = toml::parse(doc, std::string_view("override"));
  } catch (const toml::parse_error& error) {
    toml_error = std::string(error.description());
  }
  const toml::node* value = parsed ? parsed->get("v") : nullptr;
  toml::value<std::string> bare{std::string(raw)};
  const bool is_string = value != nullptr && value->is_string();
  if (!is_string && (field->bare_word == schema::BareWord::String ||
                     (value == nullptr && field->bare_word == schema::BareWord::StringIfNotToml)))
    value = &bare;
  if (value == nullptr)
    return fail(Errc::InvalidInput, prefix + ": " + key + ": '" + std::string(raw) + "' is not a TOML value (" +
                                        toml_error + ")");

  std::error_code ec;
  std::filesystem::path cwd = std::filesystem::current_path(ec);
  if (ec) cwd.clear();
  if (auto ok = field->read(next, *value, {prefix + ": " + key, cwd}); !ok) return std::unexpected(ok.error());
  if (std::string_view(key).starts_with(kExtrinsicsPrefix)) next.registration.registered = false;
  return key;
}

}  // namespace

Result<Config> parse_config(std::string_view text, std::string_view source_name,
                            const std::filesystem::path& base_dir) {
  auto root = parse_toml(text, source_name);
  if (!root) return std::unexpected(root.error());
  return Reader(source_name, base_dir).read(*root);
}

Result<Config> load_config(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status))
    return fail(Errc::Io, name + ": cannot read: " + (ec ? ec.message() : std::string("no such file")));
  if (!std::filesystem::is_regular_file(status)) return fail(Errc::Io, name + ": cannot read: not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > kMaxFileBytes)
    return fail(Errc::InvalidInput, name + ": " + std::to_string(size) + " bytes; a configuration file is at most " +
                                        std::to_string(kMaxFileBytes) + " bytes");
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(Errc::Io, name + ": cannot read: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return fail(Errc::Io, name + ": cannot read: " + std::strerror(errno));

  std::filesystem::path base = std::filesystem::absolute(path, ec).parent_path();
  if (ec) base = path.parent_path();
  return parse_config(text.str(), name, base.lexically_normal());
}

Result<void> apply_override(Config& config, std::string_view assignment) {
  const std::string prefix = "override '" + std::string(assignment) + "'";
  Config next = config;
  if (auto key = read_override(next, assignment); !key) return std::unexpected(key.error());
  schema::normalise(next);
  if (auto ok = schema::check(next, [&](std::string_view k) { return prefix + ": " + std::string(k); }); !ok)
    return ok;
  config = std::move(next);
  return {};
}

Result<void> apply_overrides(Config& config, std::span<const std::string> assignments) {
  Config next = config;
  std::map<std::string, std::string, std::less<>> origin;  // key -> its assignment
  for (const std::string& assignment : assignments) {
    auto key = read_override(next, assignment);
    if (!key) return std::unexpected(key.error());
    origin[*key] = assignment;
  }
  schema::normalise(next);
  auto where = [&](std::string_view k) {
    const auto it = origin.find(k);
    return (it == origin.end() ? std::string("overrides") : "override '" + it->second + "'") + ": " + std::string(k);
  };
  if (auto ok = schema::check(next, where); !ok) return ok;
  config = std::move(next);
  return {};
}

Result<void> check_config_permissions(const std::filesystem::path& path) {
  const std::string name = path.string();
  struct stat st {};
  if (::stat(name.c_str(), &st) != 0) return fail(Errc::Io, name + ": cannot examine: " + std::strerror(errno));
  const unsigned mode = st.st_mode & 07777;
  if ((mode & 022) != 0) {
    char octal[8];
    std::snprintf(octal, sizeof octal, "%04o", mode);
    return fail(Errc::InvalidInput, name + ": mode " + octal +
                                        " lets group or others change the configuration (it names programs the "
                                        "daemon runs); fix with: chmod go-w " + name);
  }
  return {};
}

}  // namespace boothscan::config
