// Wrist F/T sensor calibration run by the daemon (paper, "Force-Torque Sensor Calibration";
// docs/calibration.md): `telemandctl calibrate ft <arm>` -> RequestType::kCalibrateFt -> the arm is
// moved through 20 static poses, 100 raw samples are averaged in each, the least-squares estimate
// (rt/ft_calibration.hpp) is checked and written into the configuration file.
//
// Split between two threads:
//   - rt::CalibrationDriver, arm thread (realtime context, rt/calibration_driver.hpp): on command it
//     takes the arm over from the arm's own controller, runs a minimum-jerk joint move toward a goal
//     under a joint impedance (rt/joint_motion.hpp), reports when the arm has settled, and averages
//     raw sensor samples into a fixed accumulator. Commands and status cross in two wait-free
//     mailboxes.
//   - FtCalibrationSequencer, the daemon's supervision thread (non-realtime): generates the pose
//     set, posts one command at a time and waits for its status, solves, reports events 20/21 and
//     log lines, moves the arm back and hands it over, writes the config file.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/calibration_driver.hpp"
#include "telemand/rt/ft_calibration.hpp"
#include "telemand/rt/joint_motion.hpp"

namespace telemand::config {
class MapReader;
}  // namespace telemand::config

namespace telemand::daemon {

using config::MapReader;

/// Config `calibration:` (docs/calibration.md). Defaults are the paper's 20 poses x 100 samples.
struct CalibrationConfig {
  rt::FtPoseSetParams poses;
  rt::FtSolveLimits limits;
  int samples_per_pose = 100;  // new sensor samples averaged per pose
  double settle_s = 0.5;       // after each move
  double settled_velocity_rad_s = 0.01;
  double move_timeout_s = 15.0;      // move + settle must finish within this (else abort)
  double velocity_fraction = 0.4;    // move peak velocity as a fraction of each joint's limit (<= 2 rad/s)
  double acceleration_rad_s2 = 1.0;  // move peak acceleration per joint
  double stiffness_scale = 1.0;      // scales the joint impedance (default_joint_motion_params)
  bool write_config = true;          // write the result into the config file on success
  bool allow_operator_arms = false;  // operator arms carry the operator's hand: refused by default
};

/// Reads root's optional `calibration` key (marks it known). Call from load_config:
/// `cfg.calibration = read_calibration_config(root);`.
CalibrationConfig read_calibration_config(MapReader& root);

// The arm-thread side and the records it exchanges with the sequencer (rt/calibration_driver.hpp),
// named here as the sequencer uses them.
using rt::CalibrationCommand;
using rt::CalibrationDriver;
using rt::CalibrationStatus;

/// Everything one calibration run measured and concluded (events carry the summary, the log the
/// details; tests read this).
struct FtCalibrationReport {
  bool finished = false;
  bool success = false;
  std::string reason;  // failure/refusal, or the summary
  rt::JointVec q_start;
  rt::FtPoseSet pose_set;
  std::vector<rt::FtPoseMeasurement> measurements;
  std::vector<CalibrationStatus> windows;  // per pose: the kMeasure status
  rt::FtSolveResult result;
  bool config_written = false;
};

/// Non-realtime side, one per arm that can be calibrated.
class FtCalibrationSequencer {
 public:
  /// event(code, severity 0 info / 1 warning / 2 error, text <= 95 chars); log(level, text).
  using EventFn = std::function<void(std::uint32_t code, std::uint32_t severity, const std::string& text)>;
  using LogFn = std::function<void(const char* level, const std::string& text)>;
  struct Setup {
    std::string arm_name;
    rt::ArmModelSpec model_spec;  // the sequencer loads its own model instance (one per thread)
    bool operator_arm = false;
    CalibrationConfig config;
    std::string config_file;  // written on success when config.write_config
    CalibrationDriver* driver = nullptr;
    EventFn event;
    LogFn log;
  };
  explicit FtCalibrationSequencer(Setup setup);
  ~FtCalibrationSequencer();

  /// Starts a run; false (and an event 21 with the reason) if one is running or the arm may not be
  /// calibrated.
  bool start(std::uint64_t now_ns);
  /// Advances the run: call periodically from the supervision loop (any period up to ~100 ms).
  void poll(std::uint64_t now_ns);
  bool running() const noexcept { return state_ != State::kIdle; }
  const FtCalibrationReport& report() const noexcept { return report_; }

 private:
  enum class State { kIdle, kBegin, kVia, kToPose, kMeasure, kBackVia, kBackLift, kBackStart, kEnd };
  void send(CalibrationCommand::Kind kind, const rt::JointVec* q_goal, std::uint32_t n_samples, std::uint64_t now_ns);
  void fail(const std::string& why, std::uint64_t now_ns);
  void finish(std::uint64_t now_ns);
  void progress(const std::string& text);

  Setup s_;
  std::unique_ptr<rt::ArmModel> model_;
  std::vector<Eigen::Vector3d> check_points_hand_;
  State state_ = State::kIdle;
  std::uint64_t next_id_ = 1, pending_id_ = 0, sent_ns_ = 0;
  std::size_t pose_ = 0;
  std::size_t via_ = 0;  // next via configuration on the way to pose_ (or back)
  bool failing_ = false;
  std::string fail_reason_;
  FtCalibrationReport report_;
};

}  // namespace telemand::daemon
