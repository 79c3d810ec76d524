// Scenarios: minimum-jerk sampling of the keyframes (realtime context). Scenario files are read
// by config/reader (telemand/config/scenario_file.hpp).
#include "telemand/rt/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace telemand::rt {

Eigen::Matrix3d rpy_to_matrix(const Eigen::Vector3d& rpy_rad) noexcept {
  return (Eigen::AngleAxisd(rpy_rad.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_rad.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// ------------------------------------------------------------------------------ sampling ------

void minimum_jerk(double tau, double& s, double& ds_dtau) noexcept {
  if (!(tau > 0.0)) {
    s = 0.0;
    ds_dtau = 0.0;
    return;
  }
  if (tau >= 1.0) {
    s = 1.0;
    ds_dtau = 0.0;
    return;
  }
  const double t2 = tau * tau;
  const double t3 = t2 * tau;
  s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
  ds_dtau = 30.0 * t2 * (1.0 - 2.0 * tau + t2);
}

double Scenario::scenario_time(double elapsed_s, bool loop) const noexcept {
  if (!(elapsed_s > 0.0)) return 0.0;
  if (loop && duration_s > 0.0) return std::fmod(elapsed_s, duration_s);
  return elapsed_s;
}

namespace {

void sample_track(const HandTrack& track, double t_s, const Eigen::Isometry3d& T_common_start,
                  HandSample& out) noexcept {
  const std::vector<HandKeyframe>& kf = track.keyframes;
  Eigen::Vector3d p = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero(), w = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  double grip = 0.0;
  out.clutch = out.button = false;
  if (!kf.empty()) {
    // Segment [k, k+1] holding t; before the first / after the last keyframe: hold.
    const auto after =
        std::upper_bound(kf.begin(), kf.end(), t_s, [](double t, const HandKeyframe& k) { return t < k.t_s; });
    if (after == kf.begin() || after == kf.end()) {
      const HandKeyframe& k = after == kf.begin() ? kf.front() : kf.back();
      p = k.xyz_m;
      q = k.quat;
      grip = k.grip;
      // Levels: before the first keyframe (t < 0) nothing is pressed.
      out.clutch = after != kf.begin() && k.clutch;
      out.button = after != kf.begin() && k.button;
    } else {
      const HandKeyframe& a = *std::prev(after);
      const HandKeyframe& b = *after;
      out.clutch = a.clutch;
      out.button = a.button;
      const double T = b.t_s - a.t_s;
      double s = 0.0, ds_dtau = 0.0;
      minimum_jerk((t_s - a.t_s) / T, s, ds_dtau);
      const double ds_dt = ds_dtau / T;
      p = a.xyz_m + s * (b.xyz_m - a.xyz_m);
      v = ds_dt * (b.xyz_m - a.xyz_m);
      grip = a.grip + s * (b.grip - a.grip);
      // slerp(a, b, s) = a * exp(s * theta * u), u in a's frame: the angular velocity in the
      // common frame is R_a u theta ds/dt.
      q = a.quat.slerp(s, b.quat);
      const Eigen::AngleAxisd rel(a.quat.conjugate() * b.quat);
      w = ds_dt * rel.angle() * (a.quat * rel.axis());
    }
  }
  if (track.frame == ScenarioFrame::kStart) {
    out.p_m = T_common_start.translation() + p;
    out.quat = Eigen::Quaterniond(q.toRotationMatrix() * T_common_start.linear());
  } else {
    out.p_m = p;
    out.quat = q;
  }
  out.quat.normalize();
  out.v_m_s = v;
  out.w_rad_s = w;
  out.grip = grip;
}

}  // namespace

void Scenario::sample(ScenarioSide side, double t_s, const Eigen::Isometry3d& T_common_start,
                      HandSample& out) const noexcept {
  sample_track(hands[static_cast<std::size_t>(side)], t_s, T_common_start, out);
}

void Scenario::sample_tracker(ScenarioSide side, double t_s, const Eigen::Isometry3d& T_common_start,
                              HandSample& out) const noexcept {
  sample_track(trackers[static_cast<std::size_t>(side)], t_s, T_common_start, out);
  out.grip = 0.0;
}

bool Scenario::event_active(ScenarioEventType type, ScenarioSide side, double t_s) const noexcept {
  for (const ScenarioEvent& e : events) {
    if (e.type != type) continue;
    if (side == ScenarioSide::kLeft ? !e.left : !e.right) continue;
    if (t_s >= e.start_s && t_s < e.start_s + e.duration_s) return true;
  }
  return false;
}

}  // namespace telemand::rt
