// Any subset of arm pairs runs: the shipped configuration without its left arms (one pair,
// unimanual) runs config/scenarios/reach_press.yaml in lockstep time and the right avatar hand
// tracks the right operator hand as well as in the four-arm run (tests/system/test_teleop_lockstep:
// mean error under 10 mm after initialisation), and runs in realtime; each split role runs alone
// (realtime, no peer) with one arm of its side (role operator with operator_right only, role
// avatar with avatar_right only). No timing is asserted.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "system_util.hpp"

using namespace telemand;
using namespace telemand::systest;

namespace {

// config/telemand.yaml without the arms named, as text (its relative paths resolve against
// config/, where load_config_text places it).
std::string shipped_without(const std::vector<std::string>& arms) {
  YAML::Node root = YAML::LoadFile(source_path("config/telemand.yaml"));
  for (const auto& a : arms) root["arms"].remove(a);
  YAML::Emitter out;
  out << root;
  return out.c_str();
}

daemon::DaemonConfig subset_config(const std::vector<std::string>& without, const std::string& tag,
                                   std::optional<daemon::Role> role = std::nullopt) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = source_path("config/scenarios/reach_press.yaml");
  ov.instance = "test_" + tag + "_" + std::to_string(getpid());
  ov.role = role;
  daemon::DaemonConfig cfg =
      daemon::load_config_text(shipped_without(without), source_path("config/telemand_subset.yaml"), ov);
  cfg.loop_scenario = false;
  return cfg;
}

constexpr auto kOpLeft = static_cast<std::size_t>(shm::ArmId::kOperatorLeft);
constexpr auto kOpRight = static_cast<std::size_t>(shm::ArmId::kOperatorRight);
constexpr auto kAvLeft = static_cast<std::size_t>(shm::ArmId::kAvatarLeft);
constexpr auto kAvRight = static_cast<std::size_t>(shm::ArmId::kAvatarRight);

bool all_finite(const shm::ArmSample& s) {
  for (std::uint32_t i = 0; i < s.n_joints; ++i) {
    if (!std::isfinite(s.q_rad[i]) || !std::isfinite(s.tau_Nm[i])) return false;
  }
  return true;
}

}  // namespace

TEST(ArmSubsets, RightPairAloneTracksInLockstep) {
  daemon::DaemonConfig cfg = subset_config({"operator_left", "avatar_left"}, "right_pair");
  ASSERT_FALSE(cfg.arms[kOpLeft].present);
  ASSERT_TRUE(cfg.arms[kOpRight].present && cfg.arms[kAvRight].present);
  LockstepRun run(std::move(cfg));
  // The scenario (18.5 s) and one more second.
  const std::uint64_t total = 19500;
  run.step(total);
  const Recording& rec = run.rec();
  EXPECT_TRUE(rec.samples[kOpLeft].empty());
  EXPECT_TRUE(rec.samples[kAvLeft].empty());
  ASSERT_EQ(rec.samples[kOpRight].size(), total);
  ASSERT_EQ(rec.samples[kAvRight].size(), total);
  EXPECT_EQ(rec.lost[kOpRight] + rec.lost[kAvRight], 0u);

  // Tracking as the four-arm test measures it: after initialisation, in the free-space part of the
  // scenario (up to 10 s; the press commands a pose below the table by design), |commanded -
  // actual| of the palm, the command being the operator palm of the same cycle.
  const auto& os = rec.samples[kOpRight];
  const auto& as = rec.samples[kAvRight];
  double sum = 0.0, max = 0.0;
  std::size_t n = 0, first_tracking = as.size();
  for (std::size_t k = 0; k < as.size(); ++k) {
    ASSERT_TRUE(all_finite(as[k]) && all_finite(os[k])) << k;
    if (state_of(as[k]) != shm::ArmState::kTracking) continue;
    first_tracking = std::min(first_tracking, k);
    if (k >= 10000) continue;
    const double e = (vec3(os[k].p_common_hand) - vec3(as[k].p_common_hand)).norm() * 1e3;
    sum += e;
    max = std::max(max, e);
    ++n;
  }
  ASSERT_GT(n, 6000u) << "tracked for only " << n << " cycles";
  EXPECT_LT(first_tracking, 4000u) << "initialisation (3 s fade) should end by 4 s";
  const double mean = sum / static_cast<double>(n);
  std::printf("right pair alone: tracking mean %.2f mm, max %.2f mm over %zu cycles\n", mean, max, n);
  EXPECT_LT(mean, 10.0);
  // The operator hand did the reach: 0.20 m forward in the scenario, at least 0.18 m measured.
  double forward = 0.0;
  for (const auto& s : os) forward = std::max(forward, s.p_common_hand[0] - os[0].p_common_hand[0]);
  EXPECT_GT(forward, 0.18);

  // The report lists the two arms that ran, and no other.
  const std::string report = run.runtime().report_json();
  EXPECT_NE(report.find("\"operator_right\""), std::string::npos) << report;
  EXPECT_NE(report.find("\"avatar_right\""), std::string::npos) << report;
  EXPECT_EQ(report.find("\"operator_left\""), std::string::npos) << report;
  EXPECT_EQ(report.find("\"avatar_left\""), std::string::npos) << report;
}

// A split role runs in realtime (lockstep needs role both) and talks to no peer here: its link
// runs on a topic prefix of its own, so no other daemon's link can answer.
daemon::DaemonConfig split_role_config(const std::vector<std::string>& without, const std::string& tag,
                                       daemon::Role role) {
  daemon::Overrides ov;
  ov.scenario_path = source_path("config/scenarios/reach_press.yaml");
  ov.instance = "test_" + tag + "_" + std::to_string(getpid());
  ov.role = role;
  ov.duration_s = 1.5;
  daemon::DaemonConfig cfg =
      daemon::load_config_text(shipped_without(without), source_path("config/telemand_subset.yaml"), ov);
  cfg.link.topic_prefix = "rt/telemand_test_" + tag + "_" + std::to_string(getpid());
  cfg.link.allow_insecure = true;  // a plain link on loopback, no peer (docs/link.md "Security")
  return cfg;
}

TEST(ArmSubsets, RoleOperatorRunsItsArmAlone) {
  // operator_right only (no avatar arm configured: no predictive model); no feedback arrives.
  LockstepRun run(
      split_role_config({"operator_left", "avatar_left", "avatar_right"}, "op_alone", daemon::Role::kOperator));
  EXPECT_EQ(run.run_daemon([](double) {}), 0);
  const Recording& rec = run.rec();
  for (const std::size_t i : {kOpLeft, kAvLeft, kAvRight}) EXPECT_TRUE(rec.samples[i].empty()) << i;
  const auto& os = rec.samples[kOpRight];
  ASSERT_GT(os.size(), 0u);
  for (const auto& s : os) {
    ASSERT_TRUE(all_finite(s));
    ASSERT_NE(state_of(s), shm::ArmState::kFault);
  }
}

TEST(ArmSubsets, RoleAvatarRunsItsArmAlone) {
  // avatar_right only: no command arrives, the arm stays where it started.
  LockstepRun run(
      split_role_config({"operator_left", "operator_right", "avatar_left"}, "av_alone", daemon::Role::kAvatar));
  EXPECT_EQ(run.run_daemon([](double) {}), 0);
  const Recording& rec = run.rec();
  for (const std::size_t i : {kOpLeft, kOpRight, kAvLeft}) EXPECT_TRUE(rec.samples[i].empty()) << i;
  const auto& as = rec.samples[kAvRight];
  ASSERT_GT(as.size(), 0u);
  for (const auto& s : as) {
    ASSERT_TRUE(all_finite(s));
    ASSERT_NE(state_of(s), shm::ArmState::kFault);
  }
  EXPECT_LT((vec3(as.back().p_common_hand) - vec3(as.front().p_common_hand)).norm(), 0.01);
}

TEST(ArmSubsets, RightPairAloneRunsInRealtime) {
  // The same two arms on their own threads for one second (no timing is asserted: only that both
  // threads ran cycles and the run ended cleanly).
  daemon::DaemonConfig cfg = subset_config({"operator_left", "avatar_left"}, "right_rt");
  cfg.clock = daemon::ClockMode::kRealtime;
  cfg.duration_s = 1.0;
  daemon::Runtime runtime(std::move(cfg));
  const std::atomic<bool> stop{false};
  EXPECT_EQ(runtime.run(stop), 0);
  const std::string report = runtime.report_json();
  EXPECT_NE(report.find("\"stop_reason\": \"duration reached\""), std::string::npos) << report;
  EXPECT_EQ(report.find("\"operator_left\""), std::string::npos) << report;
  EXPECT_EQ(report.find("\"avatar_left\""), std::string::npos) << report;
  for (const char* arm : {"\"operator_right\": {", "\"avatar_right\": {"}) {
    const std::size_t at = report.find(arm);
    ASSERT_NE(at, std::string::npos) << report;
    const std::size_t cycles = report.find("\"cycles\": ", at);
    ASSERT_NE(cycles, std::string::npos);
    EXPECT_GT(std::stoull(report.substr(cycles + 10)), 0u) << arm;
  }
}
