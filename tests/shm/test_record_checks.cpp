// shm record content rules (telemand/shm/record_checks.hpp): which records pass, the first
// problem found, and its two wordings (the link's, with the DDS field names, and the arm's ring
// verdict), as the link's warnings and the device checks print them.
#include "telemand/shm/record_checks.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "telemand/shm/role.hpp"

namespace telemand::shm {
namespace {

std::string wire(const RecordCheck& r) {
  char b[128];
  describe(r, RecordWording::kWire, b, sizeof(b));
  return b;
}

std::string ring(const RecordCheck& r) {
  char b[96];
  describe(r, RecordWording::kRing, b, sizeof(b));
  return b;
}

TeleopCommand posed() {
  TeleopCommand c{};
  c.flags = kCmdPoseValid;
  c.quat_common_hand[0] = 1.0;
  return c;
}

TEST(RecordChecks, CommandWithAPose) {
  TeleopCommand c = posed();
  EXPECT_TRUE(check_command(c).ok());
  EXPECT_EQ(wire(check_command(c)), "");
  c.p_common_hand[1] = std::nan("");
  EXPECT_EQ(wire(check_command(c)), "p_common_hand[1] is nan (expected a finite number)");
  EXPECT_EQ(ring(check_command(c)), "ring command p[1] = nan (expected a finite value)");
  c = posed();
  c.quat_common_hand[0] = 0.0;
  EXPECT_EQ(wire(check_command(c)), "quat_common_hand has norm 0.000000 (expected a unit quaternion, within 0.001)");
  EXPECT_EQ(ring(check_command(c)), "ring command |quat| = 0 (expected 1 +- 1e-3)");
  c = posed();
  c.V_common_hand[4] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(wire(check_command(c)), "twist_common_hand[4] is inf (expected a finite number)");
  EXPECT_EQ(ring(check_command(c)), "ring command V[4] = inf (expected a finite value)");
  c = posed();
  c.glove_q_rad[19] = std::nan("");  // with a pose the glove angles are checked too
  EXPECT_EQ(wire(check_command(c)), "glove_q_rad[19] is nan (expected a finite number)");
  EXPECT_EQ(ring(check_command(c)), "ring command glove_q[19] = nan (expected a finite value)");
}

TEST(RecordChecks, CommandWithoutAPoseHasOnlyItsGloveAnglesChecked) {
  TeleopCommand c{};
  c.flags = kCmdOperatorFault;
  c.p_common_hand[0] = std::nan("");  // no pose: not looked at
  EXPECT_TRUE(check_command(c).ok());
  c.glove_q_rad[3] = std::nan("");
  EXPECT_TRUE(check_command(c).ok());  // no glove angles either (bit 1 clear)
  c.flags |= kCmdGloveValid;
  const RecordCheck r = check_command(c);
  EXPECT_EQ(r.fault, RecordFault::kNotFinite);
  EXPECT_EQ(r.field, RecordField::kCommandGlove);
  EXPECT_EQ(r.index, 3u);
}

TEST(RecordChecks, Feedback) {
  AvatarFeedback f{};
  f.n_joints = 7;
  f.n_hand_channels = 5;
  f.q_avatar_rad[7] = std::nan("");  // beyond n_joints: not looked at
  EXPECT_TRUE(check_feedback(f).ok());
  f.state = 9;
  EXPECT_EQ(wire(check_feedback(f)), "state 9 (expected an ArmState, 0 to 5)");
  EXPECT_EQ(ring(check_feedback(f)), "ring feedback state = 9 (expected an ArmState 0..5)");
  f.state = 2;
  f.n_joints = 12;
  EXPECT_EQ(wire(check_feedback(f)), "n_joints 12 (expected at most 8)");
  EXPECT_EQ(ring(check_feedback(f)), "ring feedback n_joints = 12 (expected <= 8)");
  f.n_joints = 7;
  f.n_hand_channels = 13;
  EXPECT_EQ(wire(check_feedback(f)), "n_hand_channels 13 (expected at most 12)");
  f.n_hand_channels = 5;
  f.F_ext_hand[0] = std::nan("");
  EXPECT_EQ(wire(check_feedback(f)), "wrench_ext_hand[0] is nan (expected a finite number)");
  EXPECT_EQ(ring(check_feedback(f)), "ring feedback F_ext_hand[0] = nan (expected a finite value)");
  f.F_ext_hand[0] = 0.0;
  f.q_avatar_rad[6] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(wire(check_feedback(f)), "q_avatar_rad[6] is inf (expected a finite number)");
  EXPECT_EQ(ring(check_feedback(f)), "ring feedback q[6] = inf (expected a finite value)");
  f.q_avatar_rad[6] = 0.0;
  f.finger_current_mA[4] = std::nan("");
  EXPECT_EQ(wire(check_feedback(f)), "finger_current_ma[4] is nan (expected a finite number)");
  EXPECT_EQ(ring(check_feedback(f)), "ring feedback current_mA[4] = nan (expected a finite value)");
}

TEST(RecordChecks, TextIsTruncatedToTheBuffer) {
  TeleopCommand c = posed();
  c.V_common_hand[0] = std::nan("");
  char b[8];
  describe(check_command(c), RecordWording::kWire, b, sizeof(b));
  EXPECT_EQ(std::string(b), "twist_c");
}

TEST(Role, NamesAndWireValues) {
  EXPECT_STREQ(role_name(Role::kBoth), "both");
  EXPECT_STREQ(role_name(Role::kOperator), "operator");
  EXPECT_STREQ(role_name(Role::kAvatar), "avatar");
  EXPECT_STREQ(role_name(std::uint32_t{2}), "avatar");
  EXPECT_STREQ(role_name(std::uint32_t{7}), "unknown");
  EXPECT_EQ(static_cast<std::uint32_t>(Role::kOperator), 1u);  // DaemonStatus, LinkQuality, LinkStatus
}

}  // namespace
}  // namespace telemand::shm
