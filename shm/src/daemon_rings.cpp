// The ring set of the daemon's segment (docs/shm.md "Rings of the daemon").
#include "telemand/shm/segment.hpp"

namespace telemand::shm {
namespace {

constexpr std::uint32_t kCommandCapacity = 256;
constexpr std::uint32_t kFeedbackCapacity = 256;
constexpr std::uint32_t kSampleCapacity = 4096;  // 4 s of 1 kHz samples for slow inspectors
constexpr std::uint32_t kSimCapacity = 1024;
constexpr std::uint32_t kEventCapacity = 1024;
constexpr std::uint32_t kReplyCapacity = 1024;

constexpr ArmId kArms[kNumArms] = {ArmId::kOperatorLeft, ArmId::kOperatorRight, ArmId::kAvatarLeft,
                                   ArmId::kAvatarRight};

}  // namespace

std::vector<RingSpec> daemon_ring_specs(bool with_sim) {
  std::vector<RingSpec> specs;
  specs.reserve(16);
  for (std::uint32_t side = 0; side < 2; ++side) {
    specs.push_back(RingSpec::of<TeleopCommand>(command_ring_name(side), kCommandCapacity));
  }
  for (std::uint32_t side = 0; side < 2; ++side) {
    specs.push_back(RingSpec::of<AvatarFeedback>(feedback_ring_name(side), kFeedbackCapacity));
  }
  for (ArmId arm : kArms) specs.push_back(RingSpec::of<ArmSample>(sample_ring_name(arm), kSampleCapacity));
  if (with_sim) {
    for (ArmId arm : kArms) specs.push_back(RingSpec::of<SimProbe>(sim_ring_name(arm), kSimCapacity));
  }
  specs.push_back(RingSpec::of<Event>(kEventsRing, kEventCapacity, /*multi_writer=*/true));
  // Answers to requests have a ring of their own: a request flood cannot evict the events.
  specs.push_back(RingSpec::of<Event>(kRepliesRing, kReplyCapacity, /*multi_writer=*/true));
  return specs;
}

}  // namespace telemand::shm
