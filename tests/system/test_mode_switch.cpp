// telemandctl mode during motion, in lockstep time (docs/modes.md, "a mode switch during motion
// with no torque jump beyond a stated bound"): config/scenarios/reach_press.yaml, the right
// operator arm while its avatar presses on the table (large displayed force). exo-noff at 12.6 s,
// exo-ff again at 14.0 s. The same run without a switch (same seed) is the reference.
//
// Asserted:
// - the force-feedback gain k (displayed wrench F_feedback_hand = k F_avatar, with F_avatar the
//   avatar's wrist wrench of the previous cycle, as the operator received it) moves by at most
//   feedback_gain / 500 = 0.004 per cycle (rt::kModeFadeS = 0.5 s), from 2 to 0 and back;
// - tau_f + tau_diff changes per cycle by at most what the gain's ramp and the avatar wrench's own
//   change can cause: |tau_f + tau_diff|max / 500 (the ramp at the full-gain torque) + k_max (r_max
//   |df| + |dm|)max (the wrench's own largest per-cycle change in the same run, displayed at the
//   gain 2 through a lever r_max = 1.0 m: no Panda joint axis is farther from the palm), + 0.05 Nm
//   (the Jacobian's change and tau_diff's 2 Hz low-passed force). A step switch changes it by the
//   whole |tau_f + tau_diff| (47 Nm here), far above the bound;
// - the total torque within the configured rate limit (1 Nm per cycle), exo-noff displays no force
//   from 0.5 s after the switch, exo-ff displays it again.
// Why the earlier bound (the reference run's largest change + |tau_f + tau_diff|max / 500 = 0.93
// Nm) was not met (2.03 Nm): it assumed the avatar force changes as in the reference. It does not:
// once the displayed force fades, nothing resists the virtual operator's push, the operator hand
// moves 13 times faster (up to 0.25 vs 0.019 m/s), the avatar presses harder (27 -> 34 N) until its
// safety stop at 12.81 s (external joint torque, stop_reason 2), and its wrist force then collapses
// from 34 N to 1 N within 40 ms, up to 2.8 N per cycle (reference 0.54 N); displayed at k = 1.08
// (0.23 s into the ramp) that is the measured 2.03 Nm. The ramp itself moves k by exactly 0.004 per
// cycle. (TELEMAND_TEST_VERBOSE=1 prints k, |F_avatar| and the avatar's state every 20 cycles.)
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

struct ModeRun {
  std::vector<shm::ArmSample> samples;  // operator_right
  std::vector<shm::ArmSample> avatar;   // avatar_right
};

ModeRun run_reach_press(bool with_switch) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios/reach_press.yaml";
  ov.instance = "test_mode_" + std::to_string(getpid()) + (with_switch ? "_s" : "_r");
  daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml", ov);
  cfg.loop_scenario = false;
  cfg.seed = 5;
  daemon::Runtime runtime(cfg);
  const shm::Segment& seg = runtime.segment();
  shm::RingReader<shm::ArmSample> samples(seg.ring(shm::sample_ring_name(shm::ArmId::kOperatorRight)));
  shm::RingReader<shm::ArmSample> avatar(seg.ring(shm::sample_ring_name(shm::ArmId::kAvatarRight)));
  shm::RequestChannel requests = shm::RequestChannel::attach(cfg.instance);
  ModeRun r;
  auto send = [&](const char* mode) {
    shm::Request req{};
    req.type = static_cast<std::uint32_t>(shm::RequestType::kMode);
    req.arm = 0xffffffffu;
    req.sender_pid = static_cast<std::uint32_t>(getpid());
    req.id = 1;
    std::snprintf(req.arg, sizeof req.arg, "%s", mode);
    EXPECT_TRUE(requests.send(req));
    runtime.service();
  };
  for (int ms = 0; ms < 15000; ms += 50) {
    if (with_switch && ms == 12600) send("exo-noff");
    if (with_switch && ms == 14000) send("exo-ff");
    runtime.step_lockstep(50);
    shm::ArmSample s;
    while (samples.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) r.samples.push_back(s);
    while (avatar.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) r.avatar.push_back(s);
  }
  return r;
}

double t_s(const shm::ArmSample& s) {
  return static_cast<double>(s.stamp_ns) * 1e-9;
}

double feedback_norm(const shm::ArmSample& s) {
  double n2 = 0.0;
  for (std::uint32_t i = 0; i < s.n_joints; ++i) {
    const double v = s.tau_terms_Nm[shm::kTermFeedback][i] + s.tau_terms_Nm[shm::kTermDiff][i];
    n2 += v * v;
  }
  return std::sqrt(n2);
}

/// Largest per-cycle change of any joint's tau_f + tau_diff (the part the mode scales).
double max_feedback_step(const ModeRun& r, double t0, double t1) {
  double m = 0.0;
  for (std::size_t k = 1; k < r.samples.size(); ++k) {
    const auto& a = r.samples[k - 1];
    const auto& b = r.samples[k];
    if (b.cycle != a.cycle + 1 || t_s(b) < t0 || t_s(b) > t1) continue;
    for (std::uint32_t i = 0; i < b.n_joints; ++i) {
      const double fa = a.tau_terms_Nm[shm::kTermFeedback][i] + a.tau_terms_Nm[shm::kTermDiff][i];
      const double fb = b.tau_terms_Nm[shm::kTermFeedback][i] + b.tau_terms_Nm[shm::kTermDiff][i];
      m = std::max(m, std::abs(fb - fa));
    }
  }
  return m;
}

/// Largest per-cycle change of any joint torque between t0 and t1 (consecutive cycles only).
double max_step(const ModeRun& r, double t0, double t1) {
  double m = 0.0;
  for (std::size_t k = 1; k < r.samples.size(); ++k) {
    const auto& a = r.samples[k - 1];
    const auto& b = r.samples[k];
    if (b.cycle != a.cycle + 1 || t_s(b) < t0 || t_s(b) > t1) continue;
    for (std::uint32_t i = 0; i < b.n_joints; ++i) m = std::max(m, std::abs(b.tau_Nm[i] - a.tau_Nm[i]));
  }
  return m;
}

/// Where the largest per-cycle change of tau_f + tau_diff happens: its time, and there the change of
/// the displayed wrench F_feedback_hand (= k F_avatar) and of the avatar's wrist force itself.
void explain_feedback_step(const ModeRun& r, double t0, double t1) {
  double m = -1.0;
  std::size_t at = 0;
  for (std::size_t k = 1; k < r.samples.size(); ++k) {
    const auto& a = r.samples[k - 1];
    const auto& b = r.samples[k];
    if (b.cycle != a.cycle + 1 || t_s(b) < t0 || t_s(b) > t1) continue;
    for (std::uint32_t i = 0; i < b.n_joints; ++i) {
      const double d = std::abs(b.tau_terms_Nm[shm::kTermFeedback][i] + b.tau_terms_Nm[shm::kTermDiff][i] -
                                a.tau_terms_Nm[shm::kTermFeedback][i] - a.tau_terms_Nm[shm::kTermDiff][i]);
      if (d > m) {
        m = d;
        at = k;
      }
    }
  }
  if (at == 0) return;
  const auto& a = r.samples[at - 1];
  const auto& b = r.samples[at];
  double dFfb = 0.0, dFav = 0.0, Fav = 0.0, dFav_max = 0.0, v_max = 0.0;
  for (int i = 0; i < 6; ++i) dFfb = std::max(dFfb, std::abs(b.F_feedback_hand[i] - a.F_feedback_hand[i]));
  for (std::size_t k = 1; k < r.avatar.size(); ++k) {
    const auto& x = r.avatar[k - 1];
    const auto& y = r.avatar[k];
    if (y.cycle != x.cycle + 1 || t_s(y) < t0 || t_s(y) > t1) continue;
    double d = 0.0;
    for (int i = 0; i < 3; ++i) d = std::max(d, std::abs(y.F_hand[i] - x.F_hand[i]));
    dFav_max = std::max(dFav_max, d);
    if (y.cycle + 1 == b.cycle) {
      dFav = d;
      Fav = std::sqrt(y.F_hand[0] * y.F_hand[0] + y.F_hand[1] * y.F_hand[1] + y.F_hand[2] * y.F_hand[2]);
    }
  }
  for (std::size_t k = 1; k < r.samples.size(); ++k) {
    const auto& x = r.samples[k - 1];
    const auto& y = r.samples[k];
    if (y.cycle != x.cycle + 1 || t_s(y) < t0 || t_s(y) > t1) continue;
    double d2 = 0.0;
    for (int i = 0; i < 3; ++i)
      d2 += (y.p_common_hand[i] - x.p_common_hand[i]) * (y.p_common_hand[i] - x.p_common_hand[i]);
    v_max = std::max(v_max, std::sqrt(d2) * 1e3);
  }
  std::printf(
      "  largest change %.4f Nm at %.3f s: displayed wrench F_feedback_hand changes by %.3f (largest "
      "component), the avatar's wrist force by %.3f N there (|F| %.1f N); largest avatar wrist force change in "
      "the window %.3f N per cycle; operator hand speed up to %.3f m/s\n",
      m, t_s(b), dFfb, dFav, Fav, dFav_max, v_max);
}

/// The gain k = F_feedback_hand . F_avatar / |F_avatar|^2 (forces), F_avatar the avatar's wrist
/// force one cycle earlier (what the operator received): its largest per-cycle change, its range.
/// Cycles with |F_avatar| < 0.5 N are skipped (no usable estimate).
struct GainSteps {
  double max_dk = 0.0, k_min = 1e9, k_max = -1e9;
};
GainSteps gain_steps(const ModeRun& r, double t0, double t1) {
  GainSteps g;
  double k_prev = 0.0;
  std::uint64_t c_prev = 0;
  bool have_prev = false;
  std::size_t j = 0;
  for (const auto& op : r.samples) {
    if (t_s(op) < t0 || t_s(op) > t1) continue;
    while (j < r.avatar.size() && r.avatar[j].cycle + 1 < op.cycle) ++j;
    if (j >= r.avatar.size() || r.avatar[j].cycle + 1 != op.cycle) continue;
    const double* F = r.avatar[j].F_hand;
    const double n2 = F[0] * F[0] + F[1] * F[1] + F[2] * F[2];
    if (n2 < 0.25) continue;
    const double k = (op.F_feedback_hand[0] * F[0] + op.F_feedback_hand[1] * F[1] + op.F_feedback_hand[2] * F[2]) / n2;
    if (have_prev && op.cycle == c_prev + 1) g.max_dk = std::max(g.max_dk, std::abs(k - k_prev));
    if (std::getenv("TELEMAND_TEST_VERBOSE") != nullptr && op.cycle % 20 == 0) {
      std::printf("    t %.3f s k %.4f |F_avatar| %.2f N avatar state %u stop %u\n", t_s(op), k, std::sqrt(n2),
                  r.avatar[j].state, r.avatar[j].stop_reason);
    }
    g.k_min = std::min(g.k_min, k);
    g.k_max = std::max(g.k_max, k);
    k_prev = k;
    c_prev = op.cycle;
    have_prev = true;
  }
  return g;
}

/// Largest per-cycle r_max |df| + |dm| of the avatar's wrist wrench (r_max = 1.0 m).
double wrench_lever_step(const ModeRun& r, double t0, double t1) {
  double m = 0.0;
  for (std::size_t k = 1; k < r.avatar.size(); ++k) {
    const auto& a = r.avatar[k - 1];
    const auto& b = r.avatar[k];
    if (b.cycle != a.cycle + 1 || t_s(b) < t0 || t_s(b) > t1) continue;
    double df2 = 0.0, dm2 = 0.0;
    for (int i = 0; i < 3; ++i) {
      df2 += (b.F_hand[i] - a.F_hand[i]) * (b.F_hand[i] - a.F_hand[i]);
      dm2 += (b.F_hand[i + 3] - a.F_hand[i + 3]) * (b.F_hand[i + 3] - a.F_hand[i + 3]);
    }
    m = std::max(m, 1.0 * std::sqrt(df2) + std::sqrt(dm2));
  }
  return m;
}

double max_feedback(const ModeRun& r, double t0, double t1) {
  double m = 0.0;
  for (const auto& s : r.samples) {
    if (t_s(s) >= t0 && t_s(s) <= t1) m = std::max(m, feedback_norm(s));
  }
  return m;
}

}  // namespace

TEST(ModeSwitchSystem, ExoNoffAndBackDuringThePressRampTheFeedbackWithoutAJump) {
  const ModeRun ref = run_reach_press(false);
  const ModeRun sw = run_reach_press(true);
  ASSERT_GT(sw.samples.size(), 14000u);
  for (const auto& [t0, t1] : {std::pair{12.55, 13.3}, std::pair{13.95, 14.7}}) {
    const double fb = std::max(max_feedback(ref, t0, t1), max_feedback(sw, t0, t1));
    const double ref_step = max_step(ref, t0, t1);
    const double sw_step = max_step(sw, t0, t1);
    const double ref_fb_step = max_feedback_step(ref, t0, t1);
    const double sw_fb_step = max_feedback_step(sw, t0, t1);
    const double lever = wrench_lever_step(sw, t0, t1);
    const double bound = fb / 500.0 + 2.0 * lever + 0.05;
    const GainSteps g = gain_steps(sw, t0, t1);
    std::printf(
        "window %.2f..%.2f s: |tau_f + tau_diff| max %.3f Nm (a step switch would jump by that); largest "
        "per-cycle change of tau_f + tau_diff: reference %.4f Nm, with the switch %.4f Nm, bound %.4f Nm (ramp %.4f + "
        "2 x wrench change %.4f + 0.05); gain k in [%.4f, %.4f], largest change %.6f per cycle (ramp 0.004); "
        "of the total torque: reference %.4f Nm, with the switch %.4f Nm (rate limit 1 Nm per cycle)\n",
        t0, t1, fb, ref_fb_step, sw_fb_step, bound, fb / 500.0, lever, g.k_min, g.k_max, g.max_dk, ref_step, sw_step);
    EXPECT_GT(fb, 0.5) << "the switch happens while the feedback is substantial";
    EXPECT_LE(g.max_dk, 2.0 / 500.0 + 1e-9) << "the gain ramps at feedback_gain dt / kModeFadeS";
    EXPECT_NEAR(g.k_max, 2.0, 1e-6) << "full gain in the window (before the switch / after the ramp back)";
    EXPECT_LT(g.k_min, 1.0) << "the ramp is under way in the window";
    EXPECT_LE(sw_fb_step, bound);
    // A step switch changes tau_f + tau_diff by its whole value at once: at the exo-noff switch
    // (47 Nm) far above the bound. (At the exo-ff switch back the avatar is in its safety stop, off
    // the table: under 1 Nm of feedback is displayed, so no step there could be told from the ramp.)
    if (t0 < 13.0) {
      EXPECT_GT(max_feedback(sw, t0, t1), bound) << "a step switch would break the bound";
    }
    std::printf(" reference:");
    explain_feedback_step(ref, t0, t1);
    std::printf(" with the switch:");
    explain_feedback_step(sw, t0, t1);
    EXPECT_LE(sw_step, 1.0 + 1e-9) << "total torque change within the configured rate limit";
  }
  // exo-noff in effect: no displayed force from 0.5 s after the switch until exo-ff again.
  double off_max = 0.0, ref_same = 0.0;
  for (const auto& s : sw.samples) {
    if (t_s(s) > 13.15 && t_s(s) < 13.99) off_max = std::max(off_max, feedback_norm(s));
  }
  ref_same = max_feedback(ref, 13.15, 13.99);
  std::printf("13.15..13.99 s: |tau_f + tau_diff| max %.3g Nm in exo-noff, %.3f Nm in the reference\n", off_max,
              ref_same);
  EXPECT_LT(off_max, 1e-9);
  EXPECT_GT(ref_same, 0.5);
  // exo-ff again: the feedback is back by 14.6 s.
  // (The operator hand sank further while nothing resisted it, so the press differs afterwards;
  // only that the feedback is displayed again is checked.)
  std::printf("14.6..15.0 s: |tau_f + tau_diff| max %.3f Nm after exo-ff again, %.3f Nm in the reference\n",
              max_feedback(sw, 14.6, 15.0), max_feedback(ref, 14.6, 15.0));
  EXPECT_GT(max_feedback(sw, 14.6, 15.0), 0.1);
}
