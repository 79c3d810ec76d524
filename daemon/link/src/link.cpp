#include "telemand/link/link.hpp"

#include <dds/ddsrt/log.h>
#include <sys/prctl.h>

#include <cstdio>
#include <ctime>
#include <random>

#include "link_impl.hpp"
#include "telemand/shm/clock.hpp"

namespace telemand::daemon {

std::string link_command_topic(const std::string& prefix, const char* side) {
  return prefix + "/" + side + "/teleop_command";
}
std::string link_feedback_topic(const std::string& prefix, const char* side) {
  return prefix + "/" + side + "/avatar_feedback";
}
std::string link_status_topic(const std::string& prefix) {
  return prefix + "/link_status";
}

void Link::Impl::on_dds_log(void* self, const char* message, std::uint32_t priority) {
  auto* m = static_cast<Impl*>(self);
  if (message == nullptr) return;
  std::string text(message);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const bool problem = (priority & (DDS_LC_FATAL | DDS_LC_ERROR | DDS_LC_WARNING)) != 0;
  // Refusals by DDS Security: failed authentication handshakes (warnings) and endpoints of
  // participants without a valid identity (discovery trace: "Non secure remote writer ... is not
  // allowed"). Logged and turned into events so an attempt leaves a trace; rate limited.
  const bool refusal = (text.find("andshake") != std::string::npos && text.find("fail") != std::string::npos) ||
                       text.find("Non secure remote") != std::string::npos ||
                       text.find("not allowed") != std::string::npos;
  if (!problem && !refusal) return;
  if (refusal) m->security_log_count.fetch_add(1, std::memory_order_relaxed);
  const std::uint64_t now = shm::monotonic_ns();
  const std::uint64_t last = m->last_security_log_ns.load(std::memory_order_relaxed);
  if (refusal && last != 0 && now - last < 1'000'000'000ull) return;  // at most one line a second
  if (refusal) m->last_security_log_ns.store(now, std::memory_order_relaxed);
  const auto p = text.find("dq.builtin: ");
  if (p != std::string::npos) text = text.substr(p + 12);
  const std::string what = refusal ? "dds security refused: " + text : "dds: " + text;
  if (m->log) m->log(refusal || (priority & DDS_LC_WARNING) ? "warning" : "error", what);
  if (refusal) m->event(shm::kEventLinkSecurity, shm::EventSeverity::kWarning, what);
}

// An invalid sample (shm::check_command / shm::check_feedback): the first at once, then at most one warning
// and event a second per side, with the count since the previous one and the latest reason
// (flush_invalid, also called from snapshot(), so the last ones are reported too).
void Link::Impl::report_invalid(std::size_t s, const char* type, const std::string& why, std::uint64_t now) {
  ++invalid_unreported[s];
  invalid_type[s] = type;
  invalid_why[s] = why;
  flush_invalid(s, now);
}

void Link::Impl::flush_invalid(std::size_t s, std::uint64_t now) {
  if (invalid_unreported[s] == 0) return;
  if (invalid_log_ns[s] != 0 && now - invalid_log_ns[s] < 1'000'000'000ull) return;
  const std::uint64_t n = invalid_unreported[s];
  const std::string text = "link: dropped " + std::to_string(n) + " invalid " + invalid_type[s] + (n == 1 ? "" : "s") +
                           " (" + (s == 0 ? "left" : "right") + "): " + invalid_why[s];
  invalid_log_ns[s] = now;
  invalid_unreported[s] = 0;
  if (log) log("warning", text);
  event(shm::kEventLinkInvalid, shm::EventSeverity::kWarning, text);
}

void Link::Impl::event(std::uint32_t code, shm::EventSeverity sev, const std::string& text) {
  if (!has_event_ring) return;
  shm::Event e{};
  e.stamp_ns = shm::monotonic_ns();
  e.arm = 0xFFFFFFFFu;
  e.severity = static_cast<std::uint32_t>(sev);
  e.code = code;
  std::snprintf(e.text, sizeof(e.text), "%s", text.c_str());
  event_w.publish(e);
}

// Receive thread: blocks in the waitset and handles samples the moment they arrive (a thread that
// mostly sleeps is woken promptly by the scheduler; a polling one is not, on a loaded machine).
void Link::Impl::run_receive() {
  {
    // Samples that reached the readers between their creation and this thread's start have no
    // arrival time: a command could be older than it looks, and a peer status stamped now would
    // feed the clock filter a late t2 (offset error of half the wait; seen as +28 ms for 1 s
    // after a peer restart). Drop them; the next ones come within a cycle / a status period.
    std::lock_guard<std::mutex> lock(state_mutex);
    discard_pending();
  }
  while (!stop_flag.load(std::memory_order_relaxed)) {
    dds_waitset_wait(waitset, nullptr, 0, DDS_MSECS(100));
    if (stop_flag.load(std::memory_order_relaxed)) break;
    std::lock_guard<std::mutex> lock(state_mutex);
    drain();
  }
}

// Poll thread: the outgoing shm rings (the arm threads cannot wake anyone: no system calls in the
// cycle), link state, gain, statistics windows, LinkStatus and the LinkQuality record. It wakes
// when the next outgoing record is due (phase-aligned, next_outgoing_poll), at the latest every
// link.poll_period_us.
void Link::Impl::run_poll() {
  // Timer slack (default 50 us for SCHED_OTHER) would make every aligned wake-up late.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  const auto poll_ns = static_cast<std::uint64_t>(cfg.poll_period_us) * 1000u;
  const auto status_ns = static_cast<std::uint64_t>(1e9 / cfg.status_rate_hz);
  const auto window_ns = static_cast<std::uint64_t>(cfg.window_s * 1e9);
  std::uint64_t now = shm::monotonic_ns();
  std::uint64_t next_poll = now, next_status = now, next_window = now + window_ns, next_snapshot = now;
  while (!stop_flag.load(std::memory_order_relaxed)) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(next_poll / 1'000'000'000ull);
    ts.tv_nsec = static_cast<long>(next_poll % 1'000'000'000ull);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    now = shm::monotonic_ns();
    std::lock_guard<std::mutex> lock(state_mutex);
    const std::array<std::uint64_t, 2> due = {outgoing_due(0), outgoing_due(1)};
    adapt_outgoing_lag(forward_outgoing(), now, due);
    update_state(now);
    update_gain(now);
    next_poll = cfg.poll_aligned ? next_outgoing_poll(shm::monotonic_ns(), poll_ns) : now + poll_ns;
    bool window_closed = false;
    if (now >= next_window) {
      for (auto& r : rx) r.close_window(now);
      window_closed = true;
      next_window += window_ns;
      if (next_window <= now) next_window = now + window_ns;
    }
    if (now >= next_status) {
      publish_status();
      next_status += status_ns;
      if (next_status <= now) next_status = now + status_ns;
    }
    if (window_closed || now >= next_snapshot) {
      snapshot(now, window_closed);
      next_snapshot = now + status_ns;
    }
  }
}

Link::Link(const LinkConfig& config, const Options& options, const shm::Segment& segment, LogFn log)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.cfg = config;
  m.opt = options;
  m.log = std::move(log);
  m.is_operator = options.role == shm::Role::kOperator;
  std::random_device rd;
  m.session = (static_cast<std::uint64_t>(rd()) << 32 | rd()) | 1u;  // never 0 ("none")
  const auto stale_ns = static_cast<std::uint64_t>(config.stale_ms * 1e6);
  const auto session_ns = static_cast<std::uint64_t>(config.down_after_ms * 1e6);
  m.rx = {RxTracker(stale_ns, session_ns), RxTracker(stale_ns, session_ns)};
  m.window_rtt_ms.reserve(1 << 16);
  try {
    m.create_entities(segment);
  } catch (...) {
    if (m.participant > 0) dds_delete(m.participant);
    m.participant = 0;
    m.detach_dds_log();
    throw;
  }
  m.snapshot(shm::monotonic_ns(), false);
}

Link::~Link() {
  stop();
  if (impl_->participant > 0) dds_delete(impl_->participant);
  impl_->detach_dds_log();
}

void Link::start() {
  if (impl_->thread.joinable()) return;
  impl_->stop_flag.store(false);
  impl_->rx_thread = std::thread([m = impl_.get()] {
    pthread_setname_np(pthread_self(), "tm-link-rx");
    m->run_receive();
  });
  impl_->thread = std::thread([m = impl_.get()] {
    pthread_setname_np(pthread_self(), "tm-link");
    m->run_poll();
  });
}

void Link::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->stop_flag.store(true);
  dds_set_guardcondition(impl_->stop_guard, true);
  impl_->thread.join();
  impl_->rx_thread.join();
  dds_set_guardcondition(impl_->stop_guard, false);
}

LinkQuality Link::quality() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->quality;
}

std::uint64_t Link::security_rejections() const {
  return impl_->security_log_count.load();
}

}  // namespace telemand::daemon
