// Content rules of the records that cross from one side to the other: a TeleopCommand (operator
// -> avatar) and an AvatarFeedback (avatar -> operator), whether they come from another arm's
// ring (role both) or from the DDS link (split roles, docs/link.md "Content checks"). The link
// applies them to every received sample before it writes the record into a ring, and the arm
// that reads the ring applies them again (daemon device checks, docs/safety.md), so nothing
// non-finite reaches a controller.
//
// Realtime-safe: no allocation, no lock, no exception; the text goes into a caller's buffer.
#pragma once

#include <cstddef>
#include <cstdint>

#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::shm {

/// A goal orientation whose norm is off by more than this is refused, not renormalised.
inline constexpr double kUnitQuatTolerance = 1e-3;

/// The record field a check found wrong.
enum class RecordField : std::uint8_t {
  kNone,
  kCommandPosition,         // TeleopCommand::p_common_hand
  kCommandQuaternion,       // TeleopCommand::quat_common_hand
  kCommandTwist,            // TeleopCommand::V_common_hand
  kCommandGlove,            // TeleopCommand::glove_q_rad
  kFeedbackState,           // AvatarFeedback::state
  kFeedbackJoints,          // AvatarFeedback::n_joints
  kFeedbackHandChannels,    // AvatarFeedback::n_hand_channels
  kFeedbackWrench,          // AvatarFeedback::F_hand
  kFeedbackWrenchExt,       // AvatarFeedback::F_ext_hand
  kFeedbackJointPositions,  // AvatarFeedback::q_avatar_rad (the first n_joints)
  kFeedbackFingerCurrents,  // AvatarFeedback::finger_current_mA (the first n_hand_channels)
};

/// What is wrong with the field.
enum class RecordFault : std::uint8_t {
  kNone,
  kNotFinite,   // value[index] is NaN or infinite
  kNotUnit,     // the quaternion's norm (value) is off by more than kUnitQuatTolerance
  kOutOfRange,  // a count or enumeration (count) beyond what the record holds
};

/// The first problem a check found (fields in the order the checks look at them), or ok().
struct RecordCheck {
  RecordFault fault = RecordFault::kNone;
  RecordField field = RecordField::kNone;
  std::uint32_t index = 0;  // kNotFinite: the element
  double value = 0.0;       // kNotFinite: the element's value; kNotUnit: the norm
  std::uint32_t count = 0;  // kOutOfRange: the value found
  bool ok() const noexcept { return fault == RecordFault::kNone; }
};

/// With a pose (kCmdPoseValid): position, quaternion, twist and the glove angles finite, the
/// quaternion's norm within kUnitQuatTolerance of 1. Without a pose (an operator arm in fault
/// sends none): only the glove angles, when kCmdGloveValid says there are some.
RecordCheck check_command(const TeleopCommand& c) noexcept TELEMAND_NONBLOCKING;
/// state a known ArmState, n_joints <= kMaxJoints, n_hand_channels <= kMaxHandChannels, both
/// wrenches, the first n_joints joint positions and the first n_hand_channels currents finite.
RecordCheck check_feedback(const AvatarFeedback& f) noexcept TELEMAND_NONBLOCKING;

/// How a problem is worded:
///   kWire: the DDS message's field names (the link's warning and event text), e.g.
///          "twist_common_hand[4] is inf (expected a finite number)",
///          "quat_common_hand has norm 0.000000 (expected a unit quaternion, within 0.001)",
///          "state 9 (expected an ArmState, 0 to 5)";
///   kRing: the ring record's (the arm's device verdict), e.g.
///          "ring command V[4] = nan (expected a finite value)",
///          "ring feedback state = 9 (expected an ArmState 0..5)".
enum class RecordWording : std::uint8_t { kWire, kRing };

/// Writes the problem's text into out (truncated to n bytes, always terminated); "" when ok().
void describe(const RecordCheck& r, RecordWording wording, char* out, std::size_t n) noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::shm
