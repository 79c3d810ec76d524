// Controller keys of the full force-feedback controllers (docs/control.md): operator limit avoidance,
// predictive avatar model, oscillation observer, force difference; avatar safety stop; link
// emulation; the passivity layer. Every key is documented in docs/config.md; angles are given in degrees in the file
// (as the paper states them) and converted here.
#include <cmath>
#include <sstream>
#include <string>

#include "telemand/daemon/config.hpp"

namespace telemand::daemon {

namespace {

constexpr double kDeg = M_PI / 180.0;

// A number as a message quotes it: as short as the file would write it (163, not 163.000000).
std::string text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

rt::LimitAvoidanceParams read_limit_avoidance(MapReader r, const rt::LimitAvoidanceParams& d) {
  rt::LimitAvoidanceParams p = d;
  p.t_p_rad = r.number("t_p_deg", d.t_p_rad / kDeg, 0.1, 90.0) * kDeg;
  p.t_v_rad_s = r.number("t_v_deg_s", d.t_v_rad_s / kDeg, 0.1, 360.0) * kDeg;
  p.gamma_p_Nm_rad = r.number("gamma_p_Nm_rad", d.gamma_p_Nm_rad, 0.0, 1e3);
  p.gamma_v_Nm_rad_s = r.number("gamma_v_Nm_rad_s", d.gamma_v_Nm_rad_s, 0.0, 1e3);
  p.d_min_p_rad = r.number("d_min_p_deg", d.d_min_p_rad / kDeg, 1e-3, 90.0) * kDeg;
  p.d_min_v_rad_s = r.number("d_min_v_deg_s", d.d_min_v_rad_s / kDeg, 1e-3, 360.0) * kDeg;
  p.tau_max_Nm = r.number("tau_max_Nm", d.tau_max_Nm, 0.0, 1e3);
  if (p.d_min_p_rad >= p.t_p_rad) {
    r.fail("d_min_p_deg", "less than t_p_deg (" + text(p.t_p_rad / kDeg) + ")", text(p.d_min_p_rad / kDeg));
  }
  if (p.d_min_v_rad_s >= p.t_v_rad_s) {
    r.fail("d_min_v_deg_s", "less than t_v_deg_s (" + text(p.t_v_rad_s / kDeg) + ")", text(p.d_min_v_rad_s / kDeg));
  }
  r.finish();
  return p;
}

}  // namespace

void read_operator_control(MapReader& r, rt::OperatorParams& p, double period_s) {
  {
    MapReader la = r.map("limit_avoidance");
    p.limit_avoidance_enabled = la.boolean("enabled", true);
    la.allow("enabled");
    p.limit_avoidance = read_limit_avoidance(la, p.limit_avoidance);
  }
  {
    MapReader pm = r.map("predictive_model");
    auto& q = p.predictive;
    q.enabled = pm.boolean("enabled", true);
    q.velocity_cutoff_hz = pm.number("velocity_cutoff_hz", q.velocity_cutoff_hz, 0.1, 500.0);
    q.map_lambda = pm.number("map_lambda", q.map_lambda, 1e-6, 10.0);
    {
      MapReader ik = pm.map("ik");
      q.ik.max_iterations = static_cast<int>(ik.integer("max_iterations", q.ik.max_iterations, 1, 100));
      q.ik.lambda = ik.number("lambda", q.ik.lambda, 1e-6, 10.0);
      q.ik.tol_pos_m = ik.number("tol_pos_m", q.ik.tol_pos_m, 1e-9, 0.1);
      q.ik.tol_rot_rad = ik.number("tol_rot_rad", q.ik.tol_rot_rad, 1e-9, 1.0);
      q.ik.max_step_rad = ik.number("max_step_rad", q.ik.max_step_rad, 1e-3, 3.0);
      ik.finish();
    }
    q.limit_avoidance = read_limit_avoidance(pm.map("limit_avoidance"), q.limit_avoidance);
    pm.finish();
  }
  {
    MapReader o = r.map("observer");
    auto& b = p.observer;
    b.enabled = o.boolean("enabled", true);
    b.window_length =
        static_cast<int>(o.integer("window_length", b.window_length, 4, rt::OscillationObserver::kMaxWindowLength));
    // The observed frequency (docs/control.md "observer"): frequency_hz picks the bin
    // k = round(f · N · period), the paper's "4th frequency (ca. 5.7 Hz)" by default (k = 3 of 512
    // at 1 kHz: 5.86 Hz); the older key bin gives k directly. Not both.
    const double bin_hz = 1.0 / (b.window_length * period_s);  // bin spacing
    const int k_max = b.window_length / 2 - 1;
    o.allow("bin");
    o.allow("frequency_hz");
    if (o.has("bin") && o.has("frequency_hz")) {
      o.fail("frequency_hz", "either frequency_hz or bin (frequency_hz picks the bin)", o.found("frequency_hz"));
    }
    if (o.has("bin")) {
      b.bin = static_cast<int>(o.integer("bin", std::nullopt, 1, k_max));
    } else {
      const double f = o.number("frequency_hz", kObserverDefaultHz, 0.0, 1e6, "Hz");
      const long k = rt::OscillationObserver::bin_for_frequency(f, b.window_length, period_s);
      if (k < 1 || k > k_max) {
        o.fail("frequency_hz",
               "a frequency whose bin round(f · N · period) lies in [1, " + std::to_string(k_max) + "] (" +
                   text(0.5 * bin_hz) + " to " + text((k_max + 0.5) * bin_hz) + " Hz at N " +
                   std::to_string(b.window_length) + ", period " + text(period_s * 1e3) + " ms)",
               o.found("frequency_hz"));
      }
      b.bin = static_cast<int>(k);
    }
    b.v_min = o.number("v_min", b.v_min, 0.0, 1e9);
    b.v_max = o.number("v_max", b.v_max, 0.0, 1e9);
    if (!(b.v_max > b.v_min)) o.fail("v_max", "a value greater than v_min (" + text(b.v_min) + ")", text(b.v_max));
    b.amplitude_scale = o.number("amplitude_scale", b.amplitude_scale, 1e-9, 1e9);
    b.removal_time_s = o.number("removal_time_s", b.removal_time_s, 0.0, 60.0);
    b.restore_time_s = o.number("restore_time_s", b.restore_time_s, 0.0, 60.0);
    o.finish();
  }
  {
    MapReader f = r.map("force_difference");
    p.force_difference.enabled = f.boolean("enabled", true);
    p.force_difference.cutoff_hz = f.number("cutoff_hz", p.force_difference.cutoff_hz, 0.01, 100.0);
    f.finish();
  }
}

void read_avatar_control(MapReader& r, rt::AvatarParams& p) {
  p.feedforward_fade_start_N = r.number("feedforward_fade_start_N", p.feedforward_fade_start_N, 0.0, 1e4);
  p.feedforward_fade_end_N = r.number("feedforward_fade_end_N", p.feedforward_fade_end_N, 0.0, 1e4);
  if (p.feedforward_fade_end_N != 0.0 && !(p.feedforward_fade_end_N > p.feedforward_fade_start_N)) {
    r.fail("feedforward_fade_end_N",
           "0 (gate off) or more than feedforward_fade_start_N (" + text(p.feedforward_fade_start_N) + ")",
           text(p.feedforward_fade_end_N));
  }
  MapReader s = r.map("safety");
  auto& q = p.safety;
  q.enabled = s.boolean("enabled", true);
  q.force_N = s.number("force_N", q.force_N, 1.0, 1e4);
  q.torque_fraction = s.number("torque_fraction", q.torque_fraction, 0.01, 1.0);
  q.velocity_fraction = s.number("velocity_fraction", q.velocity_fraction, 0.01, 1.0);
  q.auto_restart_s = s.number("auto_restart_s", q.auto_restart_s, 0.0, 3600.0);
  q.filter_hz = s.number("filter_hz", q.filter_hz, 0.1, 1000.0);
  q.push_budget = s.number("push_budget", q.push_budget, 0.0, 1.0);
  s.finish();
}

rt::PassivityParams read_passivity(MapReader r) {
  rt::PassivityParams p;
  p.enabled = r.boolean("enabled", p.enabled);
  p.damping_max_Ns_m = r.number("damping_max_Ns_m", p.damping_max_Ns_m, 0.0, 1e4);
  p.damping_max_Nms_rad = r.number("damping_max_Nms_rad", p.damping_max_Nms_rad, 0.0, 1e3);
  p.admittance_max_m_Ns = r.number("admittance_max_m_Ns", p.admittance_max_m_Ns, 0.0, 1.0);
  p.admittance_max_rad_Nms = r.number("admittance_max_rad_Nms", p.admittance_max_rad_Nms, 0.0, 100.0);
  p.ramp_s = r.number("ramp_s", p.ramp_s, 0.001, 10.0);
  p.drift_rate_m_s = r.number("drift_rate_m_s", p.drift_rate_m_s, 0.0, 1.0);
  p.drift_rate_rad_s = r.number("drift_rate_rad_s", p.drift_rate_rad_s, 0.0, 10.0);
  p.drift_max_m = r.number("drift_max_m", p.drift_max_m, 0.0, 1.0);
  p.drift_max_rad = r.number("drift_max_rad", p.drift_max_rad, 0.0, M_PI);
  r.finish();
  return p;
}

rt::LinkParams read_link_direction(MapReader r, const rt::LinkParams& d) {
  using P = rt::LinkParams;
  rt::LinkParams p = d;
  p.delay_ms = r.number("delay_ms", d.delay_ms, 0.0, P::kMaxDelayMs);
  p.jitter_ms = r.number("jitter_ms", d.jitter_ms, 0.0, P::kMaxJitterMs);
  p.loss = r.number("loss", d.loss, 0.0, 1.0, "(a probability)");
  p.reorder = r.number("reorder", d.reorder, 0.0, 1.0, "(a probability)");
  p.reorder_ms = r.number("reorder_ms", d.reorder_ms, 0.0, P::kMaxReorderMs);
  p.duplicate = r.number("duplicate", d.duplicate, 0.0, 1.0, "(a probability)");
  MapReader b = r.map("burst");
  p.burst_mean_ms = b.number("mean_ms", d.burst_mean_ms, 0.0, P::kMaxBurstMeanMs);
  p.burst_fraction = b.number("fraction", d.burst_fraction, 0.0, P::kMaxBurstFraction);
  p.burst_loss = b.number("loss", d.burst_loss, 0.0, 1.0, "(a probability)");
  if ((p.burst_mean_ms > 0) != (p.burst_fraction > 0)) {
    const char* zero = p.burst_mean_ms > 0 ? "fraction" : "mean_ms";
    b.fail(zero, "burst.mean_ms and burst.fraction both above 0 (bursts on) or both 0 (off)",
           "mean_ms " + text(p.burst_mean_ms) + " and fraction " + text(p.burst_fraction));
  }
  b.finish();
  MapReader o = r.map("outliers");
  p.outlier_probability = o.number("probability", d.outlier_probability, 0.0, 1.0, "(a probability)");
  p.outlier_min_ms = o.number("min_ms", d.outlier_min_ms, 0.0, P::kMaxOutlierMs);
  p.outlier_max_ms = o.number("max_ms", d.outlier_max_ms, 0.0, P::kMaxOutlierMs);
  if (p.outlier_min_ms > p.outlier_max_ms) {
    o.fail("max_ms", "at least outliers.min_ms (" + text(p.outlier_min_ms) + ")", text(p.outlier_max_ms));
  }
  o.finish();
  r.finish();
  return p;
}

void read_emulation(MapReader r, EmulationConfig& e) {
  e.seed = static_cast<std::uint64_t>(r.integer("seed", static_cast<long>(e.seed), 0, 1L << 62));
  // The legacy keys: the constant part of each direction (either they or <direction>.delay_ms).
  for (const char* dir : {"command", "feedback"}) {
    const std::string legacy = std::string(dir) + "_delay_ms";
    rt::LinkParams& p = dir[0] == 'c' ? e.command : e.feedback;
    p.delay_ms = r.number(legacy, p.delay_ms, 0.0, 1000.0);
    MapReader sub = r.map(dir);
    if (r.has(legacy) && sub.has("delay_ms")) {
      sub.fail("delay_ms", std::string("either emulation.") + legacy + " or emulation." + dir + ".delay_ms",
               "both (" + legacy + " at " + r.location_of(legacy) + ")");
    }
    p = read_link_direction(sub, p);
  }
  r.finish();
}

}  // namespace telemand::daemon
