// udp_impair's impairment model, without sockets or clocks (times are passed in, so tests run it
// on fake time): one Direction per flow of datagrams (a --map, or one way of a --relay) decides for
// each datagram, in arrival order, whether it is lost and when it (and a duplicate) is released;
// the ReleaseQueue holds datagrams until their release time.
//
// Rules (docs/link.md "Testing", tools/udp_impair/udp_impair.cpp):
//   - every datagram takes exactly four draws of the direction's generator (loss, jitter, reorder,
//     duplicate), whatever the outcome, so the k-th datagram's fate depends only on the seed and k
//     (not on arrival times, other flows, or the other probabilities: a datagram lost at loss P is
//     also lost at any loss > P);
//   - delay: release = max(arrival + delay + U[0, jitter), previous release of the direction): the
//     order is kept (a queue), and no datagram leaves before arrival + delay;
//   - reorder: with probability `reorder` the release is pushed a further `reorder_ms` (after the
//     order rule), so the next datagrams overtake it; the direction's order point does not move;
//   - duplicate: with probability `duplicate` a copy leaves 0.1 ms after the original.
#pragma once

#include <cstdint>
#include <functional>
#include <queue>
#include <random>
#include <utility>
#include <vector>

namespace telemand::udp_impair {

struct Params {
  double delay_ms = 0;
  double jitter_ms = 0;
  double loss = 0;
  double reorder = 0;
  double reorder_ms = 2.0;
  double duplicate = 0;
};

/// The generator seed of flow `index` (the index-th --map, or 2 r / 2 r + 1 for the two ways of
/// the r-th --relay) under --seed `seed`: splitmix64, so neighbouring flows are uncorrelated.
inline std::uint64_t flow_seed(std::uint64_t seed, std::uint64_t index) noexcept {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (index + 1);
  z = (z ^ (z >> 30U)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27U)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31U);
}

struct Verdict {
  bool lost = false;
  bool reordered = false;
  int copies = 0;                        // 0 (lost), 1, or 2 (duplicated)
  std::uint64_t release_ns[2] = {0, 0};  // of each copy
};

class Direction {
 public:
  Direction(const Params& params, std::uint64_t seed) : params_(params), rng_(seed) {}

  /// The fate of the next datagram, arriving at now_ns.
  Verdict admit(std::uint64_t now_ns) {
    const double u_loss = u01_(rng_);
    const double u_jitter = u01_(rng_);
    const double u_reorder = u01_(rng_);
    const double u_dup = u01_(rng_);
    Verdict v;
    if (u_loss < params_.loss) {
      v.lost = true;
      return v;
    }
    const auto delay_ns = static_cast<std::uint64_t>((params_.delay_ms + params_.jitter_ms * u_jitter) * 1e6);
    std::uint64_t release = std::max(now_ns + delay_ns, last_release_ns_);
    last_release_ns_ = release;
    if (u_reorder < params_.reorder) {
      release += static_cast<std::uint64_t>(params_.reorder_ms * 1e6);
      v.reordered = true;
    }
    v.copies = 1;
    v.release_ns[0] = release;
    if (u_dup < params_.duplicate) {
      v.copies = 2;
      v.release_ns[1] = release + kDuplicateGapNs;
    }
    return v;
  }

  static constexpr std::uint64_t kDuplicateGapNs = 100'000;

 private:
  Params params_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> u01_{0.0, 1.0};
  std::uint64_t last_release_ns_ = 0;
};

/// Datagrams waiting for their release time; equal release times leave in push order.
template <typename Payload>
class ReleaseQueue {
 public:
  void push(std::uint64_t release_ns, Payload payload) { heap_.push(Item{release_ns, order_++, std::move(payload)}); }
  bool empty() const noexcept { return heap_.empty(); }
  std::size_t size() const noexcept { return heap_.size(); }
  /// Release time of the next datagram (the queue must not be empty).
  std::uint64_t next_release_ns() const { return heap_.top().release_ns; }
  /// Calls fn(release_ns, payload) for every datagram due at now_ns, in release order.
  template <typename Fn>
  std::size_t pop_due(std::uint64_t now_ns, Fn&& fn) {
    std::size_t n = 0;
    while (!heap_.empty() && heap_.top().release_ns <= now_ns) {
      Item item =
          std::move(const_cast<Item&>(heap_.top()));  // NOLINT(cppcoreguidelines-pro-type-const-cast): popped next
      heap_.pop();
      fn(item.release_ns, item.payload);
      ++n;
    }
    return n;
  }

 private:
  struct Item {
    std::uint64_t release_ns;
    std::uint64_t order;
    Payload payload;
    bool operator>(const Item& o) const {
      return release_ns != o.release_ns ? release_ns > o.release_ns : order > o.order;
    }
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap_;
  std::uint64_t order_ = 0;
};

}  // namespace telemand::udp_impair
