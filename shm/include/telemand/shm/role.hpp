// The daemon's deployment role (config key `role`, docs/link.md): one daemon runs both sides, or
// a split deployment runs the operator side and the avatar side in two daemons joined by the DDS
// link. The numeric values are on the wire and in the segment: DaemonStatus::role, LinkQuality::role
// and LinkStatus::role (daemon/link/idl/telemand_msgs.idl) carry them.
#pragma once

#include <cstdint>

namespace telemand::shm {

enum class Role : std::uint32_t { kBoth = 0, kOperator = 1, kAvatar = 2 };

/// "both", "operator", "avatar"; "unknown" for any other value (a record read from a segment).
constexpr const char* role_name(Role r) noexcept {
  switch (r) {
    case Role::kBoth:
      return "both";
    case Role::kOperator:
      return "operator";
    case Role::kAvatar:
      return "avatar";
  }
  return "unknown";
}

/// The name of a role as a record field carries it (DaemonStatus::role, LinkQuality::role).
constexpr const char* role_name(std::uint32_t role) noexcept {
  return role_name(static_cast<Role>(role));
}

}  // namespace telemand::shm
