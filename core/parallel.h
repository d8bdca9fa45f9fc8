// core/parallel.h — how many threads the reconstruction's parallel image
// stages (OpenCV's filters and the tracker's optical flow) may use. One
// setting for the whole process: set it once, before the first
// Reconstructor::run, from the thread that will run it.
#pragma once

namespace boothscan::core {

// threads < 0: the library's default (about one per core); 0: everything on
// the calling thread, no thread pool started; n > 0: at most n threads.
// Results do not depend on it (tests/system/reconstruct_cli_test.cpp).
void set_worker_threads(int threads) noexcept;

}  // namespace boothscan::core
