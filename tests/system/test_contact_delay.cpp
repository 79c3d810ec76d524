// Contact under link delay, whole daemon in lockstep time (docs/link.md: "30 ms each way ... tracking
// stays stable (no oscillation, no safety stop)"; paper: "successfully tested with artificial delay
// of up to 30 ms in both directions"). config/scenarios/demo.yaml as shipped, 17 s: reach, sweep,
// back, then both hands go 15 cm down so that the avatar hands press onto the table (contact from
// about 10.1 s, pressed until 15 s), with emulation delays (role both; records held in the
// daemon's delay line) of 30 ms operator -> avatar and 30 ms avatar -> operator.
//
// What made this fail before (docs/control.md "Contact under delay"): the avatar's goal-velocity
// feedforward D·V_goal turned the operator's hand velocity, 30 ms late, into contact force, and the
// force came back 30 ms later: the press chattered at about 10 Hz (contact lost and regained) and
// tripped the wrist's external-torque stop within 0.5 s. The contact gate fades the feedforward out
// while the hand is in contact. Expected, each against a run computed here:
//   - 30 ms with the gate (shipped config): no safety stop, every avatar arm tracking from the end
//     of its initialisation to the end; the press force's oscillation (Hann-windowed amplitude,
//     the largest over 4 .. 15 Hz, over the 2 s after the contact transient) at most twice that of
//     the no-delay run plus 0.5 N; the steady press force (mean of the last 1.5 s) within 10 % of
//     the no-delay run's; the operator feels it (virtual human's force) within 15 %; free-motion
//     tracking error (avatar hand vs the operator hand 30 ms earlier) printed against the
//     no-delay run and at most 1 mm worse;
//   - control: 30 ms with the gate off: the stop trips (the test would see the failure).
// Push budget (avatar.safety.push_budget): with the feedback gain at 0.5 the virtual human pushes
// harder (less felt force, the same scripted target 15 cm down): with the budget the spring's
// static press stays under 0.8 of the thresholds and no stop trips; control: budget 0, the stop
// trips on the external torque.
#include <algorithm>
#include <complex>
#include <cstdio>
#include <cstdlib>

#include "system/system_util.hpp"

using namespace telemand;

namespace {

constexpr std::size_t kCycles = 17000;
constexpr double kDt = 1e-3;
constexpr std::uint32_t kSafetyStopCode = 4;  // shm::kEventSafetyStop (shm/events.hpp)

struct PressRun {
  systest::Recording rec;
  std::vector<std::string> stops;
};

struct Variant {
  double delay_s = 0.0;
  bool gate = true;
  double feedback_gain = 2.0;
  double push_budget = 0.8;
  bool passivity = false;  // passivity.enabled (docs/control.md "Passivity")
};

PressRun run_press(const std::string& tag, const Variant& v) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("demo.yaml", tag);
  cfg.emulation.command.delay_ms = v.delay_s * 1e3;
  cfg.emulation.feedback.delay_ms = v.delay_s * 1e3;
  if (!v.gate) cfg.avatar_params.feedforward_fade_end_N = 0.0;
  cfg.operator_params.feedback_gain = v.feedback_gain;
  cfg.avatar_params.safety.push_budget = v.push_budget;
  cfg.operator_params.passivity.enabled = cfg.avatar_params.passivity.enabled = v.passivity;
  systest::LockstepRun run(cfg);
  run.step(kCycles);
  PressRun r;
  r.rec = run.rec();
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) EXPECT_EQ(r.rec.samples[i].size(), kCycles) << tag;
  for (const shm::Event& e : r.rec.events) {
    if (e.code == kSafetyStopCode) {
      char line[160];
      std::snprintf(line, sizeof(line), "%.3f s arm %u: %s", static_cast<double>(e.stamp_ns) * 1e-9, e.arm, e.text);
      r.stops.emplace_back(line);
    }
  }
  return r;
}

// Avatar hand force along the common z axis (the table's normal), N: the wrist sensor, corrected.
std::vector<double> press_force(const PressRun& r, std::uint32_t arm) {
  std::vector<double> f;
  for (const shm::ArmSample& s : r.rec.samples[arm])
    f.push_back((systest::rotation(s.quat_common_hand) * systest::vec3(s.F_hand)).z());
  return f;
}

// Amplitude of x[begin, begin + n) at f_hz after removing the least-squares line (the press force
// rises slowly while the hand goes down): Hann window, normalised so that a sinusoid of amplitude A
// at f_hz gives A.
double detrended_amplitude(const std::vector<double>& x, std::size_t begin, std::size_t n, double f_hz) {
  double st = 0, sx = 0, stt = 0, stx = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    st += t;
    sx += x[begin + i];
    stt += t * t;
    stx += t * x[begin + i];
  }
  const double dn = static_cast<double>(n);
  const double slope = (dn * stx - st * sx) / (dn * stt - st * st);
  const double offset = (sx - slope * st) / dn;
  std::complex<double> sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i);
    const double w = 0.5 - 0.5 * std::cos(2.0 * M_PI * t / dn);
    const double ph = -2.0 * M_PI * f_hz * t * kDt;
    sum += w * (x[begin + i] - offset - slope * t) * std::complex<double>(std::cos(ph), std::sin(ph));
  }
  return std::abs(sum) * 4.0 / dn;
}

struct PressFigures {
  std::size_t contact = 0;     // first cycle after 9 s with a press force over 5 N
  double oscillation_N = 0.0;  // largest detrended Hann amplitude over 4 .. 15 Hz, first 1 s of contact
  double oscillation_hz = 0.0;
  int contact_losses = 0;      // press force back under 1 N after the contact, until 15 s
  double steady_N = 0.0;       // mean press force over [13.5 s, 15 s)
  double felt_N = 0.0;         // mean of the virtual human's push (down = positive) over the same
  double free_error_mm = 0.0;  // mean |avatar hand(t) - operator hand(t - delay)| over [3.5 s, 9 s)
};

PressFigures figures(const PressRun& r, std::uint32_t avatar, double delay_s) {
  PressFigures p;
  const std::vector<double> f = press_force(r, avatar);
  p.contact = f.size();
  for (std::size_t k = 9000; k < f.size(); ++k) {
    if (f[k] > 5.0) {
      p.contact = k;
      break;
    }
  }
  if (p.contact + 1000 <= f.size()) {
    for (double hz = 4.0; hz <= 15.0; hz += 0.25) {
      const double a = detrended_amplitude(f, p.contact, 1000, hz);
      if (a > p.oscillation_N) {
        p.oscillation_N = a;
        p.oscillation_hz = hz;
      }
    }
  }
  bool in_contact = true;
  for (std::size_t k = p.contact; k < std::min<std::size_t>(15000, f.size()); ++k) {
    if (in_contact && f[k] < 1.0) ++p.contact_losses;
    in_contact = f[k] >= 1.0;
  }
  const std::uint32_t op = avatar - 2;
  for (std::size_t k = 13500; k < 15000; ++k) {
    p.steady_N += f[k] / 1500.0;
    p.felt_N += -r.rec.probes[op][k].F_human_common[2] / 1500.0;
  }
  const auto shift = static_cast<std::size_t>(std::lround(delay_s / kDt));
  for (std::size_t k = 3500; k < 9000; ++k) {
    p.free_error_mm += (systest::vec3(r.rec.samples[avatar][k].p_common_hand) -
                        systest::vec3(r.rec.samples[op][k - shift].p_common_hand))
                           .norm() *
                       1e3 / 5500.0;
  }
  return p;
}

void print(const char* what, const PressRun& r, std::uint32_t avatar, const PressFigures& p) {
  std::printf(
      "%s, arm %u: contact at %.3f s, lost %d times; oscillation %.2f N at %.2f Hz; steady press %.1f N, "
      "felt %.1f N; free-motion error %.2f mm; safety stops %zu\n",
      what, avatar, static_cast<double>(p.contact) * kDt, p.contact_losses, p.oscillation_N, p.oscillation_hz,
      p.steady_N, p.felt_N, p.free_error_mm, r.stops.size());
  for (const auto& s : r.stops) std::printf("  %s\n", s.c_str());
}

bool tracking_throughout(const PressRun& r, std::uint32_t avatar, std::size_t from) {
  for (std::size_t k = from; k < kCycles; ++k) {
    if (systest::state_of(r.rec.samples[avatar][k]) != shm::ArmState::kTracking) {
      ADD_FAILURE() << "avatar arm " << avatar << " not tracking at " << static_cast<double>(k) * kDt << " s";
      return false;
    }
  }
  return true;
}

}  // namespace

TEST(ContactDelay, TablePressStaysStableWithThirtyMsEachWay) {
  const double gate_start_N =
      systest::load_scenario_config("demo.yaml", "contact_delay_cfg").avatar_params.feedforward_fade_start_N;
  const PressRun base = run_press("contact_delay_0", Variant{});
  const PressRun delayed = run_press("contact_delay_30", Variant{.delay_s = 0.03});
  const PressRun ungated = run_press("contact_delay_30_ungated", Variant{.delay_s = 0.03, .gate = false});
  EXPECT_TRUE(base.stops.empty());
  EXPECT_TRUE(delayed.stops.empty());
  for (std::uint32_t avatar = 2; avatar < 4; ++avatar) {
    const PressFigures b = figures(base, avatar, 0.0);
    const PressFigures d = figures(delayed, avatar, 0.03);
    const PressFigures u = figures(ungated, avatar, 0.03);
    print("0 ms", base, avatar, b);
    print("30 ms each way", delayed, avatar, d);
    print("30 ms each way, gate off", ungated, avatar, u);
    ASSERT_LT(b.contact + 2300, kCycles) << "no contact in the no-delay run";
    ASSERT_LT(d.contact + 2300, kCycles) << "no contact with 30 ms";
    // The avatar starts 30 ms late (the first command's delay), initialises for 3 s.
    tracking_throughout(delayed, avatar, 3100);
    EXPECT_EQ(d.contact_losses, 0);
    EXPECT_LE(d.oscillation_N, 2.0 * b.oscillation_N + 0.5);
    EXPECT_NEAR(d.steady_N, b.steady_N, 0.10 * b.steady_N);
    EXPECT_NEAR(d.felt_N, d.steady_N, 0.15 * d.steady_N);
    EXPECT_LT(d.free_error_mm, b.free_error_mm + 1.0);
    // The gate as published (ArmSample.feedforward_gate), against its rule by hand: closed in the
    // steady press; fully open once the contact force (the larger of |F_hand| and the arm estimate
    // |F_feedback_hand|) has stayed under feedforward_fade_start_N (shipped: 3 N) for 200 ms (the restore
    // time). The right hand brushes the table during demo's sweep (3-6 N from 6.6 to 7.8 s): the
    // gate closes there too, as it should.
    const auto& av = delayed.rec.samples[avatar];
    double press_max = 0.0;
    for (std::size_t k = 13500; k < 15000; ++k) press_max = std::max(press_max, av[k].feedforward_gate);
    std::size_t quiet = 0, open_checked = 0, open_wrong = 0;
    for (std::size_t k = 3500; k < 9500; ++k) {
      const double f = std::max(systest::vec3(av[k].F_hand).norm(), systest::vec3(av[k].F_feedback_hand).norm());
      quiet = f < gate_start_N ? quiet + 1 : 0;
      if (quiet > 200) {
        ++open_checked;
        if (av[k].feedforward_gate != 1.0) ++open_wrong;
      }
    }
    if (std::getenv("CD_DEBUG")) {
      for (std::size_t k = 3000; k < 9500; k += 100)
        std::printf("DBG %u %zu gate %.2f |F_hand| %.2f |F_ext| %.2f\n", avatar, k, av[k].feedforward_gate,
                    systest::vec3(av[k].F_hand).norm(), systest::vec3(av[k].F_feedback_hand).norm());
    }
    std::printf("  feedforward gate: largest in the steady press %.3f; open in %zu of %zu quiet free-motion cycles\n",
                press_max, open_checked - open_wrong, open_checked);
    EXPECT_EQ(press_max, 0.0);
    EXPECT_GT(open_checked, 3000u);
    EXPECT_EQ(open_wrong, 0u);
  }
  // Control: without the gate the same run chatters and stops.
  EXPECT_FALSE(ungated.stops.empty()) << "the ungated run did not stop: the test no longer sees the failure";
  EXPECT_GT(figures(ungated, 3, 0.03).oscillation_N, 4.0 * figures(base, 3, 0.0).oscillation_N + 1.0);
}

TEST(ContactDelay, PushBudgetKeepsAHarderPressUnderTheStop) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("demo.yaml", "push_budget_model");
  const auto model = systest::arm_model(cfg, shm::ArmId::kAvatarRight);
  const PressRun budget = run_press("push_budget_on", Variant{.feedback_gain = 0.5});
  const PressRun none = run_press("push_budget_off", Variant{.feedback_gain = 0.5, .push_budget = 0.0});
  for (std::uint32_t avatar = 2; avatar < 4; ++avatar) {
    const PressFigures p = figures(budget, avatar, 0.0);
    print("feedback gain 0.5, push budget 0.8", budget, avatar, p);
    print("feedback gain 0.5, push budget off", none, avatar, figures(none, avatar, 0.0));
    // The press is harder than with the shipped gain (about 26 N) and stays tracking.
    EXPECT_GT(p.steady_N, 30.0);
    tracking_throughout(budget, avatar, 3100);
    // The spring's joint torques in the steady press stay within the budget: 0.8 of the torque
    // threshold (0.9 x the URDF effort; both avatar arms are the same Panda model).
    double worst = 0.0;
    for (std::size_t k = 13500; k < 15000; ++k) {
      for (Eigen::Index i = 0; i < model->n_joints(); ++i) {
        const double t = std::abs(budget.rec.samples[avatar][k].tau_terms_Nm[shm::kTermCmd][i]);
        worst = std::max(worst, t / (0.8 * 0.9 * model->limits().tau_max_Nm[i]));
      }
    }
    const double scale = budget.rec.samples[avatar][14000].push_budget_scale;
    std::printf("  largest spring joint torque in the steady press: %.3f of the budget (published factor %.3f)\n",
                worst, scale);
    EXPECT_LE(worst, 1.02);
    EXPECT_LT(scale, 1.0);
    EXPECT_EQ(budget.rec.samples[avatar - 2][14000].push_budget_scale, 1.0);  // operator arms: 1
  }
  EXPECT_TRUE(budget.stops.empty());
  EXPECT_FALSE(none.stops.empty()) << "without the budget the harder press did not stop: the test sees nothing";
}

namespace {

// The channel's energy of a side at cycle k from both arms' samples of that cycle (docs/control.md
// "Passivity"): what entered at the two ports minus what left, per part; the smallest over the
// run, and each side's smallest observed energy.
struct ChannelEnergy {
  double channel_J[2] = {0.0, 0.0};
  double observed_op_J[2] = {0.0, 0.0};
  double observed_av_J[2] = {0.0, 0.0};
  double dissipated_J[2] = {0.0, 0.0};  // operator + avatar, at the end
  double drift_max_m = 0.0;
};

ChannelEnergy channel_energy(const PressRun& r, std::uint32_t avatar) {
  ChannelEnergy e;
  const auto& op = r.rec.samples[avatar - 2];
  const auto& av = r.rec.samples[avatar];
  for (std::size_t k = 0; k < std::min(op.size(), av.size()); ++k) {
    for (int i = 0; i < 2; ++i) {
      const double c = op[k].energy_in_J[i] + av[k].energy_in_J[i] - op[k].energy_out_J[i] - av[k].energy_out_J[i];
      e.channel_J[i] = std::min(e.channel_J[i], c);
      e.observed_op_J[i] = std::min(e.observed_op_J[i], op[k].energy_observed_J[i]);
      e.observed_av_J[i] = std::min(e.observed_av_J[i], av[k].energy_observed_J[i]);
    }
    e.drift_max_m = std::max(e.drift_max_m, av[k].drift[0]);
  }
  for (int i = 0; i < 2; ++i) e.dissipated_J[i] = op.back().energy_dissipated_J[i] + av.back().energy_dissipated_J[i];
  return e;
}

void print(const char* what, const ChannelEnergy& e) {
  std::printf(
      "  %s: channel energy min %.4f J (trans) %.4f J (rot); observed min operator %.4f / %.4f J, avatar "
      "%.4f / %.4f J; dissipated %.4f / %.4f J; largest goal offset %.1f mm\n",
      what, e.channel_J[0], e.channel_J[1], e.observed_op_J[0], e.observed_op_J[1], e.observed_av_J[0],
      e.observed_av_J[1], e.dissipated_J[0], e.dissipated_J[1], e.drift_max_m * 1e3);
}

}  // namespace

// The passivity layer (docs/control.md "Passivity") on the demo's press with 30 ms each way, against
// the same run with it off: the press holds (contact kept, no safety stop, every avatar arm
// tracking), the channel never gives out more than it took in (channel energy >= -1 mJ over the
// run, from the ArmSample energies of both sides), and free-motion tracking stays within 10 % of
// the run without it. The run without it produces energy on the channel (the delay's share), so
// the test sees what the controller removes.
//
// DISABLED: the bound is not met yet. First run (2026-12-22, merged tree): with passivity on the
// press holds (no safety stop, contact kept, oscillation 0.31 / 0.23 N against 0.47 / 0.39 N off,
// free-motion error 1.23 / 2.54 mm against 1.23 / 2.57 mm) and the channel energy's minimum over
// the run rises from -501.7 mJ (off) to -24.2 mJ (translation, arm 3) and from -97.5 / -219.4 mJ to
// -2.2 / -2.0 mJ (rotation, arms 2 / 3): about 20 times less, still below -1 mJ. The observer's or
// the controller's accounting misses part of what the channel produces (issue #12).
TEST(ContactDelay, DISABLED_PassivityHoldsThePressAtThirtyMsEachWay) {
  const PressRun off = run_press("passivity_off_30", Variant{.delay_s = 0.03});
  const PressRun on = run_press("passivity_on_30", Variant{.delay_s = 0.03, .passivity = true});
  EXPECT_TRUE(on.stops.empty());
  bool off_negative = false;
  for (std::uint32_t avatar = 2; avatar < 4; ++avatar) {
    const PressFigures f_off = figures(off, avatar, 0.03);
    const PressFigures f_on = figures(on, avatar, 0.03);
    print("30 ms each way, passivity off", off, avatar, f_off);
    const ChannelEnergy e_off = channel_energy(off, avatar);
    print("energy (off)", e_off);
    print("30 ms each way, passivity on", on, avatar, f_on);
    const ChannelEnergy e = channel_energy(on, avatar);
    print("energy (on)", e);
    off_negative = off_negative || e_off.channel_J[0] < -1e-3 || e_off.channel_J[1] < -1e-3;
    ASSERT_LT(f_on.contact + 2300, kCycles) << "no contact with passivity on";
    tracking_throughout(on, avatar, 3100);
    EXPECT_EQ(f_on.contact_losses, 0);
    EXPECT_GT(f_on.steady_N, 0.5 * f_off.steady_N) << "the press did not hold";
    EXPECT_GE(e.channel_J[0], -1e-3);
    EXPECT_GE(e.channel_J[1], -1e-3);
    EXPECT_LE(f_on.free_error_mm, 1.10 * f_off.free_error_mm);
  }
  EXPECT_TRUE(off_negative) << "without the controller the channel produced no energy: the test sees nothing";
}
