// tests/support/opencv_threads.h — OpenCV's thread count held for one test.
#pragma once

namespace boothscan::test {

// For a test that needs OpenCV on one thread (its pool allocates a varying
// amount per job under load, so an allocation count would vary): one thread
// from construction, the previous count restored on destruction.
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
