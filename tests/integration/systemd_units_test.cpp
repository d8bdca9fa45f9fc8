// Runs tests/system/systemd_units_test.sh: systemd-analyze verify and
// security on the units, sysusers and tmpfiles into a scratch root.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/wait.h>


namespace {

TEST(SystemdUnits, VerifyCleanlyAndExposureIsAtMostThree) {
  const char* build = std::getenv("BOOTHSCAN_BUILD");
  const std::string cmd = std::string("tests/system/systemd_units_test.sh ") + (build ? build : "build") + " 2>&1";
  std::FILE* pipe = ::popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr) << "cannot run " << cmd;
  std::string out;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
  const int status = ::pclose(pipe);
  std::printf("%s", out.c_str());
  ASSERT_TRUE(WIFEXITED(status)) << "the script did not exit normally";
  if (WEXITSTATUS(status) == 77) GTEST_SKIP() << out;
  if (WEXITSTATUS(status) == 127) GTEST_SKIP() << "run from the source tree (tests/system/ not found)";
  EXPECT_EQ(WEXITSTATUS(status), 0) << "expected every check to pass, got:\n" << out;
}

}  // namespace
