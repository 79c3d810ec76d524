#include "telemand/shm/records.hpp"

namespace telemand::shm {

const char* arm_name(ArmId id) noexcept {
  switch (id) {
    case ArmId::kOperatorLeft:
      return "operator_left";
    case ArmId::kOperatorRight:
      return "operator_right";
    case ArmId::kAvatarLeft:
      return "avatar_left";
    case ArmId::kAvatarRight:
      return "avatar_right";
  }
  return "unknown_arm";
}

const char* arm_state_name(ArmState s) noexcept {
  switch (s) {
    case ArmState::kIdle:
      return "idle";
    case ArmState::kInitialising:
      return "initialising";
    case ArmState::kTracking:
      return "tracking";
    case ArmState::kHolding:
      return "holding";
    case ArmState::kStopped:
      return "stopped";
    case ArmState::kFault:
      return "fault";
    case ArmState::kStalled:
      return "stalled";
  }
  return "unknown_state";
}

}  // namespace telemand::shm
