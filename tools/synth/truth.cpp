#include "tools/synth/truth.h"

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/image_io.h"

namespace boothscan::synth {

std::uint64_t occluder_label_mask(const SynthTruth& truth) noexcept {
  std::uint64_t mask = 0;
  for (const OccluderTruth& o : truth.occluders)
    for (Part part : o.parts) mask |= std::uint64_t{1} << static_cast<int>(part);
  return mask;
}

core::GroundTruth ground_truth(const SynthOutput& output) {
  const SynthTruth& t = output.truth;
  return {output.intrinsics,        t.visible_depth_mm.view(), t.labels.view(), t.hidden_depth_mm.view(),
          t.hidden_labels.view(), occluder_label_mask(t)};
}

core::TextureTruth texture_truth(const SynthOutput& output, std::vector<std::uint64_t>& parts,
                                 std::vector<int>& onsets) {
  const SynthTruth& t = output.truth;
  parts.clear();
  onsets.clear();
  for (const OccluderTruth& o : t.occluders) {
    std::uint64_t mask = 0;
    for (Part part : o.parts) mask |= std::uint64_t{1} << static_cast<int>(part);
    parts.push_back(mask);
    onsets.push_back(o.onset_frame);
  }
  core::TextureTruth tt;
  tt.intrinsics = output.intrinsics;
  tt.visible_color = t.visible_color.view();
  tt.hidden_color = t.hidden_color.view();
  tt.labels = t.labels.view();
  tt.hidden_labels = t.hidden_labels.view();
  tt.occluder_labels = occluder_label_mask(t);
  tt.occluder_parts = parts;
  tt.onset_frames = onsets;
  return tt;
}

core::TextureTruth LoadedTruth::texture_view() const {
  core::TextureTruth tt;
  tt.intrinsics = intrinsics;
  tt.visible_color = visible_color.view();
  tt.hidden_color = hidden_color.view();
  tt.labels = labels.view();
  tt.hidden_labels = hidden_labels.view();
  tt.occluder_labels = occluder_labels;
  tt.occluder_parts = occluder_parts;
  tt.onset_frames = onset_frames;
  return tt;
}

core::GroundTruth LoadedTruth::view() const {
  return {intrinsics, visible_depth_mm.view(), labels.view(), hidden_depth_mm.view(), hidden_labels.view(),
          occluder_labels};
}

core::Result<LoadedTruth> load_truth(const std::filesystem::path& truth_dir) {
  using core::Errc;
  using core::fail;
  const auto json_path = truth_dir / "truth.json";
  std::ifstream in(json_path);
  if (!in) return fail(Errc::Io, json_path.string() + ": cannot open");
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return fail(Errc::InvalidInput, json_path.string() + ": not valid JSON");
  LoadedTruth truth;
  try {
    const auto& k = j.at("intrinsics");
    truth.intrinsics = {k.at("fx").get<double>(), k.at("fy").get<double>(), k.at("cx").get<double>(),
                        k.at("cy").get<double>(), k.at("width").get<int>(), k.at("height").get<int>()};
    truth.capture_frame = j.at("capture_frame").get<int>();
    for (const auto& o : j.at("occluders")) {
      std::uint64_t parts = 0;
      for (const auto& id : o.at("part_ids")) {
        const int part = id.get<int>();
        if (part < 0 || part >= 64) return fail(Errc::InvalidInput, json_path.string() + ": part id out of range");
        parts |= std::uint64_t{1} << part;
      }
      truth.occluder_labels |= parts;
      truth.occluder_parts.push_back(parts);
      truth.onset_frames.push_back(o.at("onset_frame").get<int>());
    }
  } catch (const nlohmann::json::exception& e) {
    return fail(Errc::InvalidInput, json_path.string() + ": " + e.what());
  }
  const core::ExpectedSize size{truth.intrinsics.width, truth.intrinsics.height, "the truth intrinsics"};
  for (auto r : {core::read_png8(truth_dir / "labels.png", truth.labels, size),
                 core::read_png8(truth_dir / "hidden_labels.png", truth.hidden_labels, size),
                 core::read_png16(truth_dir / "visible_depth.png", truth.visible_depth_mm, size),
                 core::read_png16(truth_dir / "hidden_depth.png", truth.hidden_depth_mm, size),
                 core::read_color(truth_dir / "visible_color.png", truth.visible_color, size),
                 core::read_color(truth_dir / "hidden_color.png", truth.hidden_color, size)})
    if (!r) return std::unexpected(r.error());
  return truth;
}

}  // namespace boothscan::synth
