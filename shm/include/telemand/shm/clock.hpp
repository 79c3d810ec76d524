// The time base of every stamp in the segment and of the daemon's cycles (docs/shm.md "Time base").
#pragma once

#include <cstdint>

#include "telemand/shm/realtime.hpp"

namespace telemand::shm {

/// CLOCK_MONOTONIC in ns (the raw kernel value, not since boot of the daemon). The one system
/// call the cycle may make.
std::uint64_t monotonic_ns() noexcept TELEMAND_NONBLOCKING;

}  // namespace telemand::shm
