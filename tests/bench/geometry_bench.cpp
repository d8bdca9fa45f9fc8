// Geometry figures (printed, nothing asserted): the pipeline beside the two
// baselines of tests/support/baselines.h on the same synth `arm-across`
// capture (640x480 and the paper's 720x486, default noise, seed 1), the
// quality table of core/metrics for all three, each stage's median wall time
// over warm runs on one thread, heap allocations per warm run and peak RSS.
//
//   build/bench/geometry_bench [RUNS]      (RUNS warm runs per size, default 41)
//
// The baselines mesh the pipeline's own filtered, segmented depth (stages 1-2
// run once more outside the Reconstructor for them), so the three columns
// differ only in how the surface is meshed. A checksum of the pipeline's mesh
// is printed so that two builds can be shown to give the same result.
#include <opencv2/core.hpp>

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "core/depth_filter.h"
#include "core/metrics.h"
#include "core/reconstructor.h"
#include "core/segment.h"
#include "core/stage.h"
#include "tests/support/alloc_counter.h"
#include "tests/support/baselines.h"
#include "tools/synth/synth.h"
#include "tools/synth/truth.h"

namespace {

using namespace boothscan;
using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

double minimum(const std::vector<double>& v) { return v.empty() ? 0 : *std::min_element(v.begin(), v.end()); }

double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

// /proc/self/status field in KiB (VmHWM: peak RSS, VmRSS: now); -1 if absent.
long status_kib(const char* field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  const std::size_t n = std::strlen(field);
  while (std::getline(in, line))
    if (line.compare(0, n, field) == 0 && line.size() > n && line[n] == ':') return std::atol(line.c_str() + n + 1);
  return -1;
}

// Writing 5 to clear_refs resets VmHWM to the current RSS (Linux >= 4.0), so
// the peak of the pipeline is measured apart from rendering the input.
bool reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

// FNV-1a over the live vertices' positions and the live faces' vertex
// indices: equal for two builds exactly when they give the same mesh.
std::uint64_t mesh_checksum(const core::Mesh& mesh) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  for (auto v : mesh.vertices()) {
    if (mesh.status(v).deleted()) continue;
    const auto& p = mesh.point(v);
    mix(p.data(), sizeof(double) * 3);
  }
  for (auto f : mesh.faces()) {
    if (mesh.status(f).deleted()) continue;
    for (auto v : mesh.fv_range(f)) {
      const int i = v.idx();
      mix(&i, sizeof i);
    }
  }
  return h;
}

constexpr core::Stage kGeometryStages[] = {core::Stage::Filter,      core::Stage::Segment, core::Stage::Sample,
                                           core::Stage::Silhouette,  core::Stage::Triangulate,
                                           core::Stage::Curtain,     core::Stage::Bridge,  core::Stage::Fill,
                                           core::Stage::Repair,      core::Stage::Smooth};

struct Size {
  int width, height;
  const char* note;
};

int bench_size(const Size& size, int runs) {
  synth::SynthParams sp;
  sp.scenario = synth::ScenarioId::ArmAcross;
  sp.width = size.width;
  sp.height = size.height;
  auto out = synth::render_sequence(sp);
  if (!out) {
    std::printf("synth %dx%d: %s\n", size.width, size.height, out.error().message.c_str());
    return 1;
  }
  const core::GroundTruth truth = synth::ground_truth(*out);
  const synth::SynthFrame& frame = out->frames.back();
  std::printf("\n== arm-across %dx%d (%s), open booth, seed 1, %d warm runs after one cold run, one thread\n",
              size.width, size.height, size.note, runs);

  // --- the pipeline
  const long rss_before_kib = status_kib("VmRSS");
  const bool peak_reset = reset_peak_rss();
  const core::Limits limits;
  core::Reconstructor reconstructor(limits);
  const long rss_constructed_kib = status_kib("VmRSS");
  core::CaptureView capture;
  capture.depth_intrinsics = capture.color_intrinsics = out->intrinsics;
  capture.registration.registered = true;
  capture.depth_mm = frame.depth_mm.view();
  const core::ColorView colors[1] = {frame.color.view()};
  capture.colors = colors;

  std::vector<std::vector<double>> stage_ms(core::kStageCount);
  std::vector<double> geometry_ms, total_ms, wall_ms;
  long alloc_min = -1, alloc_max = -1, bytes_max = 0;
  std::uint64_t checksum = 0;
  bool checksum_stable = true;
  core::ReconstructStats last{};
  for (int r = 0; r <= runs; ++r) {
    test::AllocationScope scope;
    const auto t0 = Clock::now();
    auto model = reconstructor.run(capture);
    const auto t1 = Clock::now();
    const test::AllocationCounts counts = scope.counts();
    if (!model) {
      std::printf("pipeline: %s\n", model.error().message.c_str());
      return 1;
    }
    const std::uint64_t sum = mesh_checksum(*model->mesh);
    if (r == 0) {
      checksum = sum;
      continue;  // cold: sizes OpenCV's and the allocator's internals
    }
    checksum_stable = checksum_stable && sum == checksum;
    last = *model->stats;
    double geometry = 0;
    for (std::size_t s = 0; s < core::kStageCount; ++s) stage_ms[s].push_back(last.timings.ms[s]);
    for (core::Stage s : kGeometryStages) geometry += last.timings[s];
    geometry_ms.push_back(geometry);
    total_ms.push_back(last.timings.total_ms());
    wall_ms.push_back(ms(t0, t1));
    alloc_min = alloc_min < 0 ? counts.total() : std::min(alloc_min, counts.total());
    alloc_max = std::max(alloc_max, counts.total());
    bytes_max = std::max(bytes_max, counts.bytes);
  }
  const long peak_kib = status_kib("VmHWM");
  // One more warm run, its allocations attributed by call stack.
  test::start_allocation_trace();
  const bool traced_ok = static_cast<bool>(reconstructor.run(capture));
  const test::AllocationTrace trace = test::stop_allocation_trace();

  // --- the baselines, on the pipeline's stages 1-2 output
  const core::ReconstructParams defaults;
  core::DepthFilter filter(limits);
  core::Segmenter segmenter(limits);
  core::DepthImage filtered(size.width, size.height), masked(size.width, size.height);
  core::GreyImage mask(size.width, size.height);
  core::Mesh grid, shadow;
  std::vector<double> prep_ms, grid_ms, shadow_ms;
  long grid_allocs = 0, shadow_allocs = 0;
  for (int r = 0; r <= runs; ++r) {
    const auto t0 = Clock::now();
    if (!filter.run(capture.depth_mm, filtered.view(), defaults.filter) ||
        !segmenter.run(filtered.view(), {}, out->intrinsics, mask.view(), defaults.segment)) {
      std::printf("baselines: stages 1-2 failed\n");
      return 1;
    }
    for (int y = 0; y < size.height; ++y)
      for (int x = 0; x < size.width; ++x) masked.at(x, y) = mask.at(x, y) ? filtered.at(x, y) : 0;
    const auto t1 = Clock::now();
    test::AllocationScope a_grid;
    test::mesh_full_grid(masked.view(), out->intrinsics, grid);
    const long n_grid = a_grid.counts().total();
    const auto t2 = Clock::now();
    test::AllocationScope a_shadow;
    test::mesh_shadow_angle(masked.view(), out->intrinsics, shadow);
    const long n_shadow = a_shadow.counts().total();
    const auto t3 = Clock::now();
    if (r == 0) continue;
    prep_ms.push_back(ms(t0, t1));
    grid_ms.push_back(ms(t1, t2));
    shadow_ms.push_back(ms(t2, t3));
    grid_allocs = std::max(grid_allocs, n_grid);
    shadow_allocs = std::max(shadow_allocs, n_shadow);
  }

  // --- quality
  auto q_pipeline = core::evaluate_mesh(*reconstructor.run(capture)->mesh, truth);
  auto q_grid = core::evaluate_mesh(grid, truth);
  auto q_shadow = core::evaluate_mesh(shadow, truth);
  if (!q_pipeline || !q_grid || !q_shadow) {
    std::printf("evaluate: failed\n");
    return 1;
  }
  const core::QualityColumn columns[] = {{"pipeline", *q_pipeline, {}},
                                         {"full grid", *q_grid, {}},
                                         {"shadow 12.5", *q_shadow, {}}};
  core::print_quality_table(stdout, columns);

  // --- time
  // The minimum is what a run takes when nothing else wants the core; the
  // median is what to expect on a shared one.
  std::printf("\n  %-40s %14s %14s %14s %14s\n", "median wall time (ms)", "pipeline", "full grid", "shadow 12.5",
              "pipeline min");
  for (core::Stage s : kGeometryStages)
    std::printf("  %-40s %14.3f %14s %14s %14.3f\n", core::stage_name(s),
                median(stage_ms[static_cast<std::size_t>(s)]), "", "", minimum(stage_ms[static_cast<std::size_t>(s)]));
  std::printf("  %-40s %14s %14.3f %14.3f\n", "filter + segment (the baselines' input)", "", median(prep_ms),
              median(prep_ms));
  std::printf("  %-40s %14s %14.3f %14.3f\n", "grid meshing", "", median(grid_ms), median(shadow_ms));
  std::printf("  %-40s %14.3f %14.3f %14.3f %14.3f\n", "geometry total (stages 1-10)", median(geometry_ms),
              median(prep_ms) + median(grid_ms), median(prep_ms) + median(shadow_ms), minimum(geometry_ms));
  std::printf("  %-40s %14.3f %14s %14s\n", "track", median(stage_ms[static_cast<std::size_t>(core::Stage::Track)]),
              "", "");
  std::printf("  %-40s %14.3f %14s %14s\n", "texture",
              median(stage_ms[static_cast<std::size_t>(core::Stage::Texture)]), "", "");
  std::printf("  %-40s %14.3f %14s %14s\n", "run() wall (stages 1-12)", median(wall_ms), "", "");
  std::vector<double> sorted = geometry_ms;
  std::sort(sorted.begin(), sorted.end());
  std::printf("  geometry total over the %zu warm runs: min %.3f, median %.3f, max %.3f ms\n", sorted.size(),
              sorted.front(), median(geometry_ms), sorted.back());

  // --- memory
  std::printf("\n  heap allocations per warm run() (stages 1-12): %ld..%ld, at most %ld bytes requested\n", alloc_min,
              alloc_max, bytes_max);
  std::printf("  by call stack (one more warm run%s): %ld by core/ itself, %ld by libraries inside core's calls:\n",
              traced_ok ? "" : ", which failed", trace.core_direct, trace.core_via_library);
  for (const test::AllocationSite& site : trace.sites)
    std::printf("    %5ld  %s%s%s\n", site.count, site.function.c_str(), site.library.empty() ? "" : "  inside ",
                site.library.c_str());
  std::printf("  heap allocations per baseline meshing: full grid %ld, shadow %ld\n", grid_allocs, shadow_allocs);
  std::printf("  RSS: %ld KiB before the Reconstructor, %ld KiB once constructed (Limits defaults: %dx%d, %d samples, "
              "%d triangles); peak during the runs %ld KiB%s\n",
              rss_before_kib, rss_constructed_kib, limits.max_width, limits.max_height, limits.max_samples,
              limits.max_triangles, peak_kib, peak_reset ? "" : " (peak not reset: includes rendering the input)");
  std::printf("  pipeline mesh: %d vertices, %d faces, %d samples, %d contour points, %d of %d holes filled; "
              "checksum %016llx%s\n",
              last.vertices, last.faces, last.samples, last.contour_points, last.holes_filled, last.holes,
              static_cast<unsigned long long>(checksum), checksum_stable ? "" : " (CHANGED between runs)");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // "on one core": OpenCV would otherwise spread its filters over threads
  const int runs = argc > 1 ? std::max(1, std::atoi(argv[1])) : 41;
  std::printf("geometry benchmark: pipeline vs full-resolution grid (Kim et al.) vs the 12.5 deg shadowed-face rule "
              "(PCL OrganizedFastMesh)\n");
  for (const Size& s : {Size{640, 480, "the booth's camera"}, Size{720, 486, "the paper's"}})
    if (int rc = bench_size(s, runs)) return rc;
  std::printf("\n  peak RSS of the whole process (getrusage): %ld KiB\n", [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return u.ru_maxrss;
  }());
  return 0;
}
