// Heap-allocation counting for tests of realtime-context code (STYLE.md: "Tests run the cycle
// under a guard that fails on any heap allocation", after Drake's limit_malloc.h).
//
// Usage, in exactly one translation unit of the test executable, at global namespace scope:
//
//   #include "common/alloc_guard.hpp"
//   TELEMAND_DEFINE_ALLOC_GUARD();
//
// (or add tests/common/alloc_guard.cpp to the executable's sources instead). Then:
//
//   telemand::test::AllocGuard guard;
//   controller.cycle(in, out);
//   EXPECT_EQ(guard.allocations(), 0u);
//
// The macro defines the replacement global operator new/delete (every variant: plain, array,
// nothrow, sized, aligned) and malloc/calloc/realloc/free/aligned_alloc/posix_memalign/memalign/
// valloc/pvalloc, all forwarding to glibc's __libc_* entry points (same heap, so memory may be
// freed by either side). Because the executable defines malloc, calls from shared libraries
// (libstdc++, KDL, urdfdom) are counted too. Counters are per thread: allocations made by other
// threads (gtest, the thread under test's peers) never show up in a guard.
//
// Forgetting the macro is a link error (the counters are only declared here), never a guard
// that silently counts nothing.
//
// Under a sanitizer that owns malloc itself (ASan, TSan, MSan, RTSan) the replacements would
// fight its interceptors, so the macro then defines only the counters and the guard counts
// nothing: AllocGuard::kActive is false, and tests that need counting should GTEST_SKIP.
#pragma once

#include <cstdint>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TELEMAND_ALLOC_GUARD_ACTIVE 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer) || __has_feature(realtime_sanitizer)
#define TELEMAND_ALLOC_GUARD_ACTIVE 0
#endif
#endif
#ifndef TELEMAND_ALLOC_GUARD_ACTIVE
#define TELEMAND_ALLOC_GUARD_ACTIVE 1
#endif

namespace telemand::test::detail {
// Defined by TELEMAND_DEFINE_ALLOC_GUARD(). Plain integers: TLS of a trivial type in the
// executable needs no allocation or initialisation function, so malloc may touch it.
extern thread_local std::uint64_t tls_allocations;
extern thread_local std::uint64_t tls_deallocations;
extern thread_local std::uint64_t tls_allocated_bytes;
}  // namespace telemand::test::detail

namespace telemand::test {

/// Counts heap allocations and frees made by the constructing thread while the guard lives.
class AllocGuard {
 public:
  /// False in sanitizer builds, where nothing is counted.
  static constexpr bool kActive = TELEMAND_ALLOC_GUARD_ACTIVE != 0;

  AllocGuard() noexcept
      : allocations0_(detail::tls_allocations),
        deallocations0_(detail::tls_deallocations),
        bytes0_(detail::tls_allocated_bytes) {}
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  ~AllocGuard() = default;

  /// operator new (all variants), malloc, calloc, realloc (also realloc as free), aligned
  /// allocations, since construction.
  std::uint64_t allocations() const noexcept { return detail::tls_allocations - allocations0_; }
  /// operator delete (all variants) and free of a non-null pointer, since construction.
  std::uint64_t deallocations() const noexcept {
    return detail::tls_deallocations - deallocations0_;
  }
  /// Bytes requested by those allocations.
  std::uint64_t allocated_bytes() const noexcept {
    return detail::tls_allocated_bytes - bytes0_;
  }

 private:
  std::uint64_t allocations0_;
  std::uint64_t deallocations0_;
  std::uint64_t bytes0_;
};

}  // namespace telemand::test

// clang-format off
#define TELEMAND_DEFINE_ALLOC_GUARD()                                                            \
  namespace telemand::test::detail {                                                             \
  __attribute__((tls_model("initial-exec"))) thread_local std::uint64_t tls_allocations = 0;     \
  __attribute__((tls_model("initial-exec"))) thread_local std::uint64_t tls_deallocations = 0;   \
  __attribute__((tls_model("initial-exec"))) thread_local std::uint64_t tls_allocated_bytes = 0; \
  }                                                                                              \
  TELEMAND_ALLOC_GUARD_REPLACEMENTS_()                                                           \
  static_assert(true, "TELEMAND_DEFINE_ALLOC_GUARD() is used with a trailing semicolon")
// clang-format on

// ---- implementation details of the macro -------------------------------------------------------

#include <cerrno>
#include <cstddef>
#include <new>

extern "C" {
// glibc's allocator under its internal names (exported by libc.so.6 since glibc 2.0).
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void __libc_free(void* ptr);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* __libc_valloc(std::size_t size);
void* __libc_pvalloc(std::size_t size);
}

namespace telemand::test::detail {
inline void count_allocation(std::size_t bytes) noexcept {
  ++tls_allocations;
  tls_allocated_bytes += bytes;
}
inline void count_deallocation(const void* ptr) noexcept {
  if (ptr != nullptr) {
    ++tls_deallocations;
  }
}
inline void* new_or_throw(std::size_t size) {
  for (;;) {
    if (void* p = __libc_malloc(size == 0 ? 1 : size)) {
      return p;
    }
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) {
      throw std::bad_alloc();
    }
    handler();
  }
}
inline void* aligned_new_or_throw(std::size_t size, std::align_val_t alignment) {
  for (;;) {
    if (void* p = __libc_memalign(static_cast<std::size_t>(alignment), size == 0 ? 1 : size)) {
      return p;
    }
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) {
      throw std::bad_alloc();
    }
    handler();
  }
}
}  // namespace telemand::test::detail

#if TELEMAND_ALLOC_GUARD_ACTIVE
#define TELEMAND_ALLOC_GUARD_REPLACEMENTS_() \
  TELEMAND_ALLOC_GUARD_DEFINE_MALLOC_()      \
  TELEMAND_ALLOC_GUARD_DEFINE_NEW_()
#else
#define TELEMAND_ALLOC_GUARD_REPLACEMENTS_()
#endif

// clang-format off
#define TELEMAND_ALLOC_GUARD_DEFINE_MALLOC_()                                                    \
  extern "C" {                                                                                   \
  void* malloc(std::size_t size) noexcept {                                                      \
    ::telemand::test::detail::count_allocation(size);                                            \
    return __libc_malloc(size);                                                                  \
  }                                                                                              \
  void* calloc(std::size_t count, std::size_t size) noexcept {                                   \
    ::telemand::test::detail::count_allocation(count * size);                                    \
    return __libc_calloc(count, size);                                                           \
  }                                                                                              \
  void* realloc(void* ptr, std::size_t size) noexcept {                                          \
    if (size != 0 || ptr == nullptr) ::telemand::test::detail::count_allocation(size);           \
    else ::telemand::test::detail::count_deallocation(ptr);                                      \
    return __libc_realloc(ptr, size);                                                            \
  }                                                                                              \
  void free(void* ptr) noexcept {                                                                \
    ::telemand::test::detail::count_deallocation(ptr);                                           \
    __libc_free(ptr);                                                                            \
  }                                                                                              \
  void* memalign(std::size_t alignment, std::size_t size) noexcept {                             \
    ::telemand::test::detail::count_allocation(size);                                            \
    return __libc_memalign(alignment, size);                                                     \
  }                                                                                              \
  void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {                        \
    ::telemand::test::detail::count_allocation(size);                                            \
    return __libc_memalign(alignment, size);                                                     \
  }                                                                                              \
  int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {             \
    if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;          \
    ::telemand::test::detail::count_allocation(size);                                            \
    void* p = __libc_memalign(alignment, size);                                                  \
    if (p == nullptr) return ENOMEM;                                                             \
    *out = p;                                                                                    \
    return 0;                                                                                    \
  }                                                                                              \
  void* valloc(std::size_t size) noexcept {                                                      \
    ::telemand::test::detail::count_allocation(size);                                            \
    return __libc_valloc(size);                                                                  \
  }                                                                                              \
  void* pvalloc(std::size_t size) noexcept {                                                     \
    ::telemand::test::detail::count_allocation(size);                                            \
    return __libc_pvalloc(size);                                                                 \
  }                                                                                              \
  }

#define TELEMAND_ALLOC_GUARD_DEFINE_NEW_()                                                       \
  void* operator new(std::size_t size) {                                                         \
    ::telemand::test::detail::count_allocation(size);                                            \
    return ::telemand::test::detail::new_or_throw(size);                                         \
  }                                                                                              \
  void* operator new[](std::size_t size) {                                                       \
    ::telemand::test::detail::count_allocation(size);                                            \
    return ::telemand::test::detail::new_or_throw(size);                                         \
  }                                                                                              \
  void* operator new(std::size_t size, const std::nothrow_t&) noexcept {                         \
    ::telemand::test::detail::count_allocation(size);                                            \
    try { return ::telemand::test::detail::new_or_throw(size); } catch (...) { return nullptr; } \
  }                                                                                              \
  void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {                       \
    ::telemand::test::detail::count_allocation(size);                                            \
    try { return ::telemand::test::detail::new_or_throw(size); } catch (...) { return nullptr; } \
  }                                                                                              \
  void* operator new(std::size_t size, std::align_val_t al) {                                    \
    ::telemand::test::detail::count_allocation(size);                                            \
    return ::telemand::test::detail::aligned_new_or_throw(size, al);                             \
  }                                                                                              \
  void* operator new[](std::size_t size, std::align_val_t al) {                                  \
    ::telemand::test::detail::count_allocation(size);                                            \
    return ::telemand::test::detail::aligned_new_or_throw(size, al);                             \
  }                                                                                              \
  void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {    \
    ::telemand::test::detail::count_allocation(size);                                            \
    try { return ::telemand::test::detail::aligned_new_or_throw(size, al); }                     \
    catch (...) { return nullptr; }                                                              \
  }                                                                                              \
  void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {  \
    ::telemand::test::detail::count_allocation(size);                                            \
    try { return ::telemand::test::detail::aligned_new_or_throw(size, al); }                     \
    catch (...) { return nullptr; }                                                              \
  }                                                                                              \
  void operator delete(void* p) noexcept {                                                       \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete[](void* p) noexcept {                                                     \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete(void* p, const std::nothrow_t&) noexcept {                                \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete[](void* p, const std::nothrow_t&) noexcept {                              \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete(void* p, std::size_t) noexcept {                                          \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete[](void* p, std::size_t) noexcept {                                        \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete(void* p, std::align_val_t) noexcept {                                     \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete[](void* p, std::align_val_t) noexcept {                                   \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete(void* p, std::size_t, std::align_val_t) noexcept {                        \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {                      \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {              \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }                                                                                              \
  void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {            \
    ::telemand::test::detail::count_deallocation(p); __libc_free(p);                             \
  }
// clang-format on
