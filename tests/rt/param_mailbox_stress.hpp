// The two-thread stress of rt::ParamMailbox shared by the gtest (tests/rt/test_param_mailbox.cpp)
// and the ThreadSanitizer executable (tests/rt/param_mailbox_tsan.cpp).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>

#include "telemand/rt/param_mailbox.hpp"

namespace telemand::test {

/// A parameter set whose every field is a function of its generation: a set mixing two posts
/// (torn) fails intact().
struct StressSet {
  std::uint64_t generation = 0;
  std::array<double, 61> values{};  // a set larger than a cache line, like a gain set
  std::uint64_t check = 0;
};

inline StressSet make_stress_set(std::uint64_t g) {
  StressSet s;
  s.generation = g;
  for (std::size_t i = 0; i < s.values.size(); ++i) s.values[i] = static_cast<double>(g * 131 + i);
  s.check = ~g;
  return s;
}

inline bool intact(const StressSet& s) {
  for (std::size_t i = 0; i < s.values.size(); ++i) {
    if (s.values[i] != static_cast<double>(s.generation * 131 + i)) return false;
  }
  return s.check == ~s.generation;
}

struct StressResult {
  std::uint64_t taken = 0;       // sets the consumer received
  std::uint64_t torn = 0;        // received sets failing intact()
  std::uint64_t backwards = 0;   // a set older than one already taken
  std::uint64_t changed = 0;     // the taken set changed while the consumer held it
  std::uint64_t last = 0;        // generation of the last set taken
};

/// The producer posts generations 1..posts (in place, as the reload thread does), the consumer
/// spins on take() and checks every set it gets, twice (right away and after a pause, so a
/// producer overwriting the consumer's slot would show).
inline StressResult run_mailbox_stress(std::uint64_t posts) {
  rt::ParamMailbox<StressSet> box(make_stress_set(0));
  std::atomic<bool> done{false};
  StressResult r;
  std::thread consumer([&] {
    for (;;) {
      const bool finished = done.load(std::memory_order_acquire);
      if (const StressSet* s = box.take()) {
        ++r.taken;
        if (!intact(*s)) ++r.torn;
        if (s->generation < r.last) ++r.backwards;
        r.last = s->generation;
        for (int k = 0; k < 50; ++k) std::atomic_signal_fence(std::memory_order_seq_cst);
        if (!intact(*s) || s->generation != r.last) ++r.changed;
      } else if (finished) {
        break;
      }
    }
  });
  for (std::uint64_t g = 1; g <= posts; ++g) {
    box.post_with([g](StressSet& s) { s = make_stress_set(g); });
    if (g % 64 == 0) std::this_thread::yield();
  }
  done.store(true, std::memory_order_release);
  consumer.join();
  return r;
}

}  // namespace telemand::test
