#include "tests/support/emulation.h"

#include <cstdlib>
#include <opencv2/core.hpp>

namespace boothscan::test {

bool under_emulation() {
  const char* w = std::getenv("BOOTHSCAN_EXEC_WRAPPER");
  return w != nullptr && *w != '\0';
}

OneOpenCvThread::OneOpenCvThread() : before_(cv::getNumThreads()) {
  if (!under_emulation()) cv::setNumThreads(1);
}

OneOpenCvThread::~OneOpenCvThread() {
  if (!under_emulation()) cv::setNumThreads(before_);
}

namespace {
// Before main(): no test may have touched OpenCV's thread pool yet.
[[maybe_unused]] const bool kOpenCvOnCallingThread = [] {
  if (under_emulation()) cv::setNumThreads(0);
  return true;
}();
}  // namespace

}  // namespace boothscan::test
