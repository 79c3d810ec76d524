// (g) determinism and (i) a lockstep run of reach_press with all four arms: the operator
// arms are dragged by the virtual human, the avatar arms follow the operator hands' motion with a
// joint-space PD (targets from differential IK), written here. Also measures the step cost and
// checks that step() and the device calls allocate nothing once running.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "common/alloc_guard.hpp"
#include "sim_test_util.hpp"

namespace telemand::test {
namespace {

struct Trace {
  std::vector<double> q;       // every arm's q, every step
  std::vector<double> ft;      // every arm's F/T reading, every step
  std::vector<double> tau_ext;
  std::vector<double> hand;  // avatar hand positions and currents
  std::vector<double> step_us;
  double max_avatar_contact_N = 0.0;
  std::uint64_t allocations = 0;
  bool finite = true;
};

constexpr double kKp[7] = {150, 150, 150, 150, 40, 40, 20};
constexpr double kKd[7] = {10, 10, 10, 10, 2, 2, 0.5};

bool hands_enabled(const std::string& options) {
  return options.find("hands: {enabled: false}") == std::string::npos;
}

Trace run(std::uint64_t seed, double seconds, const std::string& options = "") {
  SimConfig cfg(
      {panda_arm("operator_left"), panda_arm("operator_right"), panda_arm("avatar_left"), panda_arm("avatar_right")},
      options, source_path("config/scenarios/reach_press.yaml"), seed);
  const bool hands = hands_enabled(options);
  auto b = cfg.load();
  std::vector<std::unique_ptr<rt::ArmModel>> models;
  std::vector<Eigen::Isometry3d> T0(4);
  std::vector<rt::JointVec> q_goal(4);
  for (std::size_t i = 0; i < 4; ++i) {
    models.push_back(cfg.model(i));
    q_goal[i] = joint_vec(cfg.spec(i).q.data(), 7);
    models[i]->fk(q_goal[i], T0[i]);
  }
  Lockstep clock(*b);
  Trace tr;
  const int steps = static_cast<int>(seconds * 1000);
  tm_arm_state s[4];
  tm_hand_state hand[4] = {};
  for (int k = 0; k < steps; ++k) {
    {
      const AllocGuard guard;
      for (std::uint32_t i = 0; i < 4; ++i) b->read_arm(i, s[i]);
      if (hands) {
        // The avatar hands close every channel to 0.4 rad from 4 s on (reach_press has no grip), so
        // that the fingers are half closed when the hands press on the table.
        for (std::uint32_t i = 2; i < 4; ++i) {
          tm_hand_command hc{};
          hc.n_channels = i == 2 ? 5 : 9;
          for (std::uint32_t c = 0; c < hc.n_channels; ++c) hc.q_rad[c] = k >= 4000 ? 0.4 : 0.0;
          EXPECT_EQ(b->write_hand(i, hc), TM_OK);
          EXPECT_EQ(b->read_hand(i, hand[i]), TM_OK);
        }
      }
      if (k < 500) tr.allocations -= guard.allocations();  // warm-up does not count
    }
    tm_arm_command cmd[4];
    for (std::uint32_t i = 0; i < 4; ++i) {
      rt::JointVec tau(7);
      if (i < 2) {
        for (int j = 0; j < 7; ++j) tau(j) = -0.5 * s[i].dq_rad_s[j];  // let the human drag it
      } else {
        // Avatar hand goal = its start + the operator hand's displacement; one differential-IK
        // step per cycle moves the joint goal, a joint PD tracks it.
        Eigen::Isometry3d T_op, T_goal;
        models[i - 2]->fk(joint_vec(s[i - 2].q_rad, 7), T_op);
        const Eigen::Vector3d p_goal = T0[i].translation() + (T_op.translation() - T0[i - 2].translation());
        models[i]->fk(q_goal[i], T_goal);
        rt::Jacobian J;
        models[i]->jacobian_root(q_goal[i], J);
        rt::Vector6 e;
        e.head<3>() = p_goal - T_goal.translation();
        const Eigen::AngleAxisd aa(T0[i].linear() * T_goal.linear().transpose());
        e.tail<3>() = aa.angle() * aa.axis();
        const Eigen::MatrixXd Jd = J;
        q_goal[i] += Jd.transpose() * (Jd * Jd.transpose() + 1e-4 * Eigen::MatrixXd::Identity(6, 6)).ldlt().solve(e);
        for (int j = 0; j < 7; ++j) tau(j) = kKp[j] * (q_goal[i](j) - s[i].q_rad[j]) - kKd[j] * s[i].dq_rad_s[j];
      }
      cmd[i] = command(tau);
    }
    tm_ft_sample ft[4];
    tm_sim_probe probe[4];
    double step_us = 0.0;
    {
      const AllocGuard guard;
      for (std::uint32_t i = 0; i < 4; ++i) b->write_arm(i, cmd[i]);
      const auto t0 = std::chrono::steady_clock::now();
      const tm_status st = clock.step();
      const auto t1 = std::chrono::steady_clock::now();
      EXPECT_EQ(st, TM_OK);
      for (std::uint32_t i = 0; i < 4; ++i) {
        b->read_ft(i, ft[i]);
        b->read_probe(i, probe[i]);
      }
      step_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
      if (k >= 500) tr.allocations += guard.allocations();
    }
    tr.step_us.push_back(step_us);
    for (std::uint32_t i = 0; i < 4; ++i) {
      for (int j = 0; j < 7; ++j) {
        tr.q.push_back(s[i].q_rad[j]);
        tr.tau_ext.push_back(s[i].tau_ext_Nm[j]);
        tr.finite = tr.finite && std::isfinite(s[i].q_rad[j]) && std::isfinite(s[i].dq_rad_s[j]) &&
                    std::isfinite(s[i].tau_ext_Nm[j]);
      }
      for (int j = 0; j < 6; ++j) {
        tr.ft.push_back(ft[i].F_sensor[j]);
        tr.finite = tr.finite && std::isfinite(ft[i].F_sensor[j]) && std::isfinite(probe[i].F_contact_common[j]) &&
                    std::isfinite(s[i].F_ext_root[j]);
      }
      if (i >= 2) tr.max_avatar_contact_N = std::max(tr.max_avatar_contact_N, vec6(probe[i].F_contact_common).head<3>().norm());
      if (i >= 2 && hands) {
        for (std::uint32_t c = 0; c < hand[i].n_channels; ++c) {
          tr.hand.push_back(hand[i].q_rad[c]);
          tr.hand.push_back(hand[i].current_mA[c]);
          tr.finite = tr.finite && std::isfinite(hand[i].q_rad[c]) && std::isfinite(hand[i].current_mA[c]);
        }
      }
    }
  }
  return tr;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// reach_press: rest 3.5 s, reach (6 s), sideways (8 s), back (10 s), press 0.15 m down (12 s).
// 13 s cover the first 10 s of motion and the press.
TEST(SimOdeRun, ReachPressDeterministicFiniteAndAllocationFree) {
  const Trace a = run(7, 13.0);
  const Trace b = run(7, 13.0);
  const Trace c = run(8, 3.0);
  EXPECT_TRUE(a.finite);
  // (g) Same seed: bit-identical; another seed: other sensor noise, same motion (nothing in the
  // loop reads the noisy signals).
  EXPECT_TRUE(a.q == b.q);
  EXPECT_TRUE(a.ft == b.ft);
  EXPECT_TRUE(a.tau_ext == b.tau_ext);
  EXPECT_TRUE(a.hand == b.hand);
  EXPECT_FALSE(a.hand.empty());
  EXPECT_TRUE(std::equal(c.q.begin(), c.q.end(), a.q.begin()));
  EXPECT_FALSE(std::equal(c.ft.begin(), c.ft.end(), a.ft.begin()));
  // The avatar hands reached the table during the press.
  EXPECT_GT(a.max_avatar_contact_N, 5.0);
  EXPECT_EQ(a.allocations, 0u) << "step() or a device call allocated after the warm-up";

  const double median = quantile(a.step_us, 0.5), p99 = quantile(a.step_us, 0.99);
  const std::vector<double> pressing(a.step_us.begin() + 11500, a.step_us.end());
  std::printf("step cost, 4 arms: median %.1f us, p99 %.1f us; while both avatar hands press (11.5-13 s): median "
              "%.1f us, p99 %.1f us; max contact %.1f N\n",
              median, p99, quantile(pressing, 0.5), quantile(pressing, 0.99), a.max_avatar_contact_N);
  // The same run without simulated hands: what the hands cost.
  const Trace off = run(7, 13.0, "hands: {enabled: false}\n");
  const std::vector<double> pressing_off(off.step_us.begin() + 11500, off.step_us.end());
  std::printf(
      "without hands: median %.1f us, p99 %.1f us; pressing: median %.1f us (hands add %.1f us median, %.1f us "
      "pressing)\n",
      quantile(off.step_us, 0.5), quantile(off.step_us, 0.99), quantile(pressing_off, 0.5),
      median - quantile(off.step_us, 0.5), quantile(pressing, 0.5) - quantile(pressing_off, 0.5));
  EXPECT_EQ(off.allocations, 0u);
  RecordProperty("step_median_us", std::to_string(median));
  RecordProperty("step_p99_us", std::to_string(p99));
}

}  // namespace
}  // namespace telemand::test
