// Markers for realtime-context functions, checked by clang's RealtimeSanitizer (RTSan).
//
// TELEMAND_NONBLOCKING expands to [[clang::nonblocking]] only when the translation unit is
// compiled by clang with -fsanitize=realtime (the tests/rtsan build). RTSan then aborts the
// process on any malloc, lock, blocking syscall or throw inside the dynamic extent of such a
// function. In every other build (g++, clang without the sanitizer) the macros are empty, so
// marking a function costs nothing.
//
// Placement: like noexcept, after the parameter list: `void cycle(const CycleInfo&) noexcept
// TELEMAND_NONBLOCKING;` or on a lambda: `[&]() noexcept TELEMAND_NONBLOCKING { ... }`.
#pragma once

#if defined(__clang__) && defined(__has_feature)
#if __has_feature(realtime_sanitizer)
#define TELEMAND_HAS_RTSAN 1
#endif
#endif

#if defined(TELEMAND_HAS_RTSAN)
#include <sanitizer/rtsan_interface.h>
#define TELEMAND_NONBLOCKING [[clang::nonblocking]]
// Marks a function that must never be reached from realtime context (RTSan reports the call).
#define TELEMAND_BLOCKING [[clang::blocking]]
#define TELEMAND_RTSAN_CONCAT_INNER_(a, b) a##b
#define TELEMAND_RTSAN_CONCAT_(a, b) TELEMAND_RTSAN_CONCAT_INNER_(a, b)
// Suspends RTSan reporting until the end of the enclosing scope. Only for code that is known to
// be non-realtime-safe on purpose and runs outside the steady-state cycle (e.g. a fault path
// that logs once before the arm goes to its safe state); every use needs a why-comment.
#define TELEMAND_BLOCKING_OK() \
  ::__rtsan::ScopedDisabler TELEMAND_RTSAN_CONCAT_(telemand_rtsan_disabler_, __LINE__) {}
#else
#define TELEMAND_NONBLOCKING
#define TELEMAND_BLOCKING
#define TELEMAND_BLOCKING_OK() static_cast<void>(0)
#endif
