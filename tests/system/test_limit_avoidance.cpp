// Limit avoidance, whole daemon in lockstep time (docs/control.md; paper, "Predictive Limit
// Avoidance"). config/scenarios/limit_push.yaml: the virtual human twists the left operator handle
// 86 deg about the palm's approach axis, far beyond the 31 deg operator joint 7 has to its upper
// URDF limit (the avatar's joint 7, teleoperated, has 33 deg), holds the twist, releases it, and then
// both hands wave fast (yaw strokes whose target rate exceeds what the joint velocity limits allow).
//
// Expected, from the URDF limits, the configured thresholds (t_p 10 deg, t_v 40 deg/s) and the
// virtual human's strength (sim_ode defaults: 20 Nm/rad, torque limit 8 Nm):
//   - no joint of any arm crosses its position or velocity limit, and no avatar arm needs its
//     safety stop (the avoidance, not the last-resort stop, keeps the limits);
//   - operator joint 7 enters the avoidance zone (d_pos < t_p) and stops short of the limit while
//     the human twists with all its strength: the felt resisting torque grows as d_pos shrinks,
//     from next to nothing outside the zone to the human's limit;
//   - alpha follows the paper's formula alpha = clamp(2 min(d_p/t_p, d_v/t_v) - 1, 0, 1) computed
//     here from q, dq and the URDF, falling with d_pos; in the fast waves the velocity avoidance
//     takes alpha of the fastest joint to 0.
// The shipped gains (gamma_p = gamma_v = 2, tau_max 20 Nm) hold these limits; they are not tuned.
#include <algorithm>
#include <cstdio>

#include "system/system_util.hpp"

using namespace telemand;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kHumanTorqueLimitNm = 8.0;  // sim_ode virtual_human.torque_limit_Nm default
constexpr double kScriptedTwistRad = 1.5;    // limit_push.yaml, left hand, rpy roll
constexpr std::size_t kJ7 = 6;

double d_pos(const rt::JointLimits& L, const shm::ArmSample& s, std::size_t j) {
  return std::min(s.q_rad[j] - L.q_min_rad[static_cast<Eigen::Index>(j)],
                  L.q_max_rad[static_cast<Eigen::Index>(j)] - s.q_rad[j]);
}
double d_vel(const rt::JointLimits& L, const shm::ArmSample& s, std::size_t j) {
  return L.dq_max_rad_s[static_cast<Eigen::Index>(j)] - std::abs(s.dq_rad_s[j]);
}

}  // namespace

TEST(LimitAvoidance, TwistIntoTheWristLimitAndWaveFast) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("limit_push.yaml", "limit_avoidance");
  const double t_p = cfg.operator_params.limit_avoidance.t_p_rad;
  const double t_v = cfg.operator_params.limit_avoidance.t_v_rad_s;
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) models[i] = systest::arm_model(cfg, static_cast<shm::ArmId>(i));
  const std::vector<double> q0_op = cfg.arms[0].q_initial_rad;

  systest::LockstepRun run(cfg);
  run.step(13000);
  const systest::Recording& rec = run.rec();
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    ASSERT_EQ(rec.samples[i].size(), 13000u);
    ASSERT_EQ(rec.probes[i].size(), 13000u);
    EXPECT_EQ(rec.lost[i], 0u);
  }

  // 1. No joint of any arm crosses a position or velocity limit, in any cycle.
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const rt::JointLimits& L = models[i]->limits();
    const auto n = static_cast<std::size_t>(L.q_min_rad.size());
    double min_dp = 1e9, max_ratio_v = 0.0;
    std::size_t jp = 0, jv = 0;
    for (const shm::ArmSample& s : rec.samples[i]) {
      ASSERT_EQ(s.n_joints, n);
      for (std::size_t j = 0; j < n; ++j) {
        if (d_pos(L, s, j) < min_dp) {
          min_dp = d_pos(L, s, j);
          jp = j;
        }
        const double r = std::abs(s.dq_rad_s[j]) / L.dq_max_rad_s[static_cast<Eigen::Index>(j)];
        if (r > max_ratio_v) {
          max_ratio_v = r;
          jv = j;
        }
      }
    }
    std::printf(
        "%-14s closest to a position limit: joint %zu %.2f deg; fastest: joint %zu at %.1f %% of its velocity limit\n",
        shm::arm_name(static_cast<shm::ArmId>(i)), jp + 1, min_dp * kRadToDeg, jv + 1, 100.0 * max_ratio_v);
    EXPECT_GT(min_dp, 0.0) << shm::arm_name(static_cast<shm::ArmId>(i)) << " joint " << jp + 1
                           << " crossed its position limit";
    EXPECT_LT(max_ratio_v, 1.0) << shm::arm_name(static_cast<shm::ArmId>(i)) << " joint " << jv + 1
                                << " crossed its velocity limit";
  }
  // The avoidance keeps the limits, not the safety stop: the avatar arms track throughout.
  for (const shm::Event& e : rec.events) {
    EXPECT_NE(e.code, shm::kEventSafetyStop) << "at " << e.stamp_ns * 1e-9 << " s: " << e.text;
  }
  for (std::uint32_t i = 2; i < shm::kNumArms; ++i) {
    for (std::size_t k = 3000; k < 13000; ++k)
      ASSERT_EQ(systest::state_of(rec.samples[i][k]), shm::ArmState::kTracking) << k;
  }

  // 2. The twist (3.5 s .. 8 s): operator joint 7 is driven into its avoidance zone.
  const rt::JointLimits& Lo = models[0]->limits();
  const rt::JointLimits& La = models[2]->limits();
  const double room_rad = Lo.q_max_rad[kJ7] - q0_op[kJ7];
  ASSERT_GT(kScriptedTwistRad, 2.0 * room_rad) << "the scripted target must lie well beyond the limit";
  const auto& os = rec.samples[0];
  const auto& op = rec.probes[0];
  std::size_t k_min = 3500, j_nearest = kJ7;
  double d_nearest = 1e9;
  for (std::size_t k = 3500; k < 8000; ++k) {
    for (std::size_t j = 0; j < 7; ++j) {
      if (d_pos(Lo, os[k], j) < d_nearest) {
        d_nearest = d_pos(Lo, os[k], j);
        j_nearest = j;
      }
    }
    if (d_pos(Lo, os[k], kJ7) < d_pos(Lo, os[k_min], kJ7)) k_min = k;
  }
  EXPECT_EQ(j_nearest, kJ7) << "the twist about the approach axis is joint 7's";
  const double d_min = d_pos(Lo, os[k_min], kJ7);
  double d_min_avatar = 1e9;
  for (std::size_t k = 3500; k < 8000; ++k) d_min_avatar = std::min(d_min_avatar, d_pos(La, rec.samples[2][k], kJ7));
  std::printf(
      "twist: operator joint 7 from %.1f deg to %.2f deg of its limit (t = %.3f s); avatar joint 7 down to %.2f deg\n",
      room_rad * kRadToDeg, d_min * kRadToDeg, static_cast<double>(k_min) * 1e-3, d_min_avatar * kRadToDeg);
  EXPECT_LT(d_min, t_p);
  EXPECT_GT(d_min, 0.0);
  EXPECT_LT(d_min_avatar, t_p) << "the teleoperated avatar wrist follows into its own zone";

  // The felt resisting torque: the human's torque about the twist axis (common x) on the handle,
  // averaged in bands of d_pos on the way in. It grows as the joint approaches the limit.
  const double edges_deg[] = {15.0, 10.0, 9.0, 8.0, 7.0};
  std::vector<double> band_torque;
  for (std::size_t b = 0; b < std::size(edges_deg); ++b) {
    const double hi = edges_deg[b] / kRadToDeg;
    const double lo = b + 1 < std::size(edges_deg) ? edges_deg[b + 1] / kRadToDeg : 0.0;
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t k = 3500; k <= k_min; ++k) {
      const double d = d_pos(Lo, os[k], kJ7);
      if (d < hi && d >= lo) {
        sum += op[k].F_human_common[3];
        ++count;
      }
    }
    ASSERT_GT(count, 5u) << "band " << b;
    band_torque.push_back(sum / static_cast<double>(count));
    std::printf("  d_pos in [%4.1f, %4.1f) deg: human twist torque %.2f Nm (%zu cycles)\n", lo * kRadToDeg,
                hi * kRadToDeg, band_torque.back(), count);
  }
  for (std::size_t b = 1; b < band_torque.size(); ++b) EXPECT_GT(band_torque[b], band_torque[b - 1]) << "band " << b;
  EXPECT_LT(band_torque[0], 0.2 * kHumanTorqueLimitNm) << "outside the zone the arm follows the twist freely";
  // Holding the twist (7 s .. 8 s): the human twists with all its strength and the joint stays out.
  double hold_torque = 0.0, hold_norm = 0.0, hold_d_min = 1e9;
  for (std::size_t k = 7000; k < 8000; ++k) {
    hold_torque += op[k].F_human_common[3] / 1000.0;
    hold_norm += systest::vec3(op[k].F_human_common + 3).norm() / 1000.0;
    hold_d_min = std::min(hold_d_min, d_pos(Lo, os[k], kJ7));
  }
  std::printf(
      "hold: human torque %.2f Nm (%.2f Nm about the twist axis; its limit %.1f Nm), joint 7 at %.2f deg of its "
      "limit\n",
      hold_norm, hold_torque, kHumanTorqueLimitNm, hold_d_min * kRadToDeg);
  EXPECT_GT(hold_norm, 0.99 * kHumanTorqueLimitNm) << "the human twists with all its strength";
  EXPECT_GT(hold_torque, 0.8 * kHumanTorqueLimitNm);
  EXPECT_GT(hold_d_min, 0.0);

  // alpha: the paper's formula from the measured q, dq and the URDF, in every cycle of the run.
  double max_alpha_err = 0.0;
  for (const shm::ArmSample& s : os) {
    for (std::size_t j = 0; j < 7; ++j) {
      const double expect = std::clamp(2.0 * std::min(d_pos(Lo, s, j) / t_p, d_vel(Lo, s, j) / t_v) - 1.0, 0.0, 1.0);
      max_alpha_err = std::max(max_alpha_err, std::abs(s.alpha[j] - expect));
    }
  }
  EXPECT_LT(max_alpha_err, 1e-9);
  std::printf("alpha of joint 7 at the closest approach: %.3f (formula: %.3f)\n", os[k_min].alpha[kJ7],
              std::clamp(2.0 * d_min / t_p - 1.0, 0.0, 1.0));
  EXPECT_LT(os[k_min].alpha[kJ7], 0.5);

  // 3. Fast waves (9.5 s .. 12 s): the velocity avoidance engages on both operator arms (alpha of
  //    the fastest joint reaches 0: d_vel <= t_v / 2) while the human's target outruns the arm.
  for (std::uint32_t i = 0; i < 2; ++i) {
    const rt::JointLimits& L = models[i]->limits();
    double min_alpha = 1.0, min_dv = 1e9, max_twist = 0.0;
    for (std::size_t k = 9500; k < 12000; ++k) {
      const shm::ArmSample& s = rec.samples[i][k];
      for (std::size_t j = 0; j < 7; ++j) {
        min_alpha = std::min(min_alpha, s.alpha[j]);
        min_dv = std::min(min_dv, d_vel(L, s, j));
      }
      max_twist = std::max(max_twist, systest::vec3(rec.probes[i][k].F_human_common + 3).norm());
    }
    std::printf(
        "%s waves: smallest velocity margin %.3f rad/s (t_v %.3f), alpha down to %.3f, human torque up to %.2f Nm\n",
        shm::arm_name(static_cast<shm::ArmId>(i)), min_dv, t_v, min_alpha, max_twist);
    EXPECT_LE(min_dv, 0.5 * t_v);
    EXPECT_GT(min_dv, 0.0);
    EXPECT_LT(min_alpha, 1e-9);
    EXPECT_GT(max_twist, 0.95 * kHumanTorqueLimitNm);
  }
}
