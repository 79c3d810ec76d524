// The systemd protocol of a spawned telemand against a fake notify socket ($NOTIFY_SOCKET,
// $WATCHDOG_USEC as systemd sets them for Type=notify with WatchdogSec): READY=1 once the arms
// run, WATCHDOG=1 at about half the watchdog timeout, STATUS= lines, STOPPING=1 on SIGTERM; and
// SIGTERM during motion: every arm ends in its safe hold (event ring) and the exit code is 0.
// Time bounds are generous limits on waiting, never measurements.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "telemand/shm/events.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"
#include "test_service_support.hpp"

namespace {

namespace shm = telemand::shm;
using svctest::Daemon;
using svctest::Notification;
using svctest::NotifySocket;
using svctest::TempDir;

const std::string kExe = TELEMAND_EXE;
const std::string kConfig = std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml";

double seconds_between(const Notification& a, const Notification& b) {
  return std::chrono::duration<double>(b.at - a.at).count();
}

}  // namespace

TEST(ServiceProtocol, ReadyWatchdogStatusThenStoppingAndSafeHoldOnSigterm) {
  TempDir dir("svc_notify");
  NotifySocket sock(dir);
  const std::string instance = "test_svc_" + std::to_string(::getpid());
  const std::string report = dir.file("report.json");
  // WatchdogSec=300ms: pings are due every 150 ms.
  Daemon d(kExe,
           {"--config", kConfig, "--instance", instance, "--clock", "realtime", "--duration", "60", "--report", report},
           {"NOTIFY_SOCKET=" + sock.path(), "WATCHDOG_USEC=300000"}, dir.file("telemand.log"));

  const auto ready = sock.wait_for(30.0, [](const Notification& n) { return n.has("READY=1"); });
  ASSERT_TRUE(ready.has_value()) << d.log();
  EXPECT_TRUE(svctest::contains(d.log(), "systemd notify socket found, watchdog 300 ms")) << d.log();
  // READY means every arm thread has run: their sample rings have records.
  shm::Segment seg = shm::Segment::attach(instance);
  shm::RingReader<shm::Event> events(seg.ring(shm::kEventsRing), true);
  std::array<shm::RingReader<shm::ArmSample>, shm::kNumArms> samples;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    samples[i] = shm::RingReader<shm::ArmSample>(seg.ring(shm::sample_ring_name(static_cast<shm::ArmId>(i))));
    shm::ArmSample s{};
    EXPECT_TRUE(samples[i].read_latest(s)) << shm::arm_name(static_cast<shm::ArmId>(i));
  }
  // The first status line came before or with READY and names the clock and all four arms.
  std::string first_status;
  for (const auto& n : sock.all()) {
    if (first_status.empty() && n.value("STATUS")) first_status = *n.value("STATUS");
  }
  EXPECT_TRUE(svctest::contains(first_status, "realtime, t ")) << first_status;
  for (const char* arm : {"operator_left ", "operator_right ", "avatar_left ", "avatar_right "}) {
    EXPECT_TRUE(svctest::contains(first_status, arm)) << first_status;
  }

  // Run on for 2 s (the virtual operator reaches forward between 1 s and 3 s of the demo).
  sock.collect(2.0);
  std::vector<Notification> pings;
  for (const auto& n : sock.all()) {
    if (n.has("WATCHDOG=1")) pings.push_back(n);
  }
  ASSERT_GE(pings.size(), 3u) << d.log();
  // About the requested rate: one ping per 150 ms. The mean over the window, with wide margins
  // for a loaded machine (the bounds catch "every 10 ms" or "once", not scheduling noise).
  const double mean_s = seconds_between(pings.front(), pings.back()) / static_cast<double>(pings.size() - 1);
  EXPECT_GT(mean_s, 0.075) << pings.size() << " pings";
  EXPECT_LT(mean_s, 0.6) << pings.size() << " pings";
  std::size_t status_lines = 0;
  for (const auto& n : sock.all()) status_lines += n.value("STATUS") ? 1 : 0;
  EXPECT_GE(status_lines, 2u);  // about once a second

  // The arms are moving: the operator's left hand moved during the last 200 ms.
  shm::ArmSample before{}, after{};
  ASSERT_TRUE(samples[0].read_latest(before));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_TRUE(samples[0].read_latest(after));
  const double moved_m =
      std::hypot(after.p_common_hand[0] - before.p_common_hand[0], after.p_common_hand[1] - before.p_common_hand[1],
                 after.p_common_hand[2] - before.p_common_hand[2]);
  EXPECT_GT(moved_m, 0.002) << "the operator hand should be moving when SIGTERM arrives";

  const auto sigterm_at = std::chrono::steady_clock::now();
  d.signal(SIGTERM);
  const auto stopping = sock.wait_for(10.0, [](const Notification& n) { return n.has("STOPPING=1"); });
  ASSERT_TRUE(stopping.has_value()) << d.log();
  const auto code = d.wait(20.0);
  ASSERT_TRUE(code.has_value()) << "telemand did not exit within 20 s of SIGTERM\n" << d.log();
  EXPECT_EQ(*code, 0) << d.log();
  // A figure, not a check (the bound the daemon enforces is --stop-timeout, 5 s by default:
  // test_service_watchdog.cpp): SIGTERM to exit, 300 ms of it the arms' safe hold.
  std::printf("SIGTERM during motion -> exit code %d after %.3f s\n", *code,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - sigterm_at).count());
  sock.collect(0.1);
  // No ping after STOPPING=1; a final status with the exit code.
  bool after_stopping = false;
  for (const auto& n : sock.all()) {
    if (n.has("STOPPING=1")) after_stopping = true;
    if (after_stopping) {
      EXPECT_FALSE(n.has("WATCHDOG=1")) << n.text;
    }
  }
  const std::string last_status = sock.all().back().value("STATUS").value_or("");
  EXPECT_EQ(last_status.rfind("stopped after ", 0), 0u) << last_status;
  EXPECT_TRUE(svctest::contains(last_status, "(exit code 0)")) << last_status;
  EXPECT_TRUE(svctest::contains(d.log(), "SIGTERM: bringing every arm to its safe hold")) << d.log();

  // Every arm's last state change (our mapping of the event ring outlives the unlinked segment)
  // is to holding, for the shutdown.
  std::array<std::optional<shm::Event>, shm::kNumArms> last_change;
  shm::Event e{};
  while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
    if (e.code == telemand::shm::kEventStateChange && e.arm < shm::kNumArms) last_change[e.arm] = e;
  }
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const char* arm = shm::arm_name(static_cast<shm::ArmId>(i));
    ASSERT_TRUE(last_change[i].has_value()) << arm;
    EXPECT_EQ(last_change[i]->to_state, static_cast<std::uint32_t>(shm::ArmState::kHolding)) << arm;
    EXPECT_TRUE(svctest::contains(last_change[i]->text, "shutdown")) << arm << ": " << last_change[i]->text;
    shm::ArmSample s{};
    ASSERT_TRUE(samples[i].read_latest(s));
    EXPECT_EQ(s.state, static_cast<std::uint32_t>(shm::ArmState::kHolding)) << arm;
  }
  const std::string r = svctest::slurp(report);
  EXPECT_TRUE(svctest::contains(r, "\"stop_reason\": \"signal\"")) << r;
  EXPECT_NE(::access(("/dev/shm/telemand." + instance).c_str(), F_OK), 0);  // removed on a clean exit
}

TEST(ServiceProtocol, NoNotifySocketMeansNoNotificationsAndAnOrdinaryRun) {
  TempDir dir("svc_plain");
  const std::string instance = "test_svc_plain_" + std::to_string(::getpid());
  Daemon d(kExe, {"--config", kConfig, "--instance", instance, "--clock", "lockstep", "--duration", "0.5"}, {},
           dir.file("telemand.log"));
  const auto code = d.wait(60.0);
  ASSERT_TRUE(code.has_value()) << d.log();
  EXPECT_EQ(*code, 0) << d.log();
  EXPECT_FALSE(svctest::contains(d.log(), "notify socket")) << d.log();
  EXPECT_TRUE(svctest::contains(d.log(), "telemand: stopped after 0.800 s (exit code 0)")) << d.log();
}

TEST(ServiceProtocol, SighupIsAReloadRequestNotTheEndOfTheDaemon) {
  TempDir dir("svc_hup");
  NotifySocket sock(dir);
  const std::string instance = "test_svc_hup_" + std::to_string(::getpid());
  Daemon d(kExe, {"--config", kConfig, "--instance", instance, "--clock", "realtime", "--duration", "60"},
           {"NOTIFY_SOCKET=" + sock.path()}, dir.file("telemand.log"));
  ASSERT_TRUE(sock.wait_for(30.0, [](const Notification& n) { return n.has("READY=1"); }).has_value()) << d.log();
  shm::Segment seg = shm::Segment::attach(instance);
  shm::RingReader<shm::Event> events(seg.ring(shm::kEventsRing));
  d.signal(SIGHUP);  // systemctl reload (ExecReload=/bin/kill -HUP $MAINPID)
  // The reload path answers in the event ring with a reload outcome (codes 30-32); the shipped
  // file is unchanged, so: "set 0 unchanged (SIGHUP (pid N))".
  bool answered = false;
  std::string seen;
  for (int i = 0; i < 500 && !answered; ++i) {
    shm::Event e{};
    while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
      const std::string text(e.text, ::strnlen(e.text, sizeof e.text));
      seen += std::to_string(e.code) + " " + text + "\n";
      answered = answered ||
                 (e.code == telemand::shm::kEventReloadAccepted && text.rfind("set 0 unchanged (SIGHUP (pid ", 0) == 0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(answered) << seen << d.log();
  EXPECT_FALSE(d.wait(0.0).has_value()) << "SIGHUP ended the daemon\n" << d.log();
  d.signal(SIGTERM);
  const auto code = d.wait(20.0);
  ASSERT_TRUE(code.has_value()) << d.log();
  EXPECT_EQ(*code, 0) << d.log();
}
