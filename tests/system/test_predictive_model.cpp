// Predictive avatar model under a motion-execution delay, whole daemon in lockstep time (docs/control.md
// item 5; paper, "Predictive Limit Avoidance": the operator side predicts the avatar arm's joint
// configuration from the operator's own hand pose, so it meets the avatar's limits before the
// delayed avatar gets there). config/scenarios/predictive_delay.yaml with
// emulation.command_delay_ms = 200 (operator -> avatar, the paper's evaluation delay).
//
// Expected: the predicted avatar joints (operator ArmSample.q_model_rad, IK of the current operator
// hand pose) run ahead of the measured avatar joints (avatar ArmSample.q_rad) by the time the
// avatar needs to get there: the configured 200 ms for the command to arrive plus the avatar
// impedance's own tracking lag behind the goal it has received. Each lag is estimated as the time
// shift s minimising the mean squared difference E(s) = mean_t |a(t) - b(t + s)|^2 over the moving
// part of the run, refined by a parabola through the three best shifts:
//   - operator hand -> avatar goal in use: the emulated delay itself (exactly 200 ms);
//   - avatar goal in use -> avatar hand: its tracking lag, position and orientation (independent of
//     the predictive model; the rotational impedance, 60 Nm/rad, lags more than the translational);
//   - q_model -> avatar q: the prediction's lead, expected from 200 ms to 200 ms + the tracking lag
//     + 30 ms (the joint-space comparison also carries the avatar's slower wrist and null-space
//     motion, which neither Cartesian lag captures).
#include <cstdio>
#include <functional>

#include "system/system_util.hpp"

using namespace telemand;

namespace {

constexpr double kDelayS = 0.2;
using Signal = std::function<Eigen::VectorXd(std::size_t)>;

struct Lag {
  double lag_ms = 0.0;    // refined shift of b behind a
  double rms_best = 0.0;  // rms |a(t) - b(t + s)| at the best integer shift
  double rms_zero = 0.0;  // ... unshifted
};

// Shift (1 ms cycles, 0 .. max_shift) by which b lags a over a's samples [begin, end).
Lag estimate_lag(const Signal& a, const Signal& b, std::size_t begin, std::size_t end, std::size_t max_shift) {
  std::vector<double> e(max_shift + 1, 0.0);
  std::size_t best = 0;
  for (std::size_t s = 0; s <= max_shift; ++s) {
    for (std::size_t k = begin; k < end; ++k) e[s] += (a(k) - b(k + s)).squaredNorm();
    e[s] /= static_cast<double>(end - begin);
    if (e[s] < e[best]) best = s;
  }
  Lag r;
  r.lag_ms = static_cast<double>(best);
  if (best > 0 && best < max_shift) {
    const double den = e[best - 1] - 2.0 * e[best] + e[best + 1];
    if (den > 0.0) r.lag_ms += 0.5 * (e[best - 1] - e[best + 1]) / den;
  }
  r.rms_best = std::sqrt(e[best]);
  r.rms_zero = std::sqrt(e[0]);
  return r;
}

}  // namespace

TEST(PredictiveModel, PredictionLeadsTheDelayedAvatarByTheDelay) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("predictive_delay.yaml", "predictive_model");
  cfg.emulation.command.delay_ms = kDelayS * 1e3;
  ASSERT_TRUE(cfg.operator_params.predictive.enabled);
  systest::LockstepRun run(cfg);
  run.step(13000);
  const systest::Recording& rec = run.rec();
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    ASSERT_EQ(rec.samples[i].size(), 13000u);
    EXPECT_EQ(rec.lost[i], 0u);
  }

  for (std::uint32_t side = 0; side < 2; ++side) {
    const auto& os = rec.samples[side];
    const auto& as = rec.samples[side + 2];
    const auto n = static_cast<Eigen::Index>(os[0].n_joints);
    // The avatar starts initialising when the first (delayed) command arrives.
    std::size_t first_cmd = 0;
    while (first_cmd < as.size() && systest::state_of(as[first_cmd]) == shm::ArmState::kIdle) ++first_cmd;
    EXPECT_NEAR(static_cast<double>(first_cmd) * 1e-3, kDelayS, 0.0015);
    // The model runs (IK converged) through the motion; the avatar tracks.
    std::size_t converged = 0;
    for (std::size_t k = 3500; k < 12500; ++k) {
      converged += os[k].ik_status == 0 ? 1u : 0u;
      ASSERT_EQ(systest::state_of(as[k]), shm::ArmState::kTracking) << k;
    }
    EXPECT_GT(converged, 9000u * 95 / 100) << "IK converged in only " << converged << " of 9000 cycles";

    // Over the motion (3.5 s .. 12 s of operator time), shifts 0 .. 400 ms.
    const std::size_t begin = 3500, end = 12000, max_shift = 400;
    const Signal op_hand = [&](std::size_t k) -> Eigen::VectorXd { return systest::vec3(os[k].p_common_hand); };
    const Signal av_goal = [&](std::size_t k) -> Eigen::VectorXd { return systest::vec3(as[k].p_common_goal); };
    const Signal av_hand = [&](std::size_t k) -> Eigen::VectorXd { return systest::vec3(as[k].p_common_hand); };
    const auto quat = [](const double* q) -> Eigen::VectorXd {
      Eigen::VectorXd v = Eigen::Map<const Eigen::Vector4d>(q);
      return v[0] < 0.0 ? Eigen::VectorXd(-v) : v;
    };
    const Signal av_goal_rot = [&](std::size_t k) { return quat(as[k].quat_common_goal); };
    const Signal av_hand_rot = [&](std::size_t k) { return quat(as[k].quat_common_hand); };
    const Signal q_model = [&](std::size_t k) -> Eigen::VectorXd {
      return Eigen::Map<const Eigen::VectorXd>(os[k].q_model_rad, n);
    };
    const Signal q_avatar = [&](std::size_t k) -> Eigen::VectorXd {
      return Eigen::Map<const Eigen::VectorXd>(as[k].q_rad, n);
    };
    const Lag link = estimate_lag(op_hand, av_goal, begin, end, max_shift);
    const Lag tracking = estimate_lag(av_goal, av_hand, begin, end, max_shift);
    const Lag tracking_rot = estimate_lag(av_goal_rot, av_hand_rot, begin, end, max_shift);
    const double lo_ms = kDelayS * 1e3 + std::min(tracking.lag_ms, tracking_rot.lag_ms);
    const double hi_ms = kDelayS * 1e3 + std::max(tracking.lag_ms, tracking_rot.lag_ms);
    const Lag lead = estimate_lag(q_model, q_avatar, begin, end, max_shift);
    std::printf(
        "side %u: avatar leaves idle at %.3f s; operator hand -> avatar goal %.1f ms (configured %.0f ms); "
        "avatar goal -> hand (tracking lag) %.1f ms position, %.1f ms orientation\n",
        side, static_cast<double>(first_cmd) * 1e-3, link.lag_ms, kDelayS * 1e3, tracking.lag_ms, tracking_rot.lag_ms);
    std::printf(
        "side %u: predicted avatar joints lead the measured ones by %.1f ms (delay + tracking lag: %.1f .. %.1f ms); "
        "rms joint difference %.4f rad at that shift, %.4f rad unshifted\n",
        side, lead.lag_ms, lo_ms, hi_ms, lead.rms_best / std::sqrt(static_cast<double>(n)),
        lead.rms_zero / std::sqrt(static_cast<double>(n)));
    EXPECT_NEAR(link.lag_ms, kDelayS * 1e3, 1.5);
    for (const Lag& t : {tracking, tracking_rot}) {
      EXPECT_GT(t.lag_ms, 0.0);
      EXPECT_LT(t.lag_ms, 100.0);
    }
    // At least the delay; at most the delay + the tracking lag + 30 ms (the joints also carry the
    // avatar's slower wrist and null-space motion: per joint the lead is 195 .. 275 ms).
    EXPECT_GT(lead.lag_ms, kDelayS * 1e3);
    EXPECT_LT(lead.lag_ms, hi_ms + 30.0);
    // The prediction is the avatar's configuration, only earlier: small residual at the best shift.
    EXPECT_LT(lead.rms_best, 0.35 * lead.rms_zero);
  }
}
