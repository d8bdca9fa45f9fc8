// tests/support/emulation.h — what a suite does differently when it runs as
// another architecture's program under a user-mode CPU emulator (make
// test-arm64 sets BOOTHSCAN_EXEC_WRAPPER, e.g. "qemu-aarch64-static -L ...").
//
// Measured under qemu-aarch64-static 7.2 with minimal arm64 programs:
//  - OpenCV's parallel back end (TBB) hangs at its first parallel call; with
//    cv::setNumThreads(0) the same program runs. So, under emulation, this
//    file's static initialiser puts OpenCV on the calling thread before any
//    test runs (results do not depend on OpenCV's thread count).
//  - a child made by fork() never runs what it exec()s (not even /bin/echo),
//    so tests that start a program skip with kStartsAProgram; they run on the
//    build machine's own architecture.
#pragma once

namespace boothscan::test {

// True when BOOTHSCAN_EXEC_WRAPPER is set and not empty.
bool under_emulation();

inline constexpr const char* kStartsAProgram =
    "starts a program: under qemu-user a fork()ed child never runs what it exec()s (see tests/support/emulation.h)";

// For a test that needs OpenCV on one thread (its pool allocates a varying
// amount per job under load): one thread from construction, the previous
// count restored on destruction. Under emulation OpenCV already runs on the
// calling thread and is left there (restoring a count re-enables TBB).
class OneOpenCvThread {
 public:
  OneOpenCvThread();
  ~OneOpenCvThread();
  OneOpenCvThread(const OneOpenCvThread&) = delete;
  OneOpenCvThread& operator=(const OneOpenCvThread&) = delete;

 private:
  int before_;
};

}  // namespace boothscan::test
