// A wait-free mailbox handing whole parameter sets from a non-realtime producer to one realtime
// consumer (hot reload: the reload thread posts, the arm thread takes at a cycle boundary).
//
// Triple buffer: three preallocated slots; the producer owns one ("back"), the consumer one
// ("front"), the third ("middle") is handed over by a single atomic exchange of its index. The
// consumer therefore reads a slot nobody writes, and a set is never seen half written: no copy
// under a lock, no retry loop, no allocation. A post that is never taken is replaced by the next
// one (only the newest set matters).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace telemand::rt {

template <class T>
class ParamMailbox {
 public:
  /// Setup: every slot starts as `initial` (current() returns it until the first take()).
  explicit ParamMailbox(const T& initial = T{}) : slots_{initial, initial, initial} {}
  ParamMailbox(const ParamMailbox&) = delete;
  ParamMailbox& operator=(const ParamMailbox&) = delete;

  /// Producer (one thread at a time; not realtime): copies `value` into the producer's slot and
  /// publishes it. Wait-free; never blocks the consumer.
  void post(const T& value) {
    slots_[back_] = value;
    publish();
  }
  /// Producer: writes the set in place (write(T&)), then publishes it. The slot holds an older set
  /// (not necessarily the latest posted): write every field.
  template <class Write>
  void post_with(Write&& write) {
    write(slots_[back_]);
    publish();
  }
  /// Number of posts so far (producer side).
  std::uint64_t posted() const noexcept { return posted_; }

  /// Consumer (one thread). The newest set if one was posted since the last take(), else nullptr.
  /// The pointer stays valid and unchanged until the next take(). Realtime context: wait-free,
  /// no allocation, no syscall.
  const T* take() noexcept {
    // Only the consumer clears kFresh, so a fresh middle seen here stays fresh until the exchange.
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return nullptr;
    // SYNC POINT (acquire): pairs with the producer's release in publish(): the slot's contents
    // are visible. (release): our reads of the old front slot happen before the producer reuses it.
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = static_cast<std::uint8_t>(prev & kIndex);
    return &slots_[front_];
  }
  /// Consumer: the set taken last (the initial one before any take). Realtime context.
  const T& current() const noexcept { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;

  void publish() noexcept {
    // SYNC POINT (release): the writes into slots_[back_] happen before a consumer's acquire of
    // this index. (acquire): pairs with the consumer's release, so the slot we get back (its old
    // front, or the unread middle) is no longer being read.
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = static_cast<std::uint8_t>(prev & kIndex);
    ++posted_;
  }

  std::array<T, 3> slots_;
  alignas(64) std::atomic<std::uint8_t> middle_{1};  // index of the hand-over slot | kFresh
  alignas(64) std::uint8_t back_ = 2;                // producer's slot
  std::uint64_t posted_ = 0;
  alignas(64) std::uint8_t front_ = 0;               // consumer's slot
};

}  // namespace telemand::rt
