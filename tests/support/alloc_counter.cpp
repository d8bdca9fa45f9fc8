#include "tests/support/alloc_counter.h"

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
// glibc's real allocator entry points, which malloc() itself forwards to.
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);

// Linker-provided bounds of this executable's image.
extern "C" char __executable_start;
extern "C" char etext;

namespace {

std::atomic<long> g_ours{0};
std::atomic<long> g_libraries{0};
std::atomic<long> g_bytes{0};

inline void count(const void* caller, std::size_t bytes) noexcept {
  g_bytes.fetch_add(static_cast<long>(bytes), std::memory_order_relaxed);
  const auto address = reinterpret_cast<std::uintptr_t>(caller);
  const bool ours = address >= reinterpret_cast<std::uintptr_t>(&__executable_start) &&
                    address < reinterpret_cast<std::uintptr_t>(&etext);
  (ours ? g_ours : g_libraries).fetch_add(1, std::memory_order_relaxed);
}

void* counted_new(std::size_t n, const void* caller) {
  count(caller, n);
  if (void* p = __libc_malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}

}  // namespace


extern "C" void* malloc(std::size_t n) {
  count(__builtin_return_address(0), n);
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  count(__builtin_return_address(0), n * size);
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t n) {
  count(__builtin_return_address(0), n);
  return __libc_realloc(p, n);
}
extern "C" void free(void* p) { __libc_free(p); }

void* operator new(std::size_t n) { return counted_new(n, __builtin_return_address(0)); }
void* operator new[](std::size_t n) { return counted_new(n, __builtin_return_address(0)); }
void* operator new(std::size_t n, std::align_val_t a) {
  count(__builtin_return_address(0), n);
  const std::size_t align = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(align, (n + align - 1) / align * align)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::align_val_t) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { __libc_free(p); }
#endif  // sanitizers

namespace boothscan::test {
AllocationCounts allocation_counts() noexcept {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return {};
#else
  return {g_ours.load(std::memory_order_relaxed), g_libraries.load(std::memory_order_relaxed),
          g_bytes.load(std::memory_order_relaxed)};
#endif
}
}  // namespace boothscan::test
