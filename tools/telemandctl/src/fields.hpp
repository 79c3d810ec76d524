// Field-by-field description of every record type telemandctl decodes. One visit() per type
// drives the CSV header, the CSV rows and the JSON output, so the three never disagree.
// Column names are documented in docs/telemandctl.md ("CSV columns").
//
// A visitor V provides:
//   integer(name, v)              unsigned/signed integer column
//   real(name, v)                 double column
//   reals(name, p, n, suffixes)   n double columns name_<suffix> (suffixes == nullptr: name_0..)
//   label(name, text)             enumerated value written as its name (arm, state, ...)
//   text(name, text)              free text
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "common.hpp"
#include "layout_fields.hpp"
#include "telemand/shm/records.hpp"

namespace telemandctl::fields {

namespace shm = telemand::shm;

inline constexpr const char* kXyz[] = {"x", "y", "z"};
inline constexpr const char* kWxyz[] = {"w", "x", "y", "z"};
inline constexpr const char* kWrench[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
inline constexpr const char* kTwist[] = {"vx", "vy", "vz", "wx", "wy", "wz"};

/// Column stem of each torque term, in TorqueTerm order.
inline constexpr const char* kTorqueTermNames[] = {"tau_cmd",  "tau_feedback", "tau_limit_op", "tau_limit_avatar",
                                                   "tau_null", "tau_coriolis", "tau_init",     "tau_diff"};
static_assert(std::size(kTorqueTermNames) == shm::kNumTorqueTerms, "one column stem per TorqueTerm");

template <class T>
struct RecordName;
template <>
struct RecordName<shm::ArmSample> {
  static constexpr const char* kName = "ArmSample";
};
template <>
struct RecordName<shm::TeleopCommand> {
  static constexpr const char* kName = "TeleopCommand";
};
template <>
struct RecordName<shm::AvatarFeedback> {
  static constexpr const char* kName = "AvatarFeedback";
};
template <>
struct RecordName<shm::SimProbe> {
  static constexpr const char* kName = "SimProbe";
};
template <>
struct RecordName<shm::DaemonStatus> {
  static constexpr const char* kName = "DaemonStatus";
};
template <>
struct RecordName<shm::Event> {
  static constexpr const char* kName = "Event";
};
template <>
struct RecordName<shm::LinkQuality> {
  static constexpr const char* kName = "LinkQuality";
};
template <>
struct RecordName<shm::DeviceTable> {
  static constexpr const char* kName = "DeviceTable";
};

/// The ArmSample fields this build names (docs/telemandctl.md "CSV columns").
template <class V>
void visit_known(const shm::ArmSample& s, V& v) {
  v.integer("stamp_ns", s.stamp_ns);
  v.integer("cycle", s.cycle);
  v.label("arm", arm_label(s.arm));
  v.label("state", state_label(s.state));
  v.integer("n_joints", s.n_joints);
  v.integer("flags", s.flags);
  v.reals("q_rad", s.q_rad, shm::kMaxJoints, nullptr);
  v.reals("dq_rad_s", s.dq_rad_s, shm::kMaxJoints, nullptr);
  v.reals("tau_Nm", s.tau_Nm, shm::kMaxJoints, nullptr);
  for (std::uint32_t t = 0; t < shm::kNumTorqueTerms; ++t) {
    v.reals(kTorqueTermNames[t], s.tau_terms_Nm[t], shm::kMaxJoints, nullptr);
  }
  v.reals("alpha", s.alpha, shm::kMaxJoints, nullptr);
  v.real("beta", s.beta);
  v.reals("d_pos_rad", s.d_pos_rad, shm::kMaxJoints, nullptr);
  v.reals("d_vel_rad_s", s.d_vel_rad_s, shm::kMaxJoints, nullptr);
  v.reals("p_common_hand", s.p_common_hand, 3, kXyz);
  v.reals("quat_common_hand", s.quat_common_hand, 4, kWxyz);
  v.reals("p_common_goal", s.p_common_goal, 3, kXyz);
  v.reals("quat_common_goal", s.quat_common_goal, 4, kWxyz);
  v.reals("F_hand", s.F_hand, 6, kWrench);
  v.reals("F_feedback_hand", s.F_feedback_hand, 6, kWrench);
  v.integer("wake_latency_ns", s.wake_latency_ns);
  v.integer("compute_ns", s.compute_ns);
  v.integer("overruns", s.overruns);
}

/// ArmSample fields of the layout table that visit_known() does not name (fields added to the
/// record since), in layout order; their columns follow the known ones (layout_fields.hpp).
inline const std::vector<const shm::FieldInfo*>& arm_sample_extras() {
  static const std::vector<const shm::FieldInfo*> extras = [] {
    NameCollector c;
    visit_known(shm::ArmSample{}, c);
    c.names.emplace("tau_terms_Nm");  // visited term by term (tau_cmd, ...)
    return extra_fields("ArmSample", c.names);
  }();
  return extras;
}

template <class V>
void visit(const shm::ArmSample& s, V& v) {
  visit_known(s, v);
  visit_extras(&s, arm_sample_extras(), v);
}

template <class V>
void visit(const shm::TeleopCommand& c, V& v) {
  v.integer("stamp_ns", c.stamp_ns);
  v.integer("seq", c.seq);
  v.integer("flags", c.flags);
  v.reals("p_common_hand", c.p_common_hand, 3, kXyz);
  v.reals("quat_common_hand", c.quat_common_hand, 4, kWxyz);
  v.reals("V_common_hand", c.V_common_hand, 6, kTwist);
  v.reals("glove_q_rad", c.glove_q_rad, shm::kGloveJoints, nullptr);
  v.reals("energy_in_J", c.energy_in_J, 2, nullptr);
  v.reals("energy_out_J", c.energy_out_J, 2, nullptr);
}

template <class V>
void visit(const shm::AvatarFeedback& f, V& v) {
  v.integer("stamp_ns", f.stamp_ns);
  v.integer("seq", f.seq);
  v.label("state", state_label(f.state));
  v.integer("n_joints", f.n_joints);
  v.reals("F_hand", f.F_hand, 6, kWrench);
  v.reals("F_ext_hand", f.F_ext_hand, 6, kWrench);
  v.reals("q_avatar_rad", f.q_avatar_rad, shm::kMaxJoints, nullptr);
  v.reals("finger_current_mA", f.finger_current_mA, shm::kMaxHandChannels, nullptr);
  v.integer("n_hand_channels", f.n_hand_channels);
  v.reals("energy_in_J", f.energy_in_J, 2, nullptr);
  v.reals("energy_out_J", f.energy_out_J, 2, nullptr);
}

template <class V>
void visit(const shm::SimProbe& p, V& v) {
  v.integer("stamp_ns", p.stamp_ns);
  v.label("arm", arm_label(p.arm));
  v.reals("F_human_common", p.F_human_common, 6, kWrench);
  v.reals("p_common_target", p.p_common_target, 3, kXyz);
  v.reals("quat_common_target", p.quat_common_target, 4, kWxyz);
  v.reals("F_contact_common", p.F_contact_common, 6, kWrench);
  v.reals("F_sensor_true_hand", p.F_sensor_true_hand, 6, kWrench);
  v.reals("F_sensor_true_ft", p.F_sensor_true_ft, 6, kWrench);
}

template <class V>
void visit(const shm::DaemonStatus& d, V& v) {
  v.integer("stamp_ns", d.stamp_ns);
  v.label("clock_mode", clock_mode_label(d.clock_mode));
  v.label("role", role_label(d.role));
  v.integer("sim_time_ns", d.sim_time_ns);
  v.integer("wall_time_ns", d.wall_time_ns);
  v.real("real_time_factor", d.real_time_factor);
  v.integer("arm_mask", d.arm_mask);
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const shm::ArmThreadStatus& a = d.arms[i];
    const std::string p = arm_label(i) + "_";
    v.label(p + "state", state_label(a.state));
    v.integer(p + "sched_fifo", a.sched_fifo);
    v.integer(p + "priority", a.priority);
    v.integer(p + "cpu", a.cpu);
    v.integer(p + "cycles", a.cycles);
    v.integer(p + "overruns", a.overruns);
    v.integer(p + "wake_p50_ns", a.wake_p50_ns);
    v.integer(p + "wake_p99_ns", a.wake_p99_ns);
    v.integer(p + "wake_max_ns", a.wake_max_ns);
    v.integer(p + "compute_p50_ns", a.compute_p50_ns);
    v.integer(p + "compute_p99_ns", a.compute_p99_ns);
    v.integer(p + "compute_max_ns", a.compute_max_ns);
    v.integer(p + "deadline_misses", a.deadline_misses);
    for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
      const std::string sp = p + "stage_" + shm::kCycleStageNames[k] + "_";
      v.integer(sp + "p50_ns", a.stage_p50_ns[k]);
      v.integer(sp + "p99_ns", a.stage_p99_ns[k]);
      v.integer(sp + "max_ns", a.stage_max_ns[k]);
    }
  }
  v.text("config_path", bounded_string(d.config_path, sizeof d.config_path));
  v.text("scenario", bounded_string(d.scenario, sizeof d.scenario));
}

template <class V>
void visit(const shm::Event& e, V& v) {
  v.integer("stamp_ns", e.stamp_ns);
  v.label("arm", arm_label(e.arm));
  v.label("severity", severity_label(e.severity));
  v.integer("code", e.code);
  v.label("code_name", event_code_label(e.code));
  v.label("from_state", state_label(e.from_state));
  v.label("to_state", state_label(e.to_state));
  v.text("text", bounded_string(e.text, sizeof e.text));
}

/// LinkQuality: every field from its layout table alone (layout_fields.hpp visit_layout), the
/// per-side receive figures as rx_0_* (left) and rx_1_* (right).
template <class V>
void visit(const shm::LinkQuality& q, V& v) {
  static const shm::RecordLayout* const layout = shm::find_layout(RecordName<shm::LinkQuality>::kName);
  if (layout != nullptr) visit_layout(&q, *layout, std::string(), v);
}

/// DeviceTable: every field from its layout table, each slot's record as devices_<i>_* (i = arm * 5
/// + slot).
template <class V>
void visit(const shm::DeviceTable& t, V& v) {
  static const shm::RecordLayout* const layout = shm::find_layout(RecordName<shm::DeviceTable>::kName);
  if (layout != nullptr) visit_layout(&t, *layout, std::string(), v);
}

}  // namespace telemandctl::fields
