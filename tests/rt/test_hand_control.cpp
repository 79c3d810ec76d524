// Hand control (paper, "Hand Control"): glove -> hand channel map, position and rate limits, and
// the per-finger current thresholds with hysteresis that switch the glove brakes, on hand-worked
// values of a small three-channel hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/alloc_guard.hpp"
#include "telemand/rt/hand_control.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand::rt;

namespace {

// ch0 = 0.5 thumb_2 + 0.5 thumb_3 + 0.1, in [0, 1], 2 rad/s, thumb brake, limit 500 mA;
// ch1 = index_1 - 0.2, in [0, 0.8], 0.5 rad/s, index brake, limit 300 mA;
// ch2 = 0.25 (ring_1 + little_1), in [0, 1], 10 rad/s, coupled: ring and little brakes, limit 400 mA.
HandMapConfig three_channel_hand() {
  HandMapConfig c;
  c.n_channels = 3;
  c.map(0, glove_joint(Finger::kThumb, 2)) = 0.5;
  c.map(0, glove_joint(Finger::kThumb, 3)) = 0.5;
  c.offset_rad[0] = 0.1;
  c.map(1, glove_joint(Finger::kIndex, 1)) = 1.0;
  c.offset_rad[1] = -0.2;
  c.map(2, glove_joint(Finger::kRing, 1)) = 0.25;
  c.map(2, glove_joint(Finger::kLittle, 1)) = 0.25;
  c.q_min_rad.head<3>() << 0.0, 0.0, 0.0;
  c.q_max_rad.head<3>() << 1.0, 0.8, 1.0;
  c.rate_max_rad_s.head<3>() << 2.0, 0.5, 10.0;
  c.current_limit_mA.head<3>() << 500, 300, 400;
  c.finger_mask[0] = 1u << 0;
  c.finger_mask[1] = 1u << 1;
  c.finger_mask[2] = (1u << 3) | (1u << 4);
  c.current_on_mA = {250, 150, 150, 150, 120};
  c.hysteresis_mA = {50, 30, 30, 30, 20};
  c.brake_level = 0.8;
  return c;
}

std::array<double, kGloveJointCount> glove(std::initializer_list<std::pair<int, double>> joints) {
  std::array<double, kGloveJointCount> g{};
  for (const auto& [j, v] : joints) g[static_cast<std::size_t>(j)] = v;
  return g;
}

}  // namespace

TEST(HandMapper, GlovePoseToChannelTargets) {
  HandMapper m;
  m.configure(three_channel_hand(), 1e-3);
  // thumb_2 0.4, thumb_3 0.6 -> 0.5 * 1.0 + 0.1 = 0.6; index_1 0.5 -> 0.3; ring_1 0.8, little_1 1.2 -> 0.5.
  // Every other joint is ignored (index_0, the thumb's first two).
  const auto g = glove({{glove_joint(Finger::kThumb, 2), 0.4},
                        {glove_joint(Finger::kThumb, 3), 0.6},
                        {glove_joint(Finger::kThumb, 0), 0.9},
                        {glove_joint(Finger::kIndex, 1), 0.5},
                        {glove_joint(Finger::kIndex, 0), 0.3},
                        {glove_joint(Finger::kRing, 1), 0.8},
                        {glove_joint(Finger::kLittle, 1), 1.2}});
  const HandVec raw = m.unlimited(Eigen::Map<const GloveVec>(g.data()));
  EXPECT_NEAR(raw[0], 0.6, 1e-15);
  EXPECT_NEAR(raw[1], 0.3, 1e-15);
  EXPECT_NEAR(raw[2], 0.5, 1e-15);
  EXPECT_EQ(raw.tail<9>().norm(), 0.0);
  // First update without reset(): starts at the target.
  std::array<double, 3> q{};
  ASSERT_TRUE(m.update(g, q));
  EXPECT_NEAR(q[0], 0.6, 1e-15);
  EXPECT_NEAR(q[1], 0.3, 1e-15);
  EXPECT_NEAR(q[2], 0.5, 1e-15);
}

TEST(HandMapper, PositionLimits) {
  HandMapper m;
  m.configure(three_channel_hand(), 1e-3);
  std::array<double, 3> q{};
  // index_1 1.5 -> 1.3 over the 0.8 limit; thumb all 0 -> 0.1 (offset); ring/little negative -> -0.1 under 0.
  m.update(glove({{glove_joint(Finger::kIndex, 1), 1.5}, {glove_joint(Finger::kRing, 1), -0.4}}), q);
  EXPECT_NEAR(q[0], 0.1, 1e-15);
  EXPECT_NEAR(q[1], 0.8, 1e-15);
  EXPECT_NEAR(q[2], 0.0, 1e-15);
  // reset() clamps the measured positions too.
  const std::array<double, 3> measured{1.7, -0.2, 0.5};
  m.reset(measured);
  EXPECT_NEAR(m.q_cmd()[0], 1.0, 1e-15);
  EXPECT_NEAR(m.q_cmd()[1], 0.0, 1e-15);
  EXPECT_NEAR(m.q_cmd()[2], 0.5, 1e-15);
}

TEST(HandMapper, RateLimitOverCycles) {
  HandMapper m;
  m.configure(three_channel_hand(), 1e-3);
  const std::array<double, 3> start{0.0, 0.0, 0.0};
  m.reset(start);
  // Target ch0 0.6 at 2 rad/s: 0.002 per 1 ms cycle, reached after 300 cycles; ch1 0.3 at
  // 0.5 rad/s: 0.0005 per cycle, 600 cycles; ch2 0.5 at 10 rad/s: 0.01 per cycle, 50 cycles.
  const auto g = glove({{glove_joint(Finger::kThumb, 2), 0.5},
                        {glove_joint(Finger::kThumb, 3), 0.5},
                        {glove_joint(Finger::kIndex, 1), 0.5},
                        {glove_joint(Finger::kRing, 1), 1.0},
                        {glove_joint(Finger::kLittle, 1), 1.0}});
  std::array<double, 3> q{};
  telemand::test::AllocGuard guard;
  for (int k = 1; k <= 700; ++k) {
    m.update(g, q);
    const double t = k * 1e-3;
    ASSERT_NEAR(q[0], std::min(0.6, 2.0 * t), 1e-12) << k;
    ASSERT_NEAR(q[1], std::min(0.3, 0.5 * t), 1e-12) << k;
    ASSERT_NEAR(q[2], std::min(0.5, 10.0 * t), 1e-12) << k;
  }
  EXPECT_EQ(guard.allocations(), 0u);
  // Back down at the same rates: 100 cycles later ch0 is at 0.6 - 0.2.
  const auto open = glove({});
  for (int k = 0; k < 100; ++k) m.update(open, q);
  EXPECT_NEAR(q[0], 0.4, 1e-12);
  EXPECT_NEAR(q[1], 0.25, 1e-12);
  EXPECT_NEAR(q[2], 0.0, 1e-12);
}

TEST(HandMapper, NonFiniteGloveHoldsThePreviousTargets) {
  HandMapper m;
  m.configure(three_channel_hand(), 1e-3);
  std::array<double, 3> q{};
  m.update(glove({{glove_joint(Finger::kIndex, 1), 0.5}}), q);
  auto bad = glove({{glove_joint(Finger::kIndex, 1), 0.7}});
  bad[7] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(m.update(bad, q));
  EXPECT_NEAR(q[1], 0.3, 1e-15);
}

// Thumb: on above 250 mA, off below 200 mA. Sequence and the expected state after each step.
TEST(BrakeSwitch, HysteresisSwitchingSequence) {
  BrakeSwitch b;
  b.configure(three_channel_hand());
  std::array<double, kFingerCount> brake{};
  struct Step {
    double I;
    bool on;
  };
  const Step seq[] = {{100, false}, {250, false}, {260, true}, {220, true},  {200, true},
                      {199, false}, {240, false}, {251, true}, {-300, true}, {-150, false}};
  telemand::test::AllocGuard guard;
  for (const Step& s : seq) {
    const std::array<double, 3> I{s.I, 0.0, 0.0};
    const std::uint32_t mask = b.update(I, brake);
    EXPECT_EQ(b.on(0), s.on) << "at " << s.I << " mA";
    EXPECT_EQ(mask & 1u, s.on ? 1u : 0u);
    EXPECT_EQ(brake[0], s.on ? 0.8 : 0.0);
    EXPECT_EQ(mask & ~1u, 0u) << "only the thumb";
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST(BrakeSwitch, CoupledChannelAndPerFingerThresholds) {
  BrakeSwitch b;
  b.configure(three_channel_hand());
  std::array<double, kFingerCount> brake{};
  // Coupled ring+little channel at 130 mA: above little's 120, below ring's 150.
  std::array<double, 3> I{0.0, 0.0, 130.0};
  EXPECT_EQ(b.update(I, brake), 1u << 4);
  EXPECT_EQ(brake[3], 0.0);
  EXPECT_EQ(brake[4], 0.8);
  EXPECT_DOUBLE_EQ(b.finger_current_mA(3), 130.0);
  // 160 mA: both; index at 151 mA: index too (threshold 150).
  I = {0.0, 151.0, 160.0};
  EXPECT_EQ(b.update(I, brake), (1u << 1) | (1u << 3) | (1u << 4));
  // Middle has no channel: never braked.
  EXPECT_FALSE(b.on(2));
  // A non-finite current leaves that finger as it was.
  I = {0.0, std::numeric_limits<double>::quiet_NaN(), 0.0};
  EXPECT_EQ(b.update(I, brake), 1u << 1);
  b.reset();
  EXPECT_EQ(b.mask(), 0u);
}

TEST(HandMapConfig, ValidationNamesTheFault) {
  auto expect_error = [](HandMapConfig c, const std::string& needle) {
    try {
      validate_hand_map(c);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  EXPECT_NO_THROW(validate_hand_map(three_channel_hand()));
  HandMapConfig c = three_channel_hand();
  c.q_max_rad[1] = -0.1;
  expect_error(c, "channel 2: min_rad < max_rad");
  c = three_channel_hand();
  c.rate_max_rad_s[2] = 0.0;
  expect_error(c, "channel 3: rate_rad_s");
  c = three_channel_hand();
  c.current_on_mA[1] = 300.0;
  expect_error(c, "index: on_mA 300 not below the current limit 300");
  c = three_channel_hand();
  c.hysteresis_mA[0] = 260.0;
  expect_error(c, "thumb: on_mA > hysteresis_mA");
  c = three_channel_hand();
  c.n_channels = 13;
  expect_error(c, "between 1 and 12 channels");
}

// Tracker mode's hand poses on the three-channel hand at dt 10 ms: steps 0.02, 0.005 and 0.1 rad
// per cycle. The closed pose (0.9, 1.5, -0.5) is clamped into the limits to (0.9, 0.8, 0); from
// (0.5, 0.1, 0.3) channel 2 arrives after 3 cycles, channel 0 after 20 (0.5 + 20 x 0.02), channel 1
// is then at 0.1 + 20 x 0.005 = 0.2, after a 21st cycle at 0.205; one cycle toward the open pose
// (0, 0, 0) then gives (0.88, 0.2, 0).
TEST(HandPoseSlew, MovesToTheClampedPoseAtTheRateLimits) {
  const HandMapConfig c = three_channel_hand();
  HandPoseSlew slew;
  const std::array<double, 3> open{0.0, 0.0, 0.0}, closed{0.9, 1.5, -0.5};
  slew.configure(c, open, closed, 0.01);
  EXPECT_EQ(slew.n_channels(), 3);
  EXPECT_EQ(slew.closed_rad()[1], 0.8);
  EXPECT_EQ(slew.closed_rad()[2], 0.0);
  EXPECT_FALSE(slew.started());
  HandVec from = HandVec::Zero();
  from.head<3>() << 0.5, 0.1, 0.3;
  slew.start(from);
  EXPECT_TRUE(slew.started());
  std::array<double, 3> q{};
  slew.update(true, q);
  EXPECT_NEAR(q[0], 0.52, 1e-12);
  EXPECT_NEAR(q[1], 0.105, 1e-12);
  EXPECT_NEAR(q[2], 0.2, 1e-12);
  slew.update(true, q);
  slew.update(true, q);
  EXPECT_NEAR(q[2], 0.0, 1e-12);
  for (int k = 3; k < 20; ++k) slew.update(true, q);
  EXPECT_NEAR(q[0], 0.9, 1e-12);
  EXPECT_NEAR(q[1], 0.2, 1e-12);
  EXPECT_NEAR(q[2], 0.0, 1e-12);
  slew.update(true, q);
  EXPECT_NEAR(q[0], 0.9, 1e-12);  // arrived: stays
  EXPECT_NEAR(q[1], 0.205, 1e-12);
  slew.update(false, q);
  EXPECT_NEAR(q[0], 0.88, 1e-12);
  EXPECT_NEAR(q[1], 0.2, 1e-12);
  EXPECT_NEAR(q[2], 0.0, 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(slew.q_cmd()[i], q[static_cast<std::size_t>(i)]);
  slew.stop();
  EXPECT_FALSE(slew.started());
}
