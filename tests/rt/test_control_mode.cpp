// Control mode names and the operator's feedback gate on hand-worked ramps: fade 0.5 s at 1 kHz is
// a step of 1/500 per cycle.
#include <gtest/gtest.h>

#include <stdexcept>

#include "telemand/rt/control_mode.hpp"

using telemand::rt::ControlMode;
using telemand::rt::FeedbackGate;

TEST(ControlMode, NamesRoundTripAndUnknownIsRefused) {
  for (ControlMode m : {ControlMode::kExoFf, ControlMode::kExoNoff, ControlMode::kTracker}) {
    ControlMode p = ControlMode::kTracker;
    ASSERT_TRUE(telemand::rt::parse_control_mode(telemand::rt::control_mode_name(m), p));
    EXPECT_EQ(p, m);
  }
  EXPECT_STREQ(telemand::rt::control_mode_name(ControlMode::kExoNoff), "exo-noff");
  ControlMode p = ControlMode::kExoNoff;
  EXPECT_FALSE(telemand::rt::parse_control_mode("exo_ff", p));
  EXPECT_FALSE(telemand::rt::parse_control_mode("", p));
  EXPECT_EQ(p, ControlMode::kExoNoff);
}

TEST(FeedbackGate, RampsOverTheFadeAndReversesWithoutAStep) {
  FeedbackGate g;
  g.configure(0.5, 1e-3, ControlMode::kExoFf);
  EXPECT_DOUBLE_EQ(g.force_gain(), 1.0);
  EXPECT_TRUE(g.brakes_allowed());
  g.set_mode(ControlMode::kExoNoff);
  EXPECT_FALSE(g.brakes_allowed()) << "haptic feedback off at once";
  for (int i = 0; i < 250; ++i) g.update();
  EXPECT_NEAR(g.force_gain(), 0.5, 1e-12);  // 250 steps of 1/500
  // Back to exo-ff half way: from 0.5 up, 100 cycles later 0.5 + 100/500 = 0.7.
  g.set_mode(ControlMode::kExoFf);
  double prev = g.force_gain();
  for (int i = 0; i < 100; ++i) {
    const double now = g.update();
    EXPECT_LE(std::abs(now - prev), 1.0 / 500 + 1e-15);
    prev = now;
  }
  EXPECT_NEAR(g.force_gain(), 0.7, 1e-12);
  // Tracker: down to 0 in 0.7 * 500 = 350 cycles and stays there.
  g.set_mode(ControlMode::kTracker);
  for (int i = 0; i < 349; ++i) g.update();
  EXPECT_GT(g.force_gain(), 0.0);
  g.update();
  EXPECT_NEAR(g.force_gain(), 0.0, 1e-12);
  g.update();
  EXPECT_EQ(g.force_gain(), 0.0);
  EXPECT_FALSE(g.brakes_allowed());
}

TEST(FeedbackGate, StartsAtTheInitialModesValueAndRefusesABadFade) {
  FeedbackGate g;
  g.configure(0.2, 1e-3, ControlMode::kExoNoff);
  EXPECT_EQ(g.force_gain(), 0.0);
  EXPECT_THROW(g.configure(0.0, 1e-3, ControlMode::kExoFf), std::invalid_argument);
  EXPECT_THROW(g.configure(-1.0, 1e-3, ControlMode::kExoFf), std::invalid_argument);
}
