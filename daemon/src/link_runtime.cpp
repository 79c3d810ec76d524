#include "telemand/daemon/link_runtime.hpp"

#include "telemand/daemon/yaml_reader.hpp"

namespace telemand::daemon {

shm::RingSpec link_ring_spec() {
  return shm::RingSpec{kLinkRing, sizeof(LinkQuality), 16, link_quality_fingerprint(), false};
}

std::unique_ptr<Link> make_daemon_link(const DaemonConfig& cfg, const shm::Segment& segment,
                                       void (*log)(const char* level, const std::string& message)) {
  if (cfg.role == Role::kBoth) return nullptr;
  if (cfg.clock == ClockMode::kLockstep) {
    throw ConfigError(cfg.file + ": clock: lockstep needs role both (role '" + role_name(cfg.role) +
                      "' talks to a peer daemon running on its own clock); use clock: realtime");
  }
  Link::Options o;
  o.role = cfg.role == Role::kOperator ? LinkRole::kOperator : LinkRole::kAvatar;
  const auto left = static_cast<std::size_t>(cfg.role == Role::kOperator ? shm::ArmId::kOperatorLeft : shm::ArmId::kAvatarLeft);
  const auto right = static_cast<std::size_t>(cfg.role == Role::kOperator ? shm::ArmId::kOperatorRight : shm::ArmId::kAvatarRight);
  o.side_mask = (cfg.arms[left].present ? 1u : 0u) | (cfg.arms[right].present ? 2u : 0u);
  return std::make_unique<Link>(cfg.link, o, segment, [log](const char* level, const std::string& m) {
    if (log != nullptr) log(level, m);
  });
}

}  // namespace telemand::daemon
