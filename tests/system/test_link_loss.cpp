// Fault event in lockstep time: config/scenarios/link_loss.yaml drops the link both ways for
// 1 s at t = 5 s while the operator moves. Expected from the controller's rules (paper: hold after
// 100 ms without command, 3 s initialisation fade on re-engagement):
//   - last command at t = 4.999 s; the avatar is still tracking at 5.099 s (age exactly 100 ms) and
//     holds from 5.100 s;
//   - while holding, the avatar hand stays where it was when the hold began (a few mm at most);
//   - commands return at 6.000 s: initialising from the pose it holds (the goal in use does not
//     jump), tracking again 3 s later;
//   - the operator's force feedback fades out linearly while the feedback is stale, and back in;
//   - every transition is an event with its reason.
#include <gtest/gtest.h>

#include <cstring>
#include <unistd.h>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {
Eigen::Vector3d pos(const double* p) { return Eigen::Vector3d(p[0], p[1], p[2]); }
}  // namespace

TEST(LinkLoss, AvatarHoldsThenReinitialisesWithoutAJump) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios/link_loss.yaml";
  ov.instance = "test_link_loss_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml", ov);
  cfg.loop_scenario = false;
  daemon::Runtime runtime(cfg);
  const shm::Segment& seg = runtime.segment();
  shm::RingReader<shm::ArmSample> avatar(seg.ring(shm::sample_ring_name(shm::ArmId::kAvatarLeft)));
  shm::RingReader<shm::ArmSample> op(seg.ring(shm::sample_ring_name(shm::ArmId::kOperatorLeft)));
  shm::RingReader<shm::Event> events(seg.ring(shm::kEventsRing), true);
  std::vector<shm::ArmSample> as, os;
  std::vector<shm::Event> ev;
  for (int chunk = 0; chunk < 24; ++chunk) {  // 12 s
    runtime.step_lockstep(500);
    shm::ArmSample s;
    while (avatar.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) as.push_back(s);
    while (op.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) os.push_back(s);
    shm::Event e;
    while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) ev.push_back(e);
  }
  ASSERT_EQ(as.size(), 12000u);
  const auto state = [&](std::size_t k) { return static_cast<shm::ArmState>(as[k].state); };

  EXPECT_EQ(state(4999), shm::ArmState::kTracking);
  EXPECT_EQ(state(5099), shm::ArmState::kTracking) << "command exactly 100 ms old is still fresh";
  EXPECT_EQ(state(5100), shm::ArmState::kHolding);
  // Holding for the whole outage; the hand stays put.
  const Eigen::Vector3d p_hold = pos(as[5100].p_common_hand);
  double drift = 0.0;
  for (std::size_t k = 5100; k < 6000; ++k) {
    ASSERT_EQ(state(k), shm::ArmState::kHolding) << "at cycle " << k;
    drift = std::max(drift, (pos(as[k].p_common_hand) - p_hold).norm());
  }
  std::printf("drift while holding: %.2f mm\n", drift * 1e3);
  EXPECT_LT(drift, 0.005);

  // Re-engagement: initialising at 6.000 s from the held pose, tracking from 9.000 s.
  EXPECT_EQ(state(6000), shm::ArmState::kInitialising);
  EXPECT_LT((pos(as[6000].p_common_goal) - pos(as[5999].p_common_hand)).norm(), 0.002);
  EXPECT_EQ(state(8999), shm::ArmState::kInitialising);
  EXPECT_EQ(state(9000), shm::ArmState::kTracking);
  // The goal in use never jumps, except once when the hold begins: the goal becomes the measured
  // pose (the hand lags the moving command by its tracking error, a few mm).
  double max_goal_step = 0.0, max_speed = 0.0;
  for (std::size_t k = 5000; k < 10000; ++k) {
    const double step = (pos(as[k].p_common_goal) - pos(as[k - 1].p_common_goal)).norm();
    if (k != 5100) max_goal_step = std::max(max_goal_step, step);
    max_speed = std::max(max_speed, (pos(as[k].p_common_hand) - pos(as[k - 1].p_common_hand)).norm() / 1e-3);
  }
  const double hold_step = (pos(as[5100].p_common_goal) - pos(as[5099].p_common_goal)).norm();
  std::printf("goal step at hold %.2f mm, largest other goal step %.3f mm, largest hand speed %.3f m/s\n",
              hold_step * 1e3, max_goal_step * 1e3, max_speed);
  EXPECT_LT(hold_step, 0.005);
  EXPECT_LT(max_goal_step, 0.0005);  // operator < 0.1 m/s: < 0.1 mm per cycle, plus the 3 s fade
  EXPECT_LT(max_speed, 0.2);

  // Operator side: the avatar runs after the operator in each period, so the operator sees the
  // feedback stale one cycle later (5.101 s). The last received wrench is kept and faded out
  // linearly over feedback_fade_s = 0.3 s: 2/3 left at 5.200 s, none from 5.400 s; when feedback
  // returns at 6.001 s it fades in over 0.3 s from zero.
  EXPECT_EQ(os[5100].flags & 1u, 1u);
  EXPECT_EQ(os[5101].flags & 1u, 0u);
  const Eigen::Vector3d fb0 = pos(os[5100].F_feedback_hand);
  ASSERT_GT(fb0.norm(), 0.1);
  EXPECT_LT((pos(os[5200].F_feedback_hand) - fb0 * (2.0 / 3.0)).norm(), 1e-9);
  for (std::size_t k = 5400; k <= 6000; ++k) ASSERT_LT(pos(os[k].F_feedback_hand).norm(), 1e-12) << k;
  EXPECT_EQ(os[6001].flags & 1u, 1u);
  EXPECT_LT(pos(os[6001].F_feedback_hand).norm(), 0.01 * fb0.norm() + 0.05);
  EXPECT_LT(pos(os[6150].F_feedback_hand).norm(), 0.6 * pos(os[6300].F_feedback_hand).norm() + 0.1);

  // Events: holding with its reason, then initialising again.
  bool saw_hold = false, saw_reinit = false;
  for (const auto& e : ev) {
    if (e.arm != static_cast<std::uint32_t>(shm::ArmId::kAvatarLeft) || e.code != shm::kEventStateChange) continue;
    if (e.to_state == static_cast<std::uint32_t>(shm::ArmState::kHolding) && e.stamp_ns == 5'100'000'000ull) {
      saw_hold = std::strstr(e.text, "100 ms") != nullptr;
    }
    if (e.to_state == static_cast<std::uint32_t>(shm::ArmState::kInitialising) && e.stamp_ns == 6'000'000'000ull) {
      saw_reinit = true;
    }
  }
  EXPECT_TRUE(saw_hold);
  EXPECT_TRUE(saw_reinit);
}
