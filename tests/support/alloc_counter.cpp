#include "support/alloc_counter.h"

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdlib>

namespace {

// Counting is cheap and always on; counters report differences between two moments.
std::atomic<size_t> g_allocations{0};
std::atomic<size_t> g_bytes{0};

void record(size_t bytes) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  g_bytes.fetch_add(bytes, std::memory_order_relaxed);
}

}  // namespace

#if defined(__SANITIZE_ADDRESS__)
// Declared here: gcc's libasan exports it, but gcc ships no sanitizer/ headers.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             size_t),
                                                         void (*free_hook)(const volatile void*));

namespace {
void on_malloc(const volatile void*, size_t size) { record(size); }
void on_free(const volatile void*) {}
// Installed before main() so every test sees it.
const int g_hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace

const char* ssm::test::allocation_counter_mechanism() {
  return g_hooks_installed != 0 ? "asan-hooks" : "asan-hooks (not installed)";
}

#else

// glibc's real allocator entry points (exported by libc.so.6 for exactly this purpose).
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t count, size_t size);
void* __libc_realloc(void* pointer, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* pointer);
}

extern "C" {

void* malloc(size_t size) {
  record(size);
  return __libc_malloc(size);
}

void* calloc(size_t count, size_t size) {
  record(count * size);
  return __libc_calloc(count, size);
}

void* realloc(void* pointer, size_t size) {
  record(size);
  return __libc_realloc(pointer, size);
}

void free(void* pointer) { __libc_free(pointer); }

void* memalign(size_t alignment, size_t size) {
  record(size);
  return __libc_memalign(alignment, size);
}

void* aligned_alloc(size_t alignment, size_t size) {
  record(size);
  return __libc_memalign(alignment, size);
}

int posix_memalign(void** out, size_t alignment, size_t size) {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) {
    return EINVAL;
  }
  record(size);
  void* pointer = __libc_memalign(alignment, size);
  if (pointer == nullptr) {
    return ENOMEM;
  }
  *out = pointer;
  return 0;
}

void* valloc(size_t size) {
  record(size);
  return __libc_memalign(4096, size);
}

}  // extern "C"

const char* ssm::test::allocation_counter_mechanism() { return "interposed-malloc"; }

#endif

namespace ssm::test {

AllocationCounter::AllocationCounter()
    : start_allocations_(g_allocations.load(std::memory_order_acquire)),
      start_bytes_(g_bytes.load(std::memory_order_acquire)) {}

AllocationCounter::~AllocationCounter() = default;

size_t AllocationCounter::allocations() const {
  return g_allocations.load(std::memory_order_acquire) - start_allocations_;
}

size_t AllocationCounter::bytes() const {
  return g_bytes.load(std::memory_order_acquire) - start_bytes_;
}

}  // namespace ssm::test
