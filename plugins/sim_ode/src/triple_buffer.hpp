// Single-writer, single-reader triple buffer for one trivially copyable value: the simulation
// thread publishes an arm's states to that arm's thread, and the arm thread publishes its
// commands to the simulation. Wait-free on both sides: neither ever waits for the other, even
// when the other is preempted in the middle of a copy (a seqlock reader would spin then, which
// under SCHED_FIFO on a shared core is a priority inversion).
//
// Three slots: the writer fills its private back slot and swaps it with the shared middle slot
// (marking it fresh); the reader, when the middle slot is fresh, swaps it with its private front
// slot. Exactly one writer thread and one reader thread per buffer (the ABI's "the arm thread
// that owns the device" rule).
#pragma once

#include <atomic>
#include <cstdint>
#include <type_traits>

namespace telemand::sim_ode {

template <typename T>
class TripleBuffer {
  static_assert(std::is_trivially_copyable_v<T>);
  static constexpr std::uint32_t kFresh = 4;  // bit set in middle_ when it holds an unread value

 public:
  TripleBuffer() noexcept : slots_{} {}

  /// Writer side. Realtime context.
  void store(const T& value) noexcept {
    slots_[back_] = value;
    // acq_rel: release publishes the slot contents to the reader's acquire exchange; acquire
    // makes the reader's last use of the slot we get back happen before we overwrite it.
    const std::uint32_t previous = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
    back_ = previous & 3u;
    count_.fetch_add(1, std::memory_order_relaxed);
  }

  /// Reader side: the latest stored value (the initial zero value before any store). Always
  /// succeeds; returns true for symmetry with fallible sources. Realtime context.
  bool load(T& out) noexcept {
    if (middle_.load(std::memory_order_relaxed) & kFresh) {
      // acq_rel: acquire pairs with the writer's release; release hands our old front slot back.
      const std::uint32_t previous = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = previous & 3u;
    }
    out = slots_[front_];
    return true;
  }

  /// Number of stores so far (any thread; relaxed, for "was it ever written").
  std::uint32_t stores() const noexcept { return count_.load(std::memory_order_relaxed); }

 private:
  T slots_[3];
  std::uint32_t front_ = 0;                // reader's slot
  alignas(64) std::uint32_t back_ = 2;     // writer's slot
  alignas(64) std::atomic<std::uint32_t> middle_{1};
  std::atomic<std::uint32_t> count_{0};
};

}  // namespace telemand::sim_ode
