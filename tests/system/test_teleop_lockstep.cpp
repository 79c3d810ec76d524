// End-to-end in lockstep time: the whole daemon (config, models, shm rings, sim_ode backend,
// virtual operator, both controllers) runs config/scenarios/reach_press.yaml. The virtual operator
// reaches 20 cm forward, moves sideways and back, then presses down onto the avatar's table.
// Checks: after initialisation the avatar hand follows with a mean translation error
// under 10 mm; pressing on the table produces a felt force at the virtual operator's hand that
// points up and is within 20 % of the avatar's measured contact force.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <unistd.h>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

struct Rings {
  shm::RingReader<shm::ArmSample> sample;
  shm::RingReader<shm::SimProbe> probe;
};

Eigen::Matrix3d rotation(const double* quat) {
  return Eigen::Quaterniond(quat[0], quat[1], quat[2], quat[3]).normalized().toRotationMatrix();
}

}  // namespace

TEST(TeleopLockstep, ReachAndPressOnTheTable) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios/reach_press.yaml";
  ov.instance = "test_system_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml", ov);
  cfg.loop_scenario = false;
  daemon::Runtime runtime(cfg);

  const shm::Segment& seg = runtime.segment();
  std::array<Rings, shm::kNumArms> rings;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const auto id = static_cast<shm::ArmId>(i);
    rings[i].sample = shm::RingReader<shm::ArmSample>(seg.ring(shm::sample_ring_name(id)));
    rings[i].probe = shm::RingReader<shm::SimProbe>(seg.ring(shm::sim_ring_name(id)));
  }
  std::array<std::vector<shm::ArmSample>, shm::kNumArms> samples;
  std::array<std::vector<shm::SimProbe>, shm::kNumArms> probes;

  // Scenario length (18.5 s) + 1 s, drained every 500 cycles (ring capacity 4096: nothing may be lost).
  const auto total = static_cast<std::uint64_t>(1000.0 * 19.5);
  for (std::uint64_t done = 0; done < total; done += 500) {
    runtime.step_lockstep(500);
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      shm::ArmSample s;
      while (rings[i].sample.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) samples[i].push_back(s);
      shm::SimProbe p;
      while (rings[i].probe.try_read(p) == shm::RingReader<shm::SimProbe>::Result::kOk) probes[i].push_back(p);
    }
  }
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    EXPECT_EQ(rings[i].sample.lost(), 0u);
    ASSERT_EQ(samples[i].size(), total) << shm::arm_name(static_cast<shm::ArmId>(i));
    ASSERT_EQ(probes[i].size(), total);
  }

  for (const std::uint32_t side : {0u, 1u}) {
    const std::uint32_t op = side, av = side + 2;
    const auto& as = samples[av];
    // 1. Tracking: after initialisation, mean |commanded - actual| < 10 mm. The command the avatar
    //    tracks is the operator's palm pose of the same cycle (lockstep order: operator first).
    double sum = 0.0, max = 0.0;
    std::size_t n = 0, first_tracking = as.size();
    // Free-space part of the scenario (reach forward, sideways, back: 3.5 s .. 10 s); during the
    // press the commanded pose is below the table by design.
    for (std::size_t k = 0; k < as.size(); ++k) {
      if (as[k].state != static_cast<std::uint32_t>(shm::ArmState::kTracking)) continue;
      first_tracking = std::min(first_tracking, k);
      if (k >= 10000) continue;
      const auto& os = samples[op][k];
      const Eigen::Vector3d cmd(os.p_common_hand[0], os.p_common_hand[1], os.p_common_hand[2]);
      const Eigen::Vector3d act(as[k].p_common_hand[0], as[k].p_common_hand[1], as[k].p_common_hand[2]);
      const double e = (cmd - act).norm() * 1e3;
      sum += e;
      max = std::max(max, e);
      ++n;
    }
    ASSERT_GT(n, 6000u) << "avatar arm " << side << " tracked for only " << n << " cycles";
    EXPECT_LT(first_tracking, 4000u) << "initialisation (3 s fade) should end by 4 s";
    const double mean = sum / static_cast<double>(n);
    std::printf("side %u: tracking mean %.2f mm, max %.2f mm over %zu cycles\n", side, mean, max, n);
    EXPECT_LT(mean, 10.0);

    // The operator hand really did the reach: at least 18 cm forward of its start at some point.
    double max_forward = 0.0;
    for (const auto& s : samples[op]) max_forward = std::max(max_forward, s.p_common_hand[0] - samples[op][0].p_common_hand[0]);
    EXPECT_GT(max_forward, 0.18);

    // 2. Press: the window where the avatar's measured contact force (corrected wrist wrench, in
    //    the common frame) points up with more than 5 N; its last second is the quasi-static press.
    std::size_t best_begin = 0, best_len = 0;
    for (std::size_t k = 0, begin = 0, len = 0; k < as.size(); ++k) {
      const Eigen::Vector3d f_hand(as[k].F_hand[0], as[k].F_hand[1], as[k].F_hand[2]);
      const double fz = (rotation(as[k].quat_common_hand) * f_hand).z();
      if (fz > 5.0) {
        if (len == 0) begin = k;
        ++len;
        if (len > best_len) {
          best_len = len;
          best_begin = begin;
        }
      } else {
        len = 0;
      }
    }
    ASSERT_GT(best_len, 1500u) << "side " << side << ": no sustained contact with the table";
    Eigen::Vector3d contact = Eigen::Vector3d::Zero(), felt = Eigen::Vector3d::Zero();
    const std::size_t end = best_begin + best_len;
    for (std::size_t k = end - 1000; k < end; ++k) {
      const Eigen::Vector3d f_hand(as[k].F_hand[0], as[k].F_hand[1], as[k].F_hand[2]);
      contact += rotation(as[k].quat_common_hand) * f_hand;
      // Felt force: what the handle pushes onto the human's hand = minus the human's push.
      felt -= Eigen::Vector3d(probes[op][k].F_human_common[0], probes[op][k].F_human_common[1],
                              probes[op][k].F_human_common[2]);
    }
    contact /= 1000.0;
    felt /= 1000.0;
    // Ripple of the measured contact force over that second (quality of the quasi-static press).
    double var = 0.0;
    for (std::size_t k = end - 1000; k < end; ++k) {
      const Eigen::Vector3d f_hand(as[k].F_hand[0], as[k].F_hand[1], as[k].F_hand[2]);
      var += std::pow((rotation(as[k].quat_common_hand) * f_hand).z() - contact.z(), 2);
    }
    const double ripple = std::sqrt(var / 1000.0);
    std::printf("side %u: contact force ripple (std of z over the last second) %.2f N\n", side, ripple);
    std::printf("side %u: contact (%.2f %.2f %.2f) N, felt (%.2f %.2f %.2f) N\n", side, contact.x(), contact.y(),
                contact.z(), felt.x(), felt.y(), felt.z());
    EXPECT_GT(felt.z(), 0.0) << "felt force must point up";
    EXPECT_GT(felt.normalized().z(), 0.9);
    EXPECT_LT((felt - contact).norm(), 0.2 * contact.norm());
  }
}
