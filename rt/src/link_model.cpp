// The link model (rt/include/telemand/rt/link_model.hpp states the rules).
#include "telemand/rt/link_model.hpp"

#include <cmath>

namespace telemand::rt {

namespace {

constexpr double kNsPerMs = 1e6;

std::uint64_t ms_to_ns(double ms) noexcept {
  return ms > 0 ? static_cast<std::uint64_t>(ms * kNsPerMs) : 0;
}

bool in(double v, double lo, double hi) noexcept {
  return std::isfinite(v) && v >= lo && v <= hi;
}

}  // namespace

std::uint64_t LinkParams::max_hold_ns() const noexcept {
  const double outlier = outlier_probability > 0 ? outlier_max_ms : 0.0;
  const double reorder_hold = reorder > 0 ? reorder_ms : 0.0;
  return ms_to_ns(delay_ms + jitter_ms + outlier + reorder_hold) + (duplicate > 0 ? LinkDirection::kDuplicateGapNs : 0);
}

LinkParams::Problem LinkParams::check() const noexcept {
  const struct {
    const char* key;
    double value, lo, hi;
    const char* expected;
  } fields[] = {
      {"delay_ms", delay_ms, 0, kMaxDelayMs, "ms in [0, 5000]"},
      {"jitter_ms", jitter_ms, 0, kMaxJitterMs, "ms in [0, 1000]"},
      {"loss", loss, 0, 1, "a probability in [0, 1]"},
      {"reorder", reorder, 0, 1, "a probability in [0, 1]"},
      {"reorder_ms", reorder_ms, 0, kMaxReorderMs, "ms in [0, 1000]"},
      {"duplicate", duplicate, 0, 1, "a probability in [0, 1]"},
      {"burst.mean_ms", burst_mean_ms, 0, kMaxBurstMeanMs, "ms in [0, 60000]"},
      {"burst.fraction", burst_fraction, 0, kMaxBurstFraction, "a fraction in [0, 0.99]"},
      {"burst.loss", burst_loss, 0, 1, "a probability in [0, 1]"},
      {"outliers.probability", outlier_probability, 0, 1, "a probability in [0, 1]"},
      {"outliers.min_ms", outlier_min_ms, 0, kMaxOutlierMs, "ms in [0, 5000]"},
      {"outliers.max_ms", outlier_max_ms, 0, kMaxOutlierMs, "ms in [0, 5000]"},
      {"record_interval_ms", record_interval_ms, 1e-6, 1e6, "ms in [0.000001, 1000000]"},
  };
  for (const auto& f : fields) {
    if (!in(f.value, f.lo, f.hi)) return Problem{f.key, f.expected, f.value};
  }
  if (outlier_min_ms > outlier_max_ms) return Problem{"outliers.max_ms", "at least outliers.min_ms", outlier_max_ms};
  return Problem{};
}

BurstChain burst_chain(const LinkParams& p) noexcept {
  BurstChain c;
  if (!(p.burst_mean_ms > 0) || !(p.burst_fraction > 0)) return BurstChain{0.0, 1.0};
  c.r = std::clamp(p.record_interval_ms / p.burst_mean_ms, 0.0, 1.0);
  const double f = std::min(p.burst_fraction, LinkParams::kMaxBurstFraction);
  c.p = std::clamp(c.r * f / (1.0 - f), 0.0, 1.0);
  return c;
}

std::uint64_t flow_seed(std::uint64_t seed, std::uint64_t index) noexcept {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (index + 1);
  z = (z ^ (z >> 30U)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27U)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31U);
}

LinkDirection::LinkDirection(const LinkParams& params, std::uint64_t seed) noexcept
    : params_(params), chain_(burst_chain(params)), rng_(seed) {}

LinkVerdict LinkDirection::admit(std::uint64_t arrival_ns) noexcept TELEMAND_NONBLOCKING {
  // Seven draws, always, in this order (the header's first rule).
  const double u_burst = rng_.u01();
  const double u_loss = rng_.u01();
  const double u_jitter = rng_.u01();
  const double u_outlier = rng_.u01();
  const double u_outlier_size = rng_.u01();
  const double u_reorder = rng_.u01();
  const double u_dup = rng_.u01();
  ++counts_.arrived;
  bad_ = bad_ ? !(u_burst < chain_.r) : u_burst < chain_.p;
  LinkVerdict v;
  v.in_burst = bad_;
  if (u_loss < (bad_ ? params_.burst_loss : params_.loss)) {
    v.lost = true;
    ++counts_.lost;
    if (bad_) ++counts_.burst_lost;
    return v;
  }
  double delay_ms = params_.delay_ms + params_.jitter_ms * u_jitter;
  if (u_outlier < params_.outlier_probability) {
    v.outlier = true;
    ++counts_.outliers;
    delay_ms += params_.outlier_min_ms + (params_.outlier_max_ms - params_.outlier_min_ms) * u_outlier_size;
  }
  std::uint64_t release = std::max(arrival_ns + ms_to_ns(delay_ms), last_release_ns_);
  last_release_ns_ = release;
  if (u_reorder < params_.reorder) {
    release += ms_to_ns(params_.reorder_ms);
    v.reordered = true;
    ++counts_.reordered;
  }
  v.copies = 1;
  v.release_ns[0] = release;
  if (u_dup < params_.duplicate) {
    v.copies = 2;
    v.release_ns[1] = release + kDuplicateGapNs;
    ++counts_.duplicated;
  }
  return v;
}

std::size_t link_queue_capacity(const LinkParams& params, std::uint64_t period_ns) noexcept {
  const std::uint64_t period = std::max<std::uint64_t>(period_ns, 1);
  const std::uint64_t records = params.max_hold_ns() / period + 2;
  return static_cast<std::size_t>(records * (params.duplicate > 0 ? 2 : 1) + 16);
}

}  // namespace telemand::rt
