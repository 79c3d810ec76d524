// Hand control end to end in lockstep time (docs/hands.md, a lockstep grasp scenario): the virtual
// operator's right hand closes (config/scenarios/grasp_bar.yaml), the simulated glove reports the
// grip, the operator arm thread sends the 20 glove angles in its TeleopCommand, the avatar arm
// thread maps them onto the SVH hand's 9 channels and reports the motor currents in its
// AvatarFeedback, and the operator arm thread switches the glove brakes from those currents.
//
// The bar is a fixed obstacle in front of the right palm, under the index finger only (the same
// placement as the sim's FingerClosingOnTheBarDrawsCurrentOnlyForThatFinger block): the index finger
// stalls on it and draws its current limit; middle, ring and little finger close freely.
//
// What is observable of the brakes: the simulated glove blocks flexion of a braked finger, so its
// reported angles (carried in the TeleopCommand ring) stay at the value of the moment of engagement
// while the scripted grip closes further (docs/sim_ode.md "Glove"). Independently of the daemon's
// BrakeSwitch, the test applies the configured thresholds with hysteresis to the published currents
// and checks that exactly those fingers are blocked.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

// Glove ranges of the simulated glove (docs/sim_ode.md "Glove"), rad, 4 per finger, thumb first.
constexpr double kGloveRange[20] = {0.60, 0.50, 0.70, 0.80, 0.20, 1.20, 1.40, 1.00, 0.15, 1.30,
                                    1.50, 1.00, 0.15, 1.30, 1.50, 1.00, 0.20, 1.20, 1.40, 0.90};
const char* const kFinger[5] = {"thumb", "index", "middle", "ring", "little"};

}  // namespace

TEST(GraspSystem, IndexStallsOnTheBarAndOnlyItsGloveBrakeEngages) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios/grasp_bar.yaml";
  ov.instance = "test_grasp_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml", ov);
  cfg.loop_scenario = false;
  cfg.seed = 3;

  // The bar in the right palm's frame at q_initial (palm x: normal, y: index side for the right
  // hand, z: approach): centre (0.09, 0.0376, 0.06) m, 6 x 2 x 4 cm; the palm surface is at
  // x = 0.04, the index finger's axis at y = 3/8 of the 0.095 m width, so the bar faces the index
  // finger 2 cm in front of the palm and clears the middle finger (y <= 0.021 m) by 7 mm.
  const daemon::ArmConfig& ar = cfg.arms[static_cast<std::size_t>(shm::ArmId::kAvatarRight)];
  const auto model = rt::ArmModel::load(ar.model);
  rt::JointVec q0(model->n_joints());
  for (int i = 0; i < model->n_joints(); ++i) q0[i] = ar.q_initial_rad[static_cast<std::size_t>(i)];
  Eigen::Isometry3d T0;
  model->fk(q0, T0);
  const Eigen::Vector3d c = T0 * Eigen::Vector3d(0.09, 0.375 * 0.095 + 0.002, 0.06);
  const Eigen::Vector3d ypr = T0.linear().eulerAngles(2, 1, 0);
  // No table: with it, the curling ring and little fingertips touch its top (the palm starts
  // 0.11 m above it, pitched 15 deg down): 266 / 264 mA for 140 / 50 ms around 5.2 s, real
  // contact their brakes rightly report; without it they read 38 mA. The bar is then the only
  // thing a finger can touch, so "exactly the fingers in contact" is exactly the index finger.
  char opts[512];
  std::snprintf(opts, sizeof opts,
                "avatar_world: {table: {enabled: false}, vase: {enabled: false}, hole_part: {enabled: false}, bar: {enabled: false}, "
                "obstacles: [{name: bar, size_m: [0.06, 0.02, 0.04], xyz_m: [%.6f, %.6f, %.6f], "
                "rpy_rad: [%.6f, %.6f, %.6f]}]}\n",
                c.x(), c.y(), c.z(), ypr[2], ypr[1], ypr[0]);
  cfg.backend.options_yaml += "\n";
  cfg.backend.options_yaml += opts;
  std::printf("right palm at q_initial: [%.3f %.3f %.3f], bar %s", T0.translation().x(), T0.translation().y(),
              T0.translation().z(), opts);

  daemon::Runtime runtime(cfg);
  const shm::Segment& seg = runtime.segment();
  shm::RingReader<shm::AvatarFeedback> fb_r(seg.ring("fb.right"));
  shm::RingReader<shm::TeleopCommand> cmd_r(seg.ring("cmd.right"));
  std::vector<shm::AvatarFeedback> fbs;
  std::vector<shm::TeleopCommand> cmds;
  for (int chunk = 0; chunk < 9000 / 20; ++chunk) {
    runtime.step_lockstep(20);
    shm::AvatarFeedback f;
    while (fb_r.try_read(f) == shm::RingReader<shm::AvatarFeedback>::Result::kOk) fbs.push_back(f);
    shm::TeleopCommand m;
    while (cmd_r.try_read(m) == shm::RingReader<shm::TeleopCommand>::Result::kOk) cmds.push_back(m);
  }
  ASSERT_GT(fbs.size(), 8000u);
  ASSERT_GT(cmds.size(), 5000u);

  // The hand reports its 9 channels.
  EXPECT_EQ(fbs.back().n_hand_channels, 9u);

  // Brake state the configured thresholds give for the published currents (own hysteresis).
  const rt::HandMapConfig& map = cfg.hands.right.map;
  bool on[5] = {false, false, false, false, false};
  double peak_mA[5] = {0, 0, 0, 0, 0};
  std::uint64_t first_on_ns[5] = {0, 0, 0, 0, 0};
  int cycles_on[5] = {0, 0, 0, 0, 0};
  for (const auto& f : fbs) {
    double I[5] = {0, 0, 0, 0, 0};
    for (int ch = 0; ch < 9; ++ch) {
      for (int fi = 0; fi < 5; ++fi) {
        if ((map.finger_mask[static_cast<std::size_t>(ch)] >> fi) & 1u)
          I[fi] = std::max(I[fi], std::abs(f.finger_current_mA[ch]));
      }
    }
    for (int fi = 0; fi < 5; ++fi) {
      peak_mA[fi] = std::max(peak_mA[fi], I[fi]);
      if (I[fi] > map.current_on_mA[static_cast<std::size_t>(fi)]) {
        if (!on[fi] && first_on_ns[fi] == 0) first_on_ns[fi] = f.stamp_ns;
        on[fi] = true;
      } else if (I[fi] <
                 map.current_on_mA[static_cast<std::size_t>(fi)] - map.hysteresis_mA[static_cast<std::size_t>(fi)]) {
        on[fi] = false;
      }
      cycles_on[fi] += on[fi] ? 1 : 0;
    }
  }

  // The glove at the end: grip 1 for the last 3 s, so a free finger reads its full range; a
  // blocked one stays at the angles of its engagement.
  const shm::TeleopCommand& last = cmds.back();
  ASSERT_NE(last.flags & 2u, 0u) << "the command carries the glove";
  bool blocked[5];
  for (int fi = 0; fi < 5; ++fi) {
    double deficit = 0.0;  // summed (range - reading) over the finger's four joints
    for (int k = 0; k < 4; ++k) deficit += kGloveRange[4 * fi + k] - last.glove_q_rad[4 * fi + k];
    blocked[fi] = deficit > 0.05;
    std::printf(
        "  %-6s peak current %6.1f mA (on at %.0f mA), over the threshold first at %.3f s for %d ms, state at the end "
        "%s, glove deficit %.3f rad -> %s\n",
        kFinger[fi], peak_mA[fi], map.current_on_mA[static_cast<std::size_t>(fi)], first_on_ns[fi] * 1e-9,
        cycles_on[fi], on[fi] ? "on " : "off", deficit, blocked[fi] ? "BLOCKED" : "free");
    EXPECT_GT(deficit, -1e-9);
    if (!blocked[fi]) {
      EXPECT_NEAR(deficit, 0.0, 1e-6) << kFinger[fi] << ": a free finger follows the grip";
    }
  }
  // The index finger is the one in contact: its current passed the threshold and its brake holds.
  EXPECT_TRUE(on[1]);
  EXPECT_TRUE(blocked[1]);
  EXPECT_GT(first_on_ns[1], 4'000'000'000ull) << "no brake before the grip starts";
  // Thumb, middle, ring and little close freely past the bar: their brake never engages, not
  // even for one cycle.
  for (int fi : {0, 2, 3, 4}) {
    EXPECT_FALSE(on[fi]) << kFinger[fi];
    EXPECT_FALSE(blocked[fi]) << kFinger[fi];
    EXPECT_EQ(cycles_on[fi], 0) << kFinger[fi] << ": a brake engaged on a finger touching nothing";
  }
  // Exactly the fingers whose current is over the threshold are blocked (the thumb included).
  for (int fi = 0; fi < 5; ++fi) EXPECT_EQ(on[fi], blocked[fi]) << kFinger[fi];
}
