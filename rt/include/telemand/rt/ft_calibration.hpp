// Wrist force/torque sensor calibration (paper, "Force-Torque Sensor Calibration"): per static pose
// the gravity vector in the sensor frame and the mean of the raw readings; linear least squares for
// the force bias, the torque bias, the attached mass and its centre of mass. The estimate is an
// FtCalibration, exactly what correct_wrench() (control_common.hpp) removes from a raw reading.
//
// Model of a raw reading F = [f; t] (sensor frame, torque about the sensor origin) at rest, with
// g_s the gravity vector in the sensor frame (m/s^2):
//   f = b_f + m g_s
//   t = b_t + c x (m g_s) = b_t - [g_s]x (m c)
// which is linear in x = [b_f (3), b_t (3), m (1), m c (3)]: 6 equations per pose, 10 unknowns;
// c = (m c) / m afterwards.
//
// Contents: the solver (setup/non-realtime, allocation-free on fixed-capacity input), the per-pose
// sample accumulator the arm thread fills (realtime context), and the pose-set generator (setup).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/control_common.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

/// Largest number of poses the solver takes (the paper uses 20).
inline constexpr int kFtMaxPoses = 64;

/// One static pose: gravity in the sensor frame and the mean raw reading there.
struct FtPoseMeasurement {
  Eigen::Vector3d g_sensor = Eigen::Vector3d::Zero();  // m/s^2
  Vector6 F_sensor_mean = Vector6::Zero();             // raw reading, sensor frame (N, Nm)
};

/// Bounds under which a calibration is accepted (config: calibration.ft.*).
struct FtSolveLimits {
  int min_poses = 6;
  /// Condition number of the column-equilibrated design matrix (each column scaled to unit norm,
  /// so the number does not depend on units). The 20 generated poses give about 1.5-2; directions
  /// within a cone of half-angle theta give about 2/theta (20: about 6 deg).
  double max_condition = 20.0;
  /// Spread of the gravity directions: for directions on a cone this is its half-angle. Computed
  /// from the second-largest eigenvalue of the scatter of the unit directions about their mean,
  /// asin(sqrt(2 lambda_2)): zero when all poses share one orientation or the directions vary along
  /// one arc only (then the centre of mass component along the unchanged axis is poorly determined).
  double min_direction_spread_rad = 0.1745;  // 10 deg
  /// RMS over poses of the norm of the force / torque residual vector.
  double max_rms_force_N = 0.3;
  double max_rms_torque_Nm = 0.02;
  /// The attached mass must be positive (a tool hangs below the sensor) and below this.
  double max_mass_kg = 20.0;
};

enum class FtSolveStatus : std::uint32_t {
  kOk = 0,
  kTooFewPoses = 1,
  kNonFinite = 2,
  kPoorSpread = 3,        // gravity directions too similar
  kIllConditioned = 4,    // condition number over the bound
  kBadMass = 5,           // mass not in (0, max_mass_kg]
  kResidualTooLarge = 6,  // data inconsistent with the model (motion, contact, drift)
};

struct FtSolveResult {
  FtSolveStatus status = FtSolveStatus::kTooFewPoses;
  FtCalibration estimate;  // valid when the solve ran (also on a residual refusal)
  int n_poses = 0;
  double condition = 0.0;  // of the column-equilibrated design matrix
  double direction_spread_rad = 0.0;
  double rms_force_N = 0.0;    // sqrt(mean_i |f_i - b_f - m g_i|^2)
  double rms_torque_Nm = 0.0;  // sqrt(mean_i |t_i - b_t - c x m g_i|^2)
  double max_force_residual_N = 0.0;
  double max_torque_residual_Nm = 0.0;
  int worst_pose = -1;             // index of the pose with the largest force residual
  std::array<char, 192> reason{};  // NUL-terminated; why it was refused, or a summary when ok
  bool ok() const noexcept TELEMAND_NONBLOCKING { return status == FtSolveStatus::kOk; }
};

/// Least-squares estimate of bias, mass and centre of mass from n >= 1 poses (n <= kFtMaxPoses;
/// more are ignored). Normal equations of the column-equilibrated 6n x 10 design matrix, solved by
/// its eigen-decomposition (10 x 10, fixed size): no heap allocation. Refuses, in this order, too few
/// poses, non-finite input, poor spread, a condition number over the bound, an implausible mass, and
/// a residual over the bound, saying why in `reason`.
FtSolveResult solve_ft_calibration(std::span<const FtPoseMeasurement> poses, const FtSolveLimits& limits) noexcept;

/// Residual of one pose under a calibration: raw mean minus the modelled bias and load (sensor frame).
/// Equals correct_wrench(F, cal, g, identity): what the controllers would see as external wrench.
Vector6 ft_residual(const FtPoseMeasurement& pose, const FtCalibration& cal) noexcept;

/// Mean of a fixed number of raw sensor samples and of the joint positions over the same window.
/// A sample counts only when the sensor's sequence number advanced (the sensor runs at 500 Hz, the
/// arm cycle at 1 kHz: the same sample is read twice). Realtime context: fixed size, noexcept.
class FtSampleAccumulator {
 public:
  /// Starts a new window of n_samples (>= 1) new sensor samples.
  void start(int n_samples, int n_joints) noexcept TELEMAND_NONBLOCKING;
  /// Adds the reading if seq differs from the last one added; returns true once the window is full.
  bool add(std::uint64_t seq, const Vector6& F_sensor_raw, const JointVec& q_rad) noexcept TELEMAND_NONBLOCKING;
  bool complete() const noexcept TELEMAND_NONBLOCKING { return count_ >= target_ && target_ > 0; }
  int count() const noexcept TELEMAND_NONBLOCKING { return count_; }
  Vector6 mean() const noexcept TELEMAND_NONBLOCKING;
  /// Sample standard deviation per axis (0 for fewer than two samples): the sensor noise if the
  /// arm was at rest, larger if it moved.
  Vector6 std_dev() const noexcept TELEMAND_NONBLOCKING;
  JointVec q_mean() const noexcept TELEMAND_NONBLOCKING;

 private:
  int target_ = 0, count_ = 0, n_joints_ = 0;
  bool have_seq_ = false;
  std::uint64_t last_seq_ = 0;
  Vector6 first_ = Vector6::Zero();  // shift for numerically stable variance
  Vector6 sum_ = Vector6::Zero(), sum_sq_ = Vector6::Zero();
  JointVec q_sum_;
};

/// How the calibration poses are made (config: calibration.ft.*).
struct FtPoseSetParams {
  int n_poses = 20;
  /// Raise the hand by this much (IK, orientation kept) before rotating the wrist, so a hand
  /// tilted down stays clear of the table the avatar arms stand over.
  double lift_m = 0.10;
  /// Half-widths of the excursions of the last three joints around the lifted configuration,
  /// first to last (each further cut to the joint limits minus the margin).
  std::array<double, 3> wrist_range_rad{1.2, 1.2, 2.6};
  double joint_margin_rad = 0.2;
  /// Every check point must stay at or above (its height at the start - max_drop_m); the palm and
  /// the sensor origin are always checked, along the joint-space paths too.
  double max_drop_m = 0.02;
  /// The palm stays within this horizontal distance of its start.
  double max_horizontal_m = 0.25;
  /// Bimanual setups (the root frame between the shoulders, y to the left): every check point stays
  /// on the arm's own side of the mid-plane y = 0, at least this far from it, so the tool cannot
  /// reach the other arm. Negative: off. Also off when the palm starts closer than this to the plane.
  double midline_margin_m = 0.08;
  int path_checks = 12;  // points checked per joint-space segment between poses
};

struct FtPoseSet {
  JointVec q_lift;              // lifted start (the first and last pose visited)
  std::vector<JointVec> poses;  // measurement poses in visiting order; poses[0] == q_lift
  /// Per pose: configurations passed on the way there from the previous pose (q_lift before the
  /// first), in order; empty when the straight joint-space segment is safe.
  std::vector<std::vector<JointVec>> via;
  std::vector<JointVec> via_back;  // from the last pose back to q_lift
  double direction_spread_rad = 0.0;
  double condition = 0.0;        // of the design matrix these poses give
  double min_clearance_m = 0.0;  // lowest check-point height relative to its bound (>= 0)
};

/// Static joint configurations with well-spread sensor orientations for one arm, around q_start
/// (the arm's start configuration): lift the hand, then vary the last three joints on a grid inside
/// the joint limits (minus the margin), keep those whose palm, sensor and extra check points
/// (hand frame, e.g. the tool's corners) stay above the height bound, choose n_poses by farthest-point
/// sampling of the gravity directions in the sensor frame, and order them by nearest neighbour in
/// joint space; every straight joint-space segment travelled (the way up, between poses, back) is
/// checked against the same bound, and one that dips is replaced by a chain of safe segments through
/// other candidate configurations (`via`). Setup: allocates, throws ModelError when no such set
/// exists (naming what failed).
FtPoseSet generate_ft_poses(const ArmModel& model, const JointVec& q_start, const FtPoseSetParams& params,
                            std::span<const Eigen::Vector3d> check_points_hand = {});

/// Check points of the tool for the pose-set height bound: the corners of the bounding boxes of the
/// collision primitives (box, cylinder, sphere; meshes skipped) of every link attached beyond the
/// model's ft_link (movable joints there taken at 0), in the hand frame. Setup; throws ModelError.
std::vector<Eigen::Vector3d> tool_check_points(const ArmModel& model);

/// Gravity in the sensor frame at joint positions q (FK, then R_root_sensor^T g_root; the same as
/// gravity_in_sensor(model, fk(q))). Realtime context.
Eigen::Vector3d gravity_in_sensor_at(const ArmModel& model, const JointVec& q) noexcept TELEMAND_NONBLOCKING;

const char* ft_solve_status_name(FtSolveStatus s) noexcept;

}  // namespace telemand::rt
