// Link-quality arithmetic against hand-worked values: NTP offset/delay, the min-delay clock
// filter, sequence/session verdicts, RFC 3550 jitter, loss ratio, and the gain curve.
#include <gtest/gtest.h>

#include <cstdint>

#include "telemand/link/link_quality.hpp"

using telemand::daemon::ClockOffsetEstimator;
using telemand::daemon::FfGainCurve;
using telemand::daemon::RxTracker;

namespace {
constexpr std::uint64_t kMs = 1'000'000;
}

TEST(ClockOffset, SymmetricPathGivesTheTrueOffsetAndTheNetworkDelay) {
  // Peer clock = own + 5000 ns, 50 ns each way, the peer holds the status 20 ns:
  // t1 = 1000, t2 = 1050 + 5000 = 6050, t3 = 6070, t4 = 6070 - 5000 + 50 = 1120.
  ClockOffsetEstimator c;
  EXPECT_FALSE(c.valid());
  c.add(1000, 6050, 6070, 1120);
  ASSERT_TRUE(c.valid());
  EXPECT_EQ(c.offset_ns(), 5000);
  EXPECT_EQ(c.delay_ns(), 100u);  // 120 total - 20 held
}

TEST(ClockOffset, AsymmetricPathErrsByHalfTheAsymmetry) {
  // 30 ns out, 70 ns back: offset = 5000 - (70 - 30) / 2 = 4980.
  ClockOffsetEstimator c;
  c.add(1000, 6030, 6050, 1120);
  EXPECT_EQ(c.offset_ns(), 4980);
  EXPECT_EQ(c.delay_ns(), 100u);
}

TEST(ClockOffset, ClocksFarApartAndNegativeOffsets) {
  // Own clock ~1e18, peer ~1e9 (two machines booted at different times): offset -(1e18 - 1e9).
  const std::uint64_t own = 1'000'000'000'000'000'000ull, peer = 1'000'000'000ull;
  const std::int64_t theta = static_cast<std::int64_t>(peer) - static_cast<std::int64_t>(own);
  ClockOffsetEstimator c;
  c.add(own, peer + 40, peer + 60, own + 80);  // 80 in total, 20 held: 60 on the wire
  // offset = ((peer+40-own) + (peer+60-own-80)) / 2 = theta + (40 - 20) / 2 = theta + 10
  EXPECT_EQ(c.offset_ns(), theta + 10);
  EXPECT_EQ(c.delay_ns(), 60u);
}

TEST(ClockOffset, MinimumDelaySampleWinsOverQueuedOnes) {
  ClockOffsetEstimator c;
  c.add(1000, 6050, 6070, 1120);             // delay 100, offset 5000
  c.add(2000, 7050, 7070, 2120 + 10 * kMs);  // queued 10 ms on the way back: offset off by 5 ms
  EXPECT_EQ(c.offset_ns(), 5000);
  EXPECT_EQ(c.delay_ns(), 100u);
  // After kWindow newer samples the good one has left the window.
  for (std::size_t i = 0; i < ClockOffsetEstimator::kWindow; ++i) c.add(3000, 8050, 8070, 3120 + 2000);  // delay 2100
  EXPECT_EQ(c.delay_ns(), 2100u);
  EXPECT_EQ(c.offset_ns(), 4000);  // ((8050 - 3000) + (8070 - 5120)) / 2 = (5050 + 2950) / 2
}

TEST(RxTracker, GapsReorderingDuplicatesAndLoss) {
  RxTracker r(80 * kMs, 100 * kMs);
  using V = RxTracker::Verdict;
  // send at k ms, transit 10 ms, offset 0 (same clock).
  auto at = [&](std::uint64_t seq, std::uint64_t send_ms, std::uint64_t rx_ms) {
    return r.on_sample(7, seq, send_ms * kMs, rx_ms * kMs, true, 0);
  };
  EXPECT_EQ(at(1, 1, 11), V::kAccept);
  EXPECT_EQ(at(2, 2, 12), V::kAccept);
  EXPECT_EQ(at(3, 3, 13), V::kAccept);
  EXPECT_EQ(at(5, 5, 15), V::kAccept);  // 4 missing
  EXPECT_EQ(at(4, 4, 16), V::kOutOfOrder);
  EXPECT_EQ(at(5, 5, 16), V::kDuplicate);
  r.close_window(20 * kMs);
  const auto& f = r.figures();
  EXPECT_EQ(f.received, 4u);
  EXPECT_EQ(f.lost, 1u);
  EXPECT_EQ(f.out_of_order, 1u);
  EXPECT_EQ(f.duplicates, 1u);
  EXPECT_DOUBLE_EQ(f.loss_ratio, 1.0 / 5.0);  // 4 applied of 5 expected
  EXPECT_DOUBLE_EQ(f.latency_mean_ms, 10.0);
  EXPECT_DOUBLE_EQ(f.latency_max_ms, 10.0);
  EXPECT_DOUBLE_EQ(f.age_ms, 5.0);     // last accepted at 15 ms
  EXPECT_DOUBLE_EQ(f.jitter_ms, 0.0);  // constant transit
}

TEST(RxTracker, StaleSamplesAreDroppedOnlyWithAClockOffset) {
  RxTracker r(80 * kMs, 100 * kMs);
  using V = RxTracker::Verdict;
  // offset +2 ms (peer ahead): latency = rx - send + 2 ms.
  EXPECT_EQ(r.on_sample(1, 1, 0, 77 * kMs, true, 2 * kMs), V::kAccept);  // 79 ms
  EXPECT_EQ(r.on_sample(1, 2, 0, 79 * kMs, true, 2 * kMs), V::kStale);   // 81 ms
  EXPECT_EQ(r.on_sample(1, 3, 0, 500 * kMs, false, 0), V::kAccept);      // no offset: age unknown
  EXPECT_EQ(r.on_sample(1, 2, 0, 501 * kMs, true, 0), V::kOutOfOrder);   // a stale seq still advances
  EXPECT_EQ(r.figures().stale, 1u);
  EXPECT_EQ(r.figures().received, 2u);
}

TEST(RxTracker, StaleSamplesCountAsLostInTheLossRatio) {
  RxTracker r(80 * kMs, 100 * kMs);
  using V = RxTracker::Verdict;
  EXPECT_EQ(r.on_sample(1, 1, 0, 10 * kMs, true, 0), V::kAccept);         // 10 ms old
  EXPECT_EQ(r.on_sample(1, 2, 1 * kMs, 90 * kMs, true, 0), V::kStale);    // 89 ms old: not applied
  EXPECT_EQ(r.on_sample(1, 4, 85 * kMs, 95 * kMs, true, 0), V::kAccept);  // 10 ms old; 3 missing
  r.close_window(100 * kMs);
  // Expected 4 (seq 1..4): applied 1 and 4, seq 2 stale, seq 3 lost -> 2 of 4 not applied.
  EXPECT_EQ(r.figures().lost, 1u);
  EXPECT_EQ(r.figures().stale, 1u);
  EXPECT_DOUBLE_EQ(r.figures().loss_ratio, 0.5);
}

TEST(RxTracker, InvalidSamplesCountAsNotAppliedAndNotAsLife) {
  RxTracker r(80 * kMs, 100 * kMs);
  using V = RxTracker::Verdict;
  for (std::uint64_t k = 1; k <= 8; ++k) {
    ASSERT_EQ(r.on_sample(1, k, k * kMs, k * kMs + kMs, true, 0), V::kAccept);
    if (k == 3 || k == 8) r.on_invalid();  // content refused by the link
  }
  r.close_window(20 * kMs);
  // 8 sequence numbers, 6 applied, 2 invalid: received 6, loss ratio 2/8; the last life sign is
  // seq 7's arrival at 8 ms (seq 8, arriving at 9 ms, was invalid): age 12 ms at 20 ms.
  EXPECT_EQ(r.figures().received, 6u);
  EXPECT_EQ(r.figures().invalid, 2u);
  EXPECT_EQ(r.figures().lost, 0u);
  EXPECT_DOUBLE_EQ(r.figures().loss_ratio, 0.25);
  EXPECT_DOUBLE_EQ(r.figures().age_ms, 12.0);
  EXPECT_EQ(r.last_accept_ns(), 8 * kMs);
}

TEST(RxTracker, Rfc3550Jitter) {
  // Transits 10, 12, 10, 14 ms: |D| = 2, 2, 4; J = 0.125, 0.2421875, 0.4770507...
  RxTracker r(80 * kMs, 100 * kMs);
  const std::uint64_t transit_ms[] = {10, 12, 10, 14};
  for (std::uint64_t i = 0; i < 4; ++i) r.on_sample(1, i + 1, i * kMs, (i + transit_ms[i]) * kMs, true, 0);
  r.close_window(30 * kMs);
  const double j1 = 2.0 / 16.0;
  const double j2 = j1 + (2.0 - j1) / 16.0;
  const double j3 = j2 + (4.0 - j2) / 16.0;
  EXPECT_NEAR(r.figures().jitter_ms, j3, 1e-12);
  EXPECT_NEAR(j3, 0.47705078125, 1e-12);
  EXPECT_DOUBLE_EQ(r.figures().latency_mean_ms, 11.5);
  EXPECT_DOUBLE_EQ(r.figures().latency_max_ms, 14.0);
}

TEST(RxTracker, ANewSessionIsAdoptedOnlyAfterTheCurrentOneWentQuiet) {
  RxTracker r(80 * kMs, 100 * kMs);
  using V = RxTracker::Verdict;
  EXPECT_EQ(r.on_sample(11, 500, 0, 10 * kMs, true, 0), V::kAccept);         // joins mid-stream: no loss counted
  EXPECT_EQ(r.on_sample(22, 1, 50 * kMs, 60 * kMs, true, 0), V::kForeign);   // 50 ms after: current alive
  EXPECT_EQ(r.on_sample(22, 2, 100 * kMs, 111 * kMs, true, 0), V::kAccept);  // 101 ms quiet: restart adopted
  EXPECT_EQ(r.session(), 22u);
  EXPECT_EQ(r.on_sample(11, 501, 112 * kMs, 113 * kMs, true, 0), V::kForeign);
  EXPECT_EQ(r.figures().lost, 0u);
  EXPECT_EQ(r.figures().foreign, 2u);
}

TEST(FfGain, CurveValuesByHand) {
  FfGainCurve c;  // delay [80, 300] ms, loss [0.10, 0.50], min 0
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 60.0, 0.05), 1.0);
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 80.0, 0.10), 1.0);
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 190.0, 0.0), 0.5);  // midpoint of a smoothstep
  // t = 0.25: s = 3/16 - 2/64 = 0.15625 -> 0.84375
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 135.0, 0.0), 0.84375);
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 0.0, 0.30), 0.5);
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 190.0, 0.30), 0.25);  // product
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 400.0, 0.0), 0.0);
  c.gain_min = 0.2;
  EXPECT_DOUBLE_EQ(ff_gain_target(c, 190.0, 0.0), 0.6);  // 1 - 0.8 * 0.5
  EXPECT_DOUBLE_EQ(telemand::daemon::ff_gain_factor(1.0 / 0.0, 0, 1, 0.2), 0.2);
}

TEST(FfGain, RateLimitedBothWays) {
  FfGainCurve c;  // fall 0.5 s, rise 2 s
  EXPECT_DOUBLE_EQ(ff_gain_step(c, 1.0, 0.0, 0.1), 0.8);
  EXPECT_DOUBLE_EQ(ff_gain_step(c, 0.1, 0.0, 0.1), 0.0);
  EXPECT_DOUBLE_EQ(ff_gain_step(c, 0.0, 1.0, 0.1), 0.05);
  EXPECT_DOUBLE_EQ(ff_gain_step(c, 0.98, 1.0, 0.1), 1.0);
  double g = 1.0;
  int steps = 0;
  while (g > 0.0) {
    g = ff_gain_step(c, g, 0.0, 0.001);
    ++steps;
  }
  EXPECT_NEAR(steps, 500, 1);  // 0.5 s at 1 ms
}
