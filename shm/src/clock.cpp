#include "telemand/shm/clock.hpp"

#include <time.h>

namespace telemand::shm {

std::uint64_t monotonic_ns() noexcept TELEMAND_NONBLOCKING {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}

}  // namespace telemand::shm
