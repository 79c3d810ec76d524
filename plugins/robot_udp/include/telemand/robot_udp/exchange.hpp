// The robot side's exchange rules of one arm (docs/robot_udp.md "Exchange rules"), as Franka's FCI
// applies them: a pure class (no sockets; every time is passed in), used by telemand-robot and
// tested with synthetic times.
//
//   tick k (time t_k) sends STATE k. A COMMAND answering state k is taken when it arrived before
//   the robot processes tick k+1 (arrival_ns < t_{k+1}); it is then applied from tick k+1 on.
//   A tick with no command taken reuses the last torque (a miss). After max_consecutive_misses
//   misses in a row the robot STOPS: zero torque (its own gravity compensation holds the arm),
//   states keep flowing with stopped = 1 and the reason; only recover() clears it.
//   Counting starts with the first command taken (after start or a recover): before it the host
//   is not there yet, so ticks are neither taken nor missed.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "telemand/robot_udp/wire.hpp"
#include "telemand/shm/realtime.hpp"

namespace telemand::robot_udp {

inline constexpr std::uint32_t kDefaultMaxConsecutiveMisses = 20;
inline constexpr std::size_t kRecentWindow = 100;  // ticks of the recent success rate

/// What on_command did with a command.
enum class CommandVerdict : std::uint8_t {
  kPending = 0,  // answers the current state: taken at the next tick if in time
  kLate,         // answers an older state no command had answered: after its window, dropped
  kStale,        // answers a state already answered (a duplicate) or older than one: dropped
  kFuture,       // answers a state not sent yet: dropped
  kStopped,      // the robot is stopped: dropped
};

/// The outcome of one tick.
struct TickResult {
  std::uint64_t seq = 0;   // the state this tick sends
  bool evaluated = false;  // false before the first command (or while stopped)
  bool taken = false;      // a command answering the previous state was taken
  bool missed = false;     // no command in time: the last torque reused
  bool stopped_now = false;
  const Command* apply = nullptr;  // what to apply: the last taken command (zero torque when stopped / none yet)
};

struct ExchangeCounters {
  std::uint64_t ticks = 0;
  std::uint64_t taken = 0;
  std::uint64_t missed = 0;
  std::uint64_t longest_miss_run = 0;
  std::uint64_t consecutive_misses = 0;
  std::uint64_t stops = 0;
  std::uint64_t late = 0;
  std::uint64_t stale = 0;  // duplicates and older
  std::uint64_t future = 0;
  std::uint64_t dropped_stopped = 0;
  std::uint64_t stopped_ticks = 0;  // ticks while stopped
  std::uint64_t recovers = 0;
  /// The seq of the tick that took the first command since the start (-1: none yet); counted
  /// ticks run from it: taken + missed + stopped_ticks = ticks - first_command_tick -
  /// idle_ticks_after_recover.
  std::int64_t first_command_tick = -1;
  std::uint64_t idle_ticks_after_recover = 0;  // after a recover, before the next command taken
};

class Exchange {
 public:
  explicit Exchange(std::uint32_t max_consecutive_misses = kDefaultMaxConsecutiveMisses) noexcept;

  /// Tick at time now_ns: settles the previous state's command, then sends state `seq` (returned).
  TickResult tick(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;
  /// A command that arrived at arrival_ns (before the next tick() call).
  CommandVerdict on_command(const Command& c, std::uint64_t arrival_ns) noexcept TELEMAND_NONBLOCKING;
  /// Clears a stop (a RECOVER request): zero torque until the next command is taken, counting starts
  /// again with it. Returns true when the robot was stopped.
  bool recover() noexcept TELEMAND_NONBLOCKING;

  bool stopped() const noexcept { return stopped_; }
  /// "communication_constraints_violation: 20 consecutive commands missed" while stopped, else "".
  const char* reason() const noexcept { return reason_; }
  const ExchangeCounters& counters() const noexcept { return c_; }
  /// taken / (taken + missed), 1 when none.
  double success_rate() const noexcept;
  /// The same over the last kRecentWindow evaluated ticks.
  double recent_success_rate() const noexcept;
  /// The counters as a STATE carries them.
  RobotCounters wire_counters() const noexcept;
  std::uint32_t max_consecutive_misses() const noexcept { return max_misses_; }

 private:
  void record(bool taken) noexcept;

  std::uint32_t max_misses_;
  bool sent_any_ = false;
  std::uint64_t current_seq_ = 0;  // the last state sent
  std::uint64_t last_tick_ns_ = 0;
  bool have_answer_ = false;
  std::uint64_t last_answered_ = 0;  // the newest seq a command answered
  bool pending_ = false;
  std::uint64_t pending_arrival_ns_ = 0;
  Command pending_cmd_{};
  Command applied_{};   // zero torque until the first command
  bool armed_ = false;  // a command was taken since start / recover
  bool stopped_ = false;
  char reason_[kReasonSize] = {};
  ExchangeCounters c_;
  std::array<std::uint8_t, kRecentWindow> window_{};
  std::size_t window_n_ = 0, window_pos_ = 0, window_taken_ = 0;
};

}  // namespace telemand::robot_udp
