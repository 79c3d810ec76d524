// Safety stop, whole daemon in lockstep time (docs/control.md; paper: the Panda's own reflexes
// stop the avatar arm; SPEC.md "Safety stop"). config/scenarios/high_five.yaml: the right hand
// slaps down onto a rigid block (sim_ode avatar_world.obstacles, added here) and the contact force
// exceeds avatar.safety.force_N; the stop is acknowledged exactly as `telemandctl ack avatar_right`
// does it (a shm::Request of type kAck through the request channel, handled by the daemon's own
// lockstep loop, Runtime::run, which polls requests every 100 simulated ms), or, in the variant,
// ends by itself after avatar.safety.auto_restart_s.
//
// Expected, from the configuration and the state machine (docs/control.md):
//   - without the block the same slap does not stop the arm (the obstacle is the cause);
//   - with it: event code 4 (severity error) on avatar_right, ArmSample.stop_reason set, state
//     stopped; the true contact force (sim probe) exceeds the threshold at the stop; the hand holds
//     the pose measured at the stop; the operator arm sees it one cycle later (ArmSample.flags bit 1,
//     event code 5);
//   - the ack, sent at 7.9 s, is handled at 8.0 s (next loop iteration): event code 6, stopped ->
//     holding for one cycle ("safety stop acknowledged"), then initialising from the pose held,
//     tracking exactly avatar.init_duration_s (3 s) later; no jump of the goal or the hand;
//   - auto restart: holding exactly auto_restart_s after the stop, without any request;
//   - then the arm tracks the operator again (mean error under 10 mm).
#include <cstdio>
#include <cstring>

#include "system/system_util.hpp"

using namespace telemand;

namespace {

constexpr auto kAvatar = shm::ArmId::kAvatarRight;
constexpr auto kOperator = shm::ArmId::kOperatorRight;
constexpr std::size_t kAv = static_cast<std::size_t>(kAvatar);
constexpr std::size_t kOp = static_cast<std::size_t>(kOperator);

// No table (nothing else to hit), and in the stop runs a rigid block under the right avatar hand:
// top 0.08 m below the palm centre's start height (the hand's lowest point is about 0.07 m below
// it), centred under the palm. Without the block the slap meets nothing.
constexpr const char* kNoTable = "avatar_world: {table: {enabled: false}}";
constexpr const char* kBlock =
    "avatar_world: {obstacles: [{name: block, size_m: [0.30, 0.16, 0.10], xyz_m: [0.40, -0.20, -0.481], "
    "rpy_rad: [0, 0, 0]}]}";

daemon::DaemonConfig high_five_config(const std::string& tag, bool with_block) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("high_five.yaml", tag);
  systest::merge_backend_options(cfg, kNoTable);
  if (with_block) systest::merge_backend_options(cfg, kBlock);
  return cfg;
}

std::size_t first_in_state(const std::vector<shm::ArmSample>& s, shm::ArmState st, std::size_t from) {
  for (std::size_t k = from; k < s.size(); ++k) {
    if (systest::state_of(s[k]) == st) return k;
  }
  return s.size();
}

const shm::Event* find_event(const systest::Recording& rec, shm::ArmId arm, std::uint32_t code, std::size_t nth = 0) {
  for (const shm::Event& e : rec.events) {
    if (e.arm == static_cast<std::uint32_t>(arm) && e.code == code && nth-- == 0) return &e;
  }
  return nullptr;
}

// The stop and what the operator sees of it; returns the cycle index of the stop.
std::size_t check_stop(const daemon::DaemonConfig& cfg, const systest::Recording& rec) {
  const auto& as = rec.samples[kAv];
  const std::size_t k_stop = first_in_state(as, shm::ArmState::kStopped, 0);
  EXPECT_LT(k_stop, as.size()) << "no safety stop";
  if (k_stop >= as.size()) return k_stop;
  const shm::Event* e = find_event(rec, kAvatar, shm::kEventSafetyStop);
  EXPECT_NE(e, nullptr);
  if (e == nullptr) return k_stop;
  EXPECT_EQ(e->stamp_ns, as[k_stop].stamp_ns);
  EXPECT_EQ(e->severity, static_cast<std::uint32_t>(shm::EventSeverity::kError));
  EXPECT_EQ(e->to_state, static_cast<std::uint32_t>(shm::ArmState::kStopped));
  const auto reason = static_cast<shm::StopReason>(as[k_stop].stop_reason);
  std::printf("stop at %.3f s: \"%s\" (stop_reason %u)\n", static_cast<double>(k_stop) * 1e-3, e->text,
              as[k_stop].stop_reason);
  EXPECT_NE(reason, shm::StopReason::kNone);
  if (reason == shm::StopReason::kForce) {
    EXPECT_NE(std::strstr(e->text, "hand force"), nullptr);
  }
  // The physical cause: the block's true contact force on the hand (sim probe) exceeded the
  // threshold just before the stop (the arm estimate is low-passed at safety.filter_hz).
  double peak = 0.0;
  for (std::size_t k = k_stop - 50; k <= k_stop; ++k)
    peak = std::max(peak, systest::vec3(rec.probes[kAv][k].F_contact_common).norm());
  std::printf("true contact force peak in the 50 ms before the stop: %.1f N (threshold %.1f N)\n", peak,
              cfg.avatar_params.safety.force_N);
  EXPECT_GT(peak, cfg.avatar_params.safety.force_N);
  // The operator arm of that side learns it one cycle later (lockstep order: operator first).
  const auto& os = rec.samples[kOp];
  EXPECT_EQ(os[k_stop].flags & 2u, 0u);
  EXPECT_EQ(os[k_stop + 1].flags & 2u, 2u);
  const shm::Event* op_event = find_event(rec, kOperator, shm::kEventAvatarStopped);
  EXPECT_NE(op_event, nullptr);
  if (op_event != nullptr) {
    EXPECT_EQ(op_event->stamp_ns, os[k_stop + 1].stamp_ns);
  }
  return k_stop;
}

// From the stop to the restart (k_restart: first cycle in holding after the stop): stopped, the
// hand holding the pose of the stop, the operator flag set; then holding one cycle, initialising
// for init_duration_s, tracking; no jump; tracking error of the final motion.
void check_restart(const daemon::DaemonConfig& cfg, const systest::Recording& rec, std::size_t k_stop,
                   std::size_t k_restart, const char* reason) {
  const auto& as = rec.samples[kAv];
  const auto& os = rec.samples[kOp];
  ASSERT_LT(k_restart, as.size());
  const Eigen::Vector3d p_stop = systest::vec3(as[k_stop].p_common_hand);
  double drift = 0.0;
  for (std::size_t k = k_stop; k < k_restart; ++k) {
    ASSERT_EQ(systest::state_of(as[k]), shm::ArmState::kStopped) << k;
    ASSERT_EQ(os[k + 1].flags & 2u, 2u) << k;
    ASSERT_NE(as[k].stop_reason, 0u);
    EXPECT_LT((systest::vec3(as[k].p_common_goal) - p_stop).norm(), 1e-9) << "holds the pose measured at the stop";
    if (k >= k_stop + 200) drift = std::max(drift, (systest::vec3(as[k].p_common_hand) - p_stop).norm());
  }
  std::printf("stopped for %.3f s; hand within %.2f mm of the pose at the stop (after the first 200 ms)\n",
              static_cast<double>(k_restart - k_stop) * 1e-3, drift * 1e3);
  EXPECT_LT(drift, 0.008) << "a few mm: the hand settles off the block under the hold impedance";
  EXPECT_EQ(systest::state_of(as[k_restart]), shm::ArmState::kHolding);
  EXPECT_EQ(systest::state_of(as[k_restart + 1]), shm::ArmState::kInitialising);
  const auto init_cycles = static_cast<std::size_t>(std::llround(cfg.avatar_params.init_duration_s * 1e3));
  EXPECT_EQ(systest::state_of(as[k_restart + init_cycles]), shm::ArmState::kInitialising);
  EXPECT_EQ(systest::state_of(as[k_restart + 1 + init_cycles]), shm::ArmState::kTracking);
  EXPECT_EQ(os[k_restart + 2].flags & 2u, 0u) << "the operator sees the avatar running again";
  bool saw_reason = false;
  for (const shm::Event& e : rec.events) {
    if (e.arm == kAv && e.code == shm::kEventStateChange && e.stamp_ns == as[k_restart].stamp_ns) {
      saw_reason =
          e.from_state == static_cast<std::uint32_t>(shm::ArmState::kStopped) && std::strstr(e.text, reason) != nullptr;
    }
  }
  EXPECT_TRUE(saw_reason) << "stopped -> holding event with \"" << reason << "\"";
  EXPECT_NE(find_event(rec, kOperator, shm::kEventAvatarStopped, 1), nullptr) << "operator told: runs again";

  // No jump: the fade starts at the pose held; goal and hand move smoothly.
  EXPECT_LT((systest::vec3(as[k_restart + 1].p_common_goal) - systest::vec3(as[k_restart].p_common_hand)).norm(),
            0.002);
  double max_goal_step = 0.0, max_speed = 0.0;
  for (std::size_t k = k_restart + 1; k < k_restart + 1 + init_cycles + 500; ++k) {
    max_goal_step =
        std::max(max_goal_step, (systest::vec3(as[k].p_common_goal) - systest::vec3(as[k - 1].p_common_goal)).norm());
    max_speed = std::max(max_speed,
                         (systest::vec3(as[k].p_common_hand) - systest::vec3(as[k - 1].p_common_hand)).norm() / 1e-3);
  }
  std::printf("re-initialisation: largest goal step %.3f mm/cycle, largest hand speed %.3f m/s\n", max_goal_step * 1e3,
              max_speed);
  EXPECT_LT(max_goal_step, 0.0005);
  EXPECT_LT(max_speed, 0.2);

  // Tracking again: the final motion (12 s .. 16 s), the operator palm pose of the same cycle.
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t k = std::max<std::size_t>(12000, k_restart + 1 + init_cycles); k < 16000; ++k) {
    ASSERT_EQ(systest::state_of(as[k]), shm::ArmState::kTracking) << k;
    sum += (systest::vec3(os[k].p_common_hand) - systest::vec3(as[k].p_common_hand)).norm();
    ++n;
  }
  ASSERT_GT(n, 3000u);
  std::printf("tracking again: mean error %.2f mm over %zu cycles\n", sum / static_cast<double>(n) * 1e3, n);
  EXPECT_LT(sum / static_cast<double>(n), 0.010);
  EXPECT_EQ(find_event(rec, kAvatar, shm::kEventSafetyStop, 1), nullptr) << "no second stop";
}

}  // namespace

TEST(SafetyStop, TheSlapAloneDoesNotStopTheArm) {
  systest::LockstepRun run(high_five_config("safety_free", false));
  run.step(8000);
  EXPECT_EQ(find_event(run.rec(), kAvatar, shm::kEventSafetyStop), nullptr);
  double peak_speed = 0.0;
  for (const shm::ArmSample& s : run.rec().samples[kAv]) EXPECT_NE(systest::state_of(s), shm::ArmState::kStopped);
  const auto& as = run.rec().samples[kAv];
  for (std::size_t k = 5500; k < 6500; ++k) {
    peak_speed = std::max(peak_speed,
                          (systest::vec3(as[k].p_common_hand) - systest::vec3(as[k - 1].p_common_hand)).norm() / 1e-3);
  }
  std::printf("free slap: peak avatar hand speed %.2f m/s, no stop\n", peak_speed);
}

TEST(SafetyStop, HighFiveStopsTheArmAndAnAckRestartsIt) {
  const daemon::DaemonConfig cfg = high_five_config("safety_ack", true);
  ASSERT_EQ(cfg.avatar_params.safety.auto_restart_s, 0.0);
  systest::LockstepRun run(cfg);
  bool sent = false;
  const int rc = run.run_daemon([&](double sim_time_s) {
    if (!sent && sim_time_s >= 7.9 - 1e-9) {
      systest::send_ack(cfg.instance, kAvatar);  // telemandctl ack avatar_right
      sent = true;
    }
  });
  EXPECT_EQ(rc, 0);
  ASSERT_TRUE(sent);
  const systest::Recording& rec = run.rec();
  ASSERT_GE(rec.samples[kAv].size(), 16000u);
  EXPECT_EQ(rec.lost[kAv], 0u);
  const std::size_t k_stop = check_stop(cfg, rec);
  ASSERT_LT(k_stop, 7900u);
  // Handled at the next loop iteration, 8.0 s; the arm leaves the stop in that cycle.
  const shm::Event* ack = find_event(rec, static_cast<shm::ArmId>(0xFFFFFFFFu), shm::kEventAckAccepted);
  ASSERT_NE(ack, nullptr);
  std::printf("ack event at %.3f s: \"%s\"\n", static_cast<double>(ack->stamp_ns) * 1e-9, ack->text);
  EXPECT_NE(std::strstr(ack->text, "avatar_right"), nullptr);
  EXPECT_EQ(std::strstr(ack->text, "not stopped"), nullptr);
  const std::size_t k_restart = first_in_state(rec.samples[kAv], shm::ArmState::kHolding, k_stop);
  EXPECT_EQ(k_restart, 8000u);
  EXPECT_EQ(rec.samples[kAv][k_restart].stamp_ns, ack->stamp_ns);
  check_restart(cfg, rec, k_stop, k_restart, "acknowledged");
}

TEST(SafetyStop, HighFiveStopsTheArmAndItRestartsByItself) {
  daemon::DaemonConfig cfg = high_five_config("safety_auto", true);
  cfg.avatar_params.safety.auto_restart_s = 1.5;
  systest::LockstepRun run(cfg);
  run.step(16000);
  const systest::Recording& rec = run.rec();
  EXPECT_EQ(rec.lost[kAv], 0u);
  const std::size_t k_stop = check_stop(cfg, rec);
  ASSERT_LT(k_stop, 7000u);
  const std::size_t k_restart = first_in_state(rec.samples[kAv], shm::ArmState::kHolding, k_stop);
  EXPECT_EQ(k_restart, k_stop + 1500) << "auto_restart_s = 1.5 s after the stop";
  check_restart(cfg, rec, k_stop, k_restart, "automatic restart");
}
