#include "core/parallel.h"

#include <opencv2/core/utility.hpp>

namespace boothscan::core {

void set_worker_threads(int threads) noexcept {
  // OpenCV reads a negative count as "reset to the default"; 0 runs its
  // parallel loops inline, which also keeps its TBB pool from starting (a
  // pool that hangs under qemu-user, and whose synchronisation
  // ThreadSanitizer cannot see).
  try {
    cv::setNumThreads(threads < 0 ? -1 : threads);
  } catch (...) {
    // setNumThreads does not throw in practice; nothing to undo if it did.
  }
}

}  // namespace boothscan::core
