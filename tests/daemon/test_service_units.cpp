// The service pieces in-process, with hand-made inputs: the sd_notify messages ServiceNotifier
// sends for given supervision snapshots (received on a fake notify socket), its watchdog rule
// (a ping per interval only while every arm's cycle counter advances), and the log line format
// for the journal (sd-daemon "<N>" prefixes) and for a terminal.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "telemand/daemon/log.hpp"
#include "telemand/daemon/service.hpp"
#include "test_service_support.hpp"

namespace {

using telemand::daemon::ClockMode;
using telemand::daemon::LogLevel;
using telemand::daemon::ServiceNotifier;
using telemand::daemon::Supervision;
using telemand::shm::ArmState;

std::vector<std::string> g_log;
void capture_log(const char* level, const std::string& message) {
  g_log.push_back(std::string(level) + ": " + message);
}

/// Sets the systemd variables for the scope of one test.
struct SystemdEnv {
  SystemdEnv(const std::string& socket, const char* watchdog_usec, const char* watchdog_pid = nullptr) {
    ::setenv("NOTIFY_SOCKET", socket.c_str(), 1);
    if (watchdog_usec != nullptr) {
      ::setenv("WATCHDOG_USEC", watchdog_usec, 1);
    } else {
      ::unsetenv("WATCHDOG_USEC");
    }
    if (watchdog_pid != nullptr) {
      ::setenv("WATCHDOG_PID", watchdog_pid, 1);
    } else {
      ::unsetenv("WATCHDOG_PID");
    }
  }
  ~SystemdEnv() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::unsetenv("WATCHDOG_PID");
  }
};

constexpr std::uint64_t kMs = 1'000'000;

Supervision snapshot(std::uint64_t now_ns, std::array<std::uint64_t, 4> cycles, std::uint32_t mask = 0xF) {
  Supervision s;
  s.now_ns = now_ns;
  s.clock = ClockMode::kRealtime;
  s.wall_time_s = static_cast<double>(now_ns) * 1e-9;
  s.sim_time_s = s.wall_time_s;
  s.arm_mask = mask;
  s.state.fill(ArmState::kTracking);
  s.cycles = cycles;
  return s;
}

std::size_t count_with(const std::vector<svctest::Notification>& v, const std::string& assignment) {
  std::size_t n = 0;
  for (const auto& m : v) n += m.has(assignment) ? 1 : 0;
  return n;
}

}  // namespace

TEST(ServiceNotifier, WithoutNotifySocketEverythingIsANoOp) {
  ::unsetenv("NOTIFY_SOCKET");
  ::setenv("WATCHDOG_USEC", "200000", 1);
  ServiceNotifier n;
  ::unsetenv("WATCHDOG_USEC");
  EXPECT_FALSE(n.active());
  EXPECT_EQ(n.watchdog_usec(), 0u);
  n.supervise(snapshot(1 * kMs, {1, 1, 1, 1}));
  EXPECT_FALSE(n.ready_sent());
  EXPECT_EQ(n.pings_sent(), 0u);
}

TEST(ServiceNotifier, ReadyAfterEveryArmRanThenPingsOnlyWhileEveryArmAdvances) {
  svctest::TempDir dir("notify_unit");
  svctest::NotifySocket sock(dir);
  SystemdEnv env(sock.path(), "200000");  // WatchdogSec 200 ms: a ping is due every 100 ms
  g_log.clear();
  ServiceNotifier n(&capture_log);
  ASSERT_TRUE(n.active());
  EXPECT_EQ(n.watchdog_usec(), 200000u);
  EXPECT_EQ(n.ping_interval_ns(), 100 * kMs);

  const std::uint64_t t0 = 5'000 * kMs;
  // Arm 0 has not completed a cycle yet: a status line, no READY, no ping.
  n.supervise(snapshot(t0, {0, 3, 3, 3}));
  auto got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].value("STATUS").has_value());
  EXPECT_EQ(count_with(got, "READY=1"), 0u);
  EXPECT_EQ(count_with(got, "WATCHDOG=1"), 0u);

  // Every arm ran: READY=1 with the first ping, in one datagram.
  n.supervise(snapshot(t0 + 10 * kMs, {1, 13, 13, 13}));
  got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].has("READY=1"));
  EXPECT_TRUE(got[0].has("WATCHDOG=1"));
  EXPECT_TRUE(n.ready_sent());

  // 50 ms later: progress, but no ping is due yet. Nothing else changed within the status
  // rate limit (1 s), so nothing is sent.
  n.supervise(snapshot(t0 + 60 * kMs, {51, 63, 63, 63}));
  EXPECT_TRUE(sock.drain().empty());

  // 100 ms after the first ping, every arm advanced: ping.
  n.supervise(snapshot(t0 + 110 * kMs, {101, 113, 113, 113}));
  got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].text, "WATCHDOG=1");

  // avatar_left (index 2) stays at 113 cycles, the others advance: the ping is withheld and the
  // stall is logged once, naming the arm and its cycle.
  n.supervise(snapshot(t0 + 220 * kMs, {211, 223, 113, 223}));
  EXPECT_TRUE(sock.drain().empty());
  ASSERT_EQ(g_log.size(), 1u);
  EXPECT_TRUE(svctest::contains(g_log[0], "error: arm thread stalled: avatar_left (cycle 113)")) << g_log[0];
  EXPECT_TRUE(svctest::contains(g_log[0], "withholding the systemd watchdog ping")) << g_log[0];
  n.supervise(snapshot(t0 + 330 * kMs, {321, 333, 113, 333}));
  n.supervise(snapshot(t0 + 440 * kMs, {431, 443, 113, 443}));
  EXPECT_TRUE(sock.drain().empty());
  EXPECT_EQ(g_log.size(), 1u);

  // The arm runs again: pings resume at once.
  n.supervise(snapshot(t0 + 450 * kMs, {441, 453, 114, 453}));
  got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].text, "WATCHDOG=1");
  ASSERT_EQ(g_log.size(), 2u);
  EXPECT_TRUE(svctest::contains(g_log[1], "watchdog pings resumed")) << g_log[1];
  EXPECT_EQ(n.pings_sent(), 3u);

  // More than a second after the first status line: the next status update goes out.
  n.supervise(snapshot(t0 + 1100 * kMs, {1091, 1103, 764, 1103}));
  got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_TRUE(got[0].has("WATCHDOG=1"));
  EXPECT_EQ(got[0].value("STATUS").value_or(""), ServiceNotifier::status_line(snapshot(t0 + 1100 * kMs, {})));
  EXPECT_FALSE(svctest::contains(got[0].text, "STALLED"));

  // STOPPING=1 once, then status updates only; no more pings after it.
  n.stopping("stopping (SIGTERM): every arm to its safe hold");
  got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].text, "STOPPING=1\nSTATUS=stopping (SIGTERM): every arm to its safe hold");
  n.supervise(snapshot(t0 + 1300 * kMs, {1291, 1303, 964, 1303}));
  EXPECT_TRUE(sock.drain().empty());
  n.stopping("stopped after 1.300 s (exit code 0)");
  got = sock.drain();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].text, "STATUS=stopped after 1.300 s (exit code 0)");
}

TEST(ServiceNotifier, ArmsThatDoNotRunAreIgnoredAndAnArmThatNeverRanWithholdsReady) {
  svctest::TempDir dir("notify_mask");
  svctest::NotifySocket sock(dir);
  SystemdEnv env(sock.path(), "1000000");
  ServiceNotifier n(&capture_log);
  // Role operator: arms 0 and 1 only; the others' zero counters do not matter.
  n.supervise(snapshot(10 * kMs, {4, 4, 0, 0}, 0x3));
  EXPECT_TRUE(n.ready_sent());
  EXPECT_EQ(count_with(sock.drain(), "READY=1"), 1u);

  ServiceNotifier never(&capture_log);
  for (std::uint64_t k = 1; k <= 20; ++k) never.supervise(snapshot(k * 100 * kMs, {k * 100, k * 100, 0, k * 100}));
  EXPECT_FALSE(never.ready_sent());
  EXPECT_EQ(never.pings_sent(), 0u);
  const auto got = sock.drain();
  EXPECT_EQ(count_with(got, "READY=1"), 0u);
  EXPECT_EQ(count_with(got, "WATCHDOG=1"), 0u);
}

TEST(ServiceNotifier, WatchdogForAnotherPidIsNotOurs) {
  svctest::TempDir dir("notify_pid");
  svctest::NotifySocket sock(dir);
  const std::string other = std::to_string(::getpid() + 1);
  SystemdEnv env(sock.path(), "200000", other.c_str());
  ServiceNotifier n;
  EXPECT_TRUE(n.active());
  EXPECT_EQ(n.watchdog_usec(), 0u);  // sd_watchdog_enabled(3): WATCHDOG_PID names another process
  n.supervise(snapshot(10 * kMs, {1, 1, 1, 1}));
  const auto got = sock.drain();
  EXPECT_EQ(count_with(got, "READY=1"), 1u);
  EXPECT_EQ(count_with(got, "WATCHDOG=1"), 0u);
}

TEST(ServiceNotifier, StatusLineNamesClockTimeRateAndEveryRunningArm) {
  Supervision s;
  s.clock = ClockMode::kLockstep;
  s.sim_time_s = 12.34;
  s.wall_time_s = 1.25;  // rtf 9.872
  s.arm_mask = 0b0101;
  s.state = {ArmState::kTracking, ArmState::kFault, ArmState::kHolding, ArmState::kIdle};
  EXPECT_EQ(ServiceNotifier::status_line(s),
            "lockstep, t 12.3 s, rtf 9.87, 2 arms: operator_left tracking, avatar_left holding");
  s.arm_mask = 0b1000;
  s.clock = ClockMode::kRealtime;
  s.sim_time_s = s.wall_time_s = 2.0;
  EXPECT_EQ(ServiceNotifier::status_line(s), "realtime, t 2.0 s, rtf 1.00, 1 arm: avatar_right idle");
  s.arm_mask = 0b1100;
  EXPECT_EQ(ServiceNotifier::status_line(s, 0b0100),
            "realtime, t 2.0 s, rtf 1.00, 2 arms: avatar_left holding STALLED, avatar_right idle");
}

TEST(ServiceLog, JournalLinesCarryTheSyslogPriorityOnEveryLine) {
  using telemand::daemon::format_log_line;
  EXPECT_EQ(format_log_line(LogLevel::kWarning, "SCHED_FIFO refused", true), "<4>SCHED_FIFO refused\n");
  EXPECT_EQ(format_log_line(LogLevel::kError, "first\nsecond", true), "<3>first\n<3>second\n");
  EXPECT_EQ(format_log_line(LogLevel::kInfo, "running\n", true), "<6>running\n");
  EXPECT_EQ(format_log_line(LogLevel::kDebug, "x", true), "<7>x\n");
}

TEST(ServiceLog, TerminalLinesNameTheProgramAndLevel) {
  using telemand::daemon::format_log_line;
  EXPECT_EQ(format_log_line(LogLevel::kInfo, "running instance 'x'", false), "telemand: running instance 'x'\n");
  EXPECT_EQ(format_log_line(LogLevel::kNotice, "n", false), "telemand: n\n");
  EXPECT_EQ(format_log_line(LogLevel::kWarning, "w", false), "telemand: warning: w\n");
  EXPECT_EQ(format_log_line(LogLevel::kError, "a\nb", false), "telemand: error: a\n  b\n");
  EXPECT_EQ(telemand::daemon::log_level_from_name("warning"), LogLevel::kWarning);
  EXPECT_EQ(telemand::daemon::log_level_from_name("error"), LogLevel::kError);
  EXPECT_EQ(telemand::daemon::log_level_from_name("info"), LogLevel::kInfo);
  EXPECT_EQ(telemand::daemon::log_level_from_name("something"), LogLevel::kInfo);
}

TEST(ServiceLog, JournalIsDetectedByTheDeviceAndInodeOfStderr) {
  struct stat st {};
  ASSERT_EQ(::fstat(STDERR_FILENO, &st), 0);
  const std::string ours = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  const std::string other = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino + 1);
  ::setenv("JOURNAL_STREAM", ours.c_str(), 1);
  EXPECT_TRUE(telemand::daemon::stderr_is_journal());
  ::setenv("JOURNAL_STREAM", other.c_str(), 1);  // inherited, but stderr was redirected
  EXPECT_FALSE(telemand::daemon::stderr_is_journal());
  ::setenv("JOURNAL_STREAM", (ours + "x").c_str(), 1);
  EXPECT_FALSE(telemand::daemon::stderr_is_journal());
  ::setenv("JOURNAL_STREAM", "garbage", 1);
  EXPECT_FALSE(telemand::daemon::stderr_is_journal());
  ::unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(telemand::daemon::stderr_is_journal());
}
