// The written scan (model.obj, model.mtl, texture_*.png, preview.png,
// scan.json) read back by independent readers — Debian's `assimp info` and
// tinyobjloader — and the pipeline's answer to poor colour input: each case a
// clear note in scan.json and a model that still loads.
#include <gtest/gtest.h>
#include <tiny_obj_loader.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/reconstructor.h"
#include "core/scan_json.h"
#include "tests/support/synth_recordings.h"
#include "tests/support/temp_dir.h"
#include "tools/synth/synth.h"

namespace boothscan::core {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int count_lines(const std::string& text, const std::string& prefix) {
  int n = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) n += line.rfind(prefix, 0) == 0;
  return n;
}

// Runs a command, returns its stdout (stderr folded in) and exit status.
std::string run_command(const std::string& cmd, int& status) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) {
    status = -1;
    return out;
  }
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  status = ::pclose(p);
  return out;
}

// The value after "Key:" in `assimp info` output, -1 when absent.
int assimp_count(const std::string& info, const std::string& key) {
  std::istringstream in(info);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(key, 0) == 0) return std::atoi(line.c_str() + key.size());
  return -1;
}

struct Written {
  test::TempDir dir{"texout"};
  ReconstructStats stats;
  nlohmann::json scan;
};

// Reconstructs `capture`, writes the model and scan.json into a new directory.
void reconstruct_and_write(const CaptureView& capture, Written& w, const Limits& limits = {}) {
  static Reconstructor r{Limits{}};
  Reconstructor local{limits};
  Reconstructor& rec = limits == Limits{} ? r : local;
  auto model = rec.run(capture);
  ASSERT_TRUE(model) << model.error().message;
  auto written = rec.write(w.dir.path());
  ASSERT_TRUE(written) << written.error().message;
  w.stats = *model->stats;
  ScanMeta meta;
  meta.id = "test";
  meta.stats = *model->stats;
  ASSERT_TRUE(write_scan_json(w.dir.path(), meta));
  w.scan = nlohmann::json::parse(read_text(w.dir / "scan.json"));
}

// Every face has a material, every UV is inside [0,1], texture paths are
// relative without spaces and exist (tinyobjloader's view of the files).
void expect_loads_in_tinyobjloader(const fs::path& dir, int faces, int materials) {
  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> mats;
  std::string warn, err;
  const bool ok = tinyobj::LoadObj(&attrib, &shapes, &mats, &warn, &err, (dir / "model.obj").c_str(),
                                   (dir.string() + "/").c_str());
  ASSERT_TRUE(ok) << "tinyobjloader: " << err;
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_EQ(static_cast<int>(mats.size()), materials) << "materials in model.mtl";
  int n_faces = 0;
  for (const auto& s : shapes)
    for (std::size_t f = 0; f < s.mesh.num_face_vertices.size(); ++f) {
      ++n_faces;
      const int m = s.mesh.material_ids[f];
      EXPECT_TRUE(m >= 0 && m < static_cast<int>(mats.size())) << "face " << f << " has material " << m;
    }
  EXPECT_EQ(n_faces, faces);
  for (std::size_t i = 0; i < attrib.texcoords.size(); ++i) {
    const float t = attrib.texcoords[i];
    ASSERT_TRUE(t >= 0.f && t <= 1.f) << "UV component " << i << " = " << t << " outside [0,1]";
  }
  for (const auto& m : mats) {
    EXPECT_FALSE(m.diffuse_texname.empty()) << m.name << " has no map_Kd";
    EXPECT_EQ(m.diffuse_texname.find(' '), std::string::npos) << m.diffuse_texname;
    EXPECT_FALSE(fs::path(m.diffuse_texname).is_absolute()) << m.diffuse_texname;
    EXPECT_TRUE(fs::exists(dir / m.diffuse_texname)) << m.diffuse_texname << " missing";
  }
}

TEST(TextureOutput, AssimpAndTinyobjloaderReadTheMultiTextureModel) {
  const test::Recording& rec = test::recording({synth::ScenarioId::ArmAcross, false});
  Written w;
  reconstruct_and_write(rec.capture(), w);
  const std::string obj = read_text(w.dir / "model.obj");
  const int v = count_lines(obj, "v "), f = count_lines(obj, "f "), mats = w.stats.texture.materials;
  EXPECT_GE(mats, 2) << "a recovered region gives texture_1.png";
  EXPECT_EQ(count_lines(read_text(w.dir / "model.mtl"), "newmtl "), mats);
  // Only the textures used are written, and preview.png beside them.
  for (int m = 0; m < mats; ++m) EXPECT_TRUE(fs::exists(w.dir / ("texture_" + std::to_string(m) + ".png"))) << m;
  EXPECT_FALSE(fs::exists(w.dir / ("texture_" + std::to_string(mats) + ".png")));
  EXPECT_TRUE(fs::exists(w.dir / "preview.png"));

  int status = 0;
  const std::string info = run_command("assimp info " + (w.dir / "model.obj").string(), status);
  ASSERT_EQ(status, 0) << info;
  EXPECT_EQ(assimp_count(info, "Faces:"), f) << info;
  EXPECT_EQ(assimp_count(info, "Materials:"), mats) << info;
  // assimp splits vertices per material mesh: never fewer than the OBJ's.
  EXPECT_GE(assimp_count(info, "Vertices:"), v) << info;
  int tex_files = 0;
  std::set<std::string> names;
  std::istringstream in(info);
  for (std::string line; std::getline(in, line);) tex_files += line.find("$tex.file") != std::string::npos;
  EXPECT_EQ(tex_files, mats) << "one diffuse texture per material";
  expect_loads_in_tinyobjloader(w.dir.path(), f, mats);
}

// ---- poor colour input: a note in scan.json and a model that loads.

struct Small {
  synth::SynthOutput out;
  std::vector<ColorView> colors;
  std::vector<DepthView> depths;
  CaptureView capture() const {
    CaptureView c;
    c.depth_intrinsics = c.color_intrinsics = out.intrinsics;
    c.depth_mm = out.frames.back().depth_mm.view();
    c.colors = colors;
    c.depths = depths;
    c.capture_index = static_cast<int>(colors.size()) - 1;
    return c;
  }
};

Small small_recording(int frames = 12) {
  Small s;
  synth::SynthParams p;
  p.width = 320;
  p.height = 240;
  p.frames = frames;
  auto out = synth::render_sequence(p);
  EXPECT_TRUE(out) << out.error().message;
  if (!out) return s;
  s.out = std::move(*out);
  for (const auto& f : s.out.frames) {
    s.colors.push_back(f.color.view());
    s.depths.push_back(f.depth_mm.view());
  }
  return s;
}

void expect_valid_model(const Written& w) {
  const std::string obj = read_text(w.dir / "model.obj");
  expect_loads_in_tinyobjloader(w.dir.path(), count_lines(obj, "f "), w.stats.texture.materials);
  EXPECT_TRUE(fs::exists(w.dir / "preview.png"));
}

bool has_warning(const nlohmann::json& scan, const std::string& text) {
  for (const auto& x : scan["occlusion"]["warnings"])
    if (x.get<std::string>().find(text) != std::string::npos) return true;
  return false;
}

TEST(TextureOutput, SingleColourFrameRecoversNothingAndScanJsonSaysSo) {
  Small s = small_recording(1);
  Written w;
  reconstruct_and_write(s.capture(), w);
  EXPECT_FALSE(w.scan["occlusion"]["recovered"].get<bool>()) << w.scan["occlusion"].dump();
  const std::string note = w.scan["occlusion"].value("note", "");
  EXPECT_TRUE(note.find("only the capture frame") != std::string::npos ||
              note.find("no hidden region") != std::string::npos)
      << "note: " << note;
  EXPECT_TRUE(w.scan["counts"]["occlusion_frame"].is_null());
  EXPECT_EQ(w.stats.texture.recovered_faces, 0);
  expect_valid_model(w);
}

TEST(TextureOutput, FewerColourFramesThanDepthFramesIsSaid) {
  Small s = small_recording();
  // The colour of the first half is gone: the capture's colour frame is the last of the rest.
  s.colors.erase(s.colors.begin(), s.colors.begin() + 6);
  Written w;
  CaptureView c = s.capture();
  reconstruct_and_write(c, w);
  EXPECT_TRUE(has_warning(w.scan, "fewer colour frames")) << w.scan["occlusion"].dump();
  expect_valid_model(w);
}

TEST(TextureOutput, ColourFramesOfAnotherSizeAreSkippedAndSaid) {
  Small s = small_recording();
  ColorImage odd(160, 120);
  for (int i = 0; i + 1 < static_cast<int>(s.colors.size()); i += 2) s.colors[static_cast<std::size_t>(i)] = odd.view();
  Written w;
  reconstruct_and_write(s.capture(), w);
  EXPECT_TRUE(has_warning(w.scan, "another size")) << w.scan["occlusion"].dump();
  // No texture of the odd size is ever used.
  for (int m = 1; m < w.stats.texture.materials; ++m) {
    int status = 0;
    const std::string id = run_command("file " + (w.dir / ("texture_" + std::to_string(m) + ".png")).string(), status);
    EXPECT_EQ(id.find("160 x 120"), std::string::npos) << id;
  }
  expect_valid_model(w);
}

TEST(TextureOutput, MissingColourIndicesAreSkippedAndSaid) {
  Small s = small_recording();
  for (int i = 0; i + 1 < static_cast<int>(s.colors.size()); i += 3) s.colors[static_cast<std::size_t>(i)] = ColorView{};
  Written w;
  reconstruct_and_write(s.capture(), w);
  EXPECT_TRUE(has_warning(w.scan, "missing colour frames")) << w.scan["occlusion"].dump();
  expect_valid_model(w);
}

TEST(TextureOutput, TrackingThatLosesEveryFeatureStillGivesAModel) {
  Small s = small_recording();
  // Earlier frames of flat grey: LK finds nothing to follow.
  ColorImage flat(320, 240);
  std::fill_n(flat.data(), flat.capacity(), Bgr8{90, 90, 90});
  for (std::size_t i = 0; i + 1 < s.colors.size(); ++i) s.colors[i] = flat.view();
  Written w;
  reconstruct_and_write(s.capture(), w);
  // Either the features were lost, or nothing was ever trackable; either way it is said.
  const auto& o = w.scan["occlusion"];
  if (w.stats.texture.regions > 0) {
    EXPECT_TRUE(has_warning(w.scan, "lost every feature") || has_warning(w.scan, "no trackable feature"))
        << o.dump();
  }
  expect_valid_model(w);
}

}  // namespace
}  // namespace boothscan::core
