// Ring names (shm/ring_names.hpp, docs/shm.md "Rings of the daemon").
#include "telemand/shm/ring_names.hpp"

namespace telemand::shm {

const char* side_name(std::uint32_t side) noexcept {
  return side == 0 ? "left" : "right";
}
const char* command_ring_name(std::uint32_t side) noexcept {
  return side == 0 ? "cmd.left" : "cmd.right";
}
const char* feedback_ring_name(std::uint32_t side) noexcept {
  return side == 0 ? "fb.left" : "fb.right";
}
std::string sample_ring_name(ArmId arm) {
  return std::string(kSampleRingPrefix) + arm_name(arm);
}
std::string sim_ring_name(ArmId arm) {
  return std::string(kSimRingPrefix) + arm_name(arm);
}

}  // namespace telemand::shm
