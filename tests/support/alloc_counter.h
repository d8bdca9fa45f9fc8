// tests/support/alloc_counter.h — counts heap allocations in the test binary.
//
// Linking tests/support/alloc_counter.cpp replaces the global operator new /
// delete and interposes malloc/calloc/realloc (glibc allows both), counting
// every call. Each count is split by who called: code of this executable (our
// code, and templates instantiated in it) or a shared library (OpenCV,
// libstdc++ internals, ...), told apart by the caller's return address.
#pragma once

namespace boothscan::test {

struct AllocationCounts {
  long ours = 0;       // called from code linked into this executable
  long libraries = 0;  // called from a shared library
  long bytes = 0;      // requested in all
  long total() const noexcept { return ours + libraries; }
};

// False under AddressSanitizer, which owns malloc: then nothing is counted
// and tests of allocation counts must skip.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kAllocationCounting = false;
#else
inline constexpr bool kAllocationCounting = true;
#endif

// Counts since the start of the process (all threads).
AllocationCounts allocation_counts() noexcept;

// Counts of allocations made while the scope is alive.
class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_counts()) {}
  AllocationCounts counts() const noexcept {
    const AllocationCounts now = allocation_counts();
    return {now.ours - start_.ours, now.libraries - start_.libraries, now.bytes - start_.bytes};
  }

 private:
  AllocationCounts start_;
};

}  // namespace boothscan::test
