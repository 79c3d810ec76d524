// The tracking error's split into free motion and contact (docs/report.md "Free motion and
// contact") on hand-made signals: 1 ms cycles, so the hold-off of 0.1 s is 100 cycles and a cycle c
// is contact iff the force exceeds 5 N in some cycle of [c - 100, c + 100].
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "telemand/daemon/tracking_error.hpp"

using telemand::daemon::ErrorStats;
using telemand::daemon::TrackingErrorSplit;

TEST(ErrorStats, MeanQuantileAndMaxOfKnownValues) {
  ErrorStats s;
  for (int i = 1; i <= 100; ++i) s.record(0.1 * i - 0.005);  // 0.095 .. 9.995, mid-bucket
  s.record(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(s.n, 100u);
  EXPECT_NEAR(s.mean(), 5.045, 1e-12);  // (0.095 + 9.995) / 2
  EXPECT_DOUBLE_EQ(s.max, 9.995);
  // The 95th value is 9.495, in the bucket [9.49, 9.50): the quantile is its upper edge.
  EXPECT_NEAR(s.quantile(0.95), 9.50, 1e-9);
}

TEST(TrackingErrorSplit, ContactWindowIsSymmetricAroundTheForce) {
  TrackingErrorSplit split(0.001);
  ASSERT_EQ(split.hold_off_cycles(), 100);
  // 1000 tracking cycles; 10 N on cycles 400..599 -> contact 300..699 (400 cycles), free 600.
  // Errors: 8 mm / 4 deg in 300..699, 2 mm / 1 deg elsewhere.
  for (int c = 0; c < 1000; ++c) {
    const bool in_window = c >= 300 && c <= 699;
    const double force = (c >= 400 && c <= 599) ? 10.0 : (c == 100 ? 5.0 : 0.0);  // exactly 5 N: not over
    split.record(true, in_window ? 8.0 : 2.0, in_window ? 4.0 : 1.0, force);
  }
  const auto t = split.totals();
  EXPECT_EQ(t.all.translation_mm.n, 1000u);
  EXPECT_EQ(t.contact.translation_mm.n, 400u);
  EXPECT_EQ(t.free.translation_mm.n, 600u);
  EXPECT_DOUBLE_EQ(t.contact.translation_mm.mean(), 8.0);
  EXPECT_DOUBLE_EQ(t.free.translation_mm.mean(), 2.0);
  EXPECT_NEAR(t.all.translation_mm.mean(), (600 * 2.0 + 400 * 8.0) / 1000.0, 1e-12);  // 4.4
  EXPECT_DOUBLE_EQ(t.contact.rotation_deg.mean(), 4.0);
  EXPECT_DOUBLE_EQ(t.free.rotation_deg.mean(), 1.0);
  EXPECT_EQ(t.contact.rotation_deg.n, 400u);
}

TEST(TrackingErrorSplit, CyclesOutsideTrackingAreNotCountedButTheirForceIs) {
  TrackingErrorSplit split(0.001);
  // Cycles 0..199 not tracking, force 20 N on 150..160 (not tracking): tracking cycles 200..260 are
  // within 100 cycles after it -> contact (61 cycles); 261..499 free (239).
  for (int c = 0; c < 500; ++c) {
    split.record(c >= 200, 3.0, 2.0, (c >= 150 && c <= 160) ? 20.0 : 0.0);
  }
  const auto t = split.totals();
  EXPECT_EQ(t.all.translation_mm.n, 300u);
  EXPECT_EQ(t.contact.translation_mm.n, 61u);
  EXPECT_EQ(t.free.translation_mm.n, 239u);
}

TEST(TrackingErrorSplit, TheLastHoldOffIsJudgedByTheForcesUpToTheEnd) {
  TrackingErrorSplit split(0.001);
  // 1000 cycles; force 7 N on 950..999 -> contact 850..999 (150), the cycles after 899 judged in
  // totals(); NaN force on 10..20 is not a contact.
  for (int c = 0; c < 1000; ++c) {
    const double f = c >= 950 ? 7.0 : (c >= 10 && c <= 20 ? std::numeric_limits<double>::quiet_NaN() : 1.0);
    split.record(true, 1.0, 1.0, f);
  }
  const auto t = split.totals();
  EXPECT_EQ(t.contact.translation_mm.n, 150u);
  EXPECT_EQ(t.free.translation_mm.n, 850u);
  // totals() does not change the state: asked again, the same.
  EXPECT_EQ(split.totals().contact.translation_mm.n, 150u);
}

TEST(TrackingErrorSplit, HoldOffScalesWithThePeriod) {
  EXPECT_EQ(TrackingErrorSplit(0.002).hold_off_cycles(), 50);    // 0.1 s / 2 ms
  EXPECT_EQ(TrackingErrorSplit(0.0005).hold_off_cycles(), 200);  // 0.1 s / 0.5 ms
  EXPECT_EQ(TrackingErrorSplit(0.00001).hold_off_cycles(), TrackingErrorSplit::kMaxHoldOffCycles);
}
