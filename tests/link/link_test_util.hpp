// Shared by the in-process link tests: a monotonic clock in ns and a segment with the daemon's
// rings plus the link ring, as a split-role daemon creates it.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "telemand/link/link.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::linktest {

inline std::uint64_t mono_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

inline shm::Segment make_segment(const std::string& name) {
  auto rings = shm::daemon_ring_specs(false);
  rings.push_back(shm::RingSpec{daemon::kLinkRing, sizeof(daemon::LinkQuality), 16, shm::record_fingerprint<shm::LinkQuality>(),
                                false});
  return shm::Segment::create(name, rings);
}

}  // namespace telemand::linktest
