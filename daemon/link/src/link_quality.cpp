#include "telemand/link/link_quality.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace telemand::daemon {

void ClockOffsetEstimator::add(std::uint64_t t1, std::uint64_t t2, std::uint64_t t3, std::uint64_t t4) noexcept {
  // Differences first, in signed 64-bit: the two clocks may be arbitrarily far apart.
  const auto d21 = static_cast<std::int64_t>(t2 - t1);
  const auto d34 = static_cast<std::int64_t>(t3 - t4);
  const auto d41 = static_cast<std::int64_t>(t4 - t1);
  const auto d32 = static_cast<std::int64_t>(t3 - t2);
  Sample s{};
  s.offset_ns = d21 / 2 + d34 / 2 + (d21 % 2 + d34 % 2) / 2;
  s.delay_ns = std::max<std::int64_t>(0, d41 - d32);
  samples_[next_] = s;
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
}

std::int64_t ClockOffsetEstimator::offset_ns() const noexcept {
  std::size_t best = 0;
  for (std::size_t i = 1; i < count_; ++i) {
    if (samples_[i].delay_ns < samples_[best].delay_ns) best = i;
  }
  return count_ ? samples_[best].offset_ns : 0;
}

std::uint64_t ClockOffsetEstimator::delay_ns() const noexcept {
  std::int64_t best = std::numeric_limits<std::int64_t>::max();
  for (std::size_t i = 0; i < count_; ++i) best = std::min(best, samples_[i].delay_ns);
  return count_ ? static_cast<std::uint64_t>(best) : 0;
}

RxTracker::Verdict RxTracker::on_sample(std::uint64_t session, std::uint64_t seq, std::uint64_t send_ns,
                                        std::uint64_t rx_ns, bool offset_valid, std::int64_t offset_ns) noexcept {
  if (!have_session_ || session != session_) {
    // A restarted peer is a new session whose sequence starts again at 1. Only adopt it once the
    // current session has gone quiet, so two writers cannot take turns moving an arm.
    if (have_session_ && last_accept_ns_ + session_timeout_ns_ > rx_ns) {
      ++fig_.foreign;
      return Verdict::kForeign;
    }
    have_session_ = true;
    session_ = session;
    newest_seq_ = seq - 1;  // this sample is the first of the session: no loss before it
    window_accepted_ = 0;
    window_lost_ = 0;
    window_stale_ = 0;
    window_invalid_ = 0;
    have_transit_ = false;
  }
  if (seq == newest_seq_) {
    ++fig_.duplicates;
    return Verdict::kDuplicate;
  }
  if (seq < newest_seq_) {
    ++fig_.out_of_order;
    return Verdict::kOutOfOrder;
  }
  // One-way latency = rx - (send converted to the own clock) = rx - send + offset(peer - own).
  const double latency_ns = static_cast<double>(static_cast<std::int64_t>(rx_ns - send_ns) + offset_ns);
  if (offset_valid && latency_ns > static_cast<double>(stale_ns_)) {
    // A stale sample still advances the sequence: an older one arriving later is out of order.
    fig_.lost += seq - newest_seq_ - 1;
    window_lost_ += seq - newest_seq_ - 1;
    newest_seq_ = seq;
    ++fig_.stale;
    ++window_stale_;
    return Verdict::kStale;
  }
  fig_.lost += seq - newest_seq_ - 1;
  window_lost_ += seq - newest_seq_ - 1;
  newest_seq_ = seq;
  ++fig_.received;
  ++window_accepted_;
  prev_accept_ns_ = last_accept_ns_;
  last_accept_ns_ = rx_ns;
  // RFC 3550 section 6.4.1: D = transit difference of consecutive packets, J += (|D| - J) / 16.
  const auto transit = static_cast<std::int64_t>(rx_ns - send_ns);
  if (have_transit_) {
    const double d = std::abs(static_cast<double>(transit - prev_transit_ns_));
    jitter_ns_ += (d - jitter_ns_) / 16.0;
  }
  prev_transit_ns_ = transit;
  have_transit_ = true;
  if (offset_valid && window_n_ < kMaxWindowSamples) window_latency_ms_[window_n_++] = latency_ns * 1e-6;
  return Verdict::kAccept;
}

void RxTracker::on_invalid() noexcept {
  if (fig_.received > 0) --fig_.received;
  if (window_accepted_ > 0) --window_accepted_;
  ++fig_.invalid;
  ++window_invalid_;
  last_accept_ns_ = prev_accept_ns_;
  // Its latency and jitter stay in the figures: the network did deliver it.
}

void RxTracker::close_window(std::uint64_t now_ns) noexcept {
  fig_.jitter_ms = jitter_ns_ * 1e-6;
  fig_.age_ms = have_session_ ? static_cast<double>(now_ns - std::min(now_ns, last_accept_ns_)) * 1e-6 : -1.0;
  const std::uint64_t expected = window_accepted_ + window_lost_ + window_stale_ + window_invalid_;
  // Samples dropped as stale or invalid count against the window too: they were not applied. Reordered and
  // duplicate arrivals are not in `expected`: a reordered sample's sequence number was already
  // counted as a gap (lost) when the newer one overtook it.
  fig_.loss_ratio =
      expected ? static_cast<double>(window_lost_ + window_stale_ + window_invalid_) / static_cast<double>(expected)
               : 0.0;
  fig_.window_samples = window_accepted_;
  if (window_n_ > 0) {
    double* b = window_latency_ms_.data();
    double* e = b + window_n_;
    double sum = 0.0;
    for (double* p = b; p != e; ++p) sum += *p;
    fig_.latency_mean_ms = sum / static_cast<double>(window_n_);
    auto quantile = [&](double q) {
      double* k = b + static_cast<std::ptrdiff_t>(std::min<double>(static_cast<double>(window_n_ - 1),
                                                                   std::floor(q * static_cast<double>(window_n_))));
      std::nth_element(b, k, e);
      return *k;
    };
    fig_.latency_p50_ms = quantile(0.5);
    fig_.latency_p99_ms = quantile(0.99);
    fig_.latency_max_ms = *std::max_element(b, e);
  }
  window_n_ = 0;
  window_accepted_ = 0;
  window_lost_ = 0;
  window_stale_ = 0;
  window_invalid_ = 0;
}

double ff_gain_factor(double x, double full_at, double min_at, double gain_min) noexcept {
  if (!std::isfinite(x)) return gain_min;
  if (x <= full_at) return 1.0;
  if (x >= min_at) return gain_min;
  const double t = (x - full_at) / (min_at - full_at);
  const double s = t * t * (3.0 - 2.0 * t);
  return 1.0 - (1.0 - gain_min) * s;
}

double ff_gain_target(const FfGainCurve& c, double round_trip_ms, double loss_ratio) noexcept {
  return ff_gain_factor(round_trip_ms, c.delay_full_ms, c.delay_min_ms, c.gain_min) *
         ff_gain_factor(loss_ratio, c.loss_full, c.loss_min, c.gain_min);
}

double ff_gain_step(const FfGainCurve& c, double gain, double target, double dt_s) noexcept {
  const double down = c.fall_s > 0 ? dt_s / c.fall_s : 1.0;
  const double up = c.rise_s > 0 ? dt_s / c.rise_s : 1.0;
  if (target < gain) return std::max(target, gain - down);
  return std::min(target, gain + up);
}

}  // namespace telemand::daemon
