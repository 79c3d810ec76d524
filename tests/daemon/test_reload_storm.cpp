// Reload storm (docs/config.md "Hot reload"): 100 reloads per simulated second for 10 s while a lockstep daemon runs
// (a free-motion scenario), valid and invalid files mixed; the valid ones switch the avatar's
// stiffness and damping, the operator's feedback gain and null-space stiffness between two sets
// every second (and change one more gain a little in every file, so each valid reload hands a new
// set to the arms). The reloads run on the test thread, concurrently with the arm cycles.
//
// Checked:
//  - exactly 1000 reloads, one per 10 simulated ms (a supervision-step gate keeps a loaded machine
//    from thinning the storm), and every reload's outcome is the expected one (valid: accepted,
//    invalid: rejected);
//  - every cycle computes with a whole parameter set: each set an arm takes is verified against
//    the checksum its producer computed (a torn or mixed set would be refused and counted);
//  - no arm's torque jumps: the largest per-cycle |delta tau| of every joint during the storm stays
//    within that of the same run without reloads plus 0.1 Nm. The bound: with a 1 s ramp the
//    gains change by at most |delta K| per second; for the avatar 400 N/m x 5 cm tracking error
//    and 20 Ns/m x 0.5 m/s, for the operator 0.4 x 20 N of feedback, through Jacobians of about
//    1 m that is < 0.05 Nm per 1 ms cycle.
//  - the ramp is what keeps it so: the same sequence with reload.ramp_s: 0 jumps by more.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;
using namespace telemand::daemon;
namespace fs = std::filesystem;

namespace {

constexpr int kReloads = 1000;  // 100 per second for 10 s
constexpr double kRunS = 10.0;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

class Storm : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = "/tmp/telemand_test_reload_storm_" + std::to_string(getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/urdf", dir_ + "/urdf");
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios", dir_ + "/scenarios");
    file_ = dir_ + "/telemand.yaml";
    base_ = slurp(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml");
    base_ = replace(base_, "clock: realtime", "clock: lockstep");
    // Free motion only (no table, object or finger contact, whose impacts hit the torque-rate
    // limit in any run): the torque changes left are the motion's and the parameters'.
    base_ = replace(base_, "scenario: scenarios/demo.yaml", "scenario: storm_motion.yaml");
    std::ofstream(dir_ + "/storm_motion.yaml") << R"(name: storm_motion
duration_s: 10.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 1.0}
      - {t_s: 3.0, xyz_m: [0.10, 0.0, 0.05]}
      - {t_s: 5.0, xyz_m: [0.10, 0.08, 0.08], rpy_rad: [0, 0, 0.2]}
      - {t_s: 7.0, xyz_m: [0.05, 0.0, 0.04], rpy_rad: [0, 0, -0.1]}
      - {t_s: 9.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0]}
  right:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 1.0}
      - {t_s: 3.0, xyz_m: [0.10, 0.0, 0.05]}
      - {t_s: 5.0, xyz_m: [0.10, -0.08, 0.08], rpy_rad: [0, 0, -0.2]}
      - {t_s: 7.0, xyz_m: [0.05, 0.0, 0.04], rpy_rad: [0, 0, 0.1]}
      - {t_s: 9.0, xyz_m: [0.0, 0.0, 0.0], rpy_rad: [0, 0, 0]}
)";
    base_ = replace(base_, "avatar:\n", "reload: {ramp_s: RAMP, watch: false}\navatar:\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  // File k of the storm: every 4th one invalid (four kinds of error), the others valid.
  std::string variant(int k, const std::string& ramp) const {
    std::string t = replace(base_, "RAMP", ramp);
    if (k % 4 == 3) {
      switch ((k / 4) % 4) {
        case 0: return replace(t, "stiffness: [1000, 1000, 1000,", "stiffness: [1000, .nan, 1000,");
        case 1: return replace(t, "  damping: [80,", "  dampnig: [80,");
        case 2: return replace(t, "feedback_gain: 2.0", "feedback_gain: [2.0");
        default: return replace(t, "damping: [80, 80, 80, 4, 4, 4]", "damping: [80, 80, 80, -4, 4, 4]");
      }
    }
    const bool b = (k / 100) % 2 == 1;  // the set switches every second
    t = replace(t, "stiffness: [1000, 1000, 1000,", b ? "stiffness: [1400, 1400, 1400," : "stiffness: [1000, 1000, 1000,");
    t = replace(t, "damping: [80, 80, 80,", b ? "damping: [100, 100, 100," : "damping: [80, 80, 80,");
    t = replace(t, "feedback_gain: 2.0", b ? "feedback_gain: 1.6" : "feedback_gain: 2.0");
    t = replace(t, "null_stiffness_Nm_rad: 2.0", b ? "null_stiffness_Nm_rad: 2.5" : "null_stiffness_Nm_rad: 2.0");
    char hold[64];
    std::snprintf(hold, sizeof hold, "hold_damping_Nms_rad: %.4f", 8.0 + 1e-4 * (k + 1));
    return replace(t, "hold_damping_Nms_rad: 8.0", hold);
  }
  void write(const std::string& text) const { std::ofstream(file_, std::ios::trunc) << text; }

  DaemonConfig config(const std::string& instance, double speed) {
    write(replace(base_, "RAMP", "1.0"));
    Overrides ov;
    ov.instance = instance + "_" + std::to_string(getpid());
    DaemonConfig cfg = load_config(file_, ov);
    cfg.speed_factor = speed;
    cfg.duration_s = kRunS;
    return cfg;
  }

  std::string dir_, file_, base_;
};

// Largest per-cycle |tau(k) - tau(k-1)| of any joint, per arm, over consecutive cycles in [0, kRunS).
struct Jumps {
  std::array<shm::RingReader<shm::ArmSample>, shm::kNumArms> readers;
  std::array<shm::ArmSample, shm::kNumArms> last{};
  std::array<bool, shm::kNumArms> have{};
  std::array<double, shm::kNumArms> max_dtau{};
  std::array<std::uint64_t, shm::kNumArms> pairs{};
  double latest_s = 0.0;  // newest sample's time: the run's simulated clock

  explicit Jumps(const shm::Segment& seg) {
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      readers[i] = shm::RingReader<shm::ArmSample>(seg.ring(shm::sample_ring_name(static_cast<shm::ArmId>(i))));
    }
  }
  void drain() {
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      shm::ArmSample s;
      while (readers[i].try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) {
        const double t = static_cast<double>(s.stamp_ns) * 1e-9;
        latest_s = std::max(latest_s, t);
        if (t >= kRunS) continue;  // the safe hold at the end
        // From 0.5 s: the first cycles' torque starts from zero at the rate limit in any run.
        if (have[i] && s.cycle == last[i].cycle + 1 && t >= 0.5) {
          for (std::uint32_t j = 0; j < s.n_joints; ++j) {
            max_dtau[i] = std::max(max_dtau[i], std::abs(s.tau_Nm[j] - last[i].tau_Nm[j]));
          }
          ++pairs[i];
        }
        last[i] = s;
        have[i] = true;
      }
    }
  }
};

}  // namespace

TEST_F(Storm, HundredReloadsPerSecondConsistentSetsNoTorqueJumps) {
  // 1. The same run without reloads (as fast as possible; lockstep is deterministic).
  std::array<double, shm::kNumArms> baseline{};
  {
    Runtime rt(config("test_storm_base", 0.0));
    Jumps j(rt.segment());
    for (int k = 0; k < 100; ++k) {
      rt.step_lockstep(100);
      j.drain();
    }
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      EXPECT_EQ(j.readers[i].lost(), 0u);
      EXPECT_GE(j.pairs[i], 9400u);
      baseline[i] = j.max_dtau[i];
    }
  }

  // 2. The storm, concurrent with the run: reload k is made when the run's simulated clock has
  //    reached k x 10 ms, on this thread while the lockstep thread runs the cycles (paced at real
  //    time). So that a loaded machine cannot make the storm thinner than 100 per simulated
  //    second, the run waits at its supervision step (every 100 simulated ms) until the reloads
  //    due by then have been made: the reloads stay concurrent with the cycles, and the run is
  //    never more than 100 ms (+ one period) of simulated time ahead of them.
  std::array<double, shm::kNumArms> storm{};
  {
    Runtime rt(config("test_storm", 1.0));
    Jumps j(rt.segment());
    std::atomic<bool> stop{false}, ended{false}, give_up{false};
    std::atomic<int> reloads_done{0};
    rt.set_supervision_hook([&](const Supervision& s) {
      // Reloads k with k x 10 ms <= t - 5 ms are due at simulated time t.
      const int due = s.sim_time_s < 0.005 ? 0 : static_cast<int>(std::floor((s.sim_time_s - 0.005) / 0.010)) + 1;
      const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      while (reloads_done.load() < std::min(due, kReloads) && !give_up.load() &&
             std::chrono::steady_clock::now() < limit) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    });
    int code = -1;
    std::thread runner([&] {
      code = rt.run(stop);
      ended.store(true);
    });
    int k = 0, accepted = 0, rejected = 0, wrong = 0, late = 0;
    double max_lag_s = 0.0;
    while (k < kReloads && !ended.load()) {
      j.drain();
      if (j.latest_s + 1e-9 < 0.010 * k) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        continue;
      }
      if (j.latest_s > 0.010 * k + 0.010) ++late;  // more than one reload period behind
      max_lag_s = std::max(max_lag_s, j.latest_s - 0.010 * k);
      write(variant(k, "1.0"));
      const ReloadOutcome o = rt.reload("storm");
      const bool valid = k % 4 != 3;
      if (o.result == ReloadOutcome::Result::kAccepted) ++accepted;
      if (o.result == ReloadOutcome::Result::kRejected) ++rejected;
      if ((o.result == ReloadOutcome::Result::kAccepted) != valid) {
        if (++wrong < 5) ADD_FAILURE() << "reload " << k << ": " << o.error;
      }
      ++k;
      reloads_done.store(k);
    }
    give_up.store(true);
    runner.join();
    j.drain();
    std::printf(
        "storm: %d reloads during %.2f simulated s (%d made more than 10 ms late, largest lag %.1f ms), %d accepted, "
        "%d rejected\n",
        k, j.latest_s, late, max_lag_s * 1e3, accepted, rejected);
    EXPECT_EQ(code, 0);
    EXPECT_EQ(k, kReloads);
    EXPECT_LE(max_lag_s, 0.100 + 0.010 + 1e-6) << "the supervision gate holds the run within 100 ms of the storm";
    EXPECT_EQ(accepted, kReloads * 3 / 4);
    EXPECT_EQ(rejected, kReloads / 4);
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      const auto p = rt.param_stats(i);
      std::printf("arm %u: took %llu of %d accepted sets, generation %llu\n", i,
                  static_cast<unsigned long long>(p.taken), accepted, static_cast<unsigned long long>(p.generation));
      EXPECT_EQ(p.refused, 0u) << "arm " << i << ": a parameter set failed its checksum";
      // Each arm takes the newest set at its next cycle: one per valid reload when the storm keeps
      // pace, and at least one per 100 ms gate otherwise (sets made while the run waits collapse
      // into the newest).
      EXPECT_GE(p.taken, static_cast<std::uint64_t>(kReloads / 10 - 1)) << "arm " << i;
      EXPECT_LE(p.taken, static_cast<std::uint64_t>(accepted));
      // Every arm ends on the last accepted set.
      EXPECT_EQ(p.generation, static_cast<std::uint64_t>(accepted)) << "arm " << i;
      EXPECT_GE(j.pairs[i], 9000u);
      storm[i] = j.max_dtau[i];
    }
  }

  // 3. The same sequence without the ramp (deterministic: one reload every 10 cycles).
  std::array<double, shm::kNumArms> no_ramp{};
  {
    Runtime rt(config("test_storm_noramp", 0.0));
    Jumps j(rt.segment());
    for (int k = 0; k < kReloads; ++k) {
      write(variant(k, "0"));
      (void)rt.reload("storm without ramp");
      rt.step_lockstep(10);
      j.drain();
    }
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) no_ramp[i] = j.max_dtau[i];
  }

  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const char* name = shm::arm_name(static_cast<shm::ArmId>(i));
    std::printf("%-15s max |dtau| per cycle: no reloads %.4f Nm, storm (1 s ramp) %.4f Nm, storm without ramp %.4f Nm\n",
                name, baseline[i], storm[i], no_ramp[i]);
    EXPECT_LE(storm[i], baseline[i] + 0.1) << name;
  }
  // Without the ramp the stiffness, damping and feedback steps show (at least on the arms they act on).
  double worst_ramped = 0.0, worst_unramped = 0.0;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    worst_ramped = std::max(worst_ramped, storm[i] - baseline[i]);
    worst_unramped = std::max(worst_unramped, no_ramp[i] - baseline[i]);
  }
  EXPECT_GT(worst_unramped, worst_ramped + 0.1);
}
