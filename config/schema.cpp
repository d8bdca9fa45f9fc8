#include "config/schema.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <utility>
#include <vector>

namespace boothscan::config::schema {
namespace {

using core::Errc;
using core::fail;
using core::Result;

std::string_view type_name(const toml::node& value) {
  switch (value.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date:
    case toml::node_type::time:
    case toml::node_type::date_time: return "a date/time";
    case toml::node_type::none: break;
  }
  return "nothing";
}

std::unexpected<core::Error> wrong_type(const ReadContext& ctx, std::string_view expected,
                                        const toml::node& value) {
  return fail(Errc::InvalidInput,
              ctx.where + ": expected " + std::string(expected) + ", got " + std::string(type_name(value)));
}

// Shortest text reading back to `value`; whole numbers without an exponent
// ("100000", not "1e+05"), so messages show ranges as written in the docs.
std::string number_text(double value) {
  if (std::isfinite(value) && value == std::trunc(value) && std::abs(value) < 1e15)
    return std::to_string(static_cast<long long>(value));
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value);
  return ec == std::errc{} ? std::string(buf, end) : std::string("?");
}

std::string octal_text(int value) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0%o", static_cast<unsigned>(value));
  return buf;
}

// ---------------------------------------------------------------- value kinds
// Each factory takes an accessor `[](auto& c) -> auto& { return c.x.y; }`
// usable on Config& (read) and const Config& (write).
#define AT(member) [](auto& c) -> auto& { return c.member; }

template <class Acc>
Field int_field(std::string_view key, Acc acc, std::int64_t lo, std::int64_t hi) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* i = value.as_integer();
        if (i == nullptr) return wrong_type(ctx, "an integer", value);
        const std::int64_t x = i->get();
        if (x < lo || x > hi)
          return fail(Errc::InvalidInput, ctx.where + ": " + std::to_string(x) + " is out of range (" +
                                              std::to_string(lo) + ".." + std::to_string(hi) + ")");
        acc(c) = static_cast<int>(x);
        return {};
      },
      [=](const Config& c, std::string& out) { out += std::to_string(acc(c)); }};
}

// Permission bits: written as a TOML octal literal (0o660).
template <class Acc>
Field mode_field(std::string_view key, Acc acc) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* i = value.as_integer();
        if (i == nullptr) return wrong_type(ctx, "an integer (an octal literal such as 0o660)", value);
        const std::int64_t x = i->get();
        if (x < 0 || x > 0777)
          return fail(Errc::InvalidInput, ctx.where + ": " + (x < 0 ? std::to_string(x) : octal_text(static_cast<int>(x))) +
                                              " is out of range (0o000..0o777; write it as an octal literal such as 0o660)");
        acc(c) = static_cast<int>(x);
        return {};
      },
      [=](const Config& c, std::string& out) {
        char buf[16];
        std::snprintf(buf, sizeof buf, "0o%03o", static_cast<unsigned>(acc(c)));
        out += buf;
      }};
}

template <class Acc>
Field double_field(std::string_view key, Acc acc, double lo, double hi) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        double x = 0;
        if (const auto* f = value.as_floating_point())
          x = f->get();
        else if (const auto* i = value.as_integer())
          x = static_cast<double>(i->get());
        else
          return wrong_type(ctx, "a number", value);
        if (!(x >= lo && x <= hi))  // also rejects nan
          return fail(Errc::InvalidInput, ctx.where + ": " + number_text(x) + " is out of range (" +
                                              number_text(lo) + ".." + number_text(hi) + ")");
        acc(c) = x;
        return {};
      },
      [=](const Config& c, std::string& out) { out += toml_double(acc(c)); }};
}

template <class Acc>
Field bool_field(std::string_view key, Acc acc) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* b = value.as_boolean();
        if (b == nullptr) return wrong_type(ctx, "a boolean (true or false)", value);
        acc(c) = b->get();
        return {};
      },
      [=](const Config& c, std::string& out) { out += acc(c) ? "true" : "false"; }};
}

template <class Acc>
Field string_field(std::string_view key, Acc acc) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* s = value.as_string();
        if (s == nullptr) return wrong_type(ctx, "a string", value);
        acc(c) = s->get();
        return {};
      },
      [=](const Config& c, std::string& out) { out += toml_quote(acc(c)); }, BareWord::String};
}

// A path; relative ones are resolved against the file's directory. "" stays empty.
template <class Acc>
Field path_field(std::string_view key, Acc acc) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* s = value.as_string();
        if (s == nullptr) return wrong_type(ctx, "a string (a path)", value);
        std::filesystem::path p = s->get();
        if (!p.empty() && p.is_relative() && !ctx.base_dir.empty()) p = (ctx.base_dir / p).lexically_normal();
        acc(c) = std::move(p);
        return {};
      },
      [=](const Config& c, std::string& out) { out += toml_quote(acc(c).string()); }, BareWord::String};
}

template <class E>
struct Choice {
  std::string_view name;
  E value;
};

template <class E, class Acc>
Field enum_field(std::string_view key, Acc acc, std::vector<Choice<E>> choices, std::string_view what,
                 std::string_view note = {}) {
  std::string allowed;
  for (const auto& choice : choices) allowed += (allowed.empty() ? "" : ", ") + toml_quote(choice.name);
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* s = value.as_string();
        if (s == nullptr) return wrong_type(ctx, std::string("a string (") + std::string(what) + ")", value);
        for (const auto& choice : choices) {
          if (choice.name == s->get()) {
            acc(c) = choice.value;
            return {};
          }
        }
        return fail(Errc::InvalidInput, ctx.where + ": " + toml_quote(s->get()) + " is not a known " +
                                            std::string(what) + " (allowed: " + allowed + ")" +
                                            std::string(note));
      },
      [=](const Config& c, std::string& out) {
        for (const auto& choice : choices) {
          if (choice.value == acc(c)) {
            out += toml_quote(choice.name);
            return;
          }
        }
        out += "\"?\"";  // only for a configuration that never passed check()
      },
      BareWord::String};
}

template <std::size_t N, class Acc>
Field double_array_field(std::string_view key, Acc acc, double lo, double hi) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* a = value.as_array();
        if (a == nullptr) return wrong_type(ctx, "an array of " + std::to_string(N) + " numbers", value);
        if (a->size() != N)
          return fail(Errc::InvalidInput, ctx.where + ": expected " + std::to_string(N) + " numbers, got " +
                                              std::to_string(a->size()));
        std::array<double, N> parsed{};
        for (std::size_t k = 0; k < N; ++k) {
          const toml::node& element = *a->get(k);
          double x = 0;
          if (const auto* f = element.as_floating_point())
            x = f->get();
          else if (const auto* i = element.as_integer())
            x = static_cast<double>(i->get());
          else
            return fail(Errc::InvalidInput, ctx.where + "[" + std::to_string(k) + "]: expected a number, got " +
                                                std::string(type_name(element)));
          if (!(x >= lo && x <= hi))
            return fail(Errc::InvalidInput, ctx.where + "[" + std::to_string(k) + "]: " + number_text(x) +
                                                " is out of range (" + number_text(lo) + ".." + number_text(hi) + ")");
          parsed[k] = x;
        }
        acc(c) = parsed;
        return {};
      },
      [=](const Config& c, std::string& out) {
        out += '[';
        for (std::size_t k = 0; k < N; ++k) out += (k ? ", " : "") + toml_double(acc(c)[k]);
        out += ']';
      }};
}

// The post-scan hook's argv: no shell, so argv[0] must be an absolute path,
// and only the placeholders the daemon substitutes may appear.
Result<void> check_hook(const std::vector<std::string>& argv, const std::string& where) {
  if (argv.empty()) return {};
  if (argv[0].empty() || argv[0][0] != '/')
    return fail(Errc::InvalidInput, where + "[0]: " + toml_quote(argv[0]) +
                                        " must be an absolute path (the hook runs without a shell or PATH search)");
  for (std::size_t k = 0; k < argv.size(); ++k) {
    const std::string& arg = argv[k];
    for (std::size_t open = arg.find('{'); open != std::string::npos; open = arg.find('{', open + 1)) {
      const std::size_t close = arg.find('}', open);
      const std::string_view name =
          close == std::string::npos ? std::string_view(arg).substr(open) : std::string_view(arg).substr(open, close - open + 1);
      if (name != "{path}" && name != "{id}")
        return fail(Errc::InvalidInput, where + "[" + std::to_string(k) + "]: unknown placeholder " +
                                            std::string(name) + " (allowed: {path}, {id})");
    }
  }
  return {};
}

template <class Acc>
Field hook_field(std::string_view key, Acc acc) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        const auto* a = value.as_array();
        if (a == nullptr) return wrong_type(ctx, "an array of strings", value);
        std::vector<std::string> argv;
        for (std::size_t k = 0; k < a->size(); ++k) {
          const auto* s = a->get(k)->as_string();
          if (s == nullptr)
            return fail(Errc::InvalidInput, ctx.where + "[" + std::to_string(k) + "]: expected a string, got " +
                                                std::string(type_name(*a->get(k))));
          argv.push_back(s->get());
        }
        if (auto ok = check_hook(argv, ctx.where); !ok) return ok;
        acc(c) = std::move(argv);
        return {};
      },
      [=](const Config& c, std::string& out) {
        out += '[';
        for (std::size_t k = 0; k < acc(c).size(); ++k) out += (k ? ", " : "") + toml_quote(acc(c)[k]);
        out += ']';
      }};
}

// A GPIO line: an integer offset or a line name; "" = unset.
template <class Acc>
Field line_field(std::string_view key, Acc acc) {
  return Field{
      key,
      [=](Config& c, const toml::node& value, const ReadContext& ctx) -> Result<void> {
        GpioLine line;
        if (const auto* i = value.as_integer()) {
          if (i->get() < 0 || i->get() > 1023)
            return fail(Errc::InvalidInput,
                        ctx.where + ": " + std::to_string(i->get()) + " is out of range (line offset 0..1023)");
          line.offset = static_cast<int>(i->get());
        } else if (const auto* s = value.as_string()) {
          line.name = s->get();
        } else {
          return wrong_type(ctx, "a line offset (integer) or a line name (string)", value);
        }
        acc(c) = std::move(line);
        return {};
      },
      [=](const Config& c, std::string& out) {
        const GpioLine& line = acc(c);
        out += line.name.empty() && line.offset >= 0 ? std::to_string(line.offset) : toml_quote(line.name);
      },
      BareWord::StringIfNotToml};
}

std::vector<Choice<core::SourceRule>> source_rule_choices() {
  std::vector<Choice<core::SourceRule>> choices;
  for (auto rule : core::kSourceRules) choices.push_back({core::source_rule_name(rule), rule});
  return choices;
}
const std::vector<Choice<Backend>> kDepthBackends = {{"v4l2", Backend::V4l2}, {"replay", Backend::Replay}};
const std::vector<Choice<Backend>> kColorBackends = {
    {"v4l2", Backend::V4l2}, {"libcamera", Backend::Libcamera}, {"replay", Backend::Replay}};
const std::vector<Choice<DepthPixelFormat>> kDepthFormats = {
    {"Z16", DepthPixelFormat::Z16},           {"Y16", DepthPixelFormat::Y16}, {"Y16_BE", DepthPixelFormat::Y16Be},
    {"Y10BPACK", DepthPixelFormat::Y10BPack}, {"Y14", DepthPixelFormat::Y14}, {"GREY", DepthPixelFormat::Grey}};
const std::vector<Choice<ColorPixelFormat>> kColorFormats = {{"YUYV", ColorPixelFormat::Yuyv},
                                                             {"MJPG", ColorPixelFormat::Mjpg},
                                                             {"RGB3", ColorPixelFormat::Rgb3},
                                                             {"BGR3", ColorPixelFormat::Bgr3}};
const std::vector<Choice<LogLevel>> kLogLevels = {{"debug", LogLevel::Debug},
                                                  {"info", LogLevel::Info},
                                                  {"notice", LogLevel::Notice},
                                                  {"warning", LogLevel::Warning},
                                                  {"err", LogLevel::Err}};

const std::vector<Choice<FaultKind>> kFaultKinds = {{"none", FaultKind::None},         {"stop", FaultKind::Stop},
                                                     {"late", FaultKind::Late},         {"truncate", FaultKind::Truncate},
                                                     {"reorder", FaultKind::Reorder},   {"vanish", FaultKind::Vanish}};
const std::vector<Choice<FaultStream>> kFaultStreams = {{"depth", FaultStream::Depth}, {"color", FaultStream::Color}};

bool extrinsics_printed(const Config& c) { return !c.registration.registered; }

std::vector<Field> build_fields() {
  std::vector<Field> f;

  f.push_back(enum_field("camera.depth.backend", AT(camera.depth.backend), kDepthBackends, "depth backend",
                         " (libcamera drives colour cameras only)"));
  f.push_back(string_field("camera.depth.device", AT(camera.depth.device)));
  f.push_back(enum_field("camera.depth.format", AT(camera.depth.format), kDepthFormats, "depth format"));
  f.push_back(int_field("camera.depth.width", AT(camera.depth.width), 1, 8192));
  f.push_back(int_field("camera.depth.height", AT(camera.depth.height), 1, 8192));
  f.push_back(int_field("camera.depth.fps", AT(camera.depth.fps), 1, 240));
  f.push_back(double_field("camera.depth.scale_mm", AT(camera.depth.scale_mm), 0.001, 100.0));
  f.push_back(double_field("camera.depth.offset_mm", AT(camera.depth.offset_mm), -10000.0, 10000.0));
  f.push_back(int_field("camera.depth.grey_near_mm", AT(camera.depth.grey_near_mm), 0, 65535));
  f.push_back(int_field("camera.depth.grey_far_mm", AT(camera.depth.grey_far_mm), 0, 65535));
  f.push_back(int_field("camera.depth.buffers", AT(camera.depth.buffers), 2, 32));
  f.push_back(int_field("camera.depth.timeout_ms", AT(camera.depth.timeout_ms), 10, 60000));
  f.push_back(double_field("camera.depth.intrinsics.fx", AT(camera.depth.intrinsics.fx), 0.0, 100000.0));
  f.push_back(double_field("camera.depth.intrinsics.fy", AT(camera.depth.intrinsics.fy), 0.0, 100000.0));
  f.push_back(double_field("camera.depth.intrinsics.cx", AT(camera.depth.intrinsics.cx), 0.0, 8192.0));
  f.push_back(double_field("camera.depth.intrinsics.cy", AT(camera.depth.intrinsics.cy), 0.0, 8192.0));
  f.push_back(double_array_field<5>("camera.depth.intrinsics.distortion", AT(camera.depth.intrinsics.distortion),
                                    -100.0, 100.0));

  f.push_back(enum_field("camera.color.backend", AT(camera.color.backend), kColorBackends, "colour backend"));
  f.push_back(string_field("camera.color.device", AT(camera.color.device)));
  f.push_back(enum_field("camera.color.format", AT(camera.color.format), kColorFormats, "colour format"));
  f.push_back(int_field("camera.color.width", AT(camera.color.width), 1, 8192));
  f.push_back(int_field("camera.color.height", AT(camera.color.height), 1, 8192));
  f.push_back(int_field("camera.color.fps", AT(camera.color.fps), 1, 240));
  f.push_back(int_field("camera.color.buffers", AT(camera.color.buffers), 2, 32));
  f.push_back(int_field("camera.color.timeout_ms", AT(camera.color.timeout_ms), 10, 60000));
  f.push_back(double_field("camera.color.intrinsics.fx", AT(camera.color.intrinsics.fx), 0.0, 100000.0));
  f.push_back(double_field("camera.color.intrinsics.fy", AT(camera.color.intrinsics.fy), 0.0, 100000.0));
  f.push_back(double_field("camera.color.intrinsics.cx", AT(camera.color.intrinsics.cx), 0.0, 8192.0));
  f.push_back(double_field("camera.color.intrinsics.cy", AT(camera.color.intrinsics.cy), 0.0, 8192.0));
  f.push_back(double_array_field<5>("camera.color.intrinsics.distortion", AT(camera.color.intrinsics.distortion),
                                    -100.0, 100.0));

  f.push_back(path_field("replay.recording", AT(replay.recording)));
  f.push_back(bool_field("replay.realtime", AT(replay.realtime)));
  f.push_back(bool_field("replay.loop", AT(replay.loop)));
  // [replay.fault] is printed (and so enters the digest) only when a fault is set.
  const auto fault_set = [](const Config& c) { return c.replay.fault.kind != FaultKind::None; };
  f.push_back(enum_field("replay.fault.kind", AT(replay.fault.kind), kFaultKinds, "fault kind"));
  f.push_back(enum_field("replay.fault.stream", AT(replay.fault.stream), kFaultStreams, "fault stream"));
  f.push_back(path_field("replay.fault.start_file", AT(replay.fault.start_file)));
  f.push_back(int_field("replay.fault.after_frames", AT(replay.fault.after_frames), 0, 1'000'000));
  f.push_back(int_field("replay.fault.frames", AT(replay.fault.frames), 1, 1'000'000));
  f.push_back(int_field("replay.fault.duration_ms", AT(replay.fault.duration_ms), 0, 3'600'000));
  f.push_back(int_field("replay.fault.delay_ms", AT(replay.fault.delay_ms), 1, 60'000));
  f.push_back(int_field("replay.fault.keep_percent", AT(replay.fault.keep_percent), 0, 99));
  for (std::size_t i = f.size() - 8; i < f.size(); ++i) f[i].printed = fault_set;

  f.push_back(bool_field("registration.registered", AT(registration.registered)));
  f.push_back(int_field("registration.pair_tolerance_ms", AT(registration.pair_tolerance_ms), 0, 1000));
  f.push_back(double_array_field<9>("registration.depth_to_color.R", AT(registration.rotation), -1.0, 1.0));
  f.back().printed = extrinsics_printed;
  f.push_back(double_array_field<3>("registration.depth_to_color.t_m", AT(registration.translation_m), -10.0, 10.0));
  f.back().printed = extrinsics_printed;

  f.push_back(string_field("trigger.gpio_chip", AT(trigger.gpio_chip)));
  f.push_back(line_field("trigger.gpio_line", AT(trigger.gpio_line)));
  f.push_back(int_field("trigger.debounce_ms", AT(trigger.debounce_ms), 0, 1000));
  f.push_back(int_field("trigger.countdown_s", AT(trigger.countdown_s), 0, 30));
  f.push_back(int_field("trigger.post_frames", AT(trigger.post_frames), 0, 600));
  f.push_back(string_field("trigger.led_chip", AT(trigger.led_chip)));
  f.push_back(line_field("trigger.led_line", AT(trigger.led_line)));
  f.push_back(bool_field("trigger.signal_usr1", AT(trigger.signal_usr1)));

  f.push_back(int_field("ring.frames", AT(ring.frames), 1, 600));
  f.push_back(int_field("ring.capture_frames", AT(ring.capture_frames), 1, 600));
  f.push_back(int_field("ring.warn_age_ms", AT(ring.warn_age_ms), 1, 60'000));
  f.push_back(int_field("ring.max_age_ms", AT(ring.max_age_ms), 1, 60'000));

  f.push_back(int_field("core.limits.max_width", AT(core.limits.max_width), 16, 8192));
  f.push_back(int_field("core.limits.max_height", AT(core.limits.max_height), 16, 8192));
  f.push_back(int_field("core.limits.max_frames", AT(core.limits.max_frames), 1, 600));
  f.push_back(int_field("core.limits.max_samples", AT(core.limits.max_samples), 100, 10'000'000));
  f.push_back(int_field("core.limits.max_contour_points", AT(core.limits.max_contour_points), 10, 10'000'000));
  f.push_back(int_field("core.limits.max_triangles", AT(core.limits.max_triangles), 100, 100'000'000));
  f.push_back(int_field("core.limits.max_loop_vertices", AT(core.limits.max_loop_vertices), 3, 1'000'000));
  f.push_back(int_field("core.limits.max_holes", AT(core.limits.max_holes), 0, 1024));
  f.push_back(int_field("core.filter.near_mm", AT(core.filter.near_mm), 0, 65535));
  f.push_back(int_field("core.filter.far_mm", AT(core.filter.far_mm), 0, 65535));
  f.push_back(int_field("core.segment.far_mm", AT(core.segment.far_mm), 1, 65535));
  f.push_back(int_field("core.segment.background_tolerance_mm", AT(core.segment.background_tolerance_mm), 1, 2000));
  f.push_back(int_field("core.sample.min_block_px", AT(core.sample.min_block_px), 1, 256));
  f.push_back(int_field("core.sample.max_block_px", AT(core.sample.max_block_px), 1, 256));
  f.push_back(int_field("core.sample.depth_tolerance_mm", AT(core.sample.depth_tolerance_mm), 0, 1000));
  f.push_back(int_field("core.silhouette.resample_px", AT(core.silhouette.resample_px), 1, 16));
  f.push_back(int_field("core.smooth.taubin_iterations", AT(core.smooth.taubin_iterations), 0, 100));
  f.push_back(double_field("core.smooth.taubin_lambda", AT(core.smooth.taubin_lambda), 0.01, 1.0));
  f.push_back(double_field("core.smooth.taubin_mu", AT(core.smooth.taubin_mu), -1.0, -0.01));
  f.push_back(enum_field("core.track.source_rule", AT(core.track.source_rule), source_rule_choices(), "source rule"));

  f.push_back(path_field("storage.scans_dir", AT(storage.scans_dir)));
  f.push_back(path_field("storage.state_dir", AT(storage.state_dir)));
  f.push_back(int_field("storage.min_free_mb", AT(storage.min_free_mb), 0, 10'000'000));
  f.push_back(int_field("storage.keep_last", AT(storage.keep_last), 0, 10'000'000));
  f.push_back(bool_field("storage.keep_recording", AT(storage.keep_recording)));
  f.push_back(hook_field("storage.on_scan", AT(storage.on_scan)));

  f.push_back(path_field("control.socket", AT(control.socket)));
  f.push_back(string_field("control.group", AT(control.group)));
  f.push_back(mode_field("control.mode", AT(control.mode)));
  f.push_back(int_field("control.max_clients", AT(control.max_clients), 1, 256));
  f.push_back(int_field("control.max_line_bytes", AT(control.max_line_bytes), 64, 1'048'576));
  f.push_back(int_field("control.idle_timeout_ms", AT(control.idle_timeout_ms), 100, 3'600'000));

  f.push_back(enum_field("logging.level", AT(logging.level), kLogLevels, "log level"));

  f.push_back(bool_field("daemon.exit_on_device_error", AT(daemon.exit_on_device_error)));
  f.push_back(int_field("daemon.shutdown_grace_ms", AT(daemon.shutdown_grace_ms), 0, 600'000));
  f.push_back(int_field("daemon.reopen_interval_ms", AT(daemon.reopen_interval_ms), 100, 600'000));
  f.push_back(bool_field("daemon.watchdog", AT(daemon.watchdog)));
  f.push_back(int_field("daemon.reconstruct_threads", AT(daemon.reconstruct_threads), -1, 64));
  return f;
}

#undef AT

const std::vector<Field>& all_fields() {
  static const std::vector<Field> fields = build_fields();
  return fields;
}

// Checks one camera: a real device needs a device name and intrinsics.
Result<void> check_camera(const CameraConfig& cam, std::string_view table,
                          const std::function<std::string(std::string_view)>& where) {
  const std::string t(table);
  if (cam.backend == Backend::V4l2 && (cam.device.empty() || cam.device[0] != '/'))
    return fail(Errc::InvalidInput, where(t + ".device") + ": " + toml_quote(cam.device) +
                                        " must be an absolute device path (e.g. /dev/v4l/by-id/...) with backend \"v4l2\"");
  const auto& k = cam.intrinsics;
  const bool set = k.fx > 0 || k.fy > 0;
  if (cam.backend != Backend::Replay && !(k.fx > 0 && k.fy > 0))
    return fail(Errc::InvalidInput, where(t + ".intrinsics.fx") + ": fx and fy are required (> 0) with backend " +
                                        toml_quote(backend_name(cam.backend)) +
                                        " (V4L2 does not report intrinsics; take them from a calibration)");
  if (set && !(k.fx > 0 && k.fy > 0))
    return fail(Errc::InvalidInput, where(t + ".intrinsics.fx") + ": give both fx and fy, or neither (replay: the recording's)");
  if (set && k.cx > cam.width)
    return fail(Errc::InvalidInput, where(t + ".intrinsics.cx") + ": " + number_text(k.cx) + " is outside the image (0.." +
                                        std::to_string(cam.width) + ", " + t + ".width)");
  if (set && k.cy > cam.height)
    return fail(Errc::InvalidInput, where(t + ".intrinsics.cy") + ": " + number_text(k.cy) + " is outside the image (0.." +
                                        std::to_string(cam.height) + ", " + t + ".height)");
  return {};
}

}  // namespace

std::span<const Field> fields() { return all_fields(); }

const Field* find_field(std::string_view key) {
  for (const Field& field : all_fields())
    if (field.key == key) return &field;
  return nullptr;
}

bool is_table(std::string_view key) {
  if (key.empty()) return true;
  for (const Field& field : all_fields()) {
    const std::string_view k = field.key;
    if (k.size() > key.size() && k.starts_with(key) && k[key.size()] == '.') return true;
  }
  return false;
}

std::string children_of(std::string_view table) {
  std::vector<std::string_view> names;
  for (const Field& field : all_fields()) {
    std::string_view rest = field.key;
    if (!table.empty()) {
      if (!(rest.size() > table.size() && rest.starts_with(table) && rest[table.size()] == '.')) continue;
      rest.remove_prefix(table.size() + 1);
    }
    const std::string_view name = rest.substr(0, rest.find('.'));
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  std::string out;
  for (const auto name : names) out += (out.empty() ? "" : ", ") + std::string(name);
  return out;
}

void normalise(Config& config) {
  for (CameraConfig* cam : {static_cast<CameraConfig*>(&config.camera.depth),
                            static_cast<CameraConfig*>(&config.camera.color)}) {
    cam->intrinsics.width = cam->width;
    cam->intrinsics.height = cam->height;
  }
  // Without a fault the [replay.fault] table is not printed: its other keys
  // must be the defaults, or a printed configuration would read back different.
  if (config.replay.fault.kind == FaultKind::None) config.replay.fault = ReplayFaultConfig{};
  if (config.registration.registered) {
    const core::Registration identity;
    config.registration.rotation = identity.rotation;
    config.registration.translation_m = identity.translation_m;
  }
}

Result<void> check(const Config& c, const std::function<std::string(std::string_view key)>& where) {
  auto invalid = [&](std::string_view key, const std::string& what) {
    return fail(Errc::InvalidInput, where(key) + ": " + what);
  };
  const auto& depth = c.camera.depth;
  const auto& color = c.camera.color;
  if (depth.backend == Backend::Libcamera)
    return invalid("camera.depth.backend", "\"libcamera\" drives colour cameras only (allowed: \"v4l2\", \"replay\")");
  if ((depth.backend == Backend::Replay) != (color.backend == Backend::Replay))
    return invalid("camera.color.backend", toml_quote(backend_name(color.backend)) +
                                               " with camera.depth.backend = " + toml_quote(backend_name(depth.backend)) +
                                               ": \"replay\" must be the backend of both cameras or of neither");
  if (depth.backend == Backend::Replay && c.replay.recording.empty())
    return invalid("replay.recording", "required (a recording directory) when the cameras use backend \"replay\"");
  if (c.replay.fault.kind != FaultKind::None && depth.backend != Backend::Replay)
    return invalid("replay.fault.kind", "a fault is injected into replayed cameras only (camera.*.backend = \"replay\")");
  if (auto ok = check_camera(depth, "camera.depth", where); !ok) return ok;
  if (auto ok = check_camera(color, "camera.color", where); !ok) return ok;
  if (depth.width > c.core.limits.max_width)
    return invalid("camera.depth.width", std::to_string(depth.width) + " exceeds core.limits.max_width (" +
                                             std::to_string(c.core.limits.max_width) + ")");
  if (depth.height > c.core.limits.max_height)
    return invalid("camera.depth.height", std::to_string(depth.height) + " exceeds core.limits.max_height (" +
                                              std::to_string(c.core.limits.max_height) + ")");
  if (depth.grey_near_mm >= depth.grey_far_mm)
    return invalid("camera.depth.grey_near_mm", std::to_string(depth.grey_near_mm) +
                                                    " must be less than camera.depth.grey_far_mm (" +
                                                    std::to_string(depth.grey_far_mm) + ")");

  if (!c.registration.registered) {
    // A rotation: R R^T = I and det R = +1, to the precision a calibration file is written with.
    const auto& r = c.registration.rotation;
    double worst = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += r[3 * i + k] * r[3 * j + k];
        worst = std::max(worst, std::abs(dot - (i == j ? 1.0 : 0.0)));
      }
    const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                       r[2] * (r[3] * r[7] - r[4] * r[6]);
    if (worst > 1e-3 || det <= 0)
      return invalid("registration.depth_to_color.R",
                     "not a rotation (|R R^T - I| = " + number_text(worst) + ", det = " + number_text(det) +
                         "; expected 0 within 0.001 and +1)");
  }

  if (!c.trigger.gpio_chip.empty() && !c.trigger.gpio_line.is_set())
    return invalid("trigger.gpio_line", "required (a line offset or name) when trigger.gpio_chip is set");
  if (!c.trigger.led_chip.empty() && !c.trigger.led_line.is_set())
    return invalid("trigger.led_line", "required (a line offset or name) when trigger.led_chip is set");

  if (c.ring.capture_frames > c.ring.frames)
    return invalid("ring.capture_frames", std::to_string(c.ring.capture_frames) + " exceeds ring.frames (" +
                                              std::to_string(c.ring.frames) + ")");
  if (c.ring.capture_frames > c.core.limits.max_frames)
    return invalid("ring.capture_frames", std::to_string(c.ring.capture_frames) +
                                              " exceeds core.limits.max_frames (" +
                                              std::to_string(c.core.limits.max_frames) + ")");
  if (c.ring.warn_age_ms >= c.ring.max_age_ms) {
    // Named is the key that left its default (the one the file set, with its line).
    if (c.ring.warn_age_ms == RingConfig{}.warn_age_ms)
      return invalid("ring.max_age_ms", std::to_string(c.ring.max_age_ms) + " must be more than ring.warn_age_ms (" +
                                            std::to_string(c.ring.warn_age_ms) + ")");
    return invalid("ring.warn_age_ms", std::to_string(c.ring.warn_age_ms) + " must be less than ring.max_age_ms (" +
                                           std::to_string(c.ring.max_age_ms) + ")");
  }
  if (c.trigger.post_frames >= c.ring.capture_frames)
    return invalid("trigger.post_frames", std::to_string(c.trigger.post_frames) +
                                              " must be less than ring.capture_frames (" +
                                              std::to_string(c.ring.capture_frames) + ")");

  if (c.core.filter.near_mm >= c.core.filter.far_mm)
    return invalid("core.filter.near_mm", std::to_string(c.core.filter.near_mm) +
                                              " must be less than core.filter.far_mm (" +
                                              std::to_string(c.core.filter.far_mm) + ")");
  if (c.core.segment.far_mm <= c.core.filter.near_mm)
    return invalid("core.segment.far_mm", std::to_string(c.core.segment.far_mm) +
                                              " must be more than core.filter.near_mm (" +
                                              std::to_string(c.core.filter.near_mm) + ")");
  if (c.core.sample.min_block_px > c.core.sample.max_block_px)
    return invalid("core.sample.min_block_px", std::to_string(c.core.sample.min_block_px) +
                                                   " exceeds core.sample.max_block_px (" +
                                                   std::to_string(c.core.sample.max_block_px) + ")");
  // The quadtree halves a block down to the smallest: the sizes differ by a
  // power of two (the sample stage refuses every capture otherwise).
  {
    int block = c.core.sample.min_block_px;
    while (block < c.core.sample.max_block_px) block *= 2;
    if (block != c.core.sample.max_block_px)
      return invalid("core.sample.max_block_px", std::to_string(c.core.sample.max_block_px) +
                                                     " must be core.sample.min_block_px (" +
                                                     std::to_string(c.core.sample.min_block_px) +
                                                     ") times a power of two");
  }
  if (-c.core.smooth.taubin_mu <= c.core.smooth.taubin_lambda)
    return invalid("core.smooth.taubin_mu", number_text(c.core.smooth.taubin_mu) +
                                                ": -mu must exceed core.smooth.taubin_lambda (" +
                                                number_text(c.core.smooth.taubin_lambda) + ") or the mesh shrinks");

  if (c.storage.scans_dir.empty()) return invalid("storage.scans_dir", "must not be empty");
  if (c.storage.state_dir.empty()) return invalid("storage.state_dir", "must not be empty");
  if (auto ok = check_hook(c.storage.on_scan, where("storage.on_scan")); !ok) return ok;

  const std::string socket = c.control.socket.string();
  if (socket.empty() || socket.size() > 107)
    return invalid("control.socket", toml_quote(socket) + " must be 1..107 bytes long (sockaddr_un.sun_path)");
  return {};
}

std::string toml_quote(std::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (u < 0x20 || u == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04X", u);
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  out += '"';
  return out;
}

std::string toml_double(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::string text = number_text(value);
  // TOML needs a fraction or an exponent to read a float back as a float.
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  return text;
}

}  // namespace boothscan::config::schema
