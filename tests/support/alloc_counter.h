// tests/support/alloc_counter.h — counts heap allocations in the test binary.
//
// Linking tests/support/alloc_counter.cpp replaces the global operator new /
// delete and interposes malloc/calloc/realloc (glibc allows both), counting
// every call. Each count is split by who called: code of this executable (our
// code, and templates instantiated in it) or a shared library (OpenCV,
// libstdc++ internals, ...), told apart by the caller's return address.
#pragma once

#include <string>
#include <vector>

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

// Call-site attribution. Between start_allocation_trace() and
// stop_allocation_trace() every allocation also records its call stack
// (libgcc's unwinder, into a fixed buffer: tracing itself allocates nothing).
// Afterwards each is attributed to the innermost function of namespace
// boothscan::core on its stack, read from this executable's symbol table:
//  - core_direct: no shared library between that function and the allocator
//    (operator new or malloc from core/ code, including the std:: and
//    OpenMesh/Eigen templates it instantiates; libstdc++'s own out-of-line
//    members count as the caller's code too);
//  - core_via_library: a library (OpenCV, OpenMesh's .so, ...) allocated
//    inside a call from that core function;
//  - outside_core: no core function on the stack (the test itself).
struct AllocationSite {
  std::string function;  // demangled core function ("" for outside_core)
  std::string library;   // the library that allocated ("" when direct)
  long count = 0;
};
struct AllocationTrace {
  long core_direct = 0;
  long core_via_library = 0;
  long outside_core = 0;
  long unattributed = 0;  // stack not readable or beyond the buffer's depth
  long dropped = 0;       // allocations beyond the buffer's capacity (not attributed)
  std::vector<AllocationSite> sites;  // one per (function, library), most allocations first
  long total() const noexcept { return core_direct + core_via_library + outside_core + unattributed + dropped; }
};

void start_allocation_trace() noexcept;
// Stops recording and attributes what was recorded. This allocates: take
// AllocationScope::counts() before calling it.
AllocationTrace stop_allocation_trace();

}  // namespace boothscan::test
