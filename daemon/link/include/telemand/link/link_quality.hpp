// Link-quality measurement of the split-deployment link (docs/link.md): clock-offset estimate
// (NTP-style, from the LinkStatus ping/pong), per-topic receive tracking (sequence, session,
// one-way latency, RFC 3550 jitter, loss, reordering, staleness) and the force-feedback gain curve.
// Pure code without DDS or threads, driven with explicit timestamps so it is testable by hand.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "telemand/link/link_config.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

/// Link state in LinkQuality::state.
enum class LinkState : std::uint32_t { kDown = 0, kUp = 1 };

/// Receive-side figures of one topic (one side's commands or feedback), in LinkQuality.
struct LinkRxFigures {
  std::uint64_t received;      // samples accepted (applied to the shm ring)
  std::uint64_t lost;          // sequence numbers never accepted (gaps)
  std::uint64_t out_of_order;  // dropped: older than the newest accepted (reordered)
  std::uint64_t duplicates;    // dropped: same sequence as the newest accepted
  std::uint64_t stale;         // dropped: one-way age above link.stale_ms
  std::uint64_t foreign;       // dropped: another session while the current one is alive
  std::uint64_t invalid;       // dropped: content failed validation (non-finite value, quaternion
                               // not unit, a count over its array, unknown state); also not applied,
                               // so it counts in loss_ratio
  double latency_mean_ms;      // one-way latency over the last window (clock-offset corrected)
  double latency_p50_ms;
  double latency_p99_ms;
  double latency_max_ms;
  double jitter_ms;   // RFC 3550 interarrival jitter (offset-free)
  double loss_ratio;  // (lost + stale) / (accepted + lost + stale) over the last window
  double age_ms;      // time since the last accepted sample (at stamp_ns)
  std::uint64_t window_samples;
};
static_assert(sizeof(LinkRxFigures) == 120);

/// Published by the link thread about 10 times a second into the shm ring "link" (single writer).
/// Operator side: rx = avatar feedback, ff_gain = force-feedback gain factor per side for the
/// operator controller (multiply tau_f, next to beta). Avatar side: rx = teleop commands.
struct LinkQuality {
  std::uint64_t stamp_ns;        // CLOCK_MONOTONIC
  std::uint32_t role;            // Role: 1 operator, 2 avatar
  std::uint32_t state;           // LinkState
  std::uint32_t flags;           // kLinkFlag*
  std::uint32_t peer_alive;      // DDS liveliness: alive remote writers of the peer's topics
  std::uint64_t session;         // this link's session id
  std::uint64_t peer_session;    // the peer's (0: none seen)
  std::int64_t clock_offset_ns;  // peer clock - own clock (valid with kLinkFlagOffsetValid)
  std::uint64_t status_rtt_ns;   // round trip of the LinkStatus ping/pong used for the offset
  double cmd_rtt_ms;             // operator: command -> feedback echo round trip, network only
  double round_trip_ms;          // delay used by the gain curve (one-way rx + the peer's one-way)
  double ff_gain[2];             // operator: force-feedback gain factor [left, right], 0..1
  double peer_rx_latency_ms;     // the peer's receive direction, from its LinkStatus
  double peer_rx_jitter_ms;
  double peer_rx_loss_ratio;
  std::uint64_t tx[2];            // samples published per side
  std::uint64_t link_downs;       // transitions up -> down
  std::uint64_t deadline_missed;  // DDS requested-deadline-missed total
  std::uint64_t liveliness_lost;  // DDS liveliness alive -> not alive transitions
  std::uint64_t last_down_ns;     // stamp of the last up -> down transition (0: never)
  LinkRxFigures rx[2];            // per side (left, right)
};
static_assert(sizeof(LinkQuality) == 400);
static_assert(std::is_trivially_copyable_v<LinkQuality>);

inline constexpr std::uint32_t kLinkFlagSecure = 1u << 0;       // DDS Security enabled
inline constexpr std::uint32_t kLinkFlagOffsetValid = 1u << 1;  // clock_offset_ns estimated
inline constexpr std::uint32_t kLinkFlagSideLeft = 1u << 2;     // left side bridged
inline constexpr std::uint32_t kLinkFlagSideRight = 1u << 3;    // right side bridged
inline constexpr char kLinkRing[] = "link";
/// Fingerprint of LinkQuality for its shm ring (changes with the layout above). Inline, so readers
/// of the ring (arm tasks, telemandctl) need only this header.
inline std::uint64_t link_quality_fingerprint() noexcept {
  // FNV-1a over the record name, its size and the offsets of its fields: a layout change (or an
  // added field) changes the value and a reader of the old layout refuses the ring.
  constexpr std::size_t kOffsets[] = {offsetof(LinkQuality, stamp_ns),
                                      offsetof(LinkQuality, role),
                                      offsetof(LinkQuality, state),
                                      offsetof(LinkQuality, flags),
                                      offsetof(LinkQuality, peer_alive),
                                      offsetof(LinkQuality, session),
                                      offsetof(LinkQuality, peer_session),
                                      offsetof(LinkQuality, clock_offset_ns),
                                      offsetof(LinkQuality, status_rtt_ns),
                                      offsetof(LinkQuality, cmd_rtt_ms),
                                      offsetof(LinkQuality, round_trip_ms),
                                      offsetof(LinkQuality, ff_gain),
                                      offsetof(LinkQuality, peer_rx_latency_ms),
                                      offsetof(LinkQuality, peer_rx_jitter_ms),
                                      offsetof(LinkQuality, peer_rx_loss_ratio),
                                      offsetof(LinkQuality, tx),
                                      offsetof(LinkQuality, link_downs),
                                      offsetof(LinkQuality, deadline_missed),
                                      offsetof(LinkQuality, liveliness_lost),
                                      offsetof(LinkQuality, last_down_ns),
                                      offsetof(LinkQuality, rx),
                                      sizeof(LinkRxFigures),
                                      sizeof(LinkQuality)};
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](std::uint64_t v) {
    for (int i = 0; i < 8; ++i) {
      h ^= (v >> (8 * i)) & 0xFFu;
      h *= 1099511628211ull;
    }
  };
  for (const char* c = "LinkQuality"; *c != '\0'; ++c) mix(static_cast<unsigned char>(*c));
  for (std::size_t o : kOffsets) mix(o);
  return h;
}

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

namespace telemand::shm {
/// The "link" ring's record type check (RingWriter/RingReader<LinkQuality>).
template <>
inline std::uint64_t record_fingerprint<daemon::LinkQuality>() noexcept {
  return daemon::link_quality_fingerprint();
}
}  // namespace telemand::shm
