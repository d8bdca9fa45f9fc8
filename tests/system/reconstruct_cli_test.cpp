// tests/system/reconstruct_cli_test.cpp — the offline tools as programs:
// build/bin/boothscan synth writes a recording, boothscan reconstruct models
// it (what `make demo` and tools/insn_count.sh run), and bad command lines or
// inputs exit with the documented code, say what is wrong, and leave an
// earlier output directory as it was.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/temp_dir.h"
#include "tests/system/booth.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using boothscan::system_test::cli_bin;
using boothscan::system_test::kOpenCvPoolAllowed;
using boothscan::system_test::read_file;

struct CliRun {
  int exit_code = -1;  // -1: killed by a signal
  std::string out, err;
};

// Runs build/bin/boothscan ARGS with stdout and stderr into files of `dir`.
CliRun boothscan(const fs::path& dir, const std::vector<std::string>& args) {
  const fs::path out = dir / "cli.out", err = dir / "cli.err";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const std::string exe = cli_bin();
  std::vector<char*> argv{const_cast<char*>(exe.c_str())};
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  CliRun r;
  const int spawned = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    ADD_FAILURE() << "cannot start " << exe << ": " << std::strerror(spawned);
    return r;
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

class ReconstructCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(cli_bin())) GTEST_SKIP() << cli_bin() << " not built (make)";
    const CliRun synth = boothscan(dir_.path(), {"synth", "-o", rec().string(), "--size", "160x120", "--frames", "6"});
    ASSERT_EQ(synth.exit_code, 0) << synth.err;
  }
  fs::path rec() const { return dir_ / "rec"; }
  boothscan::test::TempDir dir_{"reconstruct-cli"};
};

TEST_F(ReconstructCli, WritesTheModelAndPrintsTheEvaluation) {
  const fs::path out = dir_ / "scan";
  std::vector<std::string> args = {"reconstruct", rec().string(), "-o", out.string(), "--evaluate",
                                   (rec() / "truth").string()};
  if (!kOpenCvPoolAllowed) args.insert(args.end(), {"--threads", "0"});
  const CliRun r = boothscan(dir_.path(), args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"model.obj", "model.mtl", "texture_0.png", "scan.json"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << out / f << " missing";
  EXPECT_FALSE(fs::exists(dir_ / "scan.partial"));
  EXPECT_NE(r.out.find("completeness"), std::string::npos) << "no quality table in:\n" << r.out;
}

// OpenCV's thread count (the tracker and image filters) must not change the
// model: --threads 0 is how the arm64 instruction count runs it.
TEST_F(ReconstructCli, TheModelDoesNotDependOnOpenCvsThreadCount) {
  if (!kOpenCvPoolAllowed) GTEST_SKIP() << "OpenCV's thread pool under ThreadSanitizer (see kOpenCvPoolAllowed)";
  const fs::path pool = dir_ / "pool", single = dir_ / "single";
  ASSERT_EQ(boothscan(dir_.path(), {"reconstruct", rec().string(), "-o", pool.string()}).exit_code, 0);
  const CliRun r = boothscan(dir_.path(), {"reconstruct", rec().string(), "-o", single.string(), "--threads", "0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(pool / "model.obj"), read_file(single / "model.obj"));
  EXPECT_EQ(read_file(pool / "texture_0.png"), read_file(single / "texture_0.png"));
}

TEST_F(ReconstructCli, ABadThreadCountExitsTwoAndNamesTheOption) {
  for (const char* bad : {"-1", "many", "257", "4x"}) {
    const CliRun r = boothscan(dir_.path(), {"reconstruct", rec().string(), "-o", (dir_ / "o").string(), "--threads", bad});
    EXPECT_EQ(r.exit_code, 2) << bad;
    EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(bad), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir_ / "o"));
}

TEST_F(ReconstructCli, AMissingRecordingExitsOneNamingItAndLeavesTheEarlierOutput) {
  const fs::path out = dir_ / "scan";
  fs::create_directory(out);
  std::ofstream(out / "model.obj") << "# an earlier scan\n";
  const fs::path missing = dir_ / "no-such-recording";
  const CliRun r = boothscan(dir_.path(), {"reconstruct", missing.string(), "-o", out.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(missing.string()), std::string::npos) << r.err;
  EXPECT_EQ(read_file(out / "model.obj"), "# an earlier scan\n");
  EXPECT_FALSE(fs::exists(dir_ / "scan.partial"));
}

}  // namespace
