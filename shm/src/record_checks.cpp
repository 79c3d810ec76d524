#include "telemand/shm/record_checks.hpp"

#include <cmath>
#include <cstdio>

namespace telemand::shm {

namespace {

/// Every value of v[0..n) finite; else r names field[index].
bool all_finite(const double* v, std::uint32_t n, RecordField field, RecordCheck& r) noexcept TELEMAND_NONBLOCKING {
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) {
      r = RecordCheck{RecordFault::kNotFinite, field, i, v[i], 0};
      return false;
    }
  }
  return true;
}

bool in_range(std::uint32_t found, std::uint32_t max, RecordField field, RecordCheck& r) noexcept TELEMAND_NONBLOCKING {
  if (found <= max) return true;
  r = RecordCheck{RecordFault::kOutOfRange, field, 0, 0.0, found};
  return false;
}

struct FieldNames {
  const char* wire;  // the DDS message's field (daemon/link/idl/telemand_msgs.idl)
  const char* ring;  // the ring record's, as the device verdict names it
};

FieldNames names(RecordField f) noexcept TELEMAND_NONBLOCKING {
  switch (f) {
    case RecordField::kCommandPosition:
      return {"p_common_hand", "command p"};
    case RecordField::kCommandQuaternion:
      return {"quat_common_hand", "command quat"};
    case RecordField::kCommandTwist:
      return {"twist_common_hand", "command V"};
    case RecordField::kCommandGlove:
      return {"glove_q_rad", "command glove_q"};
    case RecordField::kFeedbackState:
      return {"state", "feedback state"};
    case RecordField::kFeedbackJoints:
      return {"n_joints", "feedback n_joints"};
    case RecordField::kFeedbackHandChannels:
      return {"n_hand_channels", "feedback n_hand_channels"};
    case RecordField::kFeedbackWrench:
      return {"wrench_hand", "feedback F_hand"};
    case RecordField::kFeedbackWrenchExt:
      return {"wrench_ext_hand", "feedback F_ext_hand"};
    case RecordField::kFeedbackJointPositions:
      return {"q_avatar_rad", "feedback q"};
    case RecordField::kFeedbackFingerCurrents:
      return {"finger_current_ma", "feedback current_mA"};
    case RecordField::kNone:
      break;
  }
  return {"record", "record"};
}

/// The largest value a kOutOfRange field may hold.
std::uint32_t range_max(RecordField f) noexcept TELEMAND_NONBLOCKING {
  switch (f) {
    case RecordField::kFeedbackState:
      return static_cast<std::uint32_t>(ArmState::kFault);
    case RecordField::kFeedbackJoints:
      return kMaxJoints;
    case RecordField::kFeedbackHandChannels:
      return kMaxHandChannels;
    default:
      return 0;
  }
}

}  // namespace

RecordCheck check_command(const TeleopCommand& c) noexcept TELEMAND_NONBLOCKING {
  RecordCheck r;
  if ((c.flags & kCmdPoseValid) == 0) {
    if ((c.flags & kCmdGloveValid) != 0) all_finite(c.glove_q_rad, kGloveJoints, RecordField::kCommandGlove, r);
    return r;
  }
  if (!all_finite(c.p_common_hand, 3, RecordField::kCommandPosition, r) ||
      !all_finite(c.quat_common_hand, 4, RecordField::kCommandQuaternion, r)) {
    return r;
  }
  const double* q = c.quat_common_hand;
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) <= kUnitQuatTolerance)) {
    r = RecordCheck{RecordFault::kNotUnit, RecordField::kCommandQuaternion, 0, norm, 0};
    return r;
  }
  if (all_finite(c.V_common_hand, 6, RecordField::kCommandTwist, r)) {
    all_finite(c.glove_q_rad, kGloveJoints, RecordField::kCommandGlove, r);
  }
  return r;
}

RecordCheck check_feedback(const AvatarFeedback& f) noexcept TELEMAND_NONBLOCKING {
  RecordCheck r;
  if (in_range(f.state, range_max(RecordField::kFeedbackState), RecordField::kFeedbackState, r) &&
      in_range(f.n_joints, kMaxJoints, RecordField::kFeedbackJoints, r) &&
      in_range(f.n_hand_channels, kMaxHandChannels, RecordField::kFeedbackHandChannels, r) &&
      all_finite(f.F_hand, 6, RecordField::kFeedbackWrench, r) &&
      all_finite(f.F_ext_hand, 6, RecordField::kFeedbackWrenchExt, r) &&
      all_finite(f.q_avatar_rad, f.n_joints, RecordField::kFeedbackJointPositions, r)) {
    all_finite(f.finger_current_mA, f.n_hand_channels, RecordField::kFeedbackFingerCurrents, r);
  }
  return r;
}

void describe(const RecordCheck& r, RecordWording wording, char* out, std::size_t n) noexcept TELEMAND_NONBLOCKING {
  if (n == 0) return;
  const FieldNames fn = names(r.field);
  const bool wire = wording == RecordWording::kWire;
  switch (r.fault) {
    case RecordFault::kNone:
      out[0] = '\0';
      return;
    case RecordFault::kNotFinite:
      if (wire) {
        std::snprintf(out, n, "%s[%u] is %g (expected a finite number)", fn.wire, r.index, r.value);
      } else {
        std::snprintf(out, n, "ring %s[%u] = %g (expected a finite value)", fn.ring, r.index, r.value);
      }
      return;
    case RecordFault::kNotUnit:
      if (wire) {
        std::snprintf(out, n, "%s has norm %.6f (expected a unit quaternion, within %g)", fn.wire, r.value,
                      kUnitQuatTolerance);
      } else {
        std::snprintf(out, n, "ring command |quat| = %.6g (expected 1 +- 1e-3)", r.value);
      }
      return;
    case RecordFault::kOutOfRange: {
      const std::uint32_t max = range_max(r.field);
      if (r.field == RecordField::kFeedbackState) {
        if (wire) {
          std::snprintf(out, n, "state %u (expected an ArmState, 0 to %u)", r.count, max);
        } else {
          std::snprintf(out, n, "ring feedback state = %u (expected an ArmState 0..%u)", r.count, max);
        }
      } else if (wire) {
        std::snprintf(out, n, "%s %u (expected at most %u)", fn.wire, r.count, max);
      } else {
        std::snprintf(out, n, "ring %s = %u (expected <= %u)", fn.ring, r.count, max);
      }
      return;
    }
  }
  out[0] = '\0';
}

}  // namespace telemand::shm
