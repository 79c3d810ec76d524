// The arm-thread side of the wrist F/T sensor calibration (paper, "Force-Torque Sensor
// Calibration"; docs/calibration.md). The daemon's sequencer (daemon/calibration.hpp, non-realtime)
// posts one CalibrationCommand at a time; CalibrationDriver takes the arm over from the arm's own
// controller, runs a minimum-jerk joint move toward a goal under a joint impedance
// (rt/joint_motion.hpp), reports when the arm has settled, and averages raw sensor samples into a
// fixed accumulator (rt/ft_calibration.hpp); the CalibrationStatus goes back. Commands and status
// cross in two wait-free mailboxes (rt/param_mailbox.hpp). calibration_output() is the arm's
// controller output for a cycle the driver commands.
//
// configure() is setup; cycle(), fault(), abort() and calibration_output() are realtime context;
// post() and take_status() are the sequencer's (wait-free).
#pragma once

#include <array>
#include <cstdint>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/ft_calibration.hpp"
#include "telemand/rt/joint_motion.hpp"
#include "telemand/rt/param_mailbox.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// Sequencer -> arm thread.
struct CalibrationCommand {
  enum Kind : std::uint32_t {
    kNone = 0,
    kBegin = 1,    // take the arm over where it is (reference = measured q, torque continues)
    kMove = 2,     // minimum-jerk move to q_goal; done once settled
    kMeasure = 3,  // average n_samples new sensor samples while holding; done with the mean
    kEnd = 4,      // hand the arm back to its own controller (which restarts from the current pose)
  };
  std::uint64_t id = 0;  // increases with every command
  Kind kind = kNone;
  std::uint32_t n_samples = 0;
  std::array<double, kMaxJoints> q_goal_rad{};
};

/// Arm thread -> sequencer: the outcome of the command `id`.
struct CalibrationStatus {
  enum Result : std::uint32_t { kNone = 0, kDone = 1, kFailed = 2 };
  enum Failure : std::uint32_t {
    kNoFailure = 0,
    kNotActive = 1,      // a move/measure without kBegin
    kSettleTimeout = 2,  // not settled within move_timeout_s
    kSensorStale = 3,    // no new sensor sample for 50 ms while measuring
    kArmFault = 4,       // backend fault or non-finite torque during the calibration
    kAborted = 5,        // the daemon is stopping (safe hold)
  };
  std::uint64_t id = 0;
  Result result = kNone;
  Failure failure = kNoFailure;
  std::uint32_t n_joints = 0;
  std::uint32_t samples = 0;
  std::array<double, kMaxJoints> q_rad{};  // measured (kBegin, kMove) or mean over the window (kMeasure)
  std::array<double, 6> F_mean{};          // raw sensor frame
  std::array<double, 6> F_std{};
  std::uint64_t t_begin_ns = 0, t_end_ns = 0;  // measuring window (run clock)
  double max_speed_rad_s = 0.0;                // largest |dq| seen while measuring
};

/// Arm-thread side. configure() is setup; cycle() realtime context; post()/take_status() are
/// called by the sequencer's thread (wait-free).
class CalibrationDriver {
 public:
  /// Setup: the model must outlive the driver.
  void configure(const ArmModel& model, const JointMotionParams& motion, double dt_s, double move_timeout_s);

  enum class Cycle { kInactive, kActive, kReleased };
  /// Every cycle before the arm's own controller. kActive: tau_Nm is this cycle's command (the arm
  /// controller must not run); kReleased: the calibration just handed the arm back this cycle (the
  /// arm controller restarts from q: reset, hold); kInactive: nothing to do. tau_prev is the last
  /// command sent (the torque-rate limit continues from it). Realtime context.
  Cycle cycle(std::uint64_t now_ns, const JointVec& q, const JointVec& dq, std::uint64_t ft_seq,
              const Vector6& F_sensor_raw, const JointVec& tau_prev, JointVec& tau_Nm) noexcept TELEMAND_NONBLOCKING;
  /// Realtime context: a fault of the arm or its sensor while active ends the calibration (the arm
  /// goes to its safe state through the caller); the pending command fails with kArmFault.
  void fault() noexcept TELEMAND_NONBLOCKING { stop(CalibrationStatus::kArmFault); }
  /// Realtime context: ends a running calibration at once (the daemon is stopping: safe hold); the
  /// pending command fails with kAborted and the next cycle() returns kReleased.
  void abort() noexcept TELEMAND_NONBLOCKING { stop(CalibrationStatus::kAborted); }
  bool active() const noexcept { return phase_ != Phase::kIdle; }

  /// Sequencer side.
  void post(const CalibrationCommand& c) { commands_.post(c); }
  /// The newest status since the last call, if any.
  bool take_status(CalibrationStatus& out);

 private:
  enum class Phase { kIdle, kHolding, kMoving, kMeasuring };
  void start(const CalibrationCommand& c, std::uint64_t now_ns, const JointVec& q,
             const JointVec& tau_prev) noexcept TELEMAND_NONBLOCKING;
  void report(CalibrationStatus::Result r, CalibrationStatus::Failure f,
              const JointVec& q) noexcept TELEMAND_NONBLOCKING;
  void stop(CalibrationStatus::Failure why) noexcept TELEMAND_NONBLOCKING;

  const ArmModel* model_ = nullptr;
  JointMotionController motion_;
  FtSampleAccumulator acc_;
  double move_timeout_s_ = 15.0;
  Phase phase_ = Phase::kIdle;
  bool release_pending_ = false;  // stopped from outside: the next cycle() reports kReleased
  std::uint64_t command_id_ = 0;
  std::uint64_t phase_since_ns_ = 0, last_sample_ns_ = 0, now_ns_ = 0;
  double max_speed_ = 0.0;
  CalibrationStatus status_{};
  ParamMailbox<CalibrationCommand> commands_;
  ParamMailbox<CalibrationStatus> statuses_;
};

/// The controller output of a cycle the calibration commands (tau_Nm, CalibrationDriver::cycle()
/// kActive): the torque as the command term, no limit scaling, the measured hand pose and twist
/// (fk, Jacobian; J is the caller's scratch, 6 x n) as both hand and goal, the wrist wrench corrected
/// by ft, no feedback, state kHolding with the calibration's reason. Realtime context.
void calibration_output(const ArmModel& model, const FtCalibration& ft, const JointVec& q, const JointVec& dq,
                        const Vector6& F_sensor_raw, const JointVec& tau_Nm, Jacobian& J,
                        ControllerOutput& out) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::rt
