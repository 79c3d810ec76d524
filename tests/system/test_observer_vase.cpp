// Oscillation observer, whole daemon in lockstep time (docs/observer.md; paper, "Oscillation
// Observer"). config/scenarios/vase_place.yaml: the left avatar hand holds a vase (sim_ode
// avatar_world.held_object, enabled here) and the operator puts it down hard on the table and keeps
// pressing. Set-up (everything else as shipped, k_f = 2, avatar 1000 N/m):
//   - virtual_human.D_t_Ns_m = 40 (the sim's default; the shipped file damps the human arm with 120):
//     a lightly damped operator arm. The force-feedback loop then oscillates at about 17 Hz with
//     about 11 N amplitude for as long as the vase is pressed (the control run with k_f = 0 shows
//     that the oscillation lives in the force-feedback channel);
//   - the natural frequency is not the paper's (default bin 3: 5.86 Hz at N 512, main lobe 2.0 .. 9.8 Hz), so
//     the observer watches bin 9 (17.58 Hz; operator.observer.bin, window 512 unchanged, so the
//     thresholds keep their amplitude meaning: v = A N / 4, v_min 163 = 1.27 N, v_max 500 = 3.91 N);
//   - avatar.feedforward_fade_end_N = 0: the contact gate of the avatar's goal-velocity feedforward
//     (docs/control.md "Contact under delay") off, as before it existed: with the gate the avatar
//     no longer turns the operator's hand velocity into contact force, and this loop stops
//     oscillating (beta then never falls to 0.1);
//   - avatar.safety off: the harsh placement exceeds the wrist's external-torque threshold (joint 5,
//     10.85 Nm > 10.8 Nm through the vase's lever) and the stop would end the contact.
// Expected, computed here independently of the observer code (direct Hann DFT of the avatar's
// force, the observer's input): beta <= 0.1 within 0.8 s of the oscillation's onset (the first
// cycle at which that DFT reaches v_min; the removal rate limit alone needs 0.72 s from 1 to 0.1),
// and the oscillation amplitude at the observed frequency (avatar F_hand z in the common frame,
// Hann-windowed |DFT| over the second after onset + 0.8 s) at most half of that of the run with the
// observer off. Later bursts (beta restored, the operator still pressing) are printed.
#include <cstdio>

#include "system/system_util.hpp"

using namespace telemand;

namespace {

constexpr std::size_t kCycles = 8000;
constexpr int kBin = 9;
constexpr const char* kOptions = "avatar_world: {held_object: {enabled: true}}\nvirtual_human: {D_t_Ns_m: 40.0}";

struct VaseRun {
  std::vector<shm::ArmSample> op, av;
  std::vector<double> fz_common;  // avatar F_hand z, common frame
};

VaseRun run_vase(const std::string& tag, bool observer, double feedback_gain) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("vase_place.yaml", tag);
  systest::merge_backend_options(cfg, kOptions);
  cfg.avatar_params.safety.enabled = false;
  cfg.avatar_params.feedforward_fade_end_N = 0.0;
  cfg.operator_params.observer.bin = kBin;
  cfg.operator_params.observer.enabled = observer;
  cfg.operator_params.feedback_gain = feedback_gain;
  systest::LockstepRun run(cfg);
  run.step(kCycles);
  VaseRun r;
  r.op = run.rec().samples[0];
  r.av = run.rec().samples[2];
  EXPECT_EQ(r.op.size(), kCycles);
  EXPECT_EQ(r.av.size(), kCycles);
  for (const shm::ArmSample& s : r.av)
    r.fz_common.push_back((systest::rotation(s.quat_common_hand) * systest::vec3(s.F_hand)).z());
  return r;
}

std::size_t first_contact(const VaseRun& r) {
  for (std::size_t k = 3500; k < r.fz_common.size(); ++k) {
    if (r.fz_common[k] > 5.0) return k;
  }
  return r.fz_common.size();
}

// Raw Hann-windowed bin (the observer's convention, docs/observer.md) of the last N samples up to
// and including sample `end`, Euclidean norm over the three force axes of the avatar's F_hand.
double v_direct(const std::vector<shm::ArmSample>& av, std::size_t end, int n_window, int bin) {
  double sum_sq = 0.0;
  for (int axis = 0; axis < 3; ++axis) {
    std::complex<double> x = 0.0;
    for (int n = 0; n < n_window; ++n) {
      const double w = 0.5 - 0.5 * std::cos(2.0 * M_PI * n / n_window);
      const double ph = -2.0 * M_PI * bin * n / n_window;
      x += w * av[end + 1 - static_cast<std::size_t>(n_window) + static_cast<std::size_t>(n)].F_hand[axis] *
           std::complex<double>(std::cos(ph), std::sin(ph));
    }
    sum_sq += std::norm(x);
  }
  return std::sqrt(sum_sq);
}

}  // namespace

TEST(ObserverVase, BetaRemovesTheFeedbackOscillationWhenPlacingAVase) {
  const daemon::DaemonConfig shipped = systest::load_scenario_config("vase_place.yaml", "observer_cfg");
  const rt::ObserverParams& op = shipped.operator_params.observer;
  const int n_window = op.window_length;
  const double f_obs_hz = kBin / (n_window * 1e-3);
  const VaseRun off = run_vase("observer_off", false, shipped.operator_params.feedback_gain);
  const VaseRun on = run_vase("observer_on", true, shipped.operator_params.feedback_gain);
  const VaseRun no_feedback = run_vase("observer_kf0", false, 0.0);

  for (const VaseRun* r : {&off, &on, &no_feedback}) {
    for (std::size_t k = 3000; k < kCycles; ++k) ASSERT_EQ(systest::state_of(r->av[k]), shm::ArmState::kTracking) << k;
  }
  const std::size_t contact = first_contact(off);
  ASSERT_LT(contact, 4500u);
  ASSERT_EQ(first_contact(on), contact) << "both runs are the same until the observer acts";

  // Onset: the first cycle after contact at which the direct DFT of the observer's input reaches
  // v_min. (The operator reads the avatar's force of the previous cycle: lockstep order.)
  std::size_t onset = kCycles;
  double max_err = 0.0;
  for (std::size_t k = contact; k < contact + 1500; ++k) {
    const double v = v_direct(on.av, k - 1, n_window, kBin);
    max_err = std::max(max_err, std::abs(v - on.op[k].observer_v) / std::max(1.0, v));
    if (onset == kCycles && v >= op.v_min) onset = k;
  }
  ASSERT_LT(onset, kCycles) << "no oscillation at the observed frequency";
  std::printf("contact at %.3f s; oscillation onset (direct DFT of bin %d, %.2f Hz, >= v_min %.0f) at %.3f s\n",
              static_cast<double>(contact) * 1e-3, kBin, f_obs_hz, op.v_min, static_cast<double>(onset) * 1e-3);
  EXPECT_LT(max_err, 1e-6) << "the published observer v is the windowed DFT of the avatar force";

  // beta <= 0.1 within 0.8 s of the onset (observer on); beta stays 1 with it off.
  std::size_t k_beta = kCycles;
  for (std::size_t k = onset; k < kCycles; ++k) {
    if (on.op[k].beta <= 0.1) {
      k_beta = k;
      break;
    }
  }
  ASSERT_LT(k_beta, kCycles) << "beta never fell to 0.1";
  std::printf("observer on: beta <= 0.1 at %.3f s, %.3f s after the onset\n", static_cast<double>(k_beta) * 1e-3,
              static_cast<double>(k_beta - onset) * 1e-3);
  EXPECT_LE(k_beta - onset, 800u);
  double v_max_off = 0.0;
  for (std::size_t k = 0; k < kCycles; ++k) {
    ASSERT_EQ(off.op[k].beta, 1.0);
    v_max_off = std::max(v_max_off, off.op[k].observer_v);
  }
  std::printf("observer off: beta 1 throughout, v up to %.0f (v_max %.0f)\n", v_max_off, op.v_max);

  // Oscillation amplitude at the observed frequency, avatar F_hand z (common frame), Hann window
  // from the onset + 0.8 s to the end of the run, and over the first second of it.
  const std::size_t w0 = onset + 800, w_len = kCycles - w0;
  const double a_off = systest::hann_amplitude(off.fz_common, w0, w_len, f_obs_hz, 1e-3);
  const double a_on = systest::hann_amplitude(on.fz_common, w0, w_len, f_obs_hz, 1e-3);
  const double a_kf0 = systest::hann_amplitude(no_feedback.fz_common, w0, w_len, f_obs_hz, 1e-3);
  const double a_off_1s = systest::hann_amplitude(off.fz_common, w0, 1000, f_obs_hz, 1e-3);
  const double a_on_1s = systest::hann_amplitude(on.fz_common, w0, 1000, f_obs_hz, 1e-3);
  std::printf(
      "amplitude at %.2f Hz over [%.3f s, %.3f s): observer off %.2f N, on %.2f N (ratio %.3f); k_f = 0: %.2f N\n",
      f_obs_hz, static_cast<double>(w0) * 1e-3, static_cast<double>(kCycles) * 1e-3, a_off, a_on, a_on / a_off, a_kf0);
  std::printf("  first second of that window: observer off %.2f N, on %.2f N\n", a_off_1s, a_on_1s);
  EXPECT_GT(a_off, 4.0 * op.v_max / n_window) << "the set-up oscillates with the observer off (above v_max)";
  EXPECT_LE(a_on_1s, 0.5 * a_off_1s);
  // Over the whole rest of the run less so: once beta is restored (1.7 s) the still pressing,
  // lightly damped operator destabilises the loop again and the observer removes the next burst
  // (about 0.8 s of oscillation every 2.7 s here).
  EXPECT_LT(a_on, a_off);
  EXPECT_LT(a_kf0, 0.1 * a_off) << "no oscillation without the force-feedback channel";
}
