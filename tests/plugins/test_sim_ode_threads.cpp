// Realtime mode: step() on a simulation thread while every arm thread reads and writes its
// devices concurrently (triple buffers, no locks). Readers must always get consistent, finite values
// with non-decreasing stamps. Meant to run under ThreadSanitizer as well.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <thread>
#include <vector>

#include "sim_test_util.hpp"

namespace telemand::test {
namespace {

TEST(SimOdeThreads, ConcurrentDeviceCallsSeeConsistentStates) {
  SimConfig cfg({panda_arm("operator_left"), panda_arm("operator_right"), panda_arm("avatar_left"),
                 panda_arm("avatar_right")},
                "", source_path("config/scenarios/demo.yaml"));
  auto b = cfg.load();
  std::atomic<bool> done{false};
  std::atomic<int> bad{0};
  std::atomic<long> reads{0};
  std::vector<std::thread> arms;
  for (std::uint32_t i = 0; i < 4; ++i) {
    arms.emplace_back([&, i] {
      std::uint64_t last_arm = 0, last_ft = 0, last_seq = 0;
      while (!done.load(std::memory_order_acquire)) {
        tm_arm_state s{};
        tm_ft_sample ft{};
        tm_sim_probe p{};
        if (b->read_arm(i, s) != TM_OK || b->read_ft(i, ft) != TM_OK || b->read_probe(i, p) != TM_OK) {
          ++bad;
          continue;
        }
        if (s.n_joints != 7 || s.stamp_ns < last_arm || ft.stamp_ns < last_ft || ft.seq < last_seq) ++bad;
        for (int j = 0; j < 7; ++j) {
          if (!std::isfinite(s.q_rad[j]) || !std::isfinite(s.tau_ext_Nm[j])) ++bad;
        }
        // A torn F/T sample would break the pairing of stamp and sequence (2 ms per sample).
        if (ft.seq > last_seq && last_seq > 0 && ft.stamp_ns - last_ft != 2'000'000u * (ft.seq - last_seq)) ++bad;
        last_arm = s.stamp_ns;
        last_ft = ft.stamp_ns;
        last_seq = ft.seq;
        rt::JointVec tau = rt::JointVec::Zero(7);
        for (int j = 0; j < 7; ++j) tau(j) = -0.5 * s.dq_rad_s[j];
        if (b->write_arm(i, command(tau)) != TM_OK) ++bad;
        if (i >= 2) {
          tm_hand_state h{};
          if (b->read_hand(i, h) != TM_OK || h.n_channels != (i == 2 ? 5u : 9u)) ++bad;
          for (std::uint32_t c = 0; c < h.n_channels; ++c) {
            if (!std::isfinite(h.q_rad[c]) || !std::isfinite(h.current_mA[c])) ++bad;
          }
          tm_hand_command hc{};
          hc.n_channels = h.n_channels;
          for (std::uint32_t c = 0; c < hc.n_channels; ++c) hc.q_rad[c] = 0.5;
          if (b->write_hand(i, hc) != TM_OK) ++bad;
        }
        if (i < 2) {
          tm_glove_state g{};
          if (b->read_glove(i, g) != TM_OK) ++bad;
          tm_glove_command gc{};
          gc.brake[1] = 0.5;
          if (b->write_glove(i, gc) != TM_OK) ++bad;
        }
        ++reads;
      }
    });
  }
  std::uint64_t now = 0;
  for (int k = 0; k < 3000; ++k) {
    now += 1'000'000;
    EXPECT_NE(b->step(now, 1'000'000), TM_FAULT);
  }
  done.store(true, std::memory_order_release);
  for (auto& t : arms) t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(reads.load(), 100);
  tm_arm_state s{};
  b->read_arm(0, s);
  EXPECT_EQ(s.stamp_ns, now);
}

}  // namespace
}  // namespace telemand::test
