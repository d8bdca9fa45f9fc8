#include "tests/support/alloc_counter.h"

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

#include <cxxabi.h>
#include <dlfcn.h>
#include <elf.h>
#include <fcntl.h>
#include <link.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <unwind.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <string>
#include <utility>
#include <vector>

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

// The trace buffer: static, so recording a stack never allocates.
constexpr long kTraceCapacity = 4096;
constexpr int kTraceDepth = 48;
struct TraceRecord {
  const void* caller;
  int depth;
  std::uintptr_t frame[kTraceDepth];
};
TraceRecord g_trace[kTraceCapacity];
std::atomic<bool> g_tracing{false};
std::atomic<long> g_trace_next{0};
// Set while this thread unwinds: an allocation the unwinder itself might make
// is neither counted nor traced.
thread_local bool t_in_trace = false;

_Unwind_Reason_Code collect_frame(_Unwind_Context* context, void* arg) {
  auto* record = static_cast<TraceRecord*>(arg);
  if (record->depth >= kTraceDepth) return _URC_END_OF_STACK;
  record->frame[record->depth++] = _Unwind_GetIP(context);
  return _URC_NO_REASON;
}

void trace(const void* caller) noexcept {
  if (!g_tracing.load(std::memory_order_relaxed)) return;
  const long i = g_trace_next.fetch_add(1, std::memory_order_relaxed);
  if (i >= kTraceCapacity) return;
  t_in_trace = true;
  TraceRecord& record = g_trace[i];
  record.caller = caller;
  record.depth = 0;
  _Unwind_Backtrace(collect_frame, &record);
  t_in_trace = false;
}

inline void count(const void* caller, std::size_t bytes) noexcept {
  if (t_in_trace) return;
  trace(caller);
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

// Function symbols of this executable (its .symtab, read from the file).
class ExecutableSymbols {
 public:
  ExecutableSymbols() {
    dl_iterate_phdr(
        [](dl_phdr_info* info, std::size_t, void* self) {
          static_cast<ExecutableSymbols*>(self)->bias_ = info->dlpi_addr;
          return 1;  // the first object is the executable
        },
        this);
    const int fd = ::open("/proc/self/exe", O_RDONLY | O_CLOEXEC);
    if (fd < 0) return;
    struct stat st {};
    if (::fstat(fd, &st) == 0 && st.st_size > static_cast<off_t>(sizeof(Elf64_Ehdr))) {
      void* map = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
      if (map != MAP_FAILED) {
        read(static_cast<const char*>(map), static_cast<std::size_t>(st.st_size));
        ::munmap(map, static_cast<std::size_t>(st.st_size));
      }
    }
    ::close(fd);
    std::sort(functions_.begin(), functions_.end());
  }

  // The mangled name of the function containing `address`, "" if none.
  const std::string& at(std::uintptr_t address) const {
    static const std::string none;
    const std::uintptr_t a = address - bias_;
    auto it = std::upper_bound(functions_.begin(), functions_.end(), Function{a, ~std::uintptr_t{0}, {}});
    if (it == functions_.begin()) return none;
    --it;
    return a < it->start + std::max<std::uintptr_t>(it->size, 1) ? it->name : none;
  }

 private:
  struct Function {
    std::uintptr_t start, size;
    std::string name;
    bool operator<(const Function& o) const { return start < o.start || (start == o.start && size < o.size); }
  };

  void read(const char* file, std::size_t size) {
    const auto* eh = reinterpret_cast<const Elf64_Ehdr*>(file);
    if (std::memcmp(eh->e_ident, ELFMAG, SELFMAG) != 0 || eh->e_ident[EI_CLASS] != ELFCLASS64) return;
    if (eh->e_shoff + static_cast<std::size_t>(eh->e_shnum) * sizeof(Elf64_Shdr) > size) return;
    const auto* sh = reinterpret_cast<const Elf64_Shdr*>(file + eh->e_shoff);
    for (int i = 0; i < eh->e_shnum; ++i) {
      if (sh[i].sh_type != SHT_SYMTAB || sh[i].sh_link >= eh->e_shnum) continue;
      const Elf64_Shdr& strtab = sh[sh[i].sh_link];
      if (sh[i].sh_offset + sh[i].sh_size > size || strtab.sh_offset + strtab.sh_size > size) return;
      const auto* sym = reinterpret_cast<const Elf64_Sym*>(file + sh[i].sh_offset);
      const std::size_t n = sh[i].sh_size / sizeof(Elf64_Sym);
      for (std::size_t j = 0; j < n; ++j) {
        if (ELF64_ST_TYPE(sym[j].st_info) != STT_FUNC || sym[j].st_value == 0 ||
            sym[j].st_name >= strtab.sh_size)
          continue;
        functions_.push_back({sym[j].st_value, sym[j].st_size, file + strtab.sh_offset + sym[j].st_name});
      }
    }
  }

  std::uintptr_t bias_ = 0;
  std::vector<Function> functions_;
};

bool in_executable(std::uintptr_t address) {
  return address >= reinterpret_cast<std::uintptr_t>(&__executable_start) &&
         address < reinterpret_cast<std::uintptr_t>(&etext);
}

bool starts_with(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// Functions, methods and lambdas of namespace boothscan::core (Itanium mangling).
bool is_core(const std::string& mangled) {
  return starts_with(mangled, "_ZN9boothscan4core") || starts_with(mangled, "_ZNK9boothscan4core") ||
         starts_with(mangled, "_ZZN9boothscan4core") || starts_with(mangled, "_ZZNK9boothscan4core");
}
bool is_other_ours(const std::string& mangled) {
  return starts_with(mangled, "_ZN9boothscan") || starts_with(mangled, "_ZNK9boothscan") ||
         starts_with(mangled, "_ZZN9boothscan") || starts_with(mangled, "_ZZNK9boothscan") || mangled == "main" ||
         starts_with(mangled, "_ZN7testing");
}

// The C and C++ runtimes: their allocations belong to whoever called them.
bool is_runtime(const char* path) {
  const char* base = std::strrchr(path, '/');
  base = base ? base + 1 : path;
  for (const char* prefix : {"libstdc++", "libgcc_s", "libc.so", "libm.so", "ld-linux"})
    if (std::strncmp(base, prefix, std::strlen(prefix)) == 0) return true;
  return false;
}

std::string library_name(const char* path) {
  const char* base = std::strrchr(path, '/');
  std::string name = base ? base + 1 : path;
  if (auto so = name.find(".so"); so != std::string::npos) name.resize(so);
  return name;
}

std::string demangled(const std::string& mangled) {
  int status = 0;
  char* text = abi::__cxa_demangle(mangled.c_str(), nullptr, nullptr, &status);
  std::string out = status == 0 && text ? text : mangled;
  std::free(text);
  // The qualified name is enough to find the call site; drop the parameters.
  if (auto paren = out.find('('); paren != std::string::npos && paren > 0) out.resize(paren);
  return out;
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

void start_allocation_trace() noexcept {
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  g_trace_next.store(0, std::memory_order_relaxed);
  g_tracing.store(true, std::memory_order_seq_cst);
#endif
}

AllocationTrace stop_allocation_trace() {
  AllocationTrace out;
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  g_tracing.store(false, std::memory_order_seq_cst);
  const long recorded = g_trace_next.load(std::memory_order_relaxed);
  const long n = std::min(recorded, kTraceCapacity);
  out.dropped = recorded - n;
  static const ExecutableSymbols symbols;  // read once per process
  std::map<std::pair<std::string, std::string>, long> sites;
  for (long i = 0; i < n; ++i) {
    const TraceRecord& r = g_trace[i];
    // The stack above the allocator: from the frame that called it.
    int k = 0;
    while (k < r.depth && r.frame[k] != reinterpret_cast<std::uintptr_t>(r.caller)) ++k;
    if (k == r.depth) {
      ++out.unattributed;
      continue;
    }
    std::string library;  // the innermost non-runtime library on the way up
    bool attributed = false;
    for (; k < r.depth && !attributed; ++k) {
      const std::uintptr_t address = r.frame[k] - 1;  // inside the call instruction
      if (in_executable(address)) {
        const std::string& fn = symbols.at(address);
        if (is_core(fn)) {
          ++(library.empty() ? out.core_direct : out.core_via_library);
          ++sites[{demangled(fn), library}];
          attributed = true;
        } else if (is_other_ours(fn)) {
          ++out.outside_core;
          attributed = true;
        }
        continue;  // std::, OpenMesh and Eigen templates: their caller decides
      }
      Dl_info info{};
      if (dladdr(reinterpret_cast<void*>(address), &info) && info.dli_fname && !is_runtime(info.dli_fname) &&
          library.empty())
        library = library_name(info.dli_fname);
    }
    if (!attributed) ++out.unattributed;
  }
  for (const auto& [key, count] : sites) out.sites.push_back({key.first, key.second, count});
  std::stable_sort(out.sites.begin(), out.sites.end(),
                   [](const AllocationSite& a, const AllocationSite& b) { return a.count > b.count; });
#endif
  return out;
}

}  // namespace boothscan::test
