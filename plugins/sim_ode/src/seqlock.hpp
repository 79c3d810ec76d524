// Single-writer sequence lock for one trivially copyable value: the simulation thread publishes
// arm states while arm threads read them, and arm threads publish commands the simulation reads.
// Lock-free for both sides; the payload is copied word by word through relaxed atomics so the
// concurrent copy is not a data race (Boehm, "Can seqlocks get along with programming language
// memory models?", 2012).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace telemand::sim_ode {

template <typename T>
class SeqLock {
  static_assert(std::is_trivially_copyable_v<T>);
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;

 public:
  SeqLock() noexcept {
    T zero{};
    store(zero);
  }

  /// Writer side (one thread only). Realtime context.
  void store(const T& value) noexcept {
    std::uint64_t words[kWords] = {};
    std::memcpy(words, &value, sizeof(T));
    const std::uint32_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);  // odd: write in progress
    // Orders the odd sequence before the payload stores (pairs with the reader's acquire fence).
    std::atomic_thread_fence(std::memory_order_release);
    for (std::size_t i = 0; i < kWords; ++i) data_[i].store(words[i], std::memory_order_relaxed);
    // Release: payload stores happen-before a reader that acquires the even sequence.
    seq_.store(s + 2, std::memory_order_release);
  }

  /// Reader side (any thread). Returns false when a consistent copy could not be taken within
  /// `max_tries` attempts (the writer kept writing); `out` is then unchanged. Realtime context.
  bool load(T& out, int max_tries = 64) const noexcept {
    std::uint64_t words[kWords];
    for (int attempt = 0; attempt < max_tries; ++attempt) {
      // Acquire: pairs with the writer's final release store.
      const std::uint32_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 & 1u) continue;
      for (std::size_t i = 0; i < kWords; ++i) words[i] = data_[i].load(std::memory_order_relaxed);
      // Keeps the payload loads before the re-check (pairs with the writer's release fence).
      std::atomic_thread_fence(std::memory_order_acquire);
      if (seq_.load(std::memory_order_relaxed) == s1) {
        std::memcpy(&out, words, sizeof(T));
        return true;
      }
    }
    return false;
  }

  /// Number of completed stores. Realtime context.
  std::uint32_t version() const noexcept { return seq_.load(std::memory_order_acquire) / 2; }

 private:
  alignas(64) std::atomic<std::uint32_t> seq_{0};
  std::atomic<std::uint64_t> data_[kWords];
};

}  // namespace telemand::sim_ode
