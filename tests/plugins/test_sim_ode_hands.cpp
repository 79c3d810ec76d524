// Simulated hands and gloves (docs/hands.md): the SVH (right avatar arm, 9 channels) and SIH (left, 5)
// hands through read_hand/write_hand; channel ranges and speeds from HARDWARE.md; a finger closing
// on the bar draws its current limit while the free fingers stay at their friction current; the
// stalled finger's torque equals the contact wrench about its knuckle (computed here from the
// documented finger layout and the probe's contact wrench); glove brakes block flexion only;
// determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sim_rig.hpp"

namespace telemand::test {
namespace {

// SVH channels (HARDWARE.md): range (rad), current limit (mA); thumb channels close in 4 s, the
// others in 1 s.
constexpr int kSvh = 9, kSih = 5;
constexpr double kSvhRange[kSvh] = {0.97, 0.99, 1.33, 0.80, 1.33, 0.80, 0.98, 0.98, 0.58};
constexpr double kSvhLimit[kSvh] = {500, 500, 300, 350, 300, 350, 300, 300, 500};
constexpr double kSvhClose[kSvh] = {4, 4, 1, 1, 1, 1, 1, 1, 1};
enum SvhChannel { kThumbFlex, kThumbOpp, kIndexDistal, kIndexProx, kMiddleDistal, kMiddleProx, kRing, kPinky, kSpread };

// The documented finger layout of the right hand (docs/sim_ode.md "Hands") from the URDF hand
// box: box in the palm frame x [-0.045, 0.04], y [-0.0475, 0.0475], z [-0.1, 0.11]; fingers of
// 0.095 m from z = 0.11 - 0.095 = 0.015; finger axis 2 mm + half the 18 mm thickness inside the
// palm surface x = 0.04; index on the thumb side (+y) at 3/8 of the width from the middle.
constexpr double kFingerLength = 0.095;
const Eigen::Vector3d kIndexKnuckle_palm(0.04 - 0.002 - 0.009, 0.375 * 0.095, 0.015);

struct Sample {
  tm_hand_state hand{};
  double t_s = 0.0;
};

/// The right avatar arm held still above a table with a small block ("bar" resized) under the
/// index finger only; the hand gets `q_cmd` from t = 0.3 s on.
class BarRig {
 public:
  explicit BarRig(const std::vector<double>& q_cmd, std::uint64_t seed = 1, double noise_mA = 0.0) : q_cmd_(q_cmd) {
    const ArmSpec spec = panda_arm("avatar_right");
    Eigen::Isometry3d T0;
    SimConfig({spec}).model(0)->fk(joint_vec(spec.q.data(), 7), T0);
    // Palm down, fingers forward (test start pose): palm x = -z, palm z = +x, palm y = +y. The
    // block (4 x 2 x 6 cm, 2 kg: it neither slides nor tips) stands on a table 12 cm below the
    // palm, its top 6 cm below the palm, centred 6 cm ahead of the palm centre, under the index
    // finger.
    const Eigen::Vector3d p = T0.translation();
    const double top = p.z() - 0.12;
    const Eigen::Vector3d block = p + T0.linear() * Eigen::Vector3d(0.0, kIndexKnuckle_palm.y() + 0.002, 0.06);
    char opts[512];
    std::snprintf(opts, sizeof(opts),
                  "avatar_world: {table: {top_z_m: %.6f}, vase: {enabled: false}, hole_part: {enabled: false}, "
                  "bar: {xy_m: [%.6f, %.6f], size_m: [0.04, 0.02, 0.06], mass_kg: 2.0}}\n"
                  "hands: {current_noise_mA: %.3f}\n",
                  top, block.x(), block.y(), noise_mA);
    rig_ = std::make_unique<Rig>(spec, std::string(kIdealSensorOptions) + opts, seed);
    R_root_palm_ = T0.linear();
  }

  /// Runs `seconds`; returns the hand states (one per ms) and keeps the mean contact wrench of
  /// the last 0.3 s.
  std::vector<Sample> run(double seconds) {
    std::vector<Sample> out;
    const int steps = static_cast<int>(seconds * 1000);
    int averaged = 0;
    for (int k = 0; k < steps; ++k) {
      const double t = k * 1e-3;
      if (t >= 0.3) {
        tm_hand_command c{};
        c.n_channels = static_cast<std::uint32_t>(q_cmd_.size());
        for (std::size_t i = 0; i < q_cmd_.size(); ++i) c.q_rad[i] = q_cmd_[i];
        EXPECT_EQ(rig_->backend().write_hand(0, c), TM_OK);
      }
      rig_->cycle(rig_->T0().translation(), Eigen::Vector3d::Zero(), 1500.0, 100.0);
      Sample s;
      s.t_s = t + 1e-3;
      EXPECT_EQ(rig_->backend().read_hand(0, s.hand), TM_OK);
      out.push_back(s);
      if (t >= seconds - 0.3) {
        F_contact_ += vec6(rig_->probe().F_contact_common);
        T_palm_ = rig_->T();
        ++averaged;
      }
    }
    F_contact_ /= std::max(averaged, 1);
    return out;
  }

  const Vec6& F_contact() const { return F_contact_; }
  const Eigen::Isometry3d& T_palm() const { return T_palm_; }

 private:
  std::vector<double> q_cmd_;
  std::unique_ptr<Rig> rig_;
  Eigen::Matrix3d R_root_palm_;
  Vec6 F_contact_ = Vec6::Zero();
  Eigen::Isometry3d T_palm_ = Eigen::Isometry3d::Identity();
};

double mean_current(const std::vector<Sample>& s, int c, double from_s) {
  double sum = 0.0;
  int n = 0;
  for (const Sample& x : s) {
    if (x.t_s >= from_s) {
      sum += x.hand.current_mA[c];
      ++n;
    }
  }
  return sum / std::max(n, 1);
}

double max_abs_current(const std::vector<Sample>& s, int c, double from_s, double to_s) {
  double m = 0.0;
  for (const Sample& x : s) {
    if (x.t_s >= from_s && x.t_s < to_s) m = std::max(m, std::abs(x.hand.current_mA[c]));
  }
  return m;
}

TEST(SimOdeHands, DevicesAndCommandChecks) {
  SimConfig cfg({panda_arm("operator_left"), panda_arm("avatar_left"), panda_arm("avatar_right")});
  auto b = cfg.load();
  EXPECT_EQ(b->has_device(0, TM_SLOT_HAND), 0);
  EXPECT_EQ(b->has_device(1, TM_SLOT_HAND), 1);
  EXPECT_EQ(b->has_device(2, TM_SLOT_HAND), 1);
  EXPECT_EQ(b->has_device(0, TM_SLOT_GLOVE), 1);
  EXPECT_EQ(b->has_device(1, TM_SLOT_GLOVE), 0);
  tm_hand_state h{};
  ASSERT_EQ(b->read_hand(2, h), TM_OK);
  EXPECT_EQ(h.n_channels, static_cast<std::uint32_t>(kSvh)) << "a valid (open) state before the first step";
  Lockstep clock(*b);
  for (int k = 0; k < 20; ++k) clock.step();
  EXPECT_EQ(b->read_hand(0, h), TM_FAULT);
  ASSERT_EQ(b->read_hand(1, h), TM_OK);
  EXPECT_EQ(h.n_channels, static_cast<std::uint32_t>(kSih));
  ASSERT_EQ(b->read_hand(2, h), TM_OK);
  EXPECT_EQ(h.n_channels, static_cast<std::uint32_t>(kSvh));
  for (int c = 0; c < kSvh; ++c) EXPECT_EQ(h.q_rad[c], 0.0) << "open at the start";
  tm_hand_command cmd{};
  cmd.n_channels = 5;
  EXPECT_EQ(b->write_hand(2, cmd), TM_FAULT) << "wrong channel count";
  cmd.n_channels = 9;
  cmd.q_rad[3] = NAN;
  EXPECT_EQ(b->write_hand(2, cmd), TM_FAULT) << "non-finite";
  cmd.q_rad[3] = 0.1;
  EXPECT_EQ(b->write_hand(2, cmd), TM_OK);
  EXPECT_EQ(b->write_hand(0, cmd), TM_FAULT) << "operator arm: no hand";

  // Without hands: no device.
  SimConfig off({panda_arm("avatar_right")}, "hands: {enabled: false}");
  auto b_off = off.load();
  EXPECT_EQ(b_off->has_device(0, TM_SLOT_HAND), 0);
  SimConfig none({panda_arm("avatar_right")}, "hands: {types: {avatar_right: none}}");
  EXPECT_EQ(none.load()->has_device(0, TM_SLOT_HAND), 0);
}

// Free motion: every channel runs at its velocity limit (range / close time) to its target,
// never beyond its range whatever the command, and back to 0; the current is the friction
// current only.
TEST(SimOdeHands, ChannelRangesSpeedsAndFreeMotionCurrents) {
  SimConfig cfg({panda_arm("avatar_right")}, std::string(kNoTable) + "hands: {current_noise_mA: 0}\n");
  auto b = cfg.load();
  Lockstep clock(*b);
  std::vector<tm_hand_state> states;
  for (int k = 0; k < 9500; ++k) {
    const double t = k * 1e-3;
    tm_hand_command c{};
    c.n_channels = kSvh;
    // 0..4.5 s: close (far beyond every range); then open (below 0).
    for (int i = 0; i < kSvh; ++i) c.q_rad[i] = t < 4.5 ? 10.0 : -3.0;
    ASSERT_EQ(b->write_hand(0, c), TM_OK);
    clock.step();
    tm_hand_state h{};
    b->read_hand(0, h);
    states.push_back(h);
  }
  // Hand states come at 100 Hz.
  EXPECT_EQ(states[999].stamp_ns - states[989].stamp_ns, 10'000'000u);
  double max_free_current_fraction = 0.0;
  for (int c = 0; c < kSvh; ++c) {
    SCOPED_TRACE(c);
    const double v = kSvhRange[c] / kSvhClose[c];
    // Half of the closing time after the command: half the range (ramp at v; the last 0.05 rad
    // approach exponentially), sampled at the 100 Hz state (<= 10 ms old).
    const int k_half = static_cast<int>(500 * kSvhClose[c]) - 1;
    EXPECT_NEAR(states[static_cast<std::size_t>(k_half)].q_rad[c], 0.5 * kSvhRange[c], v * 0.011 + 1e-9);
    double q_max = 0.0, q_min = 1e9;
    for (const auto& h : states) {
      q_max = std::max(q_max, h.q_rad[c]);
      q_min = std::min(q_min, h.q_rad[c]);
      max_free_current_fraction = std::max(max_free_current_fraction, std::abs(h.current_mA[c]) / kSvhLimit[c]);
    }
    EXPECT_NEAR(q_max, kSvhRange[c], 1e-9) << "reaches its range, no more";
    EXPECT_GE(q_min, 0.0);
    EXPECT_NEAR(states[4450].q_rad[c], kSvhRange[c], 1e-9);
    EXPECT_EQ(states.back().q_rad[c], 0.0) << "back open";
    EXPECT_NEAR(states[4450].current_mA[c], 0.0, 1e-9) << "at rest, no load: no current";
  }
  std::printf("free motion: largest current %.1f %% of the channel's limit\n", 100 * max_free_current_fraction);
  EXPECT_LT(max_free_current_fraction, 0.15);
  EXPECT_GT(max_free_current_fraction, 0.05) << "moving fingers draw their friction current";
}

// The grasp: every finger channel closes fully (thumb and spread stay open); only the index
// finger meets the block. Its channels stall at their current limit, the other fingers reach
// their ranges with no more than the free-motion current.
TEST(SimOdeHands, FingerClosingOnTheBarDrawsCurrentOnlyForThatFinger) {
  std::vector<double> q(kSvh, 0.0);
  for (int c : {kIndexDistal, kIndexProx, kMiddleDistal, kMiddleProx, kRing, kPinky})
    q[static_cast<std::size_t>(c)] = kSvhRange[c];
  BarRig rig(q);
  const auto s = rig.run(2.5);
  const tm_hand_state& end = s.back().hand;
  for (int c = 0; c < kSvh; ++c) {
    std::printf("  channel %d: q %.3f / %.3f rad, current at the end %.1f mA (limit %.0f), max while closing %.1f mA\n",
                c, end.q_rad[c], kSvhRange[c], mean_current(s, c, 2.2), kSvhLimit[c], max_abs_current(s, c, 0.3, 1.3));
  }
  // The index finger is stopped by the block: below its range, at least one channel at its
  // limit, its current above any free finger's.
  const double index = std::max(mean_current(s, kIndexDistal, 2.2) / kSvhLimit[kIndexDistal],
                                mean_current(s, kIndexProx, 2.2) / kSvhLimit[kIndexProx]);
  EXPECT_LT(end.q_rad[kIndexProx] + end.q_rad[kIndexDistal], kSvhRange[kIndexProx] + kSvhRange[kIndexDistal] - 0.1);
  EXPECT_GT(index, 0.95);
  for (int c : {kMiddleDistal, kMiddleProx, kRing, kPinky}) {
    SCOPED_TRACE(c);
    EXPECT_NEAR(end.q_rad[c], kSvhRange[c], 1e-9) << "free finger closes fully";
    EXPECT_NEAR(mean_current(s, c, 2.2), 0.0, 1e-6) << "at rest without load";
    EXPECT_LT(max_abs_current(s, c, 0.3, 2.5) / kSvhLimit[c], 0.15) << "free-motion current only";
  }
  for (int c : {kThumbFlex, kThumbOpp, kSpread}) EXPECT_EQ(end.q_rad[c], 0.0);
}

// A stalled straight finger (only the index proximal channel driven, far beyond the contact
// angle): the block's wrench about the index knuckle axis equals the channel's torque limit,
// k_t I_max = 0.015 N/mA * 0.095 m * 350 mA (fingertip force slope of HARDWARE.md times the
// finger length), and the current reads the limit.
TEST(SimOdeHands, StalledFingerTorqueEqualsTheContactMomentAboutTheKnuckle) {
  std::vector<double> q(kSvh, 0.0);
  q[kIndexProx] = kSvhRange[kIndexProx];
  BarRig rig(q);
  const auto s = rig.run(2.0);
  const tm_hand_state& end = s.back().hand;
  const Eigen::Isometry3d& T = rig.T_palm();
  const Eigen::Vector3d F = rig.F_contact().head<3>(), M_palm = rig.F_contact().tail<3>();
  const Eigen::Vector3d knuckle = T * kIndexKnuckle_palm;
  const Eigen::Vector3d axis = T.linear().col(1);  // flexion about the palm y axis
  const double M_knuckle = axis.dot(M_palm + (T.translation() - knuckle).cross(F));
  const double tau_limit = 0.015 * kFingerLength * 350.0;
  std::printf(
      "stalled index: q %.3f rad, current %.1f mA, contact moment about the knuckle %.4f Nm (limit %.4f Nm), "
      "contact force [%.2f %.2f %.2f] N\n",
      end.q_rad[kIndexProx], end.current_mA[kIndexProx], M_knuckle, tau_limit, F.x(), F.y(), F.z());
  EXPECT_GT(end.q_rad[kIndexProx], 0.1);
  EXPECT_LT(end.q_rad[kIndexProx], kSvhRange[kIndexProx] - 0.1);
  EXPECT_NEAR(end.current_mA[kIndexProx], 350.0, 0.5);
  EXPECT_NEAR(-M_knuckle, tau_limit, 0.02 * tau_limit) << "the block pushes the finger open with the motor's torque";
  EXPECT_GT(F.norm(), tau_limit / kFingerLength) << "force >= torque / finger length";
}

// Same seed: bit-identical hand states; another seed: other current noise, same motion.
TEST(SimOdeHands, Deterministic) {
  std::vector<double> q(kSvh, 0.0);
  for (int c : {kIndexDistal, kIndexProx, kMiddleProx, kRing}) q[static_cast<std::size_t>(c)] = kSvhRange[c];
  const auto a = BarRig(q, 3, 2.0).run(1.2);
  const auto b = BarRig(q, 3, 2.0).run(1.2);
  const auto c = BarRig(q, 4, 2.0).run(1.2);
  bool same = true, same_q = true, same_current_other_seed = true;
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (int i = 0; i < kSvh; ++i) {
      same = same && a[k].hand.q_rad[i] == b[k].hand.q_rad[i] && a[k].hand.current_mA[i] == b[k].hand.current_mA[i];
      same_q = same_q && a[k].hand.q_rad[i] == c[k].hand.q_rad[i];
      same_current_other_seed = same_current_other_seed && a[k].hand.current_mA[i] == c[k].hand.current_mA[i];
    }
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(same_q);
  EXPECT_FALSE(same_current_other_seed);
}

// The left SIH hand [EST]: 5 channels of 0..1.5 rad, 1 s for the full range (opposition 2 s).
TEST(SimOdeHands, SihChannels) {
  SimConfig cfg({panda_arm("avatar_left")}, std::string(kNoTable));
  auto b = cfg.load();
  Lockstep clock(*b);
  tm_hand_state h{};
  for (int k = 0; k < 2400; ++k) {
    tm_hand_command c{};
    c.n_channels = kSih;
    for (int i = 0; i < kSih; ++i) c.q_rad[i] = 2.0;
    ASSERT_EQ(b->write_hand(0, c), TM_OK);
    clock.step();
    b->read_hand(0, h);
    if (k == 749) {
      for (int i = 0; i < kSih; ++i) {
        const double v = i == 1 ? 0.75 : 1.5;  // opposition: full range in 2 s
        EXPECT_NEAR(h.q_rad[i], v * 0.75, v * 0.011);
      }
    }
  }
  for (int i = 0; i < kSih; ++i) EXPECT_NEAR(h.q_rad[i], 1.5, 1e-9);
}

// ------------------------------------------------------------------------------- gloves -----

// Minimum-jerk grip of tests/plugins/data/grip_ramp.yaml: 0 -> 1 over [0, 2] s, 1 -> 0 over [2, 4] s.
double grip_at(double t) {
  const auto s = [](double tau) { return tau * tau * tau * (10 - 15 * tau + 6 * tau * tau); };
  if (t <= 0) return 0.0;
  if (t < 2) return s(t / 2);
  if (t < 4) return 1.0 - s((t - 2) / 2);
  return 0.0;
}

// The virtual operator's fingers follow the grip; the index brake, engaged at 0.8 s, holds the
// index angles at their values at engagement while the grip closes further, lets them follow the
// opening grip below that (extension free), and releases them at 3.8 s. A brake level below the
// engage threshold (0.5) does nothing.
TEST(SimOdeHands, GloveBrakeBlocksFlexionOnly) {
  const std::array<double, 20> range = {0.60, 0.50, 0.70, 0.80, 0.20, 1.20, 1.40, 1.00, 0.15, 1.30,
                                        1.50, 1.00, 0.15, 1.30, 1.50, 1.00, 0.20, 1.20, 1.40, 0.90};
  SimConfig cfg({panda_arm("operator_left")}, "", source_path("tests/plugins/data/grip_ramp.yaml"), 1, false);
  auto b = cfg.load();
  Lockstep clock(*b);
  constexpr int kEngage = 800, kRelease = 3800;
  int checked_blocked = 0, checked_free = 0, checked_follow = 0;
  for (int k = 0; k < 5000; ++k) {
    tm_glove_command gc{};
    if (k >= kEngage && k < kRelease) gc.brake[1] = 1.0;  // index
    gc.brake[2] = 0.3;                                    // middle: below the threshold
    ASSERT_EQ(b->write_glove(0, gc), TM_OK);
    clock.step();
    tm_glove_state g{};
    ASSERT_EQ(b->read_glove(0, g), TM_OK);
    if (g.stamp_ns == 0) continue;
    // The glove sample at stamp t shows the grip of the step that ended at t (sampled at t - 1 ms).
    const double t_sample = static_cast<double>(g.stamp_ns) * 1e-9 - 1e-3;
    const double grip = grip_at(t_sample);
    const double block = grip_at(kEngage * 1e-3);
    const bool braked = t_sample >= kEngage * 1e-3 && t_sample < kRelease * 1e-3;
    for (int j = 0; j < 20; ++j) {
      double expected = grip * range[static_cast<std::size_t>(j)];
      if (j / 4 == 1 && braked) expected = std::min(expected, block * range[static_cast<std::size_t>(j)]);
      ASSERT_NEAR(g.q_rad[j], expected, 1e-9) << "joint " << j << " at t = " << t_sample;
    }
    if (braked && grip > block + 0.1) ++checked_blocked;
    if (braked && grip < block - 0.1) ++checked_free;
    if (!braked && t_sample < kEngage * 1e-3 && grip > 0.05) ++checked_follow;
  }
  EXPECT_GT(checked_blocked, 100);
  EXPECT_GT(checked_free, 50);
  EXPECT_GT(checked_follow, 50);
}

}  // namespace
}  // namespace telemand::test
