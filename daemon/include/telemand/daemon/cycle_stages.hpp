// Where one arm cycle's time went (docs/ARCHITECTURE.md "The cycle's stages"): the cycle stamps
// the end of each stage on the monotonic clock, a histogram per stage keeps the durations, and a
// cycle whose write ends past its deadline is a deadline miss, reported as an event that names
// the stage with the largest share of the cycle's budget. Owned by the ArmCycle: the arm thread
// is the single writer (realtime context), other threads read the histograms and the miss count
// lock-free.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "telemand/rt/periodic.hpp"
#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"

namespace telemand::daemon {

/// Index into CycleStages' histograms and shm::kCycleStageNames.
enum class CycleStage : std::uint32_t { kWait = 0, kRead = 1, kControl = 2, kWrite = 3, kPublish = 4 };
inline constexpr std::size_t kNumCycleStages = shm::kNumCycleStages;
static_assert(kNumCycleStages == static_cast<std::size_t>(CycleStage::kPublish) + 1);

/// "wait", "read", "control", "write", "publish".
inline const char* cycle_stage_name(CycleStage s) noexcept TELEMAND_NONBLOCKING {
  return shm::kCycleStageNames[static_cast<std::size_t>(s)];
}

class CycleStages {
 public:
  /// Setup: whether cycles are checked against their deadline (the realtime clock; a lockstep run
  /// has no deadline: its time waits for the computation). Off by default.
  void set_deadline_check(bool on) noexcept { check_ = on; }
  bool deadline_check() const noexcept { return check_; }

  /// Realtime. A cycle starts: t_ns is its first clock reading; the wait before it
  /// (CycleInfo::wait_ns) goes to the wait histogram.
  void begin(const rt::CycleInfo& info, std::uint64_t t_ns) noexcept TELEMAND_NONBLOCKING;
  /// Realtime. Stage s (read, control, write or publish, in this order) ends at t_ns: it lasted
  /// from the end of the previous stage (the cycle's start for read). Returns t_ns.
  std::uint64_t end(CycleStage s, std::uint64_t t_ns) noexcept TELEMAND_NONBLOCKING;
  /// Realtime. A device call inside stage s took ns (the longest of the cycle is named by the
  /// miss text); call is a string literal.
  void device_call(CycleStage s, const char* call, std::uint64_t ns) noexcept TELEMAND_NONBLOCKING;
  /// Realtime, after end(kWrite): whether the write ended past the cycle's deadline
  /// (CycleInfo::deadline_ns + period_ns: the next timer deadline, or the device state's ready
  /// time + period when device-clocked), on the run clock: CycleInfo::now_ns + the time since the
  /// cycle's start. A miss is counted; the first is reported at once, later ones at most once a
  /// second (now_ns apart) with the count since the last report. Returns true when text (at most
  /// cap bytes, NUL-terminated) holds a report to publish.
  bool check_deadline(char* text, std::size_t cap) noexcept TELEMAND_NONBLOCKING;

  /// Any thread: the histogram of stage s (durations in ns since start).
  const rt::LatencyHistogram& histogram(CycleStage s) const noexcept { return hist_[static_cast<std::size_t>(s)]; }
  /// Any thread: cycles whose write ended past their deadline.
  std::uint64_t deadline_misses() const noexcept { return misses_.load(std::memory_order_relaxed); }
  /// Arm thread (tests): stage s's duration in the last cycle, ns.
  std::uint64_t last_ns(CycleStage s) const noexcept { return cur_[static_cast<std::size_t>(s)]; }

 private:
  std::array<rt::LatencyHistogram, kNumCycleStages> hist_{};
  std::array<std::uint64_t, kNumCycleStages> cur_{};
  std::array<const char*, kNumCycleStages> call_{};  // the longest device call per stage this cycle
  std::array<std::uint64_t, kNumCycleStages> call_ns_{};
  std::uint64_t start_ns_ = 0, mark_ns_ = 0;
  std::uint64_t now_ns_ = 0, deadline_end_ns_ = 0, wake_ns_ = 0;
  std::atomic<std::uint64_t> misses_{0};
  bool check_ = false;
  bool reported_ = false;
  std::uint64_t report_ns_ = 0, unreported_ = 0;
};

}  // namespace telemand::daemon
