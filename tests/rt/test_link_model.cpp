// The link model (rt/include/telemand/rt/link_model.hpp) on fake time: each rule of the header
// against values worked out from the rule or from the analytic result, never from a run.
//
//   - delay D, jitter J, arrivals spaced more than J apart: every record leaves in
//     [arrival + D, arrival + D + J) (the order rule never holds one back), mean delay D + J/2;
//     uniform jitter has standard deviation J / sqrt(12), so the mean of n = 100000 delays is
//     within J / sqrt(12 n) = 0.18 µs (J = 0.2 ms) of D + J/2 one sigma; bound used: 2 µs.
//   - arrivals closer than J: order kept (release times non-decreasing), never before arrival + D,
//     never after max(arrival + D + J, previous release).
//   - loss P over n records: binomial, mean nP, sigma sqrt(nP(1-P)): n = 100000, P = 0.01: mean
//     1000, sigma 31.5, bound [800, 1200]; P = 0.05: mean 5000, sigma 68.9, bound [4650, 5350]
//     (5 sigma).
//   - seven draws per record: the k-th record's fate is the same whatever the arrival times, and a
//     record lost at loss 0.01 is lost at 0.05 too (the same draw u < 0.01 < 0.05).
//   - Gilbert–Elliott, mean_ms 200, fraction 0.05, interval 1 ms (burst_loss 1, loss 0): r =
//     1/200 = 0.005, p = r f / (1 - f) = 2.6316e-4; lost <=> bad state, so the loss fraction is
//     π_bad = p / (p + r) = 0.05 and a run of lost records has mean length 1/r = 200 (200 ms).
//     Over n = 10^7 records: the time average of a two-state chain has variance
//     π(1-π)(1+λ)/((1-λ) n), λ = 1 - p - r = 0.994737: sigma 0.00134, bound 0.05 ± 0.0067 (5
//     sigma); about n π_good p = 2500 bursts, geometric lengths of sd ≈ 200: the mean's sigma is
//     4, bound 200 ± 20. Interval 2 ms: r = 0.01, mean run 100 records (still 200 ms).
//   - outliers, probability 0.01 over 100000 records: mean 1000, sigma 31.5, bound [840, 1160];
//     arrivals 10 s apart (more than any hold, so the order rule holds nothing back): an outlier's
//     delay is D + U[min, max]: within [D + 1000, D + 3000] ms, mean D + 2000 ms, sigma of the mean
//     of ~1000 draws 2000 / sqrt(12 · 1000) = 18 ms, bound ± 100 ms; a record behind an outlier
//     (1 ms later) leaves no earlier than it (the stall).
//   - reorder 1, R = 2.5 ms, arrivals 1 ms apart, no delay: record k leaves at k + 2.5 ms; reorder
//     0.1: a pushed record k leaves at k + 2.5 ms, after k + 1 and k + 2 when those are not pushed
//     and before k + 3.
//   - duplicate: the copy leaves 0.1 ms after the original.
//   - queue capacity: one record per period held up to D + J + outlier max + R: hold/period + 2
//     records, twice that with duplicates, plus 16.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <set>
#include <vector>

#include "telemand/rt/link_model.hpp"

namespace {

using telemand::rt::burst_chain;
using telemand::rt::FixedReleaseQueue;
using telemand::rt::flow_seed;
using telemand::rt::link_queue_capacity;
using telemand::rt::LinkDirection;
using telemand::rt::LinkParams;
using telemand::rt::LinkVerdict;

constexpr std::uint64_t kMs = 1'000'000;

LinkParams robot_link() {
  LinkParams p;
  p.delay_ms = 0.3;
  p.jitter_ms = 0.2;
  p.loss = 0.01;
  return p;
}

TEST(LinkModel, DelayWithinBaseAndBasePlusJitterWhenArrivalsAreSparse) {
  LinkParams p = robot_link();
  p.loss = 0;
  LinkDirection d(p, flow_seed(7, 0));
  const int n = 100000;
  double sum_ms = 0;
  std::uint64_t prev = 0;
  for (int k = 0; k < n; ++k) {
    const std::uint64_t t = 1'000'000'000ULL + static_cast<std::uint64_t>(k) * kMs;
    const LinkVerdict v = d.admit(t);
    ASSERT_FALSE(v.lost);
    ASSERT_EQ(v.copies, 1);
    ASSERT_GE(v.release_ns[0], t + 300'000) << "record " << k << " left before the base delay";
    ASSERT_LT(v.release_ns[0], t + 500'000) << "record " << k << " later than delay + jitter";
    ASSERT_GE(v.release_ns[0], prev);
    prev = v.release_ns[0];
    sum_ms += static_cast<double>(v.release_ns[0] - t) / 1e6;
  }
  EXPECT_NEAR(sum_ms / n, 0.4, 0.002);
}

TEST(LinkModel, DenseArrivalsKeepOrderAndTheBaseDelay) {
  LinkParams p = robot_link();
  p.loss = 0;
  LinkDirection d(p, flow_seed(7, 1));
  std::uint64_t prev = 0;
  int held = 0;
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t t = 5'000'000ULL + static_cast<std::uint64_t>(k) * 50'000;  // 0.05 ms apart
    const LinkVerdict v = d.admit(t);
    const std::uint64_t r = v.release_ns[0];
    ASSERT_GE(r, prev) << "record " << k << " overtook its predecessor";
    ASSERT_GE(r, t + 300'000);
    ASSERT_LE(r, std::max(t + 500'000, prev));
    if (r == prev) ++held;  // held back to its predecessor's release by the order rule
    prev = r;
  }
  EXPECT_GT(held, 0) << "with arrivals 0.05 ms apart and 0.2 ms of jitter some must be held back";
}

TEST(LinkModel, LossRateWithinTheBinomialBoundAndSeededFates) {
  const int n = 100000;
  auto lost_set = [&](double loss, std::uint64_t seed, std::uint64_t spacing_ns) {
    LinkParams p = robot_link();
    p.loss = loss;
    LinkDirection d(p, seed);
    std::set<int> lost;
    for (int k = 0; k < n; ++k) {
      if (d.admit(static_cast<std::uint64_t>(k) * spacing_ns).lost) lost.insert(k);
    }
    EXPECT_EQ(d.counts().lost, lost.size());
    EXPECT_EQ(d.counts().arrived, static_cast<std::uint64_t>(n));
    return lost;
  };
  const std::set<int> a = lost_set(0.01, flow_seed(3, 0), kMs);
  EXPECT_GE(a.size(), 800U);
  EXPECT_LE(a.size(), 1200U);
  EXPECT_EQ(lost_set(0.01, flow_seed(3, 0), 37'000), a) << "same seed, other arrival times: the same records lost";
  const std::set<int> b = lost_set(0.05, flow_seed(3, 0), kMs);
  EXPECT_TRUE(std::includes(b.begin(), b.end(), a.begin(), a.end())) << "higher loss, same seed: a superset";
  EXPECT_GE(b.size(), 4650U);
  EXPECT_LE(b.size(), 5350U);
  EXPECT_NE(lost_set(0.01, flow_seed(3, 1), kMs), a) << "another direction: its own generator";
  EXPECT_NE(flow_seed(3, 0), flow_seed(3, 1));
  EXPECT_NE(flow_seed(3, 0), flow_seed(4, 0));
  EXPECT_TRUE(lost_set(0.0, flow_seed(3, 0), kMs).empty());
  EXPECT_EQ(lost_set(1.0, flow_seed(3, 0), kMs).size(), static_cast<std::size_t>(n));
}

TEST(LinkModel, BurstChainFromMeanAndFraction) {
  LinkParams p;
  p.burst_mean_ms = 200;
  p.burst_fraction = 0.05;
  EXPECT_DOUBLE_EQ(burst_chain(p).r, 0.005);
  EXPECT_NEAR(burst_chain(p).p, 0.005 * 0.05 / 0.95, 1e-15);
  p.record_interval_ms = 2;
  EXPECT_DOUBLE_EQ(burst_chain(p).r, 0.01);
  p.burst_mean_ms = 0;  // off
  EXPECT_EQ(burst_chain(p).p, 0.0);
}

struct BurstFigures {
  double loss_fraction = 0, mean_run = 0;
  std::uint64_t runs = 0, burst_lost = 0, lost = 0;
};

BurstFigures burst_run(double interval_ms, std::uint64_t n) {
  LinkParams p;
  p.burst_mean_ms = 200;
  p.burst_fraction = 0.05;
  p.record_interval_ms = interval_ms;
  LinkDirection d(p, flow_seed(21, 0));
  BurstFigures f;
  std::uint64_t run = 0, run_sum = 0;
  for (std::uint64_t k = 0; k < n; ++k) {
    const LinkVerdict v = d.admit(k * static_cast<std::uint64_t>(interval_ms * 1e6));
    EXPECT_EQ(v.lost, v.in_burst) << "loss 0 and burst loss 1: lost exactly in the bad state";
    if (v.lost) {
      ++f.lost;
      ++run;
    } else if (run > 0) {
      run_sum += run;
      ++f.runs;
      run = 0;
    }
  }
  f.loss_fraction = static_cast<double>(f.lost) / static_cast<double>(n);
  f.mean_run = f.runs ? static_cast<double>(run_sum) / static_cast<double>(f.runs) : 0;
  f.burst_lost = d.counts().burst_lost;
  return f;
}

TEST(LinkModel, GilbertElliottStationaryLossAndMeanBurstMatchTheClosedForm) {
  const BurstFigures f = burst_run(1.0, 10'000'000);
  std::printf("1 ms: loss fraction %.5f (closed form 0.05), mean burst %.2f records (200), %llu bursts\n",
              f.loss_fraction, f.mean_run, static_cast<unsigned long long>(f.runs));
  EXPECT_NEAR(f.loss_fraction, 0.05, 0.0067) << "π_bad = p / (p + r)";
  EXPECT_NEAR(f.mean_run, 200.0, 20.0) << "mean burst 1/r records = 200 ms at 1 ms";
  EXPECT_EQ(f.burst_lost, f.lost);
  EXPECT_GT(f.runs, 2000U);
  EXPECT_LT(f.runs, 3000U);
  // The same 200 ms at 2 ms between records: half as many records per burst.
  const BurstFigures g = burst_run(2.0, 5'000'000);
  std::printf("2 ms: loss fraction %.5f (0.05), mean burst %.2f records (100)\n", g.loss_fraction, g.mean_run);
  EXPECT_NEAR(g.loss_fraction, 0.05, 0.0067);  // λ = 0.98947: the same sigma at 5·10^6 records
  EXPECT_NEAR(g.mean_run, 100.0, 10.0);
}

TEST(LinkModel, LossInBurstsAddsToTheGoodStateLoss) {
  // loss 0.05 in the good state, burst_loss 0.5 in the bad one (π_bad 0.05): 0.95 · 0.05 + 0.05 ·
  // 0.5 = 0.0725 overall. Sigma at 2·10^6 records: the bad-state share's sqrt(0.0475 · 379 / 2e6)
  // = 0.003 scaled by (0.5 - 0.05), 0.00135, plus the binomial 0.0002: bound ± 0.007 (5 sigma).
  LinkParams p;
  p.loss = 0.05;
  p.burst_mean_ms = 200;
  p.burst_fraction = 0.05;
  p.burst_loss = 0.5;
  LinkDirection d(p, flow_seed(5, 2));
  const std::uint64_t n = 2'000'000;
  for (std::uint64_t k = 0; k < n; ++k) d.admit(k * kMs);
  EXPECT_NEAR(static_cast<double>(d.counts().lost) / static_cast<double>(n), 0.0725, 0.007);
}

TEST(LinkModel, OutlierProbabilityAndSize) {
  LinkParams p;
  p.delay_ms = 100;
  p.outlier_probability = 0.01;
  p.outlier_min_ms = 1000;
  p.outlier_max_ms = 3000;
  LinkDirection d(p, flow_seed(9, 0));
  const std::uint64_t gap = 10'000 * kMs;  // 10 s: beyond any hold
  int outliers = 0;
  double extra_sum_ms = 0;
  for (std::uint64_t k = 0; k < 100000; ++k) {
    const std::uint64_t t = k * gap;
    const LinkVerdict v = d.admit(t);
    const double delay_ms = static_cast<double>(v.release_ns[0] - t) / 1e6;
    if (!v.outlier) {
      ASSERT_EQ(v.release_ns[0], t + 100 * kMs) << "record " << k;
      continue;
    }
    ++outliers;
    ASSERT_GE(delay_ms, 1100.0 - 1e-6);
    ASSERT_LE(delay_ms, 3100.0 + 1e-6);
    extra_sum_ms += delay_ms - 100.0;
  }
  EXPECT_GE(outliers, 840);
  EXPECT_LE(outliers, 1160);
  EXPECT_EQ(d.counts().outliers, static_cast<std::uint64_t>(outliers));
  EXPECT_NEAR(extra_sum_ms / outliers, 2000.0, 100.0);
}

TEST(LinkModel, AnOutlierStallsTheRecordsBehindIt) {
  LinkParams p;
  p.delay_ms = 100;
  p.outlier_probability = 0.01;
  p.outlier_min_ms = 3000;
  p.outlier_max_ms = 3000;
  LinkDirection d(p, flow_seed(9, 1));
  std::uint64_t stall_release = 0;
  int stalled = 0;
  for (std::uint64_t k = 0; k < 20000; ++k) {
    const std::uint64_t t = k * kMs;
    const LinkVerdict v = d.admit(t);
    if (v.outlier) {
      ASSERT_EQ(v.release_ns[0], std::max(t + 3100 * kMs, stall_release));
      stall_release = v.release_ns[0];
    } else if (t + 100 * kMs < stall_release) {
      ASSERT_EQ(v.release_ns[0], stall_release) << "record " << k << " behind an outlier leaves with it";
      ++stalled;
    } else {
      ASSERT_EQ(v.release_ns[0], t + 100 * kMs);
    }
  }
  EXPECT_GT(stalled, 0);
}

TEST(LinkModel, OrderKeptWithoutReorderWhateverElseIsOn) {
  LinkParams p;
  p.delay_ms = 80;
  p.jitter_ms = 40;
  p.loss = 0.05;
  p.burst_mean_ms = 200;
  p.burst_fraction = 0.02;
  p.outlier_probability = 0.001;
  p.outlier_max_ms = 3000;
  p.duplicate = 0.01;
  LinkDirection d(p, flow_seed(1, 0));
  std::uint64_t prev = 0;
  for (std::uint64_t k = 0; k < 200000; ++k) {
    const std::uint64_t t = k * kMs;
    const LinkVerdict v = d.admit(t);
    if (v.lost) continue;
    ASSERT_FALSE(v.reordered);
    ASSERT_GE(v.release_ns[0], t + 80 * kMs) << "record " << k << " left before arrival + delay";
    ASSERT_GE(v.release_ns[0], prev) << "record " << k << " overtook an earlier one";
    prev = v.release_ns[0];
  }
}

TEST(LinkModel, NoImpairmentReleasesAtArrival) {
  LinkDirection d(LinkParams{}, 1);
  EXPECT_FALSE(LinkParams{}.active());
  for (std::uint64_t t : {10ULL, 20ULL, 20ULL, 1'000'000ULL}) {
    const LinkVerdict v = d.admit(t);
    EXPECT_FALSE(v.lost);
    EXPECT_EQ(v.copies, 1);
    EXPECT_EQ(v.release_ns[0], t);
  }
}

TEST(LinkModel, ReorderEveryRecordKeepsOrder) {
  LinkParams p;
  p.reorder = 1.0;
  p.reorder_ms = 2.5;
  LinkDirection d(p, 1);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const LinkVerdict v = d.admit(k * kMs);
    EXPECT_TRUE(v.reordered);
    EXPECT_EQ(v.release_ns[0], k * kMs + 2'500'000);
  }
}

TEST(LinkModel, ReorderedRecordIsOvertakenByTheNextTwo) {
  LinkParams p;
  p.reorder = 0.1;
  p.reorder_ms = 2.5;
  LinkDirection d(p, flow_seed(11, 0));
  const int n = 20000;
  std::vector<std::uint64_t> release(n);
  std::vector<bool> pushed(n);
  for (int k = 0; k < n; ++k) {
    const LinkVerdict v = d.admit(static_cast<std::uint64_t>(k) * kMs);
    release[k] = v.release_ns[0];
    pushed[k] = v.reordered;
  }
  int reordered = 0;
  for (int k = 0; k + 3 < n; ++k) {
    if (!pushed[k]) {
      EXPECT_EQ(release[k], static_cast<std::uint64_t>(k) * kMs);
      continue;
    }
    ++reordered;
    EXPECT_EQ(release[k], static_cast<std::uint64_t>(k) * kMs + 2'500'000);
    if (!pushed[k + 1]) {
      EXPECT_GT(release[k], release[k + 1]);
    }
    if (!pushed[k + 2]) {
      EXPECT_GT(release[k], release[k + 2]);
    }
    EXPECT_LT(release[k], release[k + 3]);
  }
  EXPECT_GE(reordered, 1790);  // mean 2000, sigma 42: 5 sigma
  EXPECT_LE(reordered, 2210);
}

TEST(LinkModel, DuplicateLeavesATenthOfAMillisecondLater) {
  LinkParams p;
  p.delay_ms = 0.3;
  p.duplicate = 1.0;
  LinkDirection d(p, 1);
  const LinkVerdict v = d.admit(7 * kMs);
  ASSERT_EQ(v.copies, 2);
  EXPECT_EQ(v.release_ns[0], 7 * kMs + 300'000);
  EXPECT_EQ(v.release_ns[1], 7 * kMs + 400'000);
}

TEST(LinkModel, SameSeedSameVerdictsOtherSeedOthers) {
  LinkParams p;
  p.delay_ms = 100;
  p.jitter_ms = 40;
  p.loss = 0.05;
  p.reorder = 0.05;
  p.burst_mean_ms = 200;
  p.burst_fraction = 0.05;
  p.outlier_probability = 0.01;
  p.outlier_max_ms = 3000;
  p.duplicate = 0.01;
  LinkDirection a(p, flow_seed(42, 0)), b(p, flow_seed(42, 0)), c(p, flow_seed(43, 0));
  int differ = 0;
  for (std::uint64_t k = 0; k < 10000; ++k) {
    const LinkVerdict va = a.admit(k * kMs), vb = b.admit(k * kMs), vc = c.admit(k * kMs);
    ASSERT_EQ(va.lost, vb.lost);
    ASSERT_EQ(va.copies, vb.copies);
    ASSERT_EQ(va.release_ns[0], vb.release_ns[0]);
    ASSERT_EQ(va.release_ns[1], vb.release_ns[1]);
    if (va.lost != vc.lost || va.release_ns[0] != vc.release_ns[0]) ++differ;
  }
  EXPECT_GT(differ, 5000);  // jitter alone makes nearly every release differ
}

TEST(LinkModel, ParameterCheckNamesTheKey) {
  LinkParams p;
  EXPECT_EQ(p.check().key, nullptr);
  p.loss = 1.5;
  EXPECT_STREQ(p.check().key, "loss");
  EXPECT_EQ(p.check().found, 1.5);
  p = LinkParams{};
  p.outlier_min_ms = 2000;
  p.outlier_max_ms = 1000;
  EXPECT_STREQ(p.check().key, "outliers.max_ms");
  p = LinkParams{};
  p.delay_ms = 5001;
  EXPECT_STREQ(p.check().key, "delay_ms");
}

TEST(LinkQueue, CapacityFromTheLongestHold) {
  LinkParams p;
  p.delay_ms = 100;
  p.jitter_ms = 40;
  p.outlier_probability = 0.01;
  p.outlier_max_ms = 3000;
  EXPECT_EQ(p.max_hold_ns(), 3140 * kMs);
  EXPECT_EQ(link_queue_capacity(p, kMs), 3140U + 2 + 16);
  p.duplicate = 0.01;  // plus the copy's 0.1 ms; two copies per record
  EXPECT_EQ(p.max_hold_ns(), 3140 * kMs + 100'000);
  EXPECT_EQ(link_queue_capacity(p, kMs), 2 * (3140U + 2) + 16);
  p = LinkParams{};
  p.delay_ms = 30;
  EXPECT_EQ(link_queue_capacity(p, 500'000), 60U + 2 + 16);  // a 0.5 ms period
}

TEST(LinkQueue, ReleaseOrderTiesInPushOrder) {
  FixedReleaseQueue<int> q;
  q.reserve(8);
  EXPECT_TRUE(q.push(30, 1));
  EXPECT_TRUE(q.push(10, 2));
  EXPECT_TRUE(q.push(30, 3));  // same time as 1: after it
  EXPECT_TRUE(q.push(20, 4));
  EXPECT_EQ(q.next_release_ns(), 10U);
  std::vector<int> out;
  int x = 0;
  std::uint64_t t = 0;
  EXPECT_FALSE(q.pop_due(9, x, t));
  while (q.pop_due(20, x, t)) out.push_back(x);
  EXPECT_EQ(out, (std::vector<int>{2, 4}));
  while (q.pop_due(1000, x, t)) {
    EXPECT_EQ(t, 30U);
    out.push_back(x);
  }
  EXPECT_EQ(out, (std::vector<int>{2, 4, 1, 3}));
  EXPECT_TRUE(q.empty());
}

TEST(LinkQueue, FullQueueRefusesTheNewRecordAndTakesOneAgainAfterAPop) {
  FixedReleaseQueue<int> q;
  q.reserve(4);
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(q.push(100 + static_cast<std::uint64_t>(k), k));
  EXPECT_FALSE(q.push(50, 99)) << "full: the new one is refused, even with an earlier release";
  EXPECT_EQ(q.size(), 4U);
  int x = -1;
  std::uint64_t t = 0;
  ASSERT_TRUE(q.pop_due(100, x, t));
  EXPECT_EQ(x, 0);
  EXPECT_TRUE(q.push(50, 7));
  ASSERT_TRUE(q.pop_due(1000, x, t));
  EXPECT_EQ(x, 7);
  EXPECT_EQ(t, 50U);
}

TEST(LinkQueue, ManyRandomReleasesComeOutSorted) {
  // A heap check against sorting: 5000 releases from the model with reordering, popped at the end.
  LinkParams p;
  p.delay_ms = 10;
  p.jitter_ms = 5;
  p.reorder = 0.3;
  p.reorder_ms = 7;
  LinkDirection d(p, 3);
  FixedReleaseQueue<std::uint64_t> q;
  q.reserve(5000);
  std::vector<std::uint64_t> want;
  for (std::uint64_t k = 0; k < 5000; ++k) {
    const LinkVerdict v = d.admit(k * kMs);
    ASSERT_TRUE(q.push(v.release_ns[0], v.release_ns[0]));
    want.push_back(v.release_ns[0]);
  }
  std::sort(want.begin(), want.end());
  std::vector<std::uint64_t> got;
  std::uint64_t x = 0, t = 0;
  while (q.pop_due(~0ULL, x, t)) {
    ASSERT_EQ(x, t);
    got.push_back(x);
  }
  EXPECT_EQ(got, want);
}

}  // namespace
