// Single-writer, single-reader triple buffer: hands the newest value of T from one thread to
// another, wait-free on both sides. Neither side ever waits for the other, even when the other
// is preempted in the middle of a copy (a seqlock reader would spin then, which under SCHED_FIFO
// on a shared core is a priority inversion), and nothing allocates.
//
// Three preallocated slots: the writer owns one ("back"), the reader one ("front"), the third
// ("middle") is handed over by a single atomic exchange of its index, with kFresh set while it
// holds a value the reader has not taken. The reader therefore reads a slot nobody writes, and a
// value is never seen half written. A value that is never taken is replaced by the next one (only
// the newest matters).
//
// Uses: the sim_ode backend's device hand-over between the simulation thread and each arm thread
// (plugins/sim_ode/src/sim_backend.hpp), and rt::ParamMailbox (parameter sets posted by the
// reload thread, taken by an arm thread at a cycle boundary).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <utility>

namespace telemand::rt {

template <class T>
class TripleBuffer {
 public:
  /// Setup: every slot starts as `initial` (what the reader sees before the first store).
  explicit TripleBuffer(const T& initial = T{}) : slots_{initial, initial, initial} {}
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  /// Writer (one thread at a time): copies `value` into the writer's slot and publishes it.
  /// Wait-free; realtime context when copying T is.
  void store(const T& value) noexcept(noexcept(std::declval<T&>() = value)) {
    slots_[back_] = value;
    publish();
  }
  /// Writer: writes the value in place (write(T&)), then publishes it. The slot holds an older
  /// value (not necessarily the latest stored): write every field.
  template <class Write>
  void store_with(Write&& write) {
    write(slots_[back_]);
    publish();
  }
  /// Number of stores so far (any thread; relaxed: for "was it ever written" and counts).
  std::uint64_t stores() const noexcept { return stores_.load(std::memory_order_relaxed); }

  /// Reader (one thread). The newest value if one was stored since the last take(), else nullptr.
  /// The pointer stays valid and unchanged until the next take(). Realtime context: wait-free,
  /// no allocation, no system call.
  const T* take() noexcept {
    // Only the reader clears kFresh, so a fresh middle seen here stays fresh until the exchange.
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return nullptr;
    // SYNC POINT (acquire): pairs with the writer's release in publish(): the slot's contents are
    // visible. (release): pairs with the writer's acquire in publish(): our reads of the old front
    // slot happen before the writer reuses it.
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = static_cast<std::uint8_t>(prev & kIndex);
    return &slots_[front_];
  }
  /// Reader: the value taken last (the initial one before any take). Realtime context.
  const T& current() const noexcept { return slots_[front_]; }
  /// Reader: the latest stored value (the initial one before any store), taking it when fresh.
  /// Always succeeds; returns true for symmetry with fallible sources. Realtime context.
  bool load(T& out) noexcept(noexcept(out = std::declval<const T&>())) {
    take();
    out = current();
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;

  void publish() noexcept {
    // SYNC POINT (release): pairs with the reader's acquire in take(): the writes into
    // slots_[back_] happen before the reader sees this index. (acquire): pairs with the reader's
    // release in take(), so the slot we get back (its old front, or the unread middle) is no
    // longer being read.
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = static_cast<std::uint8_t>(prev & kIndex);
    stores_.fetch_add(1, std::memory_order_relaxed);
  }

  std::array<T, 3> slots_;
  alignas(64) std::atomic<std::uint8_t> middle_{1};  // index of the hand-over slot | kFresh
  alignas(64) std::uint8_t back_ = 2;                // writer's slot
  std::atomic<std::uint64_t> stores_{0};
  alignas(64) std::uint8_t front_ = 0;  // reader's slot
};

}  // namespace telemand::rt
