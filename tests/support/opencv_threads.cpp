#include "tests/support/opencv_threads.h"

#include <opencv2/core.hpp>

namespace boothscan::test {

OneOpenCvThread::OneOpenCvThread() : before_(cv::getNumThreads()) { cv::setNumThreads(1); }

OneOpenCvThread::~OneOpenCvThread() { cv::setNumThreads(before_); }

}  // namespace boothscan::test
