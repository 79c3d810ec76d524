// Fixed-capacity FIFO of received ring records for the single process's link emulation delay
// (config `emulation`): a record is handed on once its stamp is delay_ns old. Storage is allocated
// at setup (reserve); push and pop_due are realtime context.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "telemand/shm/realtime.hpp"

namespace telemand::daemon {

template <class Record>
struct DelayLine {
  std::vector<Record> slots;
  std::size_t head = 0, size = 0;
  /// Setup: one record per cycle arrives; twice the delay in cycles plus slack covers late cycles.
  /// No storage (and no delay) for delay_ns 0.
  void reserve(std::uint64_t delay_ns, std::uint64_t period_ns) {
    slots.assign(delay_ns > 0 ? static_cast<std::size_t>(2 * delay_ns / std::max<std::uint64_t>(period_ns, 1) + 16) : 0,
                 Record{});
    head = size = 0;
  }
  /// Realtime context: appends (dropping the oldest when full).
  void push(const Record& r) noexcept TELEMAND_NONBLOCKING {
    if (slots.empty()) return;
    if (size == slots.size()) {
      head = (head + 1) % slots.size();
      --size;
    }
    slots[(head + size) % slots.size()] = r;
    ++size;
  }
  /// Realtime context: the newest record with stamp_ns + delay_ns <= now_ns, if any (older ones
  /// are discarded).
  bool pop_due(std::uint64_t now_ns, std::uint64_t delay_ns, Record& out) noexcept TELEMAND_NONBLOCKING {
    bool found = false;
    while (size > 0 && slots[head].stamp_ns + delay_ns <= now_ns) {
      out = slots[head];
      found = true;
      head = (head + 1) % slots.size();
      --size;
    }
    return found;
  }
};

}  // namespace telemand::daemon
