// A wait-free mailbox handing whole parameter sets from a non-realtime producer to one realtime
// consumer (hot reload: the reload thread posts, the arm thread takes at a cycle boundary).
//
// An rt::TripleBuffer (telemand/rt/triple_buffer.hpp): the consumer reads a slot nobody writes,
// and a set is never seen half written: no copy under a lock, no retry loop, no allocation. A
// post that is never taken is replaced by the next one (only the newest set matters).
#pragma once

#include <cstdint>
#include <utility>

#include "telemand/rt/triple_buffer.hpp"

namespace telemand::rt {

template <class T>
class ParamMailbox {
 public:
  /// Setup: every slot starts as `initial` (current() returns it until the first take()).
  explicit ParamMailbox(const T& initial = T{}) : buffer_(initial) {}
  ParamMailbox(const ParamMailbox&) = delete;
  ParamMailbox& operator=(const ParamMailbox&) = delete;

  /// Producer (one thread at a time; not realtime): copies `value` into the producer's slot and
  /// publishes it. Wait-free; never blocks the consumer.
  void post(const T& value) { buffer_.store(value); }
  /// Producer: writes the set in place (write(T&)), then publishes it. The slot holds an older set
  /// (not necessarily the latest posted): write every field.
  template <class Write>
  void post_with(Write&& write) {
    buffer_.store_with(std::forward<Write>(write));
  }
  /// Number of posts so far (producer side).
  std::uint64_t posted() const noexcept { return buffer_.stores(); }

  /// Consumer (one thread). The newest set if one was posted since the last take(), else nullptr.
  /// The pointer stays valid and unchanged until the next take(). Realtime context: wait-free,
  /// no allocation, no syscall.
  const T* take() noexcept { return buffer_.take(); }
  /// Consumer: the set taken last (the initial one before any take). Realtime context.
  const T& current() const noexcept { return buffer_.current(); }

 private:
  TripleBuffer<T> buffer_;
};

}  // namespace telemand::rt
