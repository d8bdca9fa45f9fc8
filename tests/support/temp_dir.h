// tests/support/temp_dir.h — a fresh directory under the system temporary
// directory, removed with everything in it when the object goes out of scope.
#pragma once

#include <filesystem>
#include <string>

namespace boothscan::test {

class TempDir {
 public:
  // Creates "<tmp>/boothscan-<prefix>-XXXXXX". Aborts the test binary if the
  // directory cannot be created (nothing useful can run without it).
  explicit TempDir(const std::string& prefix = "test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  TempDir(TempDir&& other) noexcept;
  TempDir& operator=(TempDir&& other) noexcept;

  const std::filesystem::path& path() const noexcept { return path_; }
  // path() / relative, for brevity in tests.
  std::filesystem::path operator/(const std::filesystem::path& relative) const { return path_ / relative; }

 private:
  std::filesystem::path path_;
};

}  // namespace boothscan::test
