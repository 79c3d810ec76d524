// Rate limit of telemandctl requests (docs/config.md `requests`): a token bucket on the daemon's
// run clock. Non-realtime (the supervision loop); noexcept and allocation-free all the same.
#pragma once

#include <cmath>
#include <cstdint>

namespace telemand::daemon {

/// Holds up to `burst` tokens, starts full and gains `rate_per_s` tokens per second of the run
/// clock; each handled request takes one. A request that finds less than one token is dropped.
class RequestLimiter {
 public:
  RequestLimiter() = default;
  RequestLimiter(double rate_per_s, std::uint32_t burst) noexcept
      : rate_per_s_(rate_per_s), full_(std::uint64_t{burst} * kUnit), tokens_(full_) {}

  /// True (one token taken) when the request at now_ns may be handled. An earlier now_ns than
  /// the last one adds no tokens.
  bool take(std::uint64_t now_ns) noexcept {
    if (started_ && now_ns > last_ns_) {
      // Whole-number rates refill exactly (20/s: 0.02 tokens per ms).
      const double gained = rate_per_s_ * static_cast<double>(now_ns - last_ns_);
      const double room = static_cast<double>(full_ - tokens_);
      tokens_ = gained >= room ? full_ : tokens_ + static_cast<std::uint64_t>(std::llround(gained));
    }
    if (!started_ || now_ns > last_ns_) last_ns_ = now_ns;
    started_ = true;
    if (tokens_ < kUnit) return false;
    tokens_ -= kUnit;
    return true;
  }

 private:
  // One token; the bucket counts in 1e-9 tokens, so rate_per_s_ is also the refill in units per ns.
  static constexpr std::uint64_t kUnit = 1'000'000'000;
  double rate_per_s_ = 20.0;
  std::uint64_t full_ = 40 * kUnit;
  std::uint64_t tokens_ = 40 * kUnit;
  std::uint64_t last_ns_ = 0;
  bool started_ = false;
};

}  // namespace telemand::daemon
