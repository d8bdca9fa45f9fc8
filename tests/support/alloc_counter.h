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
  long total() const noexcept { return ours + libraries; }
};

// Counts since the start of the process (all threads).
AllocationCounts allocation_counts() noexcept;

// Counts of allocations made while the scope is alive.
class AllocationScope {
 public:
  AllocationScope() noexcept : start_(allocation_counts()) {}
  AllocationCounts counts() const noexcept {
    const AllocationCounts now = allocation_counts();
    return {now.ours - start_.ours, now.libraries - start_.libraries};
  }

 private:
  AllocationCounts start_;
};

}  // namespace boothscan::test
