// LatencyHistogram: bucket edges worked out by hand from the layout (1 µs linear buckets to
// 1024 µs, then 8 sub-buckets per octave), quantiles against a sorted sample list.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <thread>
#include <vector>

#include "common/alloc_guard.hpp"
#include "telemand/rt/periodic.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace {

using telemand::rt::LatencyHistogram;
constexpr std::uint64_t kUs = 1000;
constexpr int kLast = LatencyHistogram::kBuckets - 1;

// Bucket width at value v, from the layout description alone: 1 µs below 1024 µs, then
// 1024 µs * 2^o / 8 in octave o = floor(log2(v / 1024 µs)).
std::uint64_t width_at(std::uint64_t v_ns) {
  if (v_ns < 1024 * kUs) {
    return kUs;
  }
  int octave = 0;
  while (v_ns >= (2048 * kUs) << octave) {
    ++octave;
  }
  return (128 * kUs) << octave;
}

TEST(LatencyHistogram, LinearBucketEdges) {
  EXPECT_EQ(LatencyHistogram::bucket_index(0), 0);
  EXPECT_EQ(LatencyHistogram::bucket_index(999), 0);
  EXPECT_EQ(LatencyHistogram::bucket_index(1000), 1);
  EXPECT_EQ(LatencyHistogram::bucket_index(57'499), 57);
  EXPECT_EQ(LatencyHistogram::bucket_index(1'023'999), 1023);
  EXPECT_EQ(LatencyHistogram::bucket_lower_ns(0), 0u);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(0), 1000u);
  EXPECT_EQ(LatencyHistogram::bucket_lower_ns(57), 57'000u);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(57), 58'000u);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(1023), 1'024'000u);
}

TEST(LatencyHistogram, LogBucketEdges) {
  // Octave 0: [1024, 2048) µs in 128 µs steps.
  EXPECT_EQ(LatencyHistogram::bucket_index(1'024'000), 1024);
  EXPECT_EQ(LatencyHistogram::bucket_lower_ns(1024), 1'024'000u);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(1024), 1'152'000u);
  EXPECT_EQ(LatencyHistogram::bucket_index(1'151'999), 1024);
  EXPECT_EQ(LatencyHistogram::bucket_index(1'152'000), 1025);
  EXPECT_EQ(LatencyHistogram::bucket_index(2'047'999), 1031);
  // Octave 1: [2048, 4096) µs in 256 µs steps.
  EXPECT_EQ(LatencyHistogram::bucket_index(2'048'000), 1032);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(1032), 2'304'000u);
  EXPECT_EQ(LatencyHistogram::bucket_index(3'500'000), 1032 + 5);  // 3500 = 2048 + 5*256 + 172
  // 10 ms lies in octave 3 ([8192, 16384) µs, 1024 µs steps): sub-bucket (10000-8192)/1024 = 1.
  EXPECT_EQ(LatencyHistogram::bucket_index(10'000'000), 1024 + 3 * 8 + 1);
  EXPECT_EQ(LatencyHistogram::bucket_lower_ns(1024 + 3 * 8 + 1), 9'216'000u);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(1024 + 3 * 8 + 1), 10'240'000u);
}

TEST(LatencyHistogram, LastBucketIsOpen) {
  // 16 octaves: octave 15 covers [1024 µs * 2^15, 2048 µs * 2^15) = [33.55 s, 67.11 s); its
  // last sub-bucket starts at 15/16 of 67.11 s = 62.91 s.
  EXPECT_EQ(LatencyHistogram::kBuckets, 1024 + 16 * 8);
  const std::uint64_t last_lower_ns = 128 * kUs * (std::uint64_t{1} << 15) * 15;
  EXPECT_EQ(last_lower_ns, 62'914'560'000u);
  EXPECT_EQ(LatencyHistogram::bucket_lower_ns(kLast), last_lower_ns);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(kLast - 1), last_lower_ns);
  EXPECT_EQ(LatencyHistogram::bucket_upper_ns(kLast), UINT64_MAX);
  EXPECT_EQ(LatencyHistogram::bucket_index(last_lower_ns - 1), kLast - 1);
  EXPECT_EQ(LatencyHistogram::bucket_index(last_lower_ns), kLast);
  EXPECT_EQ(LatencyHistogram::bucket_index(100'000'000'000ULL), kLast);  // 100 s
  EXPECT_EQ(LatencyHistogram::bucket_index(UINT64_MAX), kLast);
}

TEST(LatencyHistogram, BucketsTileTheLine) {
  for (int b = 0; b < kLast; ++b) {
    const std::uint64_t lo = LatencyHistogram::bucket_lower_ns(b);
    const std::uint64_t hi = LatencyHistogram::bucket_upper_ns(b);
    ASSERT_LT(lo, hi) << b;
    ASSERT_EQ(hi, LatencyHistogram::bucket_lower_ns(b + 1)) << b;
    ASSERT_EQ(LatencyHistogram::bucket_index(lo), b);
    ASSERT_EQ(LatencyHistogram::bucket_index(hi - 1), b);
    ASSERT_EQ(hi - lo, width_at(lo)) << b;
  }
}

TEST(LatencyHistogram, EmptyIsZero) {
  LatencyHistogram h;
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.max_ns(), 0u);
  EXPECT_EQ(h.mean_ns(), 0.0);
  EXPECT_EQ(h.quantile_ns(0.5), 0u);
}

TEST(LatencyHistogram, SmallSetByHand) {
  LatencyHistogram h;
  for (std::uint64_t v : {3500u, 500u, 2500u, 1500u}) {
    h.record(v);
  }
  EXPECT_EQ(h.count(), 4u);
  EXPECT_EQ(h.max_ns(), 3500u);
  EXPECT_DOUBLE_EQ(h.mean_ns(), 2000.0);
  // Sorted: 500, 1500, 2500, 3500 in buckets 0, 1, 2, 3.
  EXPECT_EQ(h.quantile_ns(0.0), 1000u);   // smallest sample
  EXPECT_EQ(h.quantile_ns(0.25), 1000u);  // ceil(1.0) = 1st
  EXPECT_EQ(h.quantile_ns(0.26), 2000u);  // ceil(1.04) = 2nd
  EXPECT_EQ(h.quantile_ns(0.5), 2000u);   // 2nd
  EXPECT_EQ(h.quantile_ns(0.75), 3000u);  // 3rd
  EXPECT_EQ(h.quantile_ns(0.76), 4000u);  // 4th
  EXPECT_EQ(h.quantile_ns(1.0), 4000u);
  EXPECT_EQ(h.bucket_count(0), 1u);
  EXPECT_EQ(h.bucket_count(3), 1u);
  EXPECT_EQ(h.bucket_count(4), 0u);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.quantile_ns(1.0), 0u);
  EXPECT_EQ(h.bucket_count(0), 0u);
}

TEST(LatencyHistogram, OverflowQuantileIsTheMaximum) {
  LatencyHistogram h;
  h.record(10 * kUs);
  h.record(100'000'000'000ULL);  // 100 s, beyond the last edge
  EXPECT_EQ(h.quantile_ns(0.5), 11 * kUs);
  EXPECT_EQ(h.quantile_ns(1.0), 100'000'000'000ULL);
}

TEST(LatencyHistogram, QuantilesMatchSortedSamples) {
  // Log-uniform over 100 ns .. 10 s: exercises both the linear and the log region.
  std::mt19937_64 rng(20220407);
  std::uniform_real_distribution<double> log10_ns(2.0, 10.0);
  std::vector<std::uint64_t> samples(20'000);
  LatencyHistogram h;
  for (auto& s : samples) {
    s = static_cast<std::uint64_t>(std::pow(10.0, log10_ns(rng)));
    h.record(s);
  }
  std::sort(samples.begin(), samples.end());
  EXPECT_EQ(h.max_ns(), samples.back());
  for (double q : {0.0, 0.001, 0.1, 0.25, 0.5, 0.9, 0.99, 0.999, 1.0}) {
    const auto rank = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::ceil(q * static_cast<double>(samples.size()))));
    const std::uint64_t expected = samples[rank - 1];
    const std::uint64_t got = h.quantile_ns(q);
    // Upper edge of expected's bucket: above it by at most one bucket width.
    EXPECT_GT(got, expected) << "q=" << q;
    EXPECT_LE(got, expected + width_at(expected)) << "q=" << q;
  }
}

TEST(LatencyHistogram, RecordDoesNotAllocate) {
  if (!telemand::test::AllocGuard::kActive) {
    GTEST_SKIP() << "sanitizer build: the allocation guard counts nothing";
  }
  LatencyHistogram h;
  telemand::test::AllocGuard guard;
  for (std::uint64_t v = 0; v < 100'000'000; v += 99'991) {
    h.record(v);
  }
  EXPECT_GT(h.quantile_ns(0.99), 0u);
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST(LatencyHistogram, ReadersSeeConsistentSnapshotsWhileWriting) {
  LatencyHistogram h;
  constexpr std::uint64_t kN = 200'000;
  std::thread writer([&h] {
    for (std::uint64_t i = 0; i < kN; ++i) {
      h.record(i % 5000 * kUs);  // 0 .. 4999 µs
    }
  });
  std::uint64_t last_count = 0;
  while (last_count < kN) {
    const std::uint64_t c = h.count();
    ASSERT_GE(c, last_count);  // monotone
    last_count = c;
    const std::uint64_t q = h.quantile_ns(0.5);
    ASSERT_LE(q, 5'120'000u);  // never beyond the bucket of the largest value ever written
  }
  writer.join();
  EXPECT_EQ(h.count(), kN);
  EXPECT_EQ(h.max_ns(), 4999 * kUs);
}

}  // namespace
