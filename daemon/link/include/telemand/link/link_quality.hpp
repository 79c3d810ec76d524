// Link-quality measurement of the split-deployment link (docs/link.md): clock-offset estimate
// (NTP-style, from the LinkStatus ping/pong), per-topic receive tracking (sequence, session,
// one-way latency, RFC 3550 jitter, loss, reordering, staleness) and the force-feedback gain curve.
// Pure code without DDS or threads, driven with explicit timestamps so it is testable by hand.
// The figures go into shm::LinkQuality records (shm/records.hpp, docs/shm.md "LinkQuality").
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "telemand/link/link_config.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

// The record these classes fill (shm/records.hpp), named here for the link code.
using shm::kLinkFlagOffsetValid;
using shm::kLinkFlagSecure;
using shm::kLinkFlagSideLeft;
using shm::kLinkFlagSideRight;
using shm::kLinkRing;
using shm::LinkQuality;
using shm::LinkRxFigures;
using shm::LinkState;

/// NTP-style clock offset: t1 own send, t2 peer receive, t3 peer send, t4 own receive;
/// offset = ((t2 - t1) + (t3 - t4)) / 2 (peer - own), delay = (t4 - t1) - (t3 - t2). Of the last
/// kWindow samples the one with the smallest delay wins (NTP's clock filter: queueing only adds).
class ClockOffsetEstimator {
 public:
  static constexpr std::size_t kWindow = 8;
  void add(std::uint64_t t1, std::uint64_t t2, std::uint64_t t3, std::uint64_t t4) noexcept;
  bool valid() const noexcept { return count_ > 0; }
  std::int64_t offset_ns() const noexcept;
  std::uint64_t delay_ns() const noexcept;
  void reset() noexcept {
    count_ = 0;
    next_ = 0;
  }

 private:
  struct Sample {
    std::int64_t offset_ns;
    std::int64_t delay_ns;
  };
  std::array<Sample, kWindow> samples_{};
  std::size_t count_ = 0, next_ = 0;
};

/// Receive tracking of one topic: decides whether a sample is applied and keeps the figures.
class RxTracker {
 public:
  enum class Verdict { kAccept, kOutOfOrder, kDuplicate, kStale, kForeign };
  static constexpr std::size_t kMaxWindowSamples = 4096;
  RxTracker(std::uint64_t stale_ns, std::uint64_t session_timeout_ns) noexcept
      : stale_ns_(stale_ns), session_timeout_ns_(session_timeout_ns) {}

  /// One received sample. offset_valid false: the age test is skipped (no clock relation yet).
  /// A new session is adopted once the current one has been silent for session_timeout_ns.
  Verdict on_sample(std::uint64_t session, std::uint64_t seq, std::uint64_t send_ns, std::uint64_t rx_ns,
                    bool offset_valid, std::int64_t offset_ns) noexcept;
  /// The sample just accepted failed the content checks and was not applied: counted as invalid
  /// instead of received, in the window's loss, and it does not count as a sign of life.
  void on_invalid() noexcept;
  /// Closes the statistics window at now_ns: fills latency mean/percentiles/max and loss ratio
  /// of the samples since the previous call.
  void close_window(std::uint64_t now_ns) noexcept;
  const LinkRxFigures& figures() const noexcept { return fig_; }
  std::uint64_t session() const noexcept { return session_; }
  std::uint64_t last_accept_ns() const noexcept { return last_accept_ns_; }
  bool has_accepted() const noexcept { return have_session_; }

 private:
  std::uint64_t stale_ns_, session_timeout_ns_;
  bool have_session_ = false;
  std::uint64_t session_ = 0, newest_seq_ = 0, last_accept_ns_ = 0;
  // RFC 3550: transit of the previous accepted sample, jitter estimate (ns, fractional)
  std::int64_t prev_transit_ns_ = 0;
  bool have_transit_ = false;
  double jitter_ns_ = 0.0;
  // window
  std::uint64_t window_accepted_ = 0, window_lost_ = 0, window_stale_ = 0, window_invalid_ = 0;
  std::uint64_t prev_accept_ns_ = 0;  // last_accept_ns_ before the latest accepted sample
  std::array<double, kMaxWindowSamples> window_latency_ms_{};
  std::size_t window_n_ = 0;
  LinkRxFigures fig_{};
};

/// s(x; a, b): 1 for x <= a, gain_min for x >= b, smoothstep (3t^2 - 2t^3) between.
double ff_gain_factor(double x, double full_at, double min_at, double gain_min) noexcept;
/// Target gain of the curve for a round trip (ms) and loss ratio (docs/link.md "Gain curve").
double ff_gain_target(const FfGainCurve& curve, double round_trip_ms, double loss_ratio) noexcept;
/// Rate-limited step of the gain toward target over dt_s (fall_s / rise_s of the curve).
double ff_gain_step(const FfGainCurve& curve, double gain, double target, double dt_s) noexcept;

}  // namespace telemand::daemon
