// telemand-robot driven through the robot_udp backend by a loop of this test that plays the arm
// thread (wait_arm, read_arm, write_arm), over loopback: the simulation's avatar_left of the
// shipped configuration (config/telemand.yaml, its one instance `backend`). Checks what the rules
// of docs/robot_udp.md make certain whatever the machine's load: every command the host sent is
// counted by the robot once (taken, late or dropped), the counted ticks add up, a host that stops
// answering makes the robot stop with the documented reason, recover() brings it back.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

#include "telemand/plugins/backend_abi.h"
#include "telemand/shm/clock.hpp"

namespace {

using telemand::shm::monotonic_ns;
constexpr int kMaxMisses = 200;  // a stall of the loaded machine must not stop the robot by itself

std::string read_file(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// The number after "key": in the robot's JSON report (the one arm's).
long long json_number(const std::string& text, const std::string& key) {
  const std::size_t at = text.find("\"" + key + "\":");
  if (at == std::string::npos) throw std::runtime_error("no " + key + " in report: " + text);
  return std::stoll(text.substr(at + key.size() + 3));
}

TEST(RobotProcess, DrivenThroughTheBackendTheCountsAddUpAndAStopIsRecovered) {
  std::mt19937 rng(static_cast<unsigned>(::getpid()));
  const int port = 20000 + static_cast<int>(rng() % 30000);
  const std::string report = std::string(TELEMAND_BINARY_DIR) + "/robot_process_report_" + std::to_string(::getpid()) + ".json";
  const std::string log = report + ".log";
  const pid_t robot = fork();
  ASSERT_GE(robot, 0);
  if (robot == 0) {
    const std::string port_s = std::to_string(port - 2);  // avatar_left is arm 2
    const std::string misses = std::to_string(kMaxMisses);
    std::freopen(log.c_str(), "w", stderr);
    execl(TELEMAND_BINARY_DIR "/tools/robot/telemand-robot", "telemand-robot", "--config",
          TELEMAND_SOURCE_DIR "/config/telemand.yaml", "--backend", "backend", "--arms", "avatar_left", "--port",
          port_s.c_str(), "--max-misses", misses.c_str(), "--report", report.c_str(), nullptr);
    _exit(127);
  }
  void* h = dlopen(TELEMAND_PLUGIN_DIR "/libtelemand_robot_udp.so", RTLD_NOW | RTLD_LOCAL);
  ASSERT_NE(h, nullptr) << dlerror();
  const tm_backend_api* api = reinterpret_cast<tm_backend_entry_fn>(dlsym(h, TM_BACKEND_ENTRY_SYMBOL))();
  tm_arm_desc arm{};
  arm.name = "avatar_left";
  arm.side = "avatar";
  arm.n_joints = 7;
  arm.slots = TM_SLOT_ALL;
  // The robot needs a few seconds to load its models on a busy machine: a generous connect bound.
  const std::string yaml = "{host: 127.0.0.1, base_port: " + std::to_string(port - 2) +
                           ", arms: [avatar_left], connect_timeout_ms: 60000, recover_timeout_ms: 20000}";
  tm_backend_config c{};
  c.struct_size = sizeof c;
  c.arm_count = 1;
  c.arms = &arm;
  c.backend_yaml = yaml.c_str();
  c.config_dir = "/tmp";
  c.instance_name = "robot";
  char err[512] = "";
  tm_backend* b = api->create(&c, err, sizeof err);
  ASSERT_NE(b, nullptr) << err << "\n" << read_file(log);
  ASSERT_EQ(api->activate(b, err, sizeof err), 0) << err;
  EXPECT_EQ(api->has_device(b, 0, TM_SLOT_ARM), 1);
  EXPECT_EQ(api->has_device(b, 0, TM_SLOT_FT_SENSOR), 1);
  EXPECT_EQ(api->has_device(b, 0, TM_SLOT_HAND), 1);   // sim_ode's SIH hand
  EXPECT_EQ(api->has_device(b, 0, TM_SLOT_GLOVE), 0);  // an avatar arm has no glove

  // Phase 1: 2000 cycles answered with zero torque (the robot's gravity compensation holds).
  const auto cycle = [&](bool answer) {
    std::uint64_t ready = 0;
    const tm_status w = api->wait_arm(b, 0, monotonic_ns() + 100'000'000ull, &ready);
    tm_arm_state s{};
    const tm_status r = api->read_arm(b, 0, &s);
    if (answer) {
      tm_arm_command cmd{};
      cmd.n_joints = 7;
      api->write_arm(b, 0, &cmd);
    }
    return std::make_pair(w, r);
  };
  int ok = 0;
  for (int k = 0; k < 2000; ++k) ok += cycle(true).first == TM_OK ? 1 : 0;
  EXPECT_GT(ok, 0);
  tm_clock_stats st{};
  ASSERT_EQ(api->clock_stats(b, 0, &st), 0);
  EXPECT_EQ(st.stopped, 0u);
  EXPECT_GT(st.device_taken, 0u);
  // Phase 2: no answers. After kMaxMisses ticks the robot stops: TM_FAULT with its reason.
  std::uint64_t waited = 0;
  tm_status last = TM_OK;
  for (; waited < 20000 && last != TM_FAULT; ++waited) last = cycle(false).second;
  ASSERT_EQ(last, TM_FAULT);
  char reason[TM_FAULT_REASON_MAX] = "";
  api->fault_reason(b, 0, TM_SLOT_ARM, reason, sizeof reason);
  EXPECT_STREQ(reason, "communication_constraints_violation: 200 consecutive commands missed");
  ASSERT_EQ(api->clock_stats(b, 0, &st), 0);
  EXPECT_EQ(st.stopped, 1u);
  EXPECT_EQ(st.device_stops, 1u);
  EXPECT_GE(st.device_longest_miss_run, static_cast<std::uint64_t>(kMaxMisses));
  // Phase 3: recover on a control thread while this loop keeps cycling.
  std::atomic<int> rc{-1};
  char rerr[256] = "";
  std::thread control([&] { rc = api->recover(b, 0, TM_SLOT_ARM, rerr, sizeof rerr); });
  while (rc.load() < 0) cycle(true);
  control.join();
  EXPECT_EQ(rc.load(), 0) << rerr;
  std::pair<tm_status, tm_status> after{TM_FAULT, TM_FAULT};
  for (int k = 0; k < 200; ++k) after = cycle(true);
  EXPECT_EQ(after.second, TM_OK);
  ASSERT_EQ(api->clock_stats(b, 0, &st), 0);
  const std::uint64_t host_commands = st.commands;
  api->deactivate(b);
  api->destroy(b);
  dlclose(h);

  kill(robot, SIGTERM);
  int status = 0;
  ASSERT_EQ(waitpid(robot, &status, 0), robot);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << read_file(log);
  const std::string r = read_file(report);
  const long long ticks = json_number(r, "ticks"), taken = json_number(r, "taken"), missed = json_number(r, "missed");
  const long long late = json_number(r, "late"), stale = json_number(r, "stale"), stops = json_number(r, "stops");
  const long long stopped_ticks = json_number(r, "stopped_ticks"), first = json_number(r, "first_command_tick");
  const long long idle = json_number(r, "idle_ticks_after_recover"), recovers = json_number(r, "recovers");
  // Every tick from the first command on is taken, missed, stopped or idle (after the recover).
  EXPECT_GE(first, 0);
  EXPECT_EQ(taken + missed + stopped_ticks + idle, ticks - first) << r;
  EXPECT_EQ(stops, 1) << r;
  EXPECT_EQ(recovers, 1) << r;
  // Each command the host sent is counted once: taken, late, stale, dropped while stopped, or
  // still pending at the robot's exit (at most one); commands can also be lost on loopback
  // (never seen here, but not excluded): the robot's count is at most the host's.
  EXPECT_LE(taken + late + stale, static_cast<long long>(host_commands)) << r;
  EXPECT_GT(taken, 0);
  std::remove(report.c_str());
  std::remove(log.c_str());
}

}  // namespace
