// Requests from telemandctl under load and with hostile text (docs/config.md `requests`,
// docs/shm.md "Requests" and "Rings of the daemon"):
//  - RequestLimiter, the token bucket, against hand-worked token counts;
//  - a flood of 200 000 requests written as fast as possible while the daemon runs in lockstep
//    time: afterwards the events ring still holds daemon_start and every state change (nothing
//    in it was overwritten, no answer to a request is in it), every request is accounted for
//    exactly (answered + reported dropped = sent), drop reports come at most once per second,
//    and the log stays bounded by the rate limit;
//  - a newline and an ESC in a mode argument reach the log line (also as the journal gets it)
//    and the reply event escaped;
//  - an applied mode switch is answered with its own code (14 mode_changed), not the ack's.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/log.hpp"
#include "telemand/daemon/request_limiter.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;
using namespace telemand::daemon;

namespace {

constexpr std::uint64_t kS = 1'000'000'000;
constexpr std::uint32_t kAllArms = 0xFFFFFFFFu;

// The runtime's log sink is a plain function: lines go to this list (any thread).
std::mutex g_log_mutex;
std::vector<std::string> g_log;

void capture_log(const char* level, const std::string& message) {
  std::lock_guard<std::mutex> lock(g_log_mutex);
  g_log.push_back(std::string(level) + ": " + message);
}

std::vector<std::string> take_log() {
  std::lock_guard<std::mutex> lock(g_log_mutex);
  std::vector<std::string> out;
  out.swap(g_log);
  return out;
}

DaemonConfig lockstep_config(const std::string& tag) {
  Overrides ov;
  ov.clock = ClockMode::kLockstep;
  ov.instance = "test_req_" + tag + "_" + std::to_string(getpid());
  DaemonConfig cfg = load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml", ov);
  cfg.scenario_path.clear();  // the virtual operator holds its start pose
  cfg.reload.watch = false;
  return cfg;
}

shm::Request request(shm::RequestType type, std::uint64_t n, const char* arg = "") {
  shm::Request r{};
  r.type = static_cast<std::uint32_t>(type);
  r.arm = kAllArms;
  r.sender_pid = static_cast<std::uint32_t>(getpid());
  r.id = (std::uint64_t{r.sender_pid} << 32) | n;
  std::snprintf(r.arg, sizeof r.arg, "%s", arg);
  return r;
}

// Every record still in the ring; overwritten: how many of those ever published are gone.
std::vector<shm::Event> read_all(const shm::Segment& seg, const char* ring, std::uint64_t* overwritten = nullptr) {
  const shm::RawRing raw = seg.ring(ring);
  shm::RingReader<shm::Event> reader(raw, /*from_oldest=*/true);
  std::vector<shm::Event> out;
  shm::Event e{};
  while (reader.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) out.push_back(e);
  const std::uint64_t published = raw.header()->write_index.load(std::memory_order_acquire);
  if (overwritten != nullptr) *overwritten = published - out.size();
  return out;
}

bool has_control_byte(const std::string& s) {
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------

// rate 2/s, burst 3. Full at the start: 3 requests, the 4th finds 0 tokens. +0.4 s: 0.8 tokens,
// refused; +0.5 s: 1.0, one; +0.999 s after that: 1.998, one (0.998 left); a step back in time
// adds nothing; 100 s later the bucket is full again (3, not 200).
TEST(RequestLimiter, TokenBucketByHand) {
  RequestLimiter b(2.0, 3);
  const std::uint64_t t0 = 5 * kS;
  EXPECT_TRUE(b.take(t0));
  EXPECT_TRUE(b.take(t0));
  EXPECT_TRUE(b.take(t0));
  EXPECT_FALSE(b.take(t0));
  EXPECT_FALSE(b.take(t0 + 400'000'000));
  EXPECT_TRUE(b.take(t0 + 500'000'000));
  EXPECT_FALSE(b.take(t0 + 500'000'000));
  EXPECT_TRUE(b.take(t0 + 1'499'000'000));
  EXPECT_FALSE(b.take(t0 + 1'000'000'000));  // earlier: no tokens added, 0.998 left
  EXPECT_FALSE(b.take(t0 + 1'499'000'000));
  EXPECT_TRUE(b.take(t0 + 1'500'000'000));  // 0.998 + 0.002 = 1
  const std::uint64_t t1 = t0 + 101 * kS;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(b.take(t1)) << i;
  EXPECT_FALSE(b.take(t1));
  // 20/s (the default) refills 0.02 per 1 ms step exactly: 50 steps give one token.
  RequestLimiter d(20.0, 1);
  EXPECT_TRUE(d.take(0));
  for (std::uint64_t ms = 1; ms < 50; ++ms) EXPECT_FALSE(d.take(ms * 1'000'000)) << ms;
  EXPECT_TRUE(d.take(50'000'000));
}

// ---------------------------------------------------------------------------------------------

TEST(RequestFlood, EventsKeptEveryRequestAccountedLogBounded) {
  constexpr std::uint64_t kSent = 200'000;
  constexpr double kDurationS = 4.0;
  DaemonConfig cfg = lockstep_config("flood");
  cfg.duration_s = kDurationS;
  const double rate = cfg.requests.rate_per_s;
  const std::uint32_t burst = cfg.requests.burst;
  take_log();
  Runtime runtime(cfg, &capture_log);
  const shm::Segment& seg = runtime.segment();

  // The flood starts at the first supervision pass (0.1 s, after daemon_start) from a thread of
  // its own, as fast as it can: ack all and mode exo-ff (the mode in use) alternately.
  std::thread writer;
  std::atomic<bool> written{false};
  runtime.set_supervision_hook([&](const Supervision& s) {
    if (!writer.joinable() && !written.load()) {
      writer = std::thread([&] {
        shm::RequestChannel channel = shm::RequestChannel::attach(cfg.instance);
        for (std::uint64_t i = 1; i <= kSent; ++i) {
          const shm::Request r =
              i % 2 ? request(shm::RequestType::kAck, i) : request(shm::RequestType::kMode, i, "exo-ff");
          ASSERT_TRUE(channel.send(r));
        }
        written.store(true);
      });
    }
    if (s.sim_time_s >= 2.0 - 1e-9 && writer.joinable()) writer.join();
  });
  const std::atomic<bool> stop{false};
  EXPECT_EQ(runtime.run(stop), 0);
  if (writer.joinable()) writer.join();
  ASSERT_TRUE(written.load());

  // The events ring: nothing overwritten, daemon_start first, daemon_stop last, both avatar arms'
  // state changes into tracking (3 s initialisation), and no answer to any request.
  std::uint64_t events_lost = 0;  // overwritten
  const std::vector<shm::Event> events = read_all(seg, shm::kEventsRing, &events_lost);
  ASSERT_GE(events.size(), 2u);
  std::printf("events ring: %zu records (first code %u), %llu overwritten\n", events.size(), events.front().code,
              static_cast<unsigned long long>(events_lost));
  EXPECT_EQ(events_lost, 0u);
  EXPECT_LT(events.size(), 1024u);
  EXPECT_EQ(events.front().code, shm::kEventDaemonStart);
  EXPECT_EQ(events.back().code, shm::kEventDaemonStop);
  int to_tracking[shm::kNumArms] = {};
  for (const shm::Event& e : events) {
    EXPECT_NE(e.code, shm::kEventAckAccepted) << e.text;
    EXPECT_NE(e.code, shm::kEventModeChanged) << e.text;
    EXPECT_NE(e.code, shm::kEventRequestRejected) << e.text;
    EXPECT_NE(e.code, shm::kEventRequestsDropped) << e.text;
    if (e.code == shm::kEventStateChange && e.arm < shm::kNumArms &&
        e.to_state == static_cast<std::uint32_t>(shm::ArmState::kTracking)) {
      ++to_tracking[e.arm];
    }
  }
  EXPECT_EQ(to_tracking[static_cast<int>(shm::ArmId::kAvatarLeft)], 1);
  EXPECT_EQ(to_tracking[static_cast<int>(shm::ArmId::kAvatarRight)], 1);

  // The replies ring: one answer per handled request, the drop reports, nothing overwritten.
  std::uint64_t replies_lost = 0;
  const std::vector<shm::Event> replies = read_all(seg, shm::kRepliesRing, &replies_lost);
  EXPECT_EQ(replies_lost, 0u);
  std::uint64_t answered = 0, acks = 0, modes = 0, dropped = 0, reports = 0;
  std::uint64_t last_report_ns = 0;
  for (const shm::Event& e : replies) {
    if (e.code == shm::kEventAckAccepted) ++acks;
    if (e.code == shm::kEventModeChanged) ++modes;
    if (e.code == shm::kEventRequestsDropped) {
      unsigned long long n = 0, limited = 0, ring = 0, total = 0;
      ASSERT_EQ(std::sscanf(e.text, "dropped %llu requests: %llu over the rate limit, %llu ring full; %llu since start",
                            &n, &limited, &ring, &total),
                4)
          << e.text;
      EXPECT_EQ(n, limited + ring) << e.text;
      dropped += n;
      EXPECT_EQ(total, dropped) << e.text;
      // At most one report per second of the run clock; the last may be the end-of-run flush.
      if (reports > 0 && &e != &replies.back()) {
        EXPECT_GE(e.stamp_ns - last_report_ns, kS) << e.text;
      }
      last_report_ns = e.stamp_ns;
      ++reports;
    } else {
      EXPECT_EQ(e.code == shm::kEventAckAccepted || e.code == shm::kEventModeChanged, true) << e.code << " " << e.text;
      ++answered;
    }
  }
  std::printf("sent %llu: answered %llu (ack %llu, mode %llu), dropped %llu in %llu reports\n",
              static_cast<unsigned long long>(kSent), static_cast<unsigned long long>(answered),
              static_cast<unsigned long long>(acks), static_cast<unsigned long long>(modes),
              static_cast<unsigned long long>(dropped), static_cast<unsigned long long>(reports));
  EXPECT_EQ(answered + dropped, kSent);
  EXPECT_GT(dropped, 0u);
  // Handled at most: the full bucket plus rate x (run time: duration + 0.3 s safe hold).
  EXPECT_LE(answered, static_cast<std::uint64_t>(burst + rate * (kDurationS + 0.3)));
  EXPECT_GE(answered, static_cast<std::uint64_t>(burst));
  // The run report counts the same (docs/report.md "requests").
  const std::string report = runtime.report_json();
  const auto field = [&](const std::string& key) {
    const std::size_t at = report.find("\"" + key + "\": ");
    return at == std::string::npos ? ~0ull : std::stoull(report.substr(at + key.size() + 4));
  };
  EXPECT_EQ(field("handled"), answered) << report;
  EXPECT_EQ(field("dropped_rate_limit") + field("dropped_ring_full"), dropped) << report;

  // The log: one line per answer and per report, and the few lines of the run itself.
  const std::vector<std::string> log = take_log();
  std::uint64_t drop_lines = 0;
  for (const std::string& line : log) {
    if (line.find("requests: dropped ") != std::string::npos) ++drop_lines;
  }
  std::printf("log: %zu lines, %llu of them drop reports\n", log.size(), static_cast<unsigned long long>(drop_lines));
  EXPECT_EQ(drop_lines, reports);
  // (+12: the run's own lines, among them each operator arm's observer line at start.)
  EXPECT_LE(log.size(), answered + reports + 12) << log.size() << " log lines";
}

// ---------------------------------------------------------------------------------------------

TEST(RequestText, ControlCharactersAreEscapedInLogAndReply) {
  DaemonConfig cfg = lockstep_config("text");
  Runtime runtime(cfg, &capture_log);
  runtime.step_lockstep(10);
  take_log();
  shm::RequestChannel channel = shm::RequestChannel::attach(cfg.instance);
  // The forged line a sender hopes the journal shows, and a terminal colour escape.
  ASSERT_TRUE(channel.send(request(shm::RequestType::kMode, 1, "exo-ff\ntelemand: error: forged\x1b[31m")));
  runtime.service();

  const std::string escaped = "exo-ff\\x0atelemand: error: forged\\x1b[31m";
  const std::vector<std::string> log = take_log();
  ASSERT_EQ(log.size(), 1u);
  EXPECT_NE(log[0].find("mode '" + escaped + "' from pid " + std::to_string(getpid()) + ": unknown mode"),
            std::string::npos)
      << log[0];
  EXPECT_FALSE(has_control_byte(log[0])) << log[0];
  // As the journal receives it: one line with one priority prefix.
  const std::string journal = format_log_line(LogLevel::kWarning, log[0], true);
  EXPECT_EQ(journal.find('\n'), journal.size() - 1) << journal;
  EXPECT_EQ(journal.rfind("<4>", 0), 0u);
  EXPECT_EQ(journal.find("<4>", 1), std::string::npos) << journal;

  // The answer (replies ring) quotes the same escaped text.
  const std::vector<shm::Event> replies = read_all(runtime.segment(), shm::kRepliesRing);
  ASSERT_EQ(replies.size(), 1u);
  const std::string text = replies[0].text;
  EXPECT_EQ(replies[0].code, shm::kEventRequestRejected);
  EXPECT_EQ(text.rfind("mode '" + escaped + "' from pid ", 0), 0u) << text;
  EXPECT_FALSE(has_control_byte(text)) << text;
}

TEST(RequestText, ModeSwitchIsAnsweredWithModeChanged) {
  DaemonConfig cfg = lockstep_config("mode");
  Runtime runtime(cfg, &capture_log);
  runtime.step_lockstep(10);
  shm::RequestChannel channel = shm::RequestChannel::attach(cfg.instance);
  ASSERT_TRUE(channel.send(request(shm::RequestType::kMode, 1, "exo-noff")));
  ASSERT_TRUE(channel.send(request(shm::RequestType::kAck, 2)));
  runtime.service();
  const std::vector<shm::Event> replies = read_all(runtime.segment(), shm::kRepliesRing);
  ASSERT_EQ(replies.size(), 2u);
  EXPECT_EQ(replies[0].code, shm::kEventModeChanged);
  EXPECT_EQ(std::string(replies[0].text), "mode 'exo-noff' from pid " + std::to_string(getpid()) + ": applied");
  EXPECT_STREQ(shm::event_code_name(replies[0].code), "mode_changed");
  EXPECT_EQ(replies[1].code, shm::kEventAckAccepted);
  for (const shm::Event& e : read_all(runtime.segment(), shm::kEventsRing)) {
    EXPECT_NE(e.code, shm::kEventModeChanged);
    EXPECT_NE(e.code, shm::kEventAckAccepted);
  }
  take_log();
}

}  // namespace
