#include "telemand/daemon/cycle_stages.hpp"

#include <cstdio>

namespace telemand::daemon {

namespace {
constexpr std::uint64_t kReportIntervalNs = 1'000'000'000ull;

double ms(std::uint64_t ns) noexcept TELEMAND_NONBLOCKING {
  return static_cast<double>(ns) * 1e-6;
}
}  // namespace

void CycleStages::begin(const rt::CycleInfo& info, std::uint64_t t_ns) noexcept TELEMAND_NONBLOCKING {
  start_ns_ = mark_ns_ = t_ns;
  now_ns_ = info.now_ns;
  deadline_end_ns_ = info.deadline_ns + info.period_ns;
  wake_ns_ = info.wake_latency_ns;
  cur_.fill(0);
  call_.fill(nullptr);
  call_ns_.fill(0);
  cur_[static_cast<std::size_t>(CycleStage::kWait)] = info.wait_ns;
  hist_[static_cast<std::size_t>(CycleStage::kWait)].record(info.wait_ns);
}

std::uint64_t CycleStages::end(CycleStage s, std::uint64_t t_ns) noexcept TELEMAND_NONBLOCKING {
  const std::uint64_t d = t_ns > mark_ns_ ? t_ns - mark_ns_ : 0;
  const auto k = static_cast<std::size_t>(s);
  cur_[k] = d;
  hist_[k].record(d);
  mark_ns_ = t_ns;
  return t_ns;
}

void CycleStages::device_call(CycleStage s, const char* call, std::uint64_t ns) noexcept TELEMAND_NONBLOCKING {
  const auto k = static_cast<std::size_t>(s);
  if (call_[k] == nullptr || ns > call_ns_[k]) {
    call_[k] = call;
    call_ns_[k] = ns;
  }
}

bool CycleStages::check_deadline(char* text, std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  if (!check_) return false;
  const std::uint64_t end_ns = now_ns_ + (mark_ns_ - start_ns_);  // the write's end on the run clock
  if (end_ns <= deadline_end_ns_) return false;
  const std::uint64_t late = end_ns - deadline_end_ns_;
  misses_.fetch_add(1, std::memory_order_relaxed);
  ++unreported_;
  if (reported_ && now_ns_ - report_ns_ < kReportIntervalNs) return false;

  // The shares of the budget: the late start (the wait ended after the deadline), read, control,
  // write. The largest is named.
  std::uint64_t share = wake_ns_;
  CycleStage stage = CycleStage::kWait;
  for (CycleStage s : {CycleStage::kRead, CycleStage::kControl, CycleStage::kWrite}) {
    if (cur_[static_cast<std::size_t>(s)] > share) {
      share = cur_[static_cast<std::size_t>(s)];
      stage = s;
    }
  }
  char what[80];
  const auto k = static_cast<std::size_t>(stage);
  if (stage == CycleStage::kWait) {
    std::snprintf(what, sizeof what, "late by %.2f ms: wait %.2f ms (the cycle started late)", ms(late), ms(share));
  } else if (call_[k] != nullptr) {
    std::snprintf(what, sizeof what, "late by %.2f ms: %s %.2f ms (device %s %.2f ms)", ms(late),
                  cycle_stage_name(stage), ms(share), call_[k], ms(call_ns_[k]));
  } else {
    std::snprintf(what, sizeof what, "late by %.2f ms: %s %.2f ms", ms(late), cycle_stage_name(stage), ms(share));
  }
  if (unreported_ == 1) {
    std::snprintf(text, cap, "%s", what);
  } else {
    std::snprintf(text, cap, "%llu misses, latest: %s", static_cast<unsigned long long>(unreported_), what);
  }
  reported_ = true;
  report_ns_ = now_ns_;
  unreported_ = 0;
  return true;
}

}  // namespace telemand::daemon
