// boothscan synth — writes a synthetic booth recording with ground truth
// (tools/synth/writer.h says what goes where).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <span>
#include <string>
#include <string_view>

#include "tools/commands.h"
#include "tools/synth/synth.h"
#include "tools/synth/writer.h"

namespace boothscan::tools {
namespace {

void print_usage() {
  std::printf(
      "usage: boothscan synth -o DIR [options]\n"
      "\n"
      "Renders a person moving a forearm in front of the body, as a consumer depth\n"
      "camera with a registered colour camera would see it, and writes a recording\n"
      "directory (recording.json, depth/, color/) plus ground truth in DIR/truth/.\n"
      "The same options and seed always give the same bytes.\n"
      "\n"
      "scene:\n"
      "  --scenario NAME    arm-across (default), both-arms, hands-on-hips, no-occlusion, side-step\n"
      "  --booth KIND       open (default: nothing in range behind), wall (back wall 1 m behind),\n"
      "                     wall-floor (wall and floor; both also write the empty-booth background)\n"
      "  --distance-m X     camera to person, 1.5..2.5 (default 2.2)\n"
      "  --sway             the whole body drifts and turns a little over the sequence\n"
      "  --height-m X       the person's height, 1.2..2.2 (default 1.75)\n"
      "sequence:\n"
      "  --frames N         1..%d (default 30); the last frame is the capture frame\n"
      "  --fps X            frame rate for the timestamps (default 30)\n"
      "  --size WxH         image size, at most 1280x720 (default 640x480)\n"
      "  --seed N           noise seed (default 1)\n"
      "sensor (all on by default except exposure jitter):\n"
      "  --no-noise         switch every sensor effect off (exact depth in mm, clean colour)\n"
      "  --no-depth-noise   no Gaussian depth noise (sigma 1.5 mm at 1 m, growing with z^2)\n"
      "  --noise-mm X       depth noise sigma at 1 m, mm\n"
      "  --no-dropouts      no random missing pixels\n"
      "  --no-edge-loss     no missing pixels along depth discontinuities\n"
      "  --no-flying        no flying (mixed) pixels at edges\n"
      "  --no-bad-pixels    no fixed-pattern dead / stuck pixels\n"
      "  --no-color-noise   no colour noise\n"
      "  --exposure-jitter  vary the colour exposure a little per frame\n"
      "  --depth-8bit       8-bit depth like the paper's camera (steps of 16 mm; see truth.json)\n"
      "  --depth8-step-mm X step of the 8-bit depth (default 16)\n"
      "output:\n"
      "  -o, --output DIR   the recording directory (created; earlier files overwritten)\n"
      "  -q, --quiet        print nothing on success\n",
      synth::kMaxFrames);
}

bool parse_double(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0';
}

bool parse_int(const char* s, long long& out) {
  char* end = nullptr;
  out = std::strtoll(s, &end, 10);
  return end != s && *end == '\0';
}

int usage_error(const std::string& message) {
  std::fprintf(stderr, "boothscan synth: %s (try boothscan synth --help)\n", message.c_str());
  return kExitUsage;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// CPU time of this process: on a shared machine wall time says little.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int run_synth(std::span<char*> args) {
  synth::SynthParams params;
  std::string out_dir;
  bool quiet = false;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string_view a = args[i];
    // Options with a value take it from the next argument.
    const auto value = [&](const char*& v) {
      if (i + 1 >= args.size()) return false;
      v = args[++i];
      return true;
    };
    const char* v = nullptr;
    double d = 0;
    long long n = 0;
    if (a == "--help" || a == "-h") {
      print_usage();
      return kExitOk;
    } else if (a == "--scenario") {
      if (!value(v)) return usage_error("--scenario needs a name");
      const auto s = synth::parse_scenario(v);
      if (!s) return usage_error(std::string("unknown scenario '") + v + "'");
      params.scenario = *s;
    } else if (a == "--booth") {
      if (!value(v)) return usage_error("--booth needs open, wall or wall-floor");
      const auto b = synth::parse_booth(v);
      if (!b) return usage_error(std::string("unknown booth '") + v + "' (open, wall, wall-floor)");
      params.booth = *b;
    } else if (a == "--seed") {
      if (!value(v) || !parse_int(v, n) || n < 0) return usage_error("--seed needs a non-negative integer");
      params.seed = static_cast<std::uint64_t>(n);
    } else if (a == "--frames") {
      if (!value(v) || !parse_int(v, n) || n < 1 || n > synth::kMaxFrames)
        return usage_error("--frames needs an integer 1.." + std::to_string(synth::kMaxFrames));
      params.frames = static_cast<int>(n);
    } else if (a == "--fps") {
      if (!value(v) || !parse_double(v, d)) return usage_error("--fps needs a number");
      params.fps = d;
    } else if (a == "--size") {
      int w = 0, h = 0;
      char tail = 0;
      if (!value(v) || std::sscanf(v, "%dx%d%c", &w, &h, &tail) != 2) return usage_error("--size needs WxH, e.g. 640x480");
      params.width = w;
      params.height = h;
    } else if (a == "--distance-m") {
      if (!value(v) || !parse_double(v, d)) return usage_error("--distance-m needs a number");
      params.distance_m = d;
    } else if (a == "--height-m") {
      if (!value(v) || !parse_double(v, d)) return usage_error("--height-m needs a number");
      params.body.height_m = d;
    } else if (a == "--sway") {
      params.sway = true;
    } else if (a == "--no-noise") {
      const synth::SensorParams keep = params.sensor;
      params.sensor = synth::SensorParams::ideal();
      params.sensor.depth_8bit = keep.depth_8bit;
      params.sensor.depth8_step_mm = keep.depth8_step_mm;
    } else if (a == "--no-depth-noise") {
      params.sensor.depth_noise = false;
    } else if (a == "--noise-mm") {
      if (!value(v) || !parse_double(v, d)) return usage_error("--noise-mm needs a number");
      params.sensor.noise_sigma_mm_at_1m = d;
    } else if (a == "--no-dropouts") {
      params.sensor.dropouts = false;
    } else if (a == "--no-edge-loss") {
      params.sensor.edge_loss = false;
    } else if (a == "--no-flying") {
      params.sensor.flying_pixels = false;
    } else if (a == "--no-bad-pixels") {
      params.sensor.bad_pixels = false;
    } else if (a == "--no-color-noise") {
      params.sensor.color_noise = false;
    } else if (a == "--exposure-jitter") {
      params.sensor.exposure_jitter = true;
    } else if (a == "--depth-8bit") {
      params.sensor.depth_8bit = true;
    } else if (a == "--depth8-step-mm") {
      if (!value(v) || !parse_double(v, d)) return usage_error("--depth8-step-mm needs a number");
      params.sensor.depth8_step_mm = d;
    } else if (a == "-o" || a == "--output") {
      if (!value(v)) return usage_error("-o needs a directory");
      out_dir = v;
    } else if (a == "-q" || a == "--quiet") {
      quiet = true;
    } else {
      return usage_error("unknown option '" + std::string(a) + "'");
    }
  }
  if (out_dir.empty()) return usage_error("no output directory (-o DIR)");
  if (auto ok = synth::validate(params); !ok) {
    std::fprintf(stderr, "boothscan %s\n", ok.error().message.c_str());  // messages start with "synth:"
    return kExitUsage;
  }

  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_seconds();
  auto out = synth::render_sequence(params);
  if (!out) {
    std::fprintf(stderr, "boothscan %s\n", out.error().message.c_str());
    return kExitFailure;
  }
  const double render_s = seconds_since(t0), render_cpu_s = cpu_seconds() - c0;
  const auto t1 = std::chrono::steady_clock::now();
  const double c1 = cpu_seconds();
  if (auto r = synth::write_synth_output(params, *out, out_dir); !r) {
    std::fprintf(stderr, "boothscan synth: %s\n", r.error().message.c_str());
    return kExitFailure;
  }
  const double write_s = seconds_since(t1), write_cpu_s = cpu_seconds() - c1;
  if (!quiet) {
    std::printf("wrote %s: %s, %s booth, %d frames %dx%d, capture frame %d\n", out_dir.c_str(),
                std::string(synth::scenario_name(params.scenario)).c_str(),
                std::string(synth::booth_name(params.booth)).c_str(), params.frames, params.width, params.height,
                out->truth.capture_frame);
    for (const auto& o : out->truth.occluders)
      std::printf("  occluder %s: onset frame %d, hides %d body pixels (%d torso) in the capture frame\n",
                  o.name.c_str(), o.onset_frame, o.hidden_body_pixels, o.hidden_torso_pixels);
    std::printf("  render %.3f s (%.3f s CPU), write %.3f s (%.3f s CPU)\n", render_s, render_cpu_s, write_s,
                write_cpu_s);
  }
  return kExitOk;
}

}  // namespace boothscan::tools
