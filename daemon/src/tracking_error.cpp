#include "telemand/daemon/tracking_error.hpp"

#include <algorithm>
#include <cmath>

namespace telemand::daemon {

void ErrorStats::record(double v) noexcept TELEMAND_NONBLOCKING {
  if (!std::isfinite(v)) return;
  const auto b = static_cast<std::size_t>(std::clamp(v / kBucket, 0.0, static_cast<double>(kBuckets)));
  ++counts[b];
  ++n;
  sum += v;
  max = std::max(max, v);
}

double ErrorStats::quantile(double q) const noexcept {
  if (n == 0) return 0.0;
  const auto target = static_cast<std::uint64_t>(std::ceil(std::clamp(q, 0.0, 1.0) * static_cast<double>(n)));
  std::uint64_t acc = 0;
  for (std::size_t b = 0; b < counts.size(); ++b) {
    acc += counts[b];
    if (acc >= std::max<std::uint64_t>(target, 1)) return std::min((static_cast<double>(b) + 1.0) * kBucket, max);
  }
  return max;
}

TrackingErrorSplit::TrackingErrorSplit(double dt_s) noexcept
    : hold_off_(dt_s > 0.0 ? std::clamp(static_cast<int>(std::lround(kHoldOffS / dt_s)), 0, kMaxHoldOffCycles) : 0) {}

void TrackingErrorSplit::judge(const Pending& p, std::int64_t c, PoseErrorStats& free,
                               PoseErrorStats& contact) const noexcept TELEMAND_NONBLOCKING {
  if (!p.tracking) return;
  // The latest over-threshold cycle is at most c + hold-off when c is judged: c is in contact iff
  // it is at least c - hold-off.
  PoseErrorStats& s = last_over_ >= c - hold_off_ ? contact : free;
  s.translation_mm.record(p.translation_mm);
  s.rotation_deg.record(p.rotation_deg);
}

void TrackingErrorSplit::record(bool tracking, double translation_mm, double rotation_deg,
                                double force_N) noexcept TELEMAND_NONBLOCKING {
  const std::int64_t c = cycle_++;
  if (force_N > kContactForceN) last_over_ = c;  // NaN compares false: not a contact
  const auto slots = static_cast<std::int64_t>(hold_off_) + 1;
  pending_[static_cast<std::size_t>(c % slots)] = Pending{tracking, translation_mm, rotation_deg};
  if (tracking) {
    all_.translation_mm.record(translation_mm);
    all_.rotation_deg.record(rotation_deg);
  }
  // Cycle c - hold-off now has the forces of its whole window.
  const std::int64_t due = c - hold_off_;
  if (due >= 0) judge(pending_[static_cast<std::size_t>(due % slots)], due, free_, contact_);
}

TrackingErrorSplit::Totals TrackingErrorSplit::totals() const {
  Totals t{all_, free_, contact_};
  const auto slots = static_cast<std::int64_t>(hold_off_) + 1;
  for (std::int64_t c = std::max<std::int64_t>(0, cycle_ - hold_off_); c < cycle_; ++c) {
    judge(pending_[static_cast<std::size_t>(c % slots)], c, t.free, t.contact);
  }
  return t;
}

}  // namespace telemand::daemon
