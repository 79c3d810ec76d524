#include "telemand/daemon/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <ctime>
#include <sstream>

#include "telemand/daemon/config_writer.hpp"
#include "telemand/daemon/yaml_reader.hpp"
#include "telemand/shm/events.hpp"

namespace telemand::daemon {

// ------------------------------------------------------------------ config ----

CalibrationConfig read_calibration_config(MapReader& root) {
  CalibrationConfig c;
  if (!root.has("calibration")) {
    root.allow("calibration");
    return c;
  }
  MapReader cal = root.map("calibration");
  MapReader r = cal.map("ft");
  c.poses.n_poses = static_cast<int>(r.integer("poses", 20, 6, rt::kFtMaxPoses));
  c.samples_per_pose = static_cast<int>(r.integer("samples_per_pose", 100, 1, 100000));
  c.poses.lift_m = r.number("lift_m", c.poses.lift_m, 0.0, 0.5);
  const auto range = r.numbers("wrist_range_rad", 3, std::vector<double>{1.2, 1.2, 2.6}, 0.0, 6.3);
  for (std::size_t k = 0; k < 3; ++k) c.poses.wrist_range_rad[k] = range[k];
  c.poses.joint_margin_rad = r.number("joint_margin_rad", c.poses.joint_margin_rad, 0.0, 1.0);
  c.poses.max_drop_m = r.number("max_drop_m", c.poses.max_drop_m, 0.0, 1.0);
  c.poses.max_horizontal_m = r.number("max_horizontal_m", c.poses.max_horizontal_m, 0.0, 2.0);
  c.settle_s = r.number("settle_s", c.settle_s, 0.0, 60.0);
  c.settled_velocity_rad_s = r.number("settled_velocity_rad_s", c.settled_velocity_rad_s, 1e-6, 1.0);
  c.move_timeout_s = r.number("move_timeout_s", c.move_timeout_s, 1.0, 600.0);
  c.velocity_fraction = r.number("velocity_fraction", c.velocity_fraction, 0.01, 1.0);
  c.acceleration_rad_s2 = r.number("acceleration_rad_s2", c.acceleration_rad_s2, 0.01, 100.0);
  c.stiffness_scale = r.number("stiffness_scale", c.stiffness_scale, 0.01, 10.0);
  c.limits.max_condition = r.number("max_condition", c.limits.max_condition, 1.0, 1e12);
  c.limits.min_direction_spread_rad =
      r.number("min_spread_deg", c.limits.min_direction_spread_rad * 180.0 / M_PI, 0.0, 90.0) * M_PI / 180.0;
  c.limits.max_rms_force_N = r.number("max_rms_force_N", c.limits.max_rms_force_N, 0.0, 1e4);
  c.limits.max_rms_torque_Nm = r.number("max_rms_torque_Nm", c.limits.max_rms_torque_Nm, 0.0, 1e3);
  c.limits.max_mass_kg = r.number("max_mass_kg", c.limits.max_mass_kg, 1e-3, 1e3);
  c.write_config = r.boolean("write_config", true);
  c.allow_operator_arms = r.boolean("allow_operator_arms", false);
  r.finish();
  cal.finish();
  return c;
}

// ------------------------------------------------------------------ sequencer ----

namespace {

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

std::string vec3(const Eigen::Vector3d& v, const char* f = "%.4f") {
  const std::string e = std::string("(") + f + ", " + f + ", " + f + ")";
  return fmt(e.c_str(), v.x(), v.y(), v.z());
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

const char* failure_text(CalibrationStatus::Failure f) {
  switch (f) {
    case CalibrationStatus::kNotActive:
      return "the arm thread was not in calibration";
    case CalibrationStatus::kSettleTimeout:
      return "the arm did not come to rest in time (blocked, in contact or oscillating)";
    case CalibrationStatus::kSensorStale:
      return "no new F/T samples for 50 ms";
    case CalibrationStatus::kArmFault:
      return "arm or sensor fault";
    case CalibrationStatus::kAborted:
      return "aborted: the daemon is stopping";
    default:
      return "failed";
  }
}

}  // namespace

FtCalibrationSequencer::FtCalibrationSequencer(Setup setup) : s_(std::move(setup)) {
  model_ = rt::ArmModel::load(s_.model_spec);
  check_points_hand_ = rt::tool_check_points(*model_);
}

FtCalibrationSequencer::~FtCalibrationSequencer() = default;

void FtCalibrationSequencer::progress(const std::string& text) {
  if (s_.event) s_.event(shm::kEventCalibration, 0, text);
  if (s_.log) s_.log("info", "calibrate ft " + s_.arm_name + ": " + text);
}

void FtCalibrationSequencer::send(CalibrationCommand::Kind kind, const rt::JointVec* q_goal, std::uint32_t n_samples,
                                  std::uint64_t now_ns) {
  CalibrationCommand c;
  c.id = next_id_++;
  c.kind = kind;
  c.n_samples = n_samples;
  if (q_goal) {
    for (Eigen::Index i = 0; i < q_goal->size(); ++i) c.q_goal_rad[static_cast<std::size_t>(i)] = (*q_goal)[i];
  }
  pending_id_ = c.id;
  sent_ns_ = now_ns;
  s_.driver->post(c);
}

bool FtCalibrationSequencer::start(std::uint64_t now_ns) {
  auto refuse = [&](const std::string& why) {
    if (s_.event) s_.event(shm::kEventCalibrationFailed, 1, "refused: " + why);
    if (s_.log) s_.log("warning", "calibrate ft " + s_.arm_name + ": refused: " + why);
    return false;
  };
  if (running()) return refuse("a calibration of this arm is already running");
  if (s_.operator_arm && !s_.config.allow_operator_arms) {
    return refuse("operator arms carry the operator's hand (calibration.ft.allow_operator_arms)");
  }
  report_ = FtCalibrationReport{};
  failing_ = false;
  fail_reason_.clear();
  pose_ = 0;
  state_ = State::kBegin;
  send(CalibrationCommand::kBegin, nullptr, 0, now_ns);
  progress(fmt("started: %d poses x %d samples; the arm leaves teleoperation", s_.config.poses.n_poses,
               s_.config.samples_per_pose));
  return true;
}

void FtCalibrationSequencer::fail(const std::string& why, std::uint64_t now_ns) {
  failing_ = true;
  fail_reason_ = why;
  if (s_.log) s_.log("error", "calibrate ft " + s_.arm_name + ": " + why + "; handing the arm back where it is");
  state_ = State::kEnd;
  send(CalibrationCommand::kEnd, nullptr, 0, now_ns);
}

void FtCalibrationSequencer::finish(std::uint64_t) {
  state_ = State::kIdle;
  report_.finished = true;
  auto failed = [&](const std::string& why) {
    report_.success = false;
    report_.reason = why;
    if (s_.event) s_.event(shm::kEventCalibrationFailed, 2, why.substr(0, 95));
    if (s_.log) s_.log("error", "calibrate ft " + s_.arm_name + ": " + why);
  };
  if (failing_) return failed(fail_reason_);
  const rt::FtSolveResult& r = report_.result;
  if (!r.ok()) return failed(std::string("refused: ") + r.reason.data());
  const rt::FtCalibration& e = r.estimate;
  if (s_.config.write_config && !s_.config_file.empty()) {
    try {
      write_ft_calibration(s_.config_file, s_.arm_name, e,
                           fmt("calibrated %s by telemandctl calibrate ft: %d poses, residual RMS %.4f N / %.5f Nm",
                               utc_now().c_str(), r.n_poses, r.rms_force_N, r.rms_torque_Nm));
      report_.config_written = true;
      if (s_.log)
        s_.log("info", "calibrate ft " + s_.arm_name + ": written to " + s_.config_file + " (previous: .bak)");
    } catch (const std::exception& ex) {
      return failed(std::string("estimate not written: ") + ex.what());
    }
  }
  report_.success = true;
  report_.reason = r.reason.data();
  progress("bias " + vec3(e.bias_force_N, "%.3f") + " N " + vec3(e.bias_torque_Nm, "%.4f") + " Nm");
  progress(fmt("done: m %.4f kg, c %s mm, RMS %.3f N %.4f Nm%s", e.load_mass_kg,
               vec3(e.load_com_sensor_m * 1e3, "%.1f").c_str(), r.rms_force_N, r.rms_torque_Nm,
               report_.config_written ? ", written" : ""));
}

void FtCalibrationSequencer::poll(std::uint64_t now_ns) {
  if (state_ == State::kIdle) return;
  CalibrationStatus st;
  // One status per command (the newest wins, but a command is only sent once the previous one
  // has been answered).
  if (!s_.driver->take_status(st) || st.id != pending_id_) {
    // The arm thread answers every command within its own timeout; allow a margin on top.
    const double limit_s = s_.config.move_timeout_s + 5.0 + 0.02 * s_.config.samples_per_pose;
    if (static_cast<double>(now_ns - std::min(now_ns, sent_ns_)) * 1e-9 > limit_s) {
      if (state_ == State::kEnd) {
        fail_reason_ = "the arm thread does not answer; calibration abandoned";
        failing_ = true;
        finish(now_ns);
      } else {
        fail("the arm thread does not answer", now_ns);
      }
    }
    return;
  }
  if (st.result == CalibrationStatus::kFailed && state_ != State::kEnd) {
    const std::string where = state_ == State::kMeasure || state_ == State::kToPose || state_ == State::kVia
                                  ? fmt("pose %zu/%zu: ", pose_ + 1, report_.pose_set.poses.size())
                                  : std::string();
    return fail(where + failure_text(st.failure), now_ns);
  }
  const int n = model_->n_joints();
  // The next move toward pose i: its via configurations first, then the pose.
  auto to_pose = [&](std::size_t i) {
    const rt::FtPoseSet& set = report_.pose_set;
    if (via_ < set.via[i].size()) {
      state_ = State::kVia;
      send(CalibrationCommand::kMove, &set.via[i][via_++], 0, now_ns);
    } else {
      state_ = State::kToPose;
      send(CalibrationCommand::kMove, &set.poses[i], 0, now_ns);
    }
  };
  auto back = [&] {
    const rt::FtPoseSet& set = report_.pose_set;
    if (via_ < set.via_back.size()) {
      state_ = State::kBackVia;
      send(CalibrationCommand::kMove, &set.via_back[via_++], 0, now_ns);
    } else {
      state_ = State::kBackLift;
      send(CalibrationCommand::kMove, &set.q_lift, 0, now_ns);
    }
  };
  switch (state_) {
    case State::kBegin: {
      report_.q_start.resize(n);
      for (int i = 0; i < n; ++i) report_.q_start[i] = st.q_rad[static_cast<std::size_t>(i)];
      try {
        report_.pose_set = rt::generate_ft_poses(*model_, report_.q_start, s_.config.poses, check_points_hand_);
      } catch (const std::exception& e) {
        return fail(std::string("no pose set from here: ") + e.what(), now_ns);
      }
      const rt::FtPoseSet& set = report_.pose_set;
      if (s_.log) {
        s_.log("info", fmt("calibrate ft %s: %zu poses, orientation spread %.1f deg, condition %.2f, clearance %.3f m",
                           s_.arm_name.c_str(), set.poses.size(), set.direction_spread_rad * 180.0 / M_PI,
                           set.condition, set.min_clearance_m));
      }
      pose_ = 0;
      via_ = 0;
      return to_pose(0);
    }
    case State::kVia:
      return to_pose(pose_);
    case State::kToPose:
      state_ = State::kMeasure;
      return send(CalibrationCommand::kMeasure, nullptr, static_cast<std::uint32_t>(s_.config.samples_per_pose),
                  now_ns);
    case State::kMeasure: {
      rt::JointVec q_mean(n);
      for (int i = 0; i < n; ++i) q_mean[i] = st.q_rad[static_cast<std::size_t>(i)];
      rt::FtPoseMeasurement m;
      m.g_sensor = rt::gravity_in_sensor_at(*model_, q_mean);
      for (int k = 0; k < 6; ++k) m.F_sensor_mean[k] = st.F_mean[static_cast<std::size_t>(k)];
      report_.measurements.push_back(m);
      report_.windows.push_back(st);
      const std::size_t total = report_.pose_set.poses.size();
      progress(fmt("pose %zu/%zu: F (%.2f, %.2f, %.2f) N, noise %.3f N, %u samples", pose_ + 1, total,
                   m.F_sensor_mean[0], m.F_sensor_mean[1], m.F_sensor_mean[2],
                   Eigen::Vector3d(st.F_std[0], st.F_std[1], st.F_std[2]).norm(), st.samples));
      via_ = 0;
      if (++pose_ < total) return to_pose(pose_);
      report_.result = rt::solve_ft_calibration(report_.measurements, s_.config.limits);
      if (s_.log) {
        const rt::FtSolveResult& r = report_.result;
        const rt::FtCalibration& e = r.estimate;
        s_.log(r.ok() ? "info" : "warning",
               fmt("calibrate ft %s: %s: %s; bias %s N %s Nm, mass %.5f kg, com %s m, max residual %.4f N / %.5f Nm",
                   s_.arm_name.c_str(), rt::ft_solve_status_name(r.status), r.reason.data(),
                   vec3(e.bias_force_N).c_str(), vec3(e.bias_torque_Nm, "%.5f").c_str(), e.load_mass_kg,
                   vec3(e.load_com_sensor_m, "%.5f").c_str(), r.max_force_residual_N, r.max_torque_residual_Nm));
      }
      return back();
    }
    case State::kBackVia:
      return back();
    case State::kBackLift:
      state_ = State::kBackStart;
      return send(CalibrationCommand::kMove, &report_.q_start, 0, now_ns);
    case State::kBackStart:
      state_ = State::kEnd;
      return send(CalibrationCommand::kEnd, nullptr, 0, now_ns);
    case State::kEnd:
      return finish(now_ns);
    case State::kIdle:
      return;
  }
}

}  // namespace telemand::daemon
