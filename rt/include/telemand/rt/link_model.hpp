// The link model: a deterministic, seeded model of one direction of a real network link (delay,
// jitter, loss, loss bursts, delay outliers, reordering, duplicates), without sockets or clocks
// (arrival times are passed in). One model for both users: the single process's link emulation
// (config `emulation`, daemon/include/telemand/daemon/link_emulator.hpp, in the arm cycles) and
// the userspace UDP proxy tools/udp_impair (the same parameters on its command line). docs/link.md
// "Link model" states the rules; tests/rt/test_link_model.cpp checks them.
//
// Rules, per record (datagram) in arrival order, for LinkDirection::admit(arrival_ns):
//   - every record takes exactly seven draws of the direction's generator (burst, loss, jitter,
//     outlier, outlier size, reorder, duplicate), whatever its fate, so the k-th record's fate
//     depends only on the seed and k (not on arrival times or other directions), and a record
//     lost at loss P is also lost at any loss > P;
//   - loss bursts (Gilbert–Elliott): a two-state chain, good and bad, stepped once per record
//     before its loss draw (starting good): good -> bad with probability p, bad -> good with r.
//     In the bad state a record is lost with probability burst_loss, in the good one with `loss`.
//     Given as burst_mean_ms (mean time in the bad state) and burst_fraction (stationary share of
//     time in it) at record_interval_ms between records: r = interval / mean, p = r·f / (1 − f)
//     (both clamped to [0, 1]), so the mean burst is 1/r records and π_bad = p / (p + r) = f;
//   - delay: release = max(arrival + delay + U[0, jitter) + outlier, previous release of the
//     direction): the order is kept (a queue) and nothing leaves before arrival + delay;
//   - outliers: with probability outlier_probability a record's delay grows by
//     U[outlier_min_ms, outlier_max_ms] before the order rule: the link stalls and the records
//     behind it wait for it (released together, as a network queue behind a retransmission does);
//   - reorder: with probability `reorder` the release is pushed a further reorder_ms after the
//     order rule (the direction's order point does not move), so the next records overtake it;
//   - duplicate: with probability `duplicate` a copy leaves kDuplicateGapNs after the original.
// A lost record steps the burst chain like any other but does not move the order point.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// One direction's impairment. Field names follow the configuration keys (docs/config.md
/// `emulation.command` / `emulation.feedback`) and udp_impair's options (`--delay-ms`,
/// `--burst-mean-ms`, `--outliers-max-ms`, ...: the key path with '.' and '_' as '-').
struct LinkParams {
  double delay_ms = 0;   // constant part
  double jitter_ms = 0;  // uniform extra in [0, jitter_ms)
  double loss = 0;       // probability (good state of the burst chain)
  double reorder = 0;    // probability a record is held back reorder_ms
  double reorder_ms = 2.0;
  double duplicate = 0;       // probability of a second copy
  double burst_mean_ms = 0;   // mean time in the bad state; 0: no bursts
  double burst_fraction = 0;  // stationary share of time in the bad state, [0, 0.99]
  double burst_loss = 1.0;    // loss probability in the bad state
  double outlier_probability = 0;
  double outlier_min_ms = 0;
  double outlier_max_ms = 0;
  double record_interval_ms = 1.0;  // records' spacing the burst chain assumes (the arm period)

  /// Range limits (the configuration reader and udp_impair check against them).
  static constexpr double kMaxDelayMs = 5000.0;
  static constexpr double kMaxJitterMs = 1000.0;
  static constexpr double kMaxReorderMs = 1000.0;
  static constexpr double kMaxOutlierMs = 5000.0;
  static constexpr double kMaxBurstMeanMs = 60000.0;
  static constexpr double kMaxBurstFraction = 0.99;

  /// Any impairment at all (false: the link is ideal and the emulation stays off).
  bool active() const noexcept {
    return delay_ms > 0 || jitter_ms > 0 || loss > 0 || reorder > 0 || duplicate > 0 ||
           (burst_mean_ms > 0 && burst_fraction > 0) || outlier_probability > 0;
  }
  /// The longest a record can be held (delay + jitter + outlier + reorder + the duplicate's gap), ns.
  std::uint64_t max_hold_ns() const noexcept;
  /// The first field out of its range (or outlier_max_ms < outlier_min_ms): key is the
  /// configuration key ("loss", "burst.mean_ms"), nullptr when every field is good.
  struct Problem {
    const char* key = nullptr;
    const char* expected = "";
    double found = 0;
  };
  Problem check() const noexcept;
  bool operator==(const LinkParams&) const = default;
};

/// The Gilbert–Elliott chain's per-record probabilities of a LinkParams (good -> bad p, bad -> good r).
struct BurstChain {
  double p = 0, r = 1;
};
BurstChain burst_chain(const LinkParams& p) noexcept;

/// The generator seed of direction (flow) `index` under seed `seed`: splitmix64, so neighbouring
/// directions are uncorrelated. udp_impair: the index-th --map, or 2 i / 2 i + 1 for the two ways
/// of the i-th --relay; the emulation: 2 side + 0 for commands, 2 side + 1 for feedback (side
/// left 0, right 1), as a --relay per side would number them.
std::uint64_t flow_seed(std::uint64_t seed, std::uint64_t index) noexcept;

/// The fate of one record.
struct LinkVerdict {
  bool lost = false;
  bool in_burst = false;  // the burst chain was in its bad state for this record
  bool reordered = false;
  bool outlier = false;
  int copies = 0;                        // 0 (lost), 1, or 2 (duplicated)
  std::uint64_t release_ns[2] = {0, 0};  // of each copy
};

/// Per-direction counts (the run report's `emulation.<direction>`; udp_impair's totals).
struct LinkCounts {
  std::uint64_t arrived = 0;     // records admitted
  std::uint64_t lost = 0;        // lost (in a burst or not)
  std::uint64_t burst_lost = 0;  // of those, lost in the bad state
  std::uint64_t reordered = 0;
  std::uint64_t outliers = 0;
  std::uint64_t duplicated = 0;
  std::uint64_t queue_full = 0;  // copies refused by a full release queue
  std::uint64_t delivered = 0;   // records handed to the receiver
  std::uint64_t stale = 0;       // copies released after a newer record was handed over: discarded
  std::uint64_t superseded = 0;  // copies released in the same cycle as a newer one: discarded
};

/// splitmix64 generator: 8 bytes of state, no allocation, the same sequence on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) noexcept : s_(seed) {}
  std::uint64_t next() noexcept TELEMAND_NONBLOCKING {
    std::uint64_t z = (s_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30U)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27U)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31U);
  }
  /// Uniform in [0, 1) with 53 bits.
  double u01() noexcept TELEMAND_NONBLOCKING { return static_cast<double>(next() >> 11U) * 0x1.0p-53; }

 private:
  std::uint64_t s_;
};

/// One direction of a link: decides each record's fate in arrival order. Realtime context after
/// construction (admit allocates nothing, locks nothing).
class LinkDirection {
 public:
  LinkDirection() noexcept : LinkDirection(LinkParams{}, 0) {}
  LinkDirection(const LinkParams& params, std::uint64_t seed) noexcept;

  /// The fate of the next record, arriving at arrival_ns; counts it.
  LinkVerdict admit(std::uint64_t arrival_ns) noexcept TELEMAND_NONBLOCKING;

  const LinkParams& params() const noexcept { return params_; }
  const BurstChain& chain() const noexcept { return chain_; }
  LinkCounts& counts() noexcept { return counts_; }
  const LinkCounts& counts() const noexcept { return counts_; }

  static constexpr std::uint64_t kDuplicateGapNs = 100'000;

 private:
  LinkParams params_;
  BurstChain chain_;
  SplitMix64 rng_;
  bool bad_ = false;
  std::uint64_t last_release_ns_ = 0;
  LinkCounts counts_;
};

/// Fixed-capacity release queue for realtime context: a binary heap on (release time, push order)
/// over a pool of payloads, both allocated by reserve(). Equal release times leave in push order.
/// Full: push refuses the new payload (returns false; tail drop, as a full network queue).
template <typename Payload>
class FixedReleaseQueue {
 public:
  /// Setup: room for `capacity` payloads (allocates).
  void reserve(std::size_t capacity) {
    pool_.assign(capacity, Payload{});
    heap_.assign(capacity, Entry{});
    free_.resize(capacity);
    for (std::size_t i = 0; i < capacity; ++i) free_[i] = capacity - 1 - i;
    n_free_ = capacity;
    size_ = 0;
    order_ = 0;
  }
  std::size_t capacity() const noexcept { return pool_.size(); }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }

  bool push(std::uint64_t release_ns, const Payload& p) noexcept TELEMAND_NONBLOCKING {
    if (n_free_ == 0) return false;
    const std::size_t slot = free_[--n_free_];
    pool_[slot] = p;
    std::size_t i = size_++;
    const Entry e{release_ns, order_++, slot};
    while (i > 0) {
      const std::size_t parent = (i - 1) / 2;
      if (!before(e, heap_[parent])) break;
      heap_[i] = heap_[parent];
      i = parent;
    }
    heap_[i] = e;
    return true;
  }
  /// Release time of the next payload (the queue must not be empty).
  std::uint64_t next_release_ns() const noexcept { return heap_[0].release_ns; }
  /// The next payload due at now_ns into out (and its release time), if any.
  bool pop_due(std::uint64_t now_ns, Payload& out, std::uint64_t& release_ns) noexcept TELEMAND_NONBLOCKING {
    if (size_ == 0 || heap_[0].release_ns > now_ns) return false;
    const Entry top = heap_[0];
    out = pool_[top.slot];
    release_ns = top.release_ns;
    free_[n_free_++] = top.slot;
    const Entry last = heap_[--size_];
    std::size_t i = 0;
    for (;;) {
      const std::size_t l = 2 * i + 1;
      if (l >= size_) break;
      const std::size_t c = (l + 1 < size_ && before(heap_[l + 1], heap_[l])) ? l + 1 : l;
      if (!before(heap_[c], last)) break;
      heap_[i] = heap_[c];
      i = c;
    }
    if (size_ > 0) heap_[i] = last;
    return true;
  }

 private:
  struct Entry {
    std::uint64_t release_ns = 0, order = 0;
    std::size_t slot = 0;
  };
  static bool before(const Entry& a, const Entry& b) noexcept {
    return a.release_ns != b.release_ns ? a.release_ns < b.release_ns : a.order < b.order;
  }
  std::vector<Payload> pool_;
  std::vector<Entry> heap_;
  std::vector<std::size_t> free_;
  std::size_t n_free_ = 0, size_ = 0;
  std::uint64_t order_ = 0;
};

/// Capacity a receiver needs for one record per period_ns held up to params.max_hold_ns() (both
/// copies when duplicates are on), plus slack: a full queue then only happens when records come
/// faster than one per period.
std::size_t link_queue_capacity(const LinkParams& params, std::uint64_t period_ns) noexcept;

}  // namespace telemand::rt
