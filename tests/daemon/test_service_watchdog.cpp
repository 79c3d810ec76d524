// The watchdog rule end to end: telemand on the fake backend (tests/plugins/fake, variant
// "daemon") whose read_arm() for one arm blocks forever from its N-th call on, a deterministic
// arm thread stall. The WATCHDOG=1 pings must stop for good while the supervision loop itself
// keeps running; SIGTERM then cannot finish the shutdown (the stalled thread never joins), so
// --stop-timeout ends the process with exit code 1; a second signal ends it at once.
#include <gtest/gtest.h>

#include <string>

#include "test_service_support.hpp"

#ifndef TELEMAND_FAKE_DAEMON_PLUGIN
#error "TELEMAND_FAKE_DAEMON_PLUGIN must name libtelemand_fake_daemon.so (tests/daemon/CMakeLists.txt)"
#endif

namespace {

using svctest::Daemon;
using svctest::Notification;
using svctest::NotifySocket;
using svctest::TempDir;

const std::string kExe = TELEMAND_EXE;

std::string fake_backend(const std::string& options) {
  return std::string("backend:\n  plugin: ") + TELEMAND_FAKE_DAEMON_PLUGIN + "\n  options: " + options + "\n\n";
}

}  // namespace

TEST(ServiceWatchdog, PingsStopWhenAnArmThreadStallsAndTheShutdownIsBounded) {
  TempDir dir("svc_stall");
  NotifySocket sock(dir);
  // avatar_left's 1000th read_arm() never returns: 1 s of normal cycles, then a stall.
  const std::string config =
      svctest::write_config(dir, fake_backend("{stall_arm: avatar_left, stall_after_reads: 1000}"));
  const std::string instance = "test_svc_stall_" + std::to_string(::getpid());
  Daemon d(kExe, {"--config", config, "--instance", instance, "--clock", "realtime", "--stop-timeout", "1"},
           {"NOTIFY_SOCKET=" + sock.path(), "WATCHDOG_USEC=200000"}, dir.file("telemand.log"));

  ASSERT_TRUE(sock.wait_for(30.0, [](const Notification& n) { return n.has("READY=1"); }).has_value()) << d.log();
  // The stall is detected by the missing progress of avatar_left's cycle counter and logged.
  ASSERT_TRUE(d.wait_for_log("arm thread stalled: avatar_left (cycle 1000)", 30.0)) << d.log();
  sock.drain();
  const std::size_t pings_at_stall = sock.count("WATCHDOG=1");
  EXPECT_GE(pings_at_stall, 2u) << "pings while every arm ran";
  // Ten ping intervals later: not a single ping more, although the process runs on (status lines
  // still arrive from the supervision loop).
  sock.collect(1.2);
  EXPECT_EQ(sock.count("WATCHDOG=1"), pings_at_stall) << d.log();
  EXPECT_FALSE(d.wait(0.0).has_value()) << "telemand exited\n" << d.log();
  // The status line names the stalled arm (systemctl status shows it).
  bool stalled_status = false;
  for (const auto& n : sock.all()) {
    stalled_status = stalled_status || svctest::contains(n.value("STATUS").value_or(""), "STALLED");
  }
  EXPECT_TRUE(stalled_status);

  // SIGTERM: STOPPING=1, the arms are told to hold, but the stalled thread never finishes its
  // cycle, so the shutdown cannot complete: exit 1 after --stop-timeout (1 s) with a message.
  d.signal(SIGTERM);
  EXPECT_TRUE(sock.wait_for(10.0, [](const Notification& n) { return n.has("STOPPING=1"); }).has_value()) << d.log();
  const auto code = d.wait(30.0);
  ASSERT_TRUE(code.has_value()) << "the shutdown was not bounded\n" << d.log();
  EXPECT_EQ(*code, 1) << d.log();
  EXPECT_TRUE(svctest::contains(d.log(), "telemand: error: shutdown did not finish within 1 s (--stop-timeout)"))
      << d.log();
  ::unlink(("/dev/shm/telemand." + instance).c_str());  // the forced exit leaves a stale segment
  ::unlink(("/dev/shm/telemand." + instance + ".req").c_str());
}

TEST(ServiceWatchdog, ArmThatNeverRunsWithholdsReadyAndASecondSignalExitsAtOnce) {
  TempDir dir("svc_never");
  NotifySocket sock(dir);
  // operator_right blocks in its very first read_arm().
  const std::string config =
      svctest::write_config(dir, fake_backend("{stall_arm: operator_right, stall_after_reads: 0}"));
  const std::string instance = "test_svc_never_" + std::to_string(::getpid());
  Daemon d(kExe, {"--config", config, "--instance", instance, "--clock", "realtime", "--stop-timeout", "600"},
           {"NOTIFY_SOCKET=" + sock.path(), "WATCHDOG_USEC=200000"}, dir.file("telemand.log"));

  // The supervision loop runs (status lines) but READY=1 never comes: systemd's start timeout,
  // not a watchdog ping, handles a daemon whose arms never start.
  const auto status = sock.wait_for(30.0, [](const Notification& n) { return n.value("STATUS").has_value(); });
  ASSERT_TRUE(status.has_value()) << d.log();
  EXPECT_TRUE(svctest::contains(*status->value("STATUS"), "operator_right")) << status->text;
  sock.collect(1.0);
  EXPECT_EQ(sock.count("READY=1"), 0u);
  EXPECT_EQ(sock.count("WATCHDOG=1"), 0u);

  d.signal(SIGTERM);
  ASSERT_TRUE(sock.wait_for(10.0, [](const Notification& n) { return n.has("STOPPING=1"); }).has_value()) << d.log();
  EXPECT_FALSE(d.wait(0.5).has_value()) << "the stalled shutdown should still be waiting\n" << d.log();
  d.signal(SIGINT);
  const auto code = d.wait(10.0);
  ASSERT_TRUE(code.has_value()) << d.log();
  EXPECT_EQ(*code, 1) << d.log();
  EXPECT_TRUE(svctest::contains(d.log(), "telemand: error: second stop signal: exiting at once with code 1"))
      << d.log();
  ::unlink(("/dev/shm/telemand." + instance).c_str());
  ::unlink(("/dev/shm/telemand." + instance + ".req").c_str());
}
