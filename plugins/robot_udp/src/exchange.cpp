// The robot side's exchange rules (docs/robot_udp.md "Exchange rules").
#include "telemand/robot_udp/exchange.hpp"

namespace telemand::robot_udp {
namespace {

/// "communication_constraints_violation: N consecutive commands missed" without formatting that
/// could allocate (the robot's tick is realtime).
void write_reason(char (&out)[kReasonSize], std::uint32_t n) noexcept {
  std::size_t k = 0;
  const auto put = [&](const char* s) noexcept {
    while (*s != '\0' && k + 1 < kReasonSize) out[k++] = *s++;
  };
  put("communication_constraints_violation: ");
  char digits[12];
  std::size_t d = 0;
  do {
    digits[d++] = static_cast<char>('0' + n % 10);
    n /= 10;
  } while (n != 0);
  while (d > 0 && k + 1 < kReasonSize) out[k++] = digits[--d];
  put(" consecutive commands missed");
  out[k] = '\0';
}

}  // namespace

Exchange::Exchange(std::uint32_t max_consecutive_misses) noexcept
    : max_misses_(max_consecutive_misses == 0 ? 1 : max_consecutive_misses) {}

void Exchange::record(bool taken) noexcept {
  if (window_n_ == kRecentWindow) {
    window_taken_ -= window_[window_pos_];
  } else {
    ++window_n_;
  }
  window_[window_pos_] = taken ? 1 : 0;
  window_taken_ += taken ? 1 : 0;
  window_pos_ = (window_pos_ + 1) % kRecentWindow;
}

TickResult Exchange::tick(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING {
  TickResult r;
  if (sent_any_) {
    // Settle the command of the state sent at the previous tick.
    const bool in_time = pending_ && pending_arrival_ns_ < now_ns;
    if (pending_ && !in_time) {
      ++c_.late;  // answered the previous state, but arrived at or after this tick
      pending_ = false;
    }
    if (stopped_) {
      ++c_.stopped_ticks;
    } else if (in_time) {
      if (c_.first_command_tick < 0) c_.first_command_tick = static_cast<std::int64_t>(current_seq_ + 1);
      applied_ = pending_cmd_;
      armed_ = true;
      r.evaluated = r.taken = true;
      ++c_.taken;
      c_.consecutive_misses = 0;
      record(true);
    } else if (armed_) {
      r.evaluated = r.missed = true;
      ++c_.missed;
      ++c_.consecutive_misses;
      if (c_.consecutive_misses > c_.longest_miss_run) c_.longest_miss_run = c_.consecutive_misses;
      record(false);
      if (c_.consecutive_misses >= max_misses_) {
        stopped_ = true;
        r.stopped_now = true;
        ++c_.stops;
        applied_ = Command{};  // zero torque: the robot's own gravity compensation holds the arm
        write_reason(reason_, max_misses_);
      }
    } else if (c_.first_command_tick >= 0) {
      ++c_.idle_ticks_after_recover;
    }
    pending_ = false;
    ++current_seq_;
  }
  sent_any_ = true;
  last_tick_ns_ = now_ns;
  ++c_.ticks;
  r.seq = current_seq_;
  r.apply = &applied_;
  return r;
}

CommandVerdict Exchange::on_command(const Command& c, std::uint64_t arrival_ns) noexcept TELEMAND_NONBLOCKING {
  if (!sent_any_ || c.seq > current_seq_) {
    ++c_.future;
    return CommandVerdict::kFuture;
  }
  if (have_answer_ && c.seq <= last_answered_) {
    ++c_.stale;
    return CommandVerdict::kStale;
  }
  have_answer_ = true;
  last_answered_ = c.seq;
  if (stopped_) {
    ++c_.dropped_stopped;
    return CommandVerdict::kStopped;
  }
  if (c.seq < current_seq_) {
    ++c_.late;
    return CommandVerdict::kLate;
  }
  pending_ = true;
  pending_arrival_ns_ = arrival_ns;
  pending_cmd_ = c;
  return CommandVerdict::kPending;
}

bool Exchange::recover() noexcept TELEMAND_NONBLOCKING {
  const bool was = stopped_;
  stopped_ = false;
  armed_ = false;
  pending_ = false;
  c_.consecutive_misses = 0;
  applied_ = Command{};
  reason_[0] = '\0';
  if (was) ++c_.recovers;
  return was;
}

double Exchange::success_rate() const noexcept {
  const std::uint64_t n = c_.taken + c_.missed;
  return n == 0 ? 1.0 : static_cast<double>(c_.taken) / static_cast<double>(n);
}

double Exchange::recent_success_rate() const noexcept {
  return window_n_ == 0 ? 1.0 : static_cast<double>(window_taken_) / static_cast<double>(window_n_);
}

RobotCounters Exchange::wire_counters() const noexcept {
  RobotCounters w;
  w.ticks = c_.ticks;
  w.taken = c_.taken;
  w.missed = c_.missed;
  w.longest_miss_run = c_.longest_miss_run;
  w.stops = c_.stops;
  w.late = c_.late;
  w.success_rate = success_rate();
  w.recent_success_rate = recent_success_rate();
  return w;
}

}  // namespace telemand::robot_udp
