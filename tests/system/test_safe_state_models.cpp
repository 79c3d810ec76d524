// The safe state of every arm model the configuration accepts (SPEC.md "Safety rules"), whole
// daemon in lockstep time on config/scenarios/demo.yaml: the shipped configuration with
// avatar_left (or operator_left) replaced by the 6-joint arm of tests/data/arm6.urdf or the
// 8-joint arm of tests/data/arm8.urdf (the configuration takes 6..8 joints); avatar_right stays the
// 7-joint Panda. The swapped arm starts where the shipped arm's palm starts (q_initial by IK), so
// the demo's motion is reachable; the sim gives it its default 0.3 kg tool sphere (nothing hangs
// below tool), whose load ft_calibration names.
//
// Expected (docs/control.md "Damping and the control period"):
//   - no safety stop in the whole start (idle, initialisation fade) and the first tracking
//     seconds with the shipped thresholds;
//   - a stop forced by a low velocity threshold (velocity_fraction 0.05) during the reach: in the
//     2 s after it the arm stays stopped; the kinetic energy 1/2 dq^T M(q) dq never exceeds the
//     energy at the stop (the hold is a passive spring-damper about the pose measured at the stop,
//     whose spring starts relaxed: whatever the arm has it can only lose) and is nearly gone after
//     2 s; no joint velocity reverses on two consecutive cycles (the hold spring's own oscillation
//     reverses it at most every few cycles); the commanded torque changes by under 0.1 Nm per cycle
//     from 100 ms after the stop on (the chatter was +-1 Nm per cycle, the torque-rate limit).
//   - arm6 as an operator arm: tracking well under its velocity limits, its safe hold at shutdown
//     without reversals (the virtual human's damping is bounded by the arm's inertia in sim_ode).
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>

#include "system/system_util.hpp"
#include "telemand/rt/ik.hpp"

using namespace telemand;

namespace {

struct SwapArm {
  const char* urdf;  // relative to the source tree
  int n;
  double hand_pitch_rad;  // hand_rpy [0, pitch, 0]
};
// arm6 reaches the start palm 0.35 m below its base only with the tool pointing straight down
// (its joint 2 stops at 2 rad): the palm frame is the tool's turned by -75 deg about y.
constexpr SwapArm kArm6{"tests/data/arm6.urdf", 6, -1.308997};
constexpr SwapArm kArm8{"tests/data/arm8.urdf", 8, 0.0};

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string list(const rt::JointVec& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

// Joint positions of `arm` whose hand frame is at T_goal: DLS IK from a grid of seeds (shoulder
// turned toward the goal or away, upper arm, elbow and wrist bent either way), the first that
// converges.
rt::JointVec ik_start(const SwapArm& arm, const Eigen::Isometry3d& T_goal) {
  rt::ArmModelSpec spec;
  spec.urdf_path = systest::source_path(arm.urdf);
  spec.root_link = "base_link";
  spec.base_link = "base_link";
  spec.tip_link = "tool";
  spec.hand_rpy = Eigen::Vector3d(0.0, arm.hand_pitch_rad, 0.0);
  const auto m = rt::ArmModel::load(spec);
  rt::DlsIkParams p;
  p.max_iterations = 100;
  p.tol_pos_m = 1e-6;
  p.tol_rot_rad = 1e-5;
  const double azimuth = std::atan2(T_goal.translation().y(), T_goal.translation().x());
  for (const double j1 : {azimuth, azimuth - 3.14159}) {
    for (const double j2 : {0.5, 1.0, 1.5, -0.5, -1.0}) {
      for (const double j3 : {0.5, 1.2, 2.0, -0.5, -1.2}) {
        for (const double jw : {0.8, -0.8, 1.5, -1.5}) {
          rt::JointVec q = rt::JointVec::Zero(arm.n);
          q[0] = j1;
          q[1] = j2;
          q[2] = j3;
          q[4] = jw;
          if (arm.n > 6) q[6] = 0.3;
          rt::IkResult r;
          for (int k = 0; k < 10 && r.status != rt::IkStatus::kConverged; ++k) {
            rt::JointVec q_out;
            r = rt::solve_dls_ik(*m, T_goal, q, p, q_out);
            q = q_out;
          }
          if (r.status == rt::IkStatus::kConverged) return q;
        }
      }
    }
  }
  ADD_FAILURE() << arm.urdf << ": no IK solution for the start pose";
  return rt::JointVec::Zero(arm.n);
}

// The shipped configuration with `role_arm` (avatar_left or operator_left) swapped for `arm`, in
// lockstep time on demo.yaml, written to a file of its own (absolute paths).
daemon::DaemonConfig swapped_config(const SwapArm& arm, const std::string& role_arm, const std::string& tag) {
  const daemon::DaemonConfig shipped = systest::load_scenario_config("demo.yaml", tag + "_shipped");
  const auto id = role_arm == "avatar_left" ? shm::ArmId::kAvatarLeft : shm::ArmId::kOperatorLeft;
  const auto model = systest::arm_model(shipped, id);
  const std::vector<double>& q_shipped = shipped.arms[static_cast<std::size_t>(id)].q_initial_rad;
  rt::JointVec q_start(static_cast<Eigen::Index>(q_shipped.size()));
  for (std::size_t i = 0; i < q_shipped.size(); ++i) q_start[static_cast<Eigen::Index>(i)] = q_shipped[i];
  Eigen::Isometry3d T_start;
  model->fk(q_start, T_start);
  const rt::JointVec q0 = ik_start(arm, T_start);

  std::string text = read_text(systest::source_path("config/telemand.yaml"));
  text = std::regex_replace(text, std::regex("urdf: urdf/"), "urdf: " + systest::source_path("config/urdf/"));
  text = std::regex_replace(text, std::regex("scenario: scenarios/"),
                            "scenario: " + systest::source_path("config/scenarios/"));
  const auto from = text.find("  " + role_arm + ":\n");
  const auto to = text.find("\n  ", text.find("    q_null:", from)) + 1;
  const std::string side = role_arm == "avatar_left" ? "avatar" : "operator";
  std::string block = "  " + role_arm + ":\n    side: " + side + "\n    urdf: " + systest::source_path(arm.urdf) +
                      "\n    root_link: base_link\n    base_link: base_link\n    tip_link: tool\n"
                      "    hand_rpy: [0, " +
                      std::to_string(arm.hand_pitch_rad) +
                      ", 0]\n"
                      "    q_initial: " +
                      list(q0) + "\n    q_null: " + list(q0) +
                      "\n    dtau_max_Nm_s: " + list(rt::JointVec::Constant(arm.n, 1000.0)) +
                      "\n    ft_calibration: {bias_force_N: [1.2, -0.8, 2.5], bias_torque_Nm: [0.04, -0.03, 0.015], "
                      "mass_kg: 0.3, com_m: [0, 0, 0.03]}\n";
  text = text.substr(0, from) + block + text.substr(to);
  const std::string path = "/tmp/telemand_safe_state_" + tag + "_" + std::to_string(getpid()) + ".yaml";
  std::ofstream(path) << text;
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = systest::source_path("config/scenarios/demo.yaml");
  ov.instance = "test_" + tag + "_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(path, ov);
  daemon::check_config(cfg);
  cfg.loop_scenario = false;
  return cfg;
}

double kinetic_energy(const rt::ArmModel& m, const shm::ArmSample& s) {
  const Eigen::Index n = s.n_joints;
  rt::JointVec q(n), dq(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    q[i] = s.q_rad[i];
    dq[i] = s.dq_rad_s[i];
  }
  rt::JointMat M;
  m.mass(q, M);
  return 0.5 * dq.dot(M * dq);
}

// Cycles in [from, to) in which some joint's velocity reversed for the second cycle in a row
// (both reversals above 1e-3 rad/s).
int double_reversals(const std::vector<shm::ArmSample>& s, std::size_t from, std::size_t to) {
  int count = 0;
  for (std::size_t k = from + 2; k < to; ++k) {
    for (std::uint32_t i = 0; i < s[k].n_joints; ++i) {
      const double a = s[k - 2].dq_rad_s[i], b = s[k - 1].dq_rad_s[i], c = s[k].dq_rad_s[i];
      if (a * b < 0.0 && b * c < 0.0 && std::abs(b) > 1e-3 && std::abs(c) > 1e-3) {
        ++count;
        break;
      }
    }
  }
  return count;
}

double max_torque_step(const std::vector<shm::ArmSample>& s, std::size_t from, std::size_t to) {
  double m = 0.0;
  for (std::size_t k = from + 1; k < to; ++k) {
    for (std::uint32_t i = 0; i < s[k].n_joints; ++i) m = std::max(m, std::abs(s[k].tau_Nm[i] - s[k - 1].tau_Nm[i]));
  }
  return m;
}

double max_speed(const std::vector<shm::ArmSample>& s, std::size_t from, std::size_t to) {
  double m = 0.0;
  for (std::size_t k = from; k < to; ++k) {
    for (std::uint32_t i = 0; i < s[k].n_joints; ++i) m = std::max(m, std::abs(s[k].dq_rad_s[i]));
  }
  return m;
}

const shm::Event* stop_event(const systest::Recording& rec, shm::ArmId arm) {
  for (const shm::Event& e : rec.events) {
    if (e.arm == static_cast<std::uint32_t>(arm) && e.code == shm::kEventSafetyStop) return &e;
  }
  return nullptr;
}

// Start without a false stop: 6 s (1 s at rest, the reach, the fade ends at 3 s), shipped thresholds.
void check_start(const SwapArm& arm, const std::string& tag) {
  const daemon::DaemonConfig cfg = swapped_config(arm, "avatar_left", tag);
  systest::LockstepRun run(cfg);
  run.step(6000);
  for (const auto id : {shm::ArmId::kAvatarLeft, shm::ArmId::kAvatarRight}) {
    const auto& s = run.rec().samples[static_cast<std::size_t>(id)];
    const shm::Event* e = stop_event(run.rec(), id);
    std::printf(
        "%s %s (%u joints): %s; largest joint speed %.3f rad/s in the first 1 s, %.3f rad/s over 6 s; "
        "%d double reversals; largest torque step %.3f Nm\n",
        tag.c_str(), shm::arm_name(id), s[0].n_joints, e != nullptr ? e->text : "no stop", max_speed(s, 0, 1000),
        max_speed(s, 0, s.size()), double_reversals(s, 0, s.size()), max_torque_step(s, 1, s.size()));
    EXPECT_EQ(e, nullptr) << shm::arm_name(id) << ": " << (e != nullptr ? e->text : "");
    EXPECT_EQ(systest::state_of(s.back()), shm::ArmState::kTracking) << shm::arm_name(id);
    EXPECT_LT(max_speed(s, 0, 1000), 0.05) << shm::arm_name(id) << ": the start is at rest";
    EXPECT_EQ(double_reversals(s, 0, s.size()), 0) << shm::arm_name(id);
  }
}

// A stop forced by a low velocity threshold, then 2 s in it.
void check_stop(const SwapArm& arm, const std::string& tag) {
  daemon::DaemonConfig c = swapped_config(arm, "avatar_left", tag);
  c.avatar_params.safety.velocity_fraction = 0.05;
  systest::LockstepRun run(c);
  run.step(5000);  // the reach trips both arms
  std::array<std::size_t, 2> k_stop{0, 0};
  const std::array<shm::ArmId, 2> ids{shm::ArmId::kAvatarLeft, shm::ArmId::kAvatarRight};
  for (std::size_t a = 0; a < 2; ++a) {
    const auto& s = run.rec().samples[static_cast<std::size_t>(ids[a])];
    k_stop[a] = 0;
    while (k_stop[a] < s.size() && systest::state_of(s[k_stop[a]]) != shm::ArmState::kStopped) ++k_stop[a];
    ASSERT_LT(k_stop[a], s.size()) << shm::arm_name(ids[a]) << ": no stop";
  }
  const std::size_t k_end = std::max(k_stop[0], k_stop[1]) + 2001;
  if (k_end > run.cycles()) run.step(k_end - run.cycles());
  for (std::size_t a = 0; a < 2; ++a) {
    const auto id = ids[a];
    const auto& s = run.rec().samples[static_cast<std::size_t>(id)];
    const auto model = systest::arm_model(c, id);
    const std::size_t k0 = k_stop[a], k1 = k0 + 2000;
    const double ke0 = kinetic_energy(*model, s[k0]);
    double ke_max = 0.0;
    for (std::size_t k = k0; k < k1; ++k) {
      ASSERT_EQ(systest::state_of(s[k]), shm::ArmState::kStopped) << shm::arm_name(id) << " cycle " << k;
      ke_max = std::max(ke_max, kinetic_energy(*model, s[k]));
    }
    const double ke_end = kinetic_energy(*model, s[k1 - 1]);
    const int flips = double_reversals(s, k0, k1);
    const double dtau = max_torque_step(s, k0 + 100, k1);
    std::printf(
        "%s %s (%u joints): stop at %.3f s (%s); kinetic energy %.3g J at the stop, peak %.3g J, %.3g J "
        "after 2 s; largest joint speed in the stop %.3f rad/s; %d double reversals; largest torque step "
        "from 100 ms on %.4f Nm\n",
        tag.c_str(), shm::arm_name(id), s[k0].n_joints, static_cast<double>(k0) * 1e-3, stop_event(run.rec(), id)->text,
        ke0, ke_max, ke_end, max_speed(s, k0, k1), flips, dtau);
    EXPECT_LE(ke_max, ke0 * 1.02 + 1e-6) << shm::arm_name(id);
    EXPECT_LT(ke_end, 0.01 * ke0 + 1e-7) << shm::arm_name(id);
    EXPECT_EQ(flips, 0) << shm::arm_name(id);
    EXPECT_LT(dtau, 0.1) << shm::arm_name(id);
  }
}

}  // namespace

TEST(SafeStateModels, Arm6AvatarStartsWithoutFalseStop) {
  check_start(kArm6, "arm6_start");
}
TEST(SafeStateModels, Arm6AndPandaStopsAreStable) {
  check_stop(kArm6, "arm6_stop");
}
TEST(SafeStateModels, Arm8AvatarStartsWithoutFalseStop) {
  check_start(kArm8, "arm8_start");
}
TEST(SafeStateModels, Arm8AndPandaStopsAreStable) {
  check_stop(kArm8, "arm8_stop");
}

// arm6 as operator_left: tracking the virtual human for 6 s, then (Runtime::run's end) the safe
// hold for 300 ms. Tracking: every joint under 0.95 of its velocity limit (what would trip the
// avatar's velocity stop on the same arm); the hold: no velocity reversing twice in a row and the
// torque changing by under 0.1 Nm per cycle from 100 ms in.
TEST(SafeStateModels, Arm6OperatorTracksAndHoldsStably) {
  daemon::DaemonConfig cfg = swapped_config(kArm6, "operator_left", "arm6_op");
  cfg.duration_s = 6.0;
  systest::LockstepRun run(cfg);
  const int rc = run.run_daemon([](double) {});
  EXPECT_EQ(rc, 0);
  const auto& s = run.rec().samples[static_cast<std::size_t>(shm::ArmId::kOperatorLeft)];
  ASSERT_GT(s.size(), 6200u);
  std::size_t k_hold = 0;
  while (k_hold < s.size() && systest::state_of(s[k_hold]) != shm::ArmState::kHolding) ++k_hold;
  ASSERT_LT(k_hold + 200, s.size());
  const auto model = systest::arm_model(cfg, shm::ArmId::kOperatorLeft);
  double speed_share = 0.0;
  for (std::size_t k = 0; k < k_hold; ++k) {
    for (std::uint32_t i = 0; i < s[k].n_joints; ++i)
      speed_share = std::max(speed_share, std::abs(s[k].dq_rad_s[i]) / model->limits().dq_max_rad_s[i]);
  }
  const int flips = double_reversals(s, k_hold, s.size());
  const double dtau = max_torque_step(s, k_hold + 100, s.size());
  std::printf(
      "arm6 operator: hold from %.3f s; tracking: largest joint speed %.3f rad/s, %.3f of its limit, %d "
      "double reversals; hold: %d double reversals, largest torque step from 100 ms on %.4f Nm, largest "
      "joint speed %.3f rad/s\n",
      static_cast<double>(k_hold) * 1e-3, max_speed(s, 0, k_hold), speed_share, double_reversals(s, 0, k_hold), flips,
      dtau, max_speed(s, k_hold, s.size()));
  EXPECT_LT(speed_share, 0.95);
  EXPECT_EQ(flips, 0);
  EXPECT_LT(dtau, 0.1);
}
