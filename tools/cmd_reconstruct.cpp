// boothscan reconstruct: the core pipeline, offline, on a recording directory.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "core/atomic_file.h"
#include "core/metrics.h"
#include "core/parallel.h"
#include "core/reconstructor.h"
#include "core/recording.h"
#include "core/scan_json.h"
#include "core/texture_metrics.h"
#include "tools/commands.h"
#include "tools/synth/truth.h"

namespace boothscan::tools {
namespace {

namespace fs = std::filesystem;

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: boothscan reconstruct RECORDING -o OUTDIR [--evaluate TRUTHDIR] [--no-fill] [--threads N]\n"
               "                           [--source-rule visibility|scout|displacement]\n"
               "\n"
               "Models the capture frame of RECORDING (a recording directory: recording.json,\n"
               "depth/, color/) and writes OUTDIR/model.obj, model.mtl, texture_0.png and\n"
               "scan.json (and texture_1.png ... for recovered regions, preview.png). OUTDIR is written as OUTDIR.partial and renamed when complete, so\n"
               "an existing OUTDIR is replaced whole or not at all.\n"
               "\n"
               "  -o OUTDIR            output directory\n"
               "  --evaluate TRUTHDIR  print the quality table against ground truth (the truth/\n"
               "                       directory that `boothscan synth` writes), geometry and\n"
               "                       texture (onset per occluder, recovered and visible colour)\n"
               "  --no-fill            leave the holes behind occluders open (for measurement)\n"
               "  --threads N          worker threads of the OpenCV stages (tracking, image\n"
               "                       filters); 0 = all on the calling thread\n"
               "                       (default: OpenCV's choice, about one per core)\n"
               "  --source-rule R      where hidden surface takes its colour from: visibility\n"
               "                       (default; per face, the latest frame whose depth sees\n"
               "                       it), scout (the paper's scouting point) or displacement\n"
               "                       (colour only); as core.track.source_rule\n"
               "\n"
               "exit codes: 0 ok, 1 failure (message on stderr), 2 bad command line\n");
}

int failed(const core::Error& e) {
  std::fprintf(stderr, "boothscan reconstruct: %s\n", e.message.c_str());
  return kExitFailure;
}

// Replaces `out` by the complete `partial` directory: the old one is moved
// aside first and removed only once the new one is in place.
core::Result<void> publish(const fs::path& partial, const fs::path& out) {
  std::error_code ec;
  fs::path old = out;
  old += ".old";
  fs::remove_all(old, ec);
  const bool had_old = fs::exists(out);
  if (had_old) {
    fs::rename(out, old, ec);
    if (ec) return core::fail(core::Errc::Io, out.string() + ": cannot move aside: " + ec.message());
  }
  fs::rename(partial, out, ec);
  if (ec) {
    if (had_old) fs::rename(old, out, ec);
    return core::fail(core::Errc::Io, out.string() + ": cannot rename from " + partial.string());
  }
  if (auto synced = core::fsync_directory(out.has_parent_path() ? out.parent_path() : fs::path(".")); !synced)
    return synced;
  if (had_old) fs::remove_all(old, ec);
  return {};
}

}  // namespace

int run_reconstruct(std::span<char*> args) {
  fs::path recording_dir, out_dir, truth_dir;
  core::ReconstructParams params;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string arg = args[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "boothscan reconstruct: %s needs a value\n", name);
        return nullptr;
      }
      return args[++i];
    };
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return kExitOk;
    } else if (arg == "-o" || arg == "--output") {
      const char* v = value("-o");
      if (!v) return kExitUsage;
      out_dir = v;
    } else if (arg == "--evaluate") {
      const char* v = value("--evaluate");
      if (!v) return kExitUsage;
      truth_dir = v;
    } else if (arg == "--no-fill") {
      params.fill_holes = false;
    } else if (arg == "--source-rule") {
      const char* v = value("--source-rule");
      if (!v) return kExitUsage;
      bool known = false;
      for (auto rule : core::kSourceRules) {
        if (std::string_view(v) == core::source_rule_name(rule)) {
          params.track.rule = rule;
          known = true;
        }
      }
      if (!known) {
        std::fprintf(stderr, "boothscan reconstruct: --source-rule needs visibility, scout or displacement (got '%s')\n", v);
        return kExitUsage;
      }
    } else if (arg == "--threads") {
      const char* v = value("--threads");
      if (!v) return kExitUsage;
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (end == v || *end != '\0' || n < 0 || n > 256) {
        std::fprintf(stderr, "boothscan reconstruct: --threads needs a number 0..256 (got '%s')\n", v);
        return kExitUsage;
      }
      // Process-wide, before the Reconstructor exists. 0 also keeps OpenCV's
      // thread pool from starting, which is what qemu-user needs (tools/insn_count.sh).
      core::set_worker_threads(static_cast<int>(n));
    } else if (!arg.empty() && arg[0] == '-') {
      std::fprintf(stderr, "boothscan reconstruct: unknown option %s\n", arg.c_str());
      usage(stderr);
      return kExitUsage;
    } else if (recording_dir.empty()) {
      recording_dir = arg;
    } else {
      std::fprintf(stderr, "boothscan reconstruct: one recording only (got %s)\n", arg.c_str());
      return kExitUsage;
    }
  }
  if (recording_dir.empty() || out_dir.empty()) {
    usage(stderr);
    return kExitUsage;
  }

  auto recording = core::read_recording(recording_dir);
  if (!recording) return failed(recording.error());
  const core::Limits limits;
  core::Reconstructor reconstructor(limits, params);

  // The capture frame's depth, the background, and the colour frames up to
  // and including the capture frame (the most recent core.limits.max_frames).
  core::DepthImage depth, background;
  if (auto r = core::load_depth(*recording, recording->capture_frame, depth); !r) return failed(r.error());
  if (!recording->background.empty())
    if (auto r = core::load_background(*recording, background); !r) return failed(r.error());
  std::vector<const core::RecordingFrame*> frames;
  for (const auto& f : recording->frames)
    if (f.index <= recording->capture_frame && !f.color.empty()) frames.push_back(&f);
  if (static_cast<int>(frames.size()) > limits.max_frames)
    frames.erase(frames.begin(), frames.end() - limits.max_frames);
  std::vector<core::ColorImage> colors(frames.size());
  std::vector<core::DepthImage> depths(frames.size());
  std::vector<core::ColorView> color_views;
  std::vector<core::DepthView> depth_views;
  std::vector<std::int64_t> t_us;
  int capture_index = -1;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (auto r = core::load_color(*recording, frames[i]->index, colors[i]); !r) return failed(r.error());
    if (!frames[i]->depth.empty())
      if (auto r = core::load_depth(*recording, frames[i]->index, depths[i]); !r) return failed(r.error());
    color_views.push_back(colors[i].view());
    depth_views.push_back(depths[i].view());
    t_us.push_back(frames[i]->t_us);
    if (frames[i]->index == recording->capture_frame) capture_index = static_cast<int>(i);
  }
  if (capture_index < 0 && !frames.empty()) {
    std::fprintf(stderr, "boothscan reconstruct: warning: the capture frame has no colour; texturing with the "
                         "latest colour frame before it\n");
    capture_index = static_cast<int>(frames.size()) - 1;
  }

  core::CaptureView capture;
  capture.depth_intrinsics = recording->depth_intrinsics;
  capture.color_intrinsics = recording->color_intrinsics;
  capture.registration = recording->registration;
  capture.depth_mm = depth.view();
  capture.background_mm = background.view();
  capture.colors = color_views;
  capture.depths = depth_views;
  capture.t_us = t_us;
  capture.capture_index = std::max(capture_index, 0);

  auto model = reconstructor.run(capture);
  if (!model) return failed(model.error());

  fs::path partial = out_dir;
  partial += ".partial";
  std::error_code ec;
  fs::remove_all(partial, ec);
  fs::create_directories(partial, ec);
  if (ec) return failed({core::Errc::Io, partial.string() + ": cannot create: " + ec.message()});
  auto cleanup = [&] { fs::remove_all(partial, ec); };
  auto written = reconstructor.write(partial);
  if (!written) {
    cleanup();
    return failed(written.error());
  }
  core::ScanMeta meta;
  meta.id = out_dir.filename().string();
  meta.time = std::chrono::system_clock::now();
  const std::string source = fs::absolute(recording_dir).lexically_normal().string();
  meta.camera.depth = {"recording", source, recording->depth_intrinsics.width, recording->depth_intrinsics.height};
  meta.camera.color = {"recording", source, recording->color_intrinsics.width, recording->color_intrinsics.height};
  meta.stats = *model->stats;
  if (auto json = core::write_scan_json(partial, meta); !json) {
    cleanup();
    return failed(json.error());
  }
  if (auto synced = core::fsync_directory(partial); !synced) {
    cleanup();
    return failed(synced.error());
  }
  if (auto published = publish(partial, out_dir); !published) {
    cleanup();
    return failed(published.error());
  }

  const core::ReconstructStats& stats = *model->stats;
  std::printf("reconstruct: %s -> %s: %d vertices, %d faces, %d curtain edges, %d of %d holes filled, %d people "
              "in view\n",
              recording_dir.c_str(), out_dir.c_str(), stats.vertices, stats.faces, stats.curtain_edges,
              stats.holes_filled, stats.holes, stats.people_found);
  const core::TextureRecoveryStats& tex = stats.texture;
  if (tex.recovered) {
    int parts = 0;
    for (int i = 0; i < tex.reported_regions(); ++i) parts += tex.region[static_cast<std::size_t>(i)].parts;
    std::printf("texture: %d hidden regions (%d occluding parts), %d faces from earlier frames (%s), %d unseen; "
                "%d textures\n",
                tex.regions, parts, tex.recovered_faces, core::source_rule_name(tex.rule_used), tex.unseen_faces,
                tex.materials);
  } else {
    std::printf("texture: hidden surface not recovered: %s\n", tex.note);
  }
  if (params.write_preview) std::printf("preview: %s (%.2f ms)\n", (out_dir / "preview.png").c_str(), stats.preview_ms);
  std::printf("timings (ms):");
  for (std::size_t i = 0; i < core::kStageCount; ++i)
    std::printf(" %s %.2f", core::stage_name(static_cast<core::Stage>(i)), stats.timings.ms[i]);
  std::printf(" | total %.2f\n", stats.timings.total_ms());

  if (!truth_dir.empty()) {
    auto truth = synth::load_truth(truth_dir);
    if (!truth) return failed(truth.error());
    auto report = core::evaluate_mesh(*model->mesh, truth->view());
    if (!report) return failed(report.error());
    core::QualityColumn column{"boothscan", *report, {}};
    auto texture = core::evaluate_scan_texture(*model->mesh, model->texturing, *model->track, color_views,
                                               truth->texture_view());
    if (!texture) return failed(texture.error());
    column.texture = *texture;
    core::print_quality_table(stdout, std::span(&column, 1));
  }
  return kExitOk;
}

}  // namespace boothscan::tools
