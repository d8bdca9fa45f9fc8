#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "config/config.h"
#include "config/load.h"
#include "config/print.h"

namespace boothscan::config {
namespace {

namespace fs = std::filesystem;

// The example configuration of the source tree, found from the working
// directory upward (tests run from the tree's root or below it).
fs::path example_path() {
  for (fs::path dir = fs::current_path(); !dir.empty(); dir = dir.parent_path()) {
    if (fs::exists(dir / "config/boothscan.toml")) return dir / "config/boothscan.toml";
    if (dir == dir.root_path()) break;
  }
  return {};
}

// A scratch directory removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "boothscan-config-XXXXXX").string();
    if (::mkdtemp(pattern.data()) != nullptr) path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path write(const std::string& name, const std::string& text, mode_t mode = 0644) const {
    const fs::path file = path_ / name;
    std::ofstream(file) << text;
    ::chmod(file.c_str(), mode);
    return file;
  }

 private:
  fs::path path_;
};

// The built-in defaults name V4L2 cameras, which need calibrated intrinsics;
// a text that does not mention the cameras gets replay cameras appended, so
// each test meets only the error it is about. Appending keeps line numbers.
std::string with_cameras(const std::string& text) {
  if (text.find("[camera") != std::string::npos) return text;
  std::string tail = "\n[camera.depth]\nbackend = \"replay\"\n[camera.color]\nbackend = \"replay\"\n";
  if (text.find("[replay]") == std::string::npos) tail += "[replay]\nrecording = \"/rec\"\n";
  return text + tail;
}

core::Result<Config> parse(const std::string& text, const fs::path& base_dir = {}) {
  return parse_config(with_cameras(text), "t.toml", base_dir);
}

// Parses `text` as "t.toml" and returns the error message ("" if it parsed).
std::string error_of(const std::string& text) {
  auto config = parse(text);
  return config ? std::string() : config.error().message;
}

// A valid configuration to apply overrides to.
Config replay_config() {
  Config config;
  config.camera.depth.backend = Backend::Replay;
  config.camera.color.backend = Backend::Replay;
  config.replay.recording = "/rec";
  return config;
}

// ---------------------------------------------------------------- example file

TEST(ExampleConfig, ParsesAndReplaysTheBuildTimeDemoRecording) {
  const fs::path path = example_path();
  ASSERT_FALSE(path.empty()) << "config/boothscan.toml not found above " << fs::current_path();
  auto config = load_config(path);
  ASSERT_TRUE(config) << config.error().message;
  EXPECT_EQ(config->camera.depth.backend, Backend::Replay);
  EXPECT_EQ(config->camera.color.backend, Backend::Replay);
  const fs::path expected = (fs::absolute(path).parent_path() / "../build/demo-recording").lexically_normal();
  EXPECT_EQ(config->replay.recording, expected) << "the recording is relative to config/, got "
                                                << config->replay.recording;
}

TEST(ExampleConfig, ShowsTheBuiltInDefaults) {
  // The file says "a key left out keeps the default shown here": it must
  // differ from Config{} only in choosing the replay demo.
  auto config = load_config(example_path());
  ASSERT_TRUE(config) << config.error().message;
  Config expected;
  expected.camera.depth.backend = Backend::Replay;
  expected.camera.color.backend = Backend::Replay;
  expected.replay.recording = config->replay.recording;
  EXPECT_EQ(print_config(*config), print_config(expected));
  EXPECT_TRUE(*config == expected);
}

TEST(ExampleConfig, EveryKeyIsDocumentedInTheExample) {
  // Each key of the printed configuration appears, set, in the example file.
  std::ifstream in(example_path());
  const std::string example((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Config all;
  all.registration.registered = false;  // so depth_to_color is printed too
  std::istringstream printed(print_config(all));
  int keys = 0;
  for (std::string line; std::getline(printed, line);) {
    const auto eq = line.find(" = ");
    if (eq == std::string::npos) continue;
    const std::string key = line.substr(0, eq);
    ++keys;
    // depth_to_color is shown commented out, as registered = true is the default.
    EXPECT_TRUE(example.find("\n" + key + " = ") != std::string::npos ||
                example.find("\n# " + key + " = ") != std::string::npos)
        << key << " is missing from the example";
  }
  EXPECT_GT(keys, 80) << "the printed configuration has " << keys << " keys";
}

// ---------------------------------------------------------------- errors

TEST(ConfigErrors, UnknownNestedKeyNamesLineKeyAndAllowedKeys) {
  const std::string message = error_of("[camera.depth.intrinsics]\nfx = 500.0\nfz = 500.0\n");
  EXPECT_EQ(message.rfind("t.toml:3:1: camera.depth.intrinsics.fz: unknown key", 0), 0u) << message;
  EXPECT_NE(message.find("fx, fy, cx, cy, distortion"), std::string::npos) << message;
}

TEST(ConfigErrors, UnknownTableAndDottedKeysAreRejected) {
  std::string message = error_of("\n[camera.dept]\nwidth = 3\n");
  EXPECT_EQ(message.rfind("t.toml:2:", 0), 0u) << message;
  EXPECT_NE(message.find("camera.dept: unknown table (allowed in [camera]: depth, color)"), std::string::npos)
      << message;
  message = error_of("[storage]\nretention.days = 3\n");
  EXPECT_NE(message.find("t.toml:2:1: storage.retention: unknown"), std::string::npos) << message;
  message = error_of("colour = 1\n");
  EXPECT_NE(message.find("t.toml:1:1: colour: unknown key (allowed tables: camera, replay,"), std::string::npos)
      << message;
}

TEST(ConfigErrors, WrongTypeNamesExpectedAndGot) {
  EXPECT_EQ(error_of("[ring]\nframes = \"many\"\n"), "t.toml:2:1: ring.frames: expected an integer, got a string");
  EXPECT_EQ(error_of("[daemon]\nwatchdog = 1\n"),
            "t.toml:2:1: daemon.watchdog: expected a boolean (true or false), got an integer");
  EXPECT_EQ(error_of("[camera]\ndepth = 3\n").rfind("t.toml:2:1: camera.depth: expected a table", 0), 0u);
  EXPECT_EQ(error_of("[storage]\non_scan = [\"/bin/true\", 3]\n"),
            "t.toml:2:1: storage.on_scan[1]: expected a string, got an integer");
}

TEST(ConfigErrors, OutOfRangeNamesTheRange) {
  EXPECT_EQ(error_of("\n[ring]\nframes = 0\n"), "t.toml:3:1: ring.frames: 0 is out of range (1..600)");
  EXPECT_EQ(error_of("[core.smooth]\ntaubin_lambda = 1.5\n"),
            "t.toml:2:1: core.smooth.taubin_lambda: 1.5 is out of range (0.01..1)");
  EXPECT_EQ(error_of("[control]\nmode = 0o1777\n").rfind("t.toml:2:1: control.mode: 01777 is out of range", 0), 0u);
  EXPECT_EQ(error_of("[registration.depth_to_color]\nt_m = [0.0, 20.0, 0.0]\n"),
            "t.toml:2:1: registration.depth_to_color.t_m[1]: 20 is out of range (-10..10)");
  EXPECT_EQ(error_of("[registration.depth_to_color]\nt_m = [0.0, 0.0]\n"),
            "t.toml:2:1: registration.depth_to_color.t_m: expected 3 numbers, got 2");
}

TEST(ConfigErrors, BadEnumStringListsTheAllowedValues) {
  EXPECT_EQ(error_of("[logging]\nlevel = \"verbose\"\n"),
            "t.toml:2:1: logging.level: \"verbose\" is not a known log level (allowed: \"debug\", \"info\", "
            "\"notice\", \"warning\", \"err\")");
  const std::string message = error_of("[camera.depth]\nbackend = \"libcamera\"\n");
  EXPECT_EQ(message.rfind("t.toml:2:1: camera.depth.backend: \"libcamera\" is not a known depth backend "
                          "(allowed: \"v4l2\", \"replay\")", 0), 0u) << message;
}

TEST(ConfigErrors, BadFourccIsRejectedPerCamera) {
  EXPECT_EQ(error_of("[camera.depth]\nformat = \"RGB3\"\n"),
            "t.toml:2:1: camera.depth.format: \"RGB3\" is not a known depth format (allowed: \"Z16\", \"Y16\", "
            "\"Y16_BE\", \"Y10BPACK\", \"Y14\", \"GREY\")");
  EXPECT_EQ(error_of("[camera.color]\nformat = \"Z16\"\n").rfind(
                "t.toml:2:1: camera.color.format: \"Z16\" is not a known colour format (allowed: \"YUYV\"", 0), 0u);
}

TEST(ConfigErrors, HookMustStartWithAnAbsolutePathAndUseKnownPlaceholders) {
  EXPECT_EQ(error_of("[storage]\non_scan = [\"rsync\", \"{path}\"]\n").rfind(
                "t.toml:2:1: storage.on_scan[0]: \"rsync\" must be an absolute path", 0), 0u);
  EXPECT_EQ(error_of("[storage]\non_scan = [\"/usr/bin/rsync\", \"{dir}/x\"]\n"),
            "t.toml:2:1: storage.on_scan[1]: unknown placeholder {dir} (allowed: {path}, {id})");
  auto config = parse("[storage]\non_scan = [\"/usr/bin/up\", \"{path}\", \"--id={id}\"]\n");
  ASSERT_TRUE(config) << config.error().message;
  EXPECT_EQ(config->storage.on_scan.size(), 3u);
}

TEST(ConfigErrors, InconsistentKeysNameTheKeyWhereItWasSet) {
  EXPECT_EQ(error_of("[ring]\nframes = 10\ncapture_frames = 20\n"),
            "t.toml:3:1: ring.capture_frames: 20 exceeds ring.frames (10)");
  // A key left at its default is named without a line.
  EXPECT_EQ(error_of("[ring]\nframes = 10\n"), "t.toml: ring.capture_frames: 30 exceeds ring.frames (10)");
  EXPECT_EQ(error_of("[ring]\nmax_age_ms = 300\n"),
            "t.toml:2:1: ring.max_age_ms: 300 must be more than ring.warn_age_ms (400)");
  EXPECT_EQ(error_of("[ring]\nwarn_age_ms = 2000\n"),
            "t.toml:2:1: ring.warn_age_ms: 2000 must be less than ring.max_age_ms (1000)");
  EXPECT_EQ(error_of("[camera.depth]\nbackend = \"replay\"\n").rfind("t.toml: camera.color.backend: \"v4l2\"", 0), 0u);
  EXPECT_EQ(error_of("[camera.depth]\nbackend = \"replay\"\n[camera.color]\nbackend = \"replay\"\n"),
            "t.toml: replay.recording: required (a recording directory) when the cameras use backend \"replay\"");
  EXPECT_EQ(error_of("[trigger]\ngpio_chip = \"gpiochip0\"\n"),
            "t.toml: trigger.gpio_line: required (a line offset or name) when trigger.gpio_chip is set");
  // Values the core stages would refuse at every capture are refused here.
  EXPECT_EQ(error_of("[core.sample]\nmax_block_px = 24\n"),
            "t.toml:2:1: core.sample.max_block_px: 24 must be core.sample.min_block_px (4) times a power of two");
  EXPECT_EQ(error_of("[core.segment]\nfar_mm = 200\n"),
            "t.toml:2:1: core.segment.far_mm: 200 must be more than core.filter.near_mm (300)");
}

TEST(ConfigErrors, RealCameraNeedsIntrinsicsAndADevicePath) {
  EXPECT_EQ(error_of("[camera.depth]\nbackend = \"v4l2\"\n").rfind(
                "t.toml: camera.depth.intrinsics.fx: fx and fy are required (> 0) with backend \"v4l2\"", 0), 0u);
  EXPECT_EQ(error_of("[camera.depth]\ndevice = \"video0\"\n").rfind(
                "t.toml:2:1: camera.depth.device: \"video0\" must be an absolute device path", 0), 0u);
}

TEST(ConfigErrors, TomlSyntaxErrorNamesLineAndColumn) {
  const std::string message = error_of("[ring]\nframes = = 3\n");
  EXPECT_EQ(message.rfind("t.toml:2:", 0), 0u) << message;
  const std::string octal = error_of("[control]\nmode = 0660\n");
  EXPECT_EQ(octal.rfind("t.toml:2:", 0), 0u) << octal;
  EXPECT_NE(octal.find("mode = 0o660"), std::string::npos) << "no hint for C-style octal: " << octal;
}

TEST(ConfigErrors, MissingFileIsIoNamingThePath) {
  TempDir dir;
  const fs::path path = dir.path() / "absent.toml";
  auto config = load_config(path);
  ASSERT_FALSE(config);
  EXPECT_EQ(config.error().code, core::Errc::Io);
  EXPECT_EQ(config.error().message.rfind(path.string() + ": cannot read", 0), 0u) << config.error().message;
}

TEST(ConfigErrors, FileErrorsNameTheFileAsGiven) {
  TempDir dir;
  const fs::path path = dir.write("b.toml", with_cameras("[ring]\nframes = 601\n"));
  auto config = load_config(path);
  ASSERT_FALSE(config);
  EXPECT_EQ(config.error().code, core::Errc::InvalidInput);
  EXPECT_EQ(config.error().message, path.string() + ":2:1: ring.frames: 601 is out of range (1..600)");
}

TEST(ConfigPermissions, GroupOrOtherWritableFileIsRejectedWithTheFix) {
  TempDir dir;
  for (const mode_t mode : {0664, 0646}) {
    const fs::path path = dir.write("w.toml", "", mode);
    ::chmod(path.c_str(), mode);
    auto ok = check_config_permissions(path);
    ASSERT_FALSE(ok) << "mode " << std::oct << mode << " accepted";
    EXPECT_EQ(ok.error().code, core::Errc::InvalidInput);
    const std::string& message = ok.error().message;
    EXPECT_EQ(message.rfind(path.string() + ": mode 06", 0), 0u) << message;
    EXPECT_NE(message.find("chmod go-w " + path.string()), std::string::npos) << message;
  }
  const fs::path safe = dir.write("s.toml", "", 0644);
  EXPECT_TRUE(check_config_permissions(safe));
  auto missing = check_config_permissions(dir.path() / "none.toml");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, core::Errc::Io);
}

// ---------------------------------------------------------------- registration

TEST(ConfigRegistration, ExtrinsicsImplyUnregistered) {
  auto config = parse("[registration.depth_to_color]\nR = [0, -1, 0, 1, 0, 0, 0, 0, 1]\nt_m = [0.025, 0, 0]\n");
  ASSERT_TRUE(config) << config.error().message;
  EXPECT_FALSE(config->registration.registered);
  EXPECT_DOUBLE_EQ(config->registration.rotation[1], -1.0);
  EXPECT_DOUBLE_EQ(config->registration.translation_m[0], 0.025);
}

TEST(ConfigRegistration, RegisteredTrueWithExtrinsicsOrANonRotationIsAnError) {
  EXPECT_EQ(error_of("[registration]\nregistered = true\n[registration.depth_to_color]\nt_m = [0, 0, 0]\n").rfind(
                "t.toml:2:1: registration.registered: true contradicts registration.depth_to_color", 0), 0u);
  EXPECT_EQ(error_of("[registration.depth_to_color]\nR = [1, 0, 0, 0, 1, 0, 0, 0, -1]\n").rfind(
                "t.toml:2:1: registration.depth_to_color.R: not a rotation", 0), 0u);
}

// ---------------------------------------------------------------- paths

TEST(ConfigPaths, RelativePathsResolveAgainstTheFilesDirectory) {
  auto config = parse("[replay]\nrecording = \"rec\"\n[storage]\nscans_dir = \"../scans\"\nstate_dir = \"/abs/state\"\n",
                      "/etc/boothscan");
  ASSERT_TRUE(config) << config.error().message;
  EXPECT_EQ(config->replay.recording, fs::path("/etc/boothscan/rec"));
  EXPECT_EQ(config->storage.scans_dir, fs::path("/etc/scans"));
  EXPECT_EQ(config->storage.state_dir, fs::path("/abs/state"));

  TempDir dir;
  fs::create_directory(dir.path() / "sub");
  auto loaded = load_config(dir.write("sub/c.toml", with_cameras("[replay]\nrecording = \"../demo\"\n")));
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_EQ(loaded->replay.recording, (dir.path() / "demo").lexically_normal());
}

// ---------------------------------------------------------------- overrides

TEST(ConfigOverride, SetsValuesOfEveryKind) {
  Config config = replay_config();
  ASSERT_TRUE(apply_override(config, "ring.frames=120"));
  EXPECT_EQ(config.ring.frames, 120);
  ASSERT_TRUE(apply_override(config, "logging.level=debug"));
  EXPECT_EQ(config.logging.level, LogLevel::Debug);
  ASSERT_TRUE(apply_override(config, "camera.depth.device = /dev/v4l/by-id/usb-depth"));
  EXPECT_EQ(config.camera.depth.device, "/dev/v4l/by-id/usb-depth");
  ASSERT_TRUE(apply_override(config, "control.group=1000"));
  EXPECT_EQ(config.control.group, "1000") << "a string key takes a number-looking word as text";
  ASSERT_TRUE(apply_override(config, "storage.on_scan=[\"/usr/bin/rsync\", \"{path}\", \"host:\"]"));
  EXPECT_EQ(config.storage.on_scan.size(), 3u);
  ASSERT_TRUE(apply_override(config, "core.smooth.taubin_lambda=0.4"));
  EXPECT_DOUBLE_EQ(config.core.smooth.taubin_lambda, 0.4);
  ASSERT_TRUE(apply_override(config, "trigger.gpio_line=17"));
  EXPECT_EQ(config.trigger.gpio_line.offset, 17);
  ASSERT_TRUE(apply_override(config, "trigger.gpio_chip=gpiochip0"));
  ASSERT_TRUE(apply_override(config, "trigger.gpio_line=BUTTON"));
  EXPECT_EQ(config.trigger.gpio_line.name, "BUTTON");
  EXPECT_EQ(config.trigger.gpio_line.offset, -1);
  ASSERT_TRUE(apply_override(config, "registration.depth_to_color.t_m=[0.02, 0, 0]"));
  EXPECT_FALSE(config.registration.registered);
}

TEST(ConfigOverride, InvalidOverrideIsRejectedAndChangesNothing) {
  Config config = replay_config();
  const Config before = config;
  auto bad = apply_override(config, "ring.frames=0");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "override 'ring.frames=0': ring.frames: 0 is out of range (1..600)");
  bad = apply_override(config, "ring.frames=20");  // capture_frames 30 > 20
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "override 'ring.frames=20': ring.capture_frames: 30 exceeds ring.frames (20)");
  bad = apply_override(config, "ring.frams=20");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message.rfind("override 'ring.frams=20': ring.frams: unknown key (allowed in [ring]: "
                                      "frames, capture_frames, warn_age_ms, max_age_ms)", 0), 0u) << bad.error().message;
  bad = apply_override(config, "ring.frames=lots");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message.rfind("override 'ring.frames=lots': ring.frames: 'lots' is not a TOML value", 0), 0u)
      << bad.error().message;
  EXPECT_FALSE(apply_override(config, "ring"));
  EXPECT_FALSE(apply_override(config, "ring=3"));
  EXPECT_FALSE(apply_override(config, "logging.level=loud"));
  EXPECT_TRUE(config == before);
}

TEST(ConfigOverride, ASetOfOverridesIsCheckedTogether) {
  Config config = replay_config();
  EXPECT_FALSE(apply_override(config, "trigger.led_chip=gpiochip1")) << "a chip without a line must be refused";
  const std::vector<std::string> pair = {"trigger.led_chip=gpiochip1", "trigger.led_line=LED"};
  ASSERT_TRUE(apply_overrides(config, pair));
  EXPECT_EQ(config.trigger.led_chip, "gpiochip1");
  EXPECT_EQ(config.trigger.led_line.name, "LED");

  const Config before = config;
  const std::vector<std::string> bad = {"ring.frames=100", "ring.capture_frames=200"};
  auto result = apply_overrides(config, bad);
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().message, "override 'ring.capture_frames=200': ring.capture_frames: 200 exceeds ring.frames (100)");
  const std::vector<std::string> inconsistent = {"ring.frames=10"};
  result = apply_overrides(config, inconsistent);
  ASSERT_FALSE(result);
  EXPECT_EQ(result.error().message, "overrides: ring.capture_frames: 30 exceeds ring.frames (10)");
  EXPECT_TRUE(config == before) << "a refused set must change nothing";
}

TEST(ConfigOverride, RelativePathResolvesAgainstTheWorkingDirectory) {
  Config config = replay_config();
  ASSERT_TRUE(apply_override(config, "storage.scans_dir=scans"));
  EXPECT_EQ(config.storage.scans_dir, (fs::current_path() / "scans").lexically_normal());
}

// ---------------------------------------------------------------- print and digest

Config unusual_config() {
  Config c;
  c.camera.depth.format = DepthPixelFormat::Y10BPack;
  c.camera.depth.scale_mm = 0.1;
  c.camera.depth.offset_mm = -12.25;
  c.camera.depth.intrinsics.fx = 585.1234567890123;
  c.camera.depth.intrinsics.fy = 1e-3 + 585;
  c.camera.depth.intrinsics.cx = 319.5;
  c.camera.depth.intrinsics.cy = 239.5;
  c.camera.depth.intrinsics.distortion = {0.1, -0.2, 1e-5, 0, 3};
  c.camera.color.backend = Backend::Libcamera;
  c.camera.color.device = "";
  c.camera.color.format = ColorPixelFormat::Mjpg;
  c.camera.color.intrinsics.fx = 1000;
  c.camera.color.intrinsics.fy = 1000;
  c.registration.registered = false;
  c.registration.rotation = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  c.registration.translation_m = {0.025, -0.001, 0};
  c.trigger.gpio_chip = "pinctrl-bcm2711";
  c.trigger.gpio_line.name = "GPIO17";
  c.trigger.led_chip = "/dev/gpiochip0";
  c.trigger.led_line.offset = 0;
  c.storage.on_scan = {"/usr/local/bin/up load", "say \"hi\"\\", "tab\there\n", "{path}"};
  c.storage.scans_dir = "/srv/scans";
  c.control.mode = 0600;
  c.logging.level = LogLevel::Warning;
  c.core.smooth.taubin_mu = -0.6;
  c.core.segment.far_mm = 2500;
  c.core.track.source_rule = boothscan::core::SourceRule::Displacement;
  return c;
}

TEST(ConfigPrint, RoundTripsTheExampleAndAnUnusualConfig) {
  auto example = load_config(example_path());
  ASSERT_TRUE(example) << example.error().message;
  for (const Config& config : {*example, unusual_config()}) {
    const std::string text = print_config(config);
    auto again = parse_config(text, "printed.toml");
    ASSERT_TRUE(again) << again.error().message << "\n" << text;
    EXPECT_TRUE(*again == config) << "printed:\n" << text << "\nreprinted:\n" << print_config(*again);
    EXPECT_EQ(print_config(*again), text);
  }
}

TEST(ConfigPrint, OmitsExtrinsicsWhenRegistered) {
  const std::string text = print_config(Config{});
  EXPECT_EQ(text.find("depth_to_color"), std::string::npos) << text;
  EXPECT_NE(print_config(unusual_config()).find("[registration.depth_to_color]\nR = [0.0, -1.0,"),
            std::string::npos);
}

TEST(ConfigDigest, IsStableAndChangesWithAnyValue) {
  const std::string digest = config_digest(unusual_config());
  ASSERT_EQ(digest.size(), 16u);
  for (const char ch : digest) EXPECT_TRUE(std::isxdigit(static_cast<unsigned char>(ch)) && !std::isupper(ch)) << digest;
  EXPECT_EQ(config_digest(unusual_config()), digest) << "same configuration, different digest";
  auto reparsed = parse_config(print_config(unusual_config()), "p.toml");
  ASSERT_TRUE(reparsed);
  EXPECT_EQ(config_digest(*reparsed), digest) << "a round trip changed the digest";

  Config changed = unusual_config();
  changed.core.filter.far_mm += 1;
  EXPECT_NE(config_digest(changed), digest);
  changed = unusual_config();
  changed.storage.on_scan.back() = "{id}";
  EXPECT_NE(config_digest(changed), digest);
  changed = unusual_config();
  changed.camera.depth.intrinsics.fx = std::nextafter(changed.camera.depth.intrinsics.fx, 1e9);
  EXPECT_NE(config_digest(changed), digest) << "a one-ulp change must show";
}

}  // namespace
}  // namespace boothscan::config
