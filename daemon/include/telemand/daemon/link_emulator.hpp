// One direction of the single process's link emulation (config `emulation`, docs/config.md;
// the model: rt/include/telemand/rt/link_model.hpp): the receiving arm pushes each new record of
// its partner's ring (arrival time: the record's stamp, the sender's cycle time) and takes, each
// cycle, the newest record that the model has released by then. Out of order (reordering) or
// duplicated copies that come due after a newer record was handed over are discarded (counted as
// stale): the receiver always holds the newest record by sequence number. Storage is allocated by
// configure(); push and pop are realtime context. A full queue (records arriving faster than one
// per period, the only way to fill it when sized by rt::link_queue_capacity) refuses the new
// record, counted as queue_full, as a full network queue drops at its tail.
#pragma once

#include <cstdint>

#include "telemand/rt/link_model.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::daemon {

template <class Record>
class LinkEmulator {
 public:
  /// Setup: the direction's model and seed; the queue sized for one record per period_ns.
  /// Inactive parameters (rt::LinkParams::active false) keep no storage: records pass unchanged.
  void configure(const rt::LinkParams& params, std::uint64_t seed, std::uint64_t period_ns) {
    active_ = params.active();
    dir_ = rt::LinkDirection(params, seed);
    queue_.reserve(active_ ? rt::link_queue_capacity(params, period_ns) : 0);
    last_seq_ = 0;
  }
  bool active() const noexcept { return active_; }
  std::size_t capacity() const noexcept { return queue_.capacity(); }
  const rt::LinkCounts& counts() const noexcept { return dir_.counts(); }
  const rt::LinkParams& params() const noexcept { return dir_.params(); }

  /// Realtime context: a new record from the partner's ring enters the link.
  void push(const Record& r) noexcept TELEMAND_NONBLOCKING {
    const rt::LinkVerdict v = dir_.admit(r.stamp_ns);
    for (int c = 0; c < v.copies; ++c) {
      if (!queue_.push(v.release_ns[c], r)) ++dir_.counts().queue_full;
    }
  }
  /// Realtime context: the newest record released by now_ns and newer (by seq) than every record
  /// handed over before, into out; false when there is none.
  bool pop(std::uint64_t now_ns, Record& out) noexcept TELEMAND_NONBLOCKING {
    rt::LinkCounts& n = dir_.counts();
    bool found = false;
    std::uint64_t release_ns = 0;
    while (queue_.pop_due(now_ns, scratch_, release_ns)) {
      if (scratch_.seq <= last_seq_) {
        ++n.stale;
        continue;
      }
      if (found) ++n.superseded;
      out = scratch_;
      last_seq_ = scratch_.seq;
      found = true;
    }
    if (found) ++n.delivered;
    return found;
  }

 private:
  bool active_ = false;
  rt::LinkDirection dir_;
  rt::FixedReleaseQueue<Record> queue_;
  Record scratch_{};
  std::uint64_t last_seq_ = 0;
};

}  // namespace telemand::daemon
