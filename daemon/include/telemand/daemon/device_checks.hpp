// The boundary between devices (and rings) and the controllers: every value a backend hands over
// and every record taken from another arm's ring is checked here before a controller sees it —
// sizes, finiteness, physical ranges, stamps that move (docs/safety.md "Boundary checks").
// A failed check names the device, the field, the index, the value and what was expected, in a
// fixed-size text the arm thread can publish as an event. Realtime context throughout: no
// allocation, no exception, no system call.
#pragma once

#include <atomic>
#include <cstdint>

#include "telemand/plugins/backend_abi.h"
#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::daemon {

/// `devices.fault_policy` (docs/safety.md "Fault policy"): which other arms hold while an arm has a
/// latched fault (arm fault or F/T hold): none (kArm: the partner reacts as to any partner fault),
/// the other arm of the same station (kSide: both avatar arms, or both operator arms), every arm.
enum class FaultPolicy : std::uint32_t { kArm = 0, kSide = 1, kAll = 2 };
const char* fault_policy_name(FaultPolicy p) noexcept TELEMAND_NONBLOCKING;

/// `devices:` (docs/config.md): what a device value may be before it counts as a fault.
struct DeviceLimits {
  double stale_timeout_s = 0.2;     // arm stamp / F/T sequence unchanged this long: stale
  double degraded_timeout_s = 0.5;  // TM_DEGRADED without a break this long: fault
  double joint_margin_rad = 0.1;    // q beyond the URDF limits by more: invalid
  double velocity_factor = 3.0;     // |dq| over this multiple of the URDF velocity limit: invalid
  double torque_factor = 10.0;      // |tau_measured|, |tau_ext| over this multiple of the effort limit
  double force_max_N = 10000.0;     // |F| of any axis of a wrist wrench (sensor or arm estimate)
  double torque_max_Nm = 1000.0;    // |T| of any axis of a wrist wrench
  double fault_recover_s = 0.0;     // > 0: a latched fault clears by itself after this long healthy
  // Issue 14 (docs/safety.md "Slow calls", "Fault policy", "Recover"); parsed by the config reader
  // as devices.call_budget_ms, devices.fault_policy, devices.recover_timeout_s.
  double call_budget_ms = 10.0;                  // a device call longer than this (monotonic clock): fault
  FaultPolicy fault_policy = FaultPolicy::kArm;  // what the other arms do while one is in fault
  double recover_timeout_s = 5.0;                // telemandctl recover gives up waiting for Backend::recover
  // Issue 11 (docs/safety.md "Device-clocked cycles"): devices.clock_watchdog_ms.
  double clock_watchdog_ms = 10.0;  // a device-clocked arm without a new state this long: fault
};

/// The arms' latched faults as one word the arm cycles share (bit shm::ArmId: that arm has a
/// latched arm fault or F/T hold), and the policy that decides who else holds. One per process;
/// every arm writes its own bit, every arm reads the word each cycle. Realtime context (atomics).
struct FaultBoard {
  FaultPolicy policy = FaultPolicy::kArm;
  std::atomic<std::uint32_t> faulted{0};
  void set(std::uint32_t arm, bool on) noexcept TELEMAND_NONBLOCKING {
    const std::uint32_t bit = 1u << arm;
    if (on) {
      faulted.fetch_or(bit, std::memory_order_relaxed);
    } else {
      faulted.fetch_and(~bit, std::memory_order_relaxed);
    }
  }
  /// The arms whose fault makes `arm` hold under the policy (arm ids 0, 1 operators; 2, 3 avatars).
  static std::uint32_t affecting(FaultPolicy p, std::uint32_t arm) noexcept TELEMAND_NONBLOCKING {
    const std::uint32_t self = 1u << arm;
    const std::uint32_t station = arm < 2 ? 0x3u : 0xCu;
    return p == FaultPolicy::kAll ? (0xFu & ~self) : p == FaultPolicy::kSide ? (station & ~self) : 0u;
  }
  /// The lowest-numbered arm whose fault holds `arm`, or -1.
  int holder(std::uint32_t arm) const noexcept TELEMAND_NONBLOCKING {
    const std::uint32_t m = faulted.load(std::memory_order_relaxed) & affecting(policy, arm);
    for (int i = 0; i < 4; ++i) {
      if ((m & (1u << i)) != 0) return i;
    }
    return -1;
  }
};

/// Which device of an arm a value came from (event texts, docs/safety.md).
enum class DeviceSlot : std::uint32_t { kArm = 0, kFtSensor = 1, kHand = 2, kGlove = 3, kTracker = 4, kRing = 5 };
const char* device_slot_name(DeviceSlot s) noexcept TELEMAND_NONBLOCKING;
/// The read call of a slot ("read_arm", "read_ft", ...), for event texts.
const char* device_call_name(DeviceSlot s) noexcept TELEMAND_NONBLOCKING;

/// The verdict of one check. ok() or a text such as
///   "arm q[3] = nan (expected a finite value)"
///   "ft_sensor read_ft returned TM_FAULT"
///   "ft_sensor F[2] = 5200 N (expected |F| <= 2000 N)"
struct DeviceVerdict {
  bool bad = false;
  DeviceSlot slot = DeviceSlot::kArm;
  char text[96] = {};
  bool ok() const noexcept TELEMAND_NONBLOCKING { return !bad; }
  /// Sets the verdict (printf-style text, truncated to the buffer). Returns false (bad).
  bool fail(DeviceSlot s, const char* fmt, ...) noexcept TELEMAND_NONBLOCKING __attribute__((format(printf, 3, 4)));
};

/// One arm's checks with the state they need across cycles (stamps, degraded time).
class DeviceChecker {
 public:
  /// Setup.
  void configure(const rt::ArmModel& model, const DeviceLimits& limits, double dt_s);
  void reset() noexcept TELEMAND_NONBLOCKING;
  const DeviceLimits& limits() const noexcept TELEMAND_NONBLOCKING { return limits_; }

  /// Arm state: status (TM_FAULT is a fault, TM_DEGRADED is counted and a fault only after
  /// degraded_timeout_s), n_joints, finite values, joint positions within limits + margin,
  /// velocities and torques within their factor of the URDF limits, F_ext_root within the wrench
  /// bounds, stamp_ns increasing (unchanged for stale_timeout_s: stale; backwards: invalid).
  bool check_arm(tm_status status, const tm_arm_state& s, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  /// Wrist F/T sample: status, finite, within the wrench bounds, seq moving (stale_timeout_s).
  bool check_ft(tm_status status, const tm_ft_sample& s, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  /// Hand state: status, channel count, finite positions and currents.
  static bool check_hand(tm_status status, const tm_hand_state& s, std::uint32_t n_channels,
                         DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  /// Glove state: status, finite joint angles.
  static bool check_glove(tm_status status, const tm_glove_state& s, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  /// Tracker state: status, finite pose, unit quaternion (within 1e-3).
  static bool check_tracker(tm_status status, const tm_tracker_state& s,
                            DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;

  /// Cycles with TM_DEGRADED from any slot since configure (counted, reported).
  std::uint64_t degraded_cycles() const noexcept TELEMAND_NONBLOCKING { return degraded_cycles_; }

  /// A value that should move every sample: how many readings in a row repeated the last one.
  struct Repeats {
    std::uint64_t last = 0;
    bool seen = false;
    std::uint32_t run = 0;
    std::uint32_t update(std::uint64_t v) noexcept TELEMAND_NONBLOCKING {
      run = seen && v == last ? run + 1 : 0;
      last = v;
      seen = true;
      return run;
    }
  };
  /// A stamp that should move (glove, tracker: stamp_ns): false with "<slot> stale: stamp_ns
  /// unchanged for N readings (expected new data within S s)" once it repeated `stale_readings`
  /// times in a row (the arm's stale_cycles(): devices.stale_timeout_s / period).
  static bool check_fresh(DeviceSlot slot, std::uint64_t stamp_ns, Repeats& r, std::uint32_t stale_readings,
                          double stale_timeout_s, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  std::uint32_t stale_cycles() const noexcept TELEMAND_NONBLOCKING { return stale_cycles_; }

 private:
  bool degraded(tm_status status, DeviceSlot slot, std::uint32_t& run, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
  const rt::ArmModel* model_ = nullptr;
  DeviceLimits limits_;
  double dt_s_ = 1e-3;
  std::uint32_t stale_cycles_ = 50, degraded_limit_cycles_ = 500;
  Repeats arm_stamp_, ft_seq_;  // arm_state stamp_ns, F/T seq
  std::uint32_t arm_degraded_run_ = 0, ft_degraded_run_ = 0;
  std::uint64_t degraded_cycles_ = 0;
};

/// Records from another arm's ring (role both) or from the link thread (split roles): the same
/// content rules the link applies to DDS samples (docs/link.md), so nothing non-finite crosses
/// from one side to the other.
bool check_command_record(const shm::TeleopCommand& c, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;
bool check_feedback_record(const shm::AvatarFeedback& f, DeviceVerdict& v) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::daemon
