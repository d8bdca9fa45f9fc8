// tests/fuzz/recording_json_fuzz.cpp — arbitrary bytes as recording.json,
// read by core::read_recording from a scratch directory (the parser reads
// files only). Accepted recordings must satisfy the documented checks.
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/recording.h"

using namespace boothscan;

namespace {

// "paths relative and inside the directory"
bool inside(const std::string& rel) {
  if (rel.empty()) return true;
  const std::filesystem::path p(rel);
  if (p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == "..") return false;
  return true;
}

const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    const char* base = std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp";
    std::string t = std::string(base) + "/boothscan-fuzz-rec-XXXXXX";
    if (!::mkdtemp(t.data())) std::abort();
    return std::filesystem::path(t);
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  {
    std::ofstream out(scratch() / "recording.json", std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  auto r = core::read_recording(scratch());
  if (!r) {
    if (r.error().message.empty()) std::abort();
    return 0;
  }
  if (!r->depth_intrinsics.valid() || !r->find(r->capture_frame)) std::abort();
  for (const auto& f : r->frames) {
    if (r->find(f.index) != &f) std::abort();  // indices unique
    if (!inside(f.depth) || !inside(f.color)) std::abort();
  }
  if (!inside(r->background)) std::abort();
  return 0;
}
