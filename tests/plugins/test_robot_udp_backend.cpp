// The robot_udp backend through its C ABI against a fake robot played by the test (one UDP socket
// on the arm's port, speaking docs/robot_udp.md): the test decides when a STATE goes out, so no
// assertion depends on timing. Covers the handshake, wait_arm's send-then-wait, the copy of the
// last state, the COMMAND's content and seq, lost/stale states, the robot's stop as TM_FAULT with
// its reason, recover(), clock_stats, and a robot that does not answer.
#include <arpa/inet.h>
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/alloc_guard.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/robot_udp/wire.hpp"
#include "telemand/shm/clock.hpp"

namespace {

using namespace telemand::robot_udp;
using telemand::shm::monotonic_ns;
constexpr std::uint64_t kSession = 0x5E55;

/// The robot's side: answers HELLO and RECOVER on its own thread; STATEs when the test says.
class FakeRobot {
 public:
  FakeRobot() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("bind");
    socklen_t n = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &n);
    port_ = ntohs(a.sin_port);
    timeval tv{0, 20000};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    thread_ = std::thread([this] { loop(); });
  }
  ~FakeRobot() {
    run_ = false;
    thread_.join();
    ::close(fd_);
  }
  std::uint16_t port() const { return port_; }
  bool has_peer() const { return has_peer_.load(); }

  void send_state(std::uint64_t seq, std::uint32_t stopped, double q0, std::uint64_t session = kSession) {
    State s;
    s.seq = seq;
    s.counters.ticks = seq + 1;
    s.counters.taken = seq;
    s.counters.missed = 1;
    s.counters.longest_miss_run = 1;
    s.counters.success_rate = 0.5;
    s.counters.recent_success_rate = 0.25;
    s.stopped = stopped;
    if (stopped != 0) std::strcpy(s.reason, "communication_constraints_violation: 20 consecutive commands missed");
    s.presence = kHasArm | kHasFt | kHasGlove | kHasTracker | kHasProbe;
    s.arm.n_joints = 7;
    s.arm.q_rad[0] = q0;
    s.arm.stamp_ns = 1000 + seq;
    s.ft.seq = seq;
    s.ft.F_sensor[2] = -9.81;
    s.tracker.valid = 1;
    s.tracker.quat_common_hand[0] = 1.0;
    s.probe.F_human_common[0] = 3.0;
    std::uint8_t buf[kMaxDatagram];
    const std::size_t n = encode_state(Header{MsgType::kState, 0, session}, s, buf, sizeof buf);
    send_raw(buf, n);
  }
  void send_raw(const std::uint8_t* b, std::size_t n) {
    std::lock_guard<std::mutex> l(mu_);
    ::sendto(fd_, b, n, 0, reinterpret_cast<const sockaddr*>(&peer_), sizeof peer_);
  }
  std::vector<Command> commands() {
    std::lock_guard<std::mutex> l(mu_);
    return commands_;
  }
  std::atomic<int> hellos{0}, recovers{0};
  std::atomic<bool> answer_recover{true};

 private:
  void loop() {
    std::uint8_t buf[2048];
    while (run_) {
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &fl);
      if (n <= 0) continue;
      Header h;
      if (decode_header(buf, static_cast<std::size_t>(n), h) != DecodeError::kOk) continue;
      {
        std::lock_guard<std::mutex> l(mu_);
        peer_ = from;
      }
      has_peer_ = true;
      std::uint8_t out[256];
      if (h.type == MsgType::kHello) {
        Hello m;
        decode_hello(buf, static_cast<std::size_t>(n), m);
        HelloReply r;
        r.nonce = m.nonce;
        r.period_ns = 1'000'000;
        r.max_consecutive_misses = 20;
        r.presence = kHasArm | kHasFt | kHasGlove | kHasTracker | kHasProbe;
        r.n_joints = 7;
        std::strcpy(r.serial, "fake-robot-1");
        ++hellos;
        send_raw(out, encode_hello_reply(Header{MsgType::kHelloReply, 0, kSession}, r, out, sizeof out));
      } else if (h.type == MsgType::kCommand) {
        Command c;
        if (decode_command(buf, static_cast<std::size_t>(n), c) == DecodeError::kOk) {
          std::lock_guard<std::mutex> l(mu_);
          commands_.push_back(c);
        }
      } else if (h.type == MsgType::kRecover && answer_recover) {
        Recover m;
        decode_recover(buf, static_cast<std::size_t>(n), m);
        ++recovers;
        send_raw(out, encode_recover_reply(Header{MsgType::kRecoverReply, 0, kSession}, RecoverReply{m.request_id, 1},
                                           out, sizeof out));
      }
    }
  }
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::atomic<bool> run_{true};
  std::atomic<bool> has_peer_{false};
  std::mutex mu_;
  sockaddr_in peer_{};
  std::vector<Command> commands_;
  std::thread thread_;
};

class Plugin {
 public:
  Plugin() {
    handle_ = dlopen(TELEMAND_PLUGIN_DIR "/libtelemand_robot_udp.so", RTLD_NOW | RTLD_LOCAL);
    if (handle_ == nullptr) throw std::runtime_error(dlerror());
    api_ = reinterpret_cast<tm_backend_entry_fn>(dlsym(handle_, TM_BACKEND_ENTRY_SYMBOL))();
  }
  ~Plugin() {
    if (b_ != nullptr) api_->destroy(b_);
    dlclose(handle_);
  }
  Plugin(const Plugin&) = delete;
  Plugin& operator=(const Plugin&) = delete;
  tm_backend_config config(const std::string& yaml) {
    yaml_ = yaml;
    arm_ = tm_arm_desc{};
    arm_.name = "operator_left";
    arm_.side = "operator";
    arm_.n_joints = 7;
    arm_.slots = TM_SLOT_ALL;
    tm_backend_config c{};
    c.struct_size = sizeof c;
    c.arm_count = 1;
    c.arms = &arm_;
    c.backend_yaml = yaml_.c_str();
    c.config_dir = "/tmp";
    c.instance_name = "robot";
    return c;
  }
  std::string create(const std::string& yaml) {
    const tm_backend_config c = config(yaml);
    char err[512] = "";
    b_ = api_->create(&c, err, sizeof err);
    return b_ != nullptr ? "" : err;
  }
  std::string check(const std::string& yaml) {
    const tm_backend_config c = config(yaml);
    char err[512] = "";
    return api_->check_options(&c, err, sizeof err) == 0 ? "" : err;
  }
  const tm_backend_api& api() const { return *api_; }
  tm_backend* b() const { return b_; }
  std::string reason() const {
    char buf[TM_FAULT_REASON_MAX];
    const std::size_t n = api_->fault_reason(b_, 0, TM_SLOT_ARM, buf, sizeof buf);
    return std::string(buf, n);
  }
  /// wait_arm with a deadline far enough away for a loaded machine (the state is already sent or
  /// never comes: the outcome does not depend on the time it takes).
  tm_status wait(std::uint64_t budget_ns = 2'000'000'000ull) {
    std::uint64_t ready = 0;
    return api_->wait_arm(b_, 0, monotonic_ns() + budget_ns, &ready);
  }

 private:
  void* handle_ = nullptr;
  const tm_backend_api* api_ = nullptr;
  tm_backend* b_ = nullptr;
  std::string yaml_;
  tm_arm_desc arm_{};
};

std::string options(std::uint16_t port, int connect_ms = 2000) {
  return "{host: 127.0.0.1, base_port: " + std::to_string(port) + ", connect_timeout_ms: " + std::to_string(connect_ms) +
         ", recover_timeout_ms: 3000}";
}

TEST(RobotUdpBackend, OptionsAreCheckedWithKeyAndValue) {
  Plugin p;
  EXPECT_EQ(p.check("{host: 127.0.0.1, base_port: 47100}"), "");
  const std::string bad_host = p.check("{host: robot.local}");
  EXPECT_NE(bad_host.find("host"), std::string::npos) << bad_host;
  EXPECT_NE(bad_host.find("IPv4"), std::string::npos) << bad_host;
  EXPECT_NE(bad_host.find("robot.local"), std::string::npos) << bad_host;
  const std::string bad_port = p.check("{base_port: 70000}");
  EXPECT_NE(bad_port.find("base_port"), std::string::npos) << bad_port;
  const std::string bad_key = p.check("{hots: 127.0.0.1}");
  EXPECT_NE(bad_key.find("hots"), std::string::npos) << bad_key;
  const std::string bad_arm = p.check("{arms: [avatar_middle]}");
  EXPECT_NE(bad_arm.find("avatar_middle"), std::string::npos) << bad_arm;
}

TEST(RobotUdpBackend, NoRobotFailsCreateNamingHostAndPort) {
  // A port with nobody on it: bind one and close it again.
  std::uint16_t port = 0;
  {
    FakeRobot probe;
    port = probe.port();
  }
  Plugin p;
  const std::string err = p.create(options(port, 100));
  EXPECT_NE(err.find("127.0.0.1:" + std::to_string(port)), std::string::npos) << err;
  EXPECT_NE(err.find("operator_left"), std::string::npos) << err;
  EXPECT_NE(err.find("telemand-robot"), std::string::npos) << err;
}

TEST(RobotUdpBackend, WaitSendsTheQueuedCommandThenTakesTheNextState) {
  FakeRobot robot;
  Plugin p;
  ASSERT_EQ(p.create(options(robot.port())), "");
  ASSERT_EQ(p.api().clocks_cycle(p.b(), 0), 1);
  EXPECT_EQ(p.api().has_device(p.b(), 0, TM_SLOT_ARM), 1);
  EXPECT_EQ(p.api().has_device(p.b(), 0, TM_SLOT_HAND), 0);  // not in the robot's presence
  EXPECT_EQ(p.api().has_device(p.b(), 0, TM_SLOT_GLOVE), 1);
  tm_device_info info{};
  ASSERT_EQ(p.api().device_info(p.b(), 0, TM_SLOT_ARM, &info), 0);
  EXPECT_STREQ(info.vendor, "telemand");
  EXPECT_STREQ(info.model, "robot_udp arm");
  EXPECT_STREQ(info.serial, "fake-robot-1");
  // activate: HELLO again and the first state (sent once the robot knows its peer).
  std::thread first([&] {
    while (robot.hellos.load() < 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    robot.send_state(0, 0, 0.5);
  });
  char err[256] = "";
  ASSERT_EQ(p.api().activate(p.b(), err, sizeof err), 0) << err;
  first.join();
  tm_arm_state s{};
  ASSERT_EQ(p.api().read_arm(p.b(), 0, &s), TM_OK);
  EXPECT_EQ(s.q_rad[0], 0.5);
  EXPECT_EQ(s.n_joints, 7u);
  // Cycle: write (queued only: nothing sent yet), then wait sends it and takes state 1.
  tm_arm_command c{};
  c.n_joints = 7;
  c.tau_Nm[0] = 1.25;
  c.tau_Nm[6] = -2.5;
  ASSERT_EQ(p.api().write_arm(p.b(), 0, &c), TM_OK);
  tm_glove_command g{};
  g.brake[4] = 0.75;
  ASSERT_EQ(p.api().write_glove(p.b(), 0, &g), TM_OK);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(robot.commands().empty());
  robot.send_state(1, 0, 0.6);
  EXPECT_EQ(p.wait(), TM_OK);
  ASSERT_EQ(p.api().read_arm(p.b(), 0, &s), TM_OK);
  EXPECT_EQ(s.q_rad[0], 0.6);
  tm_ft_sample ft{};
  EXPECT_EQ(p.api().read_ft(p.b(), 0, &ft), TM_OK);
  EXPECT_EQ(ft.F_sensor[2], -9.81);
  tm_sim_probe probe{};
  EXPECT_EQ(p.api().read_probe(p.b(), 0, &probe), TM_OK);
  EXPECT_EQ(probe.F_human_common[0], 3.0);
  for (int i = 0; i < 1000 && robot.commands().empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const std::vector<Command> cmds = robot.commands();
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].seq, 0u);  // answers state 0, the state the cycle computed with
  EXPECT_EQ(cmds[0].presence, kHasArm | kHasGlove);
  EXPECT_EQ(cmds[0].n_joints, 7u);
  EXPECT_EQ(cmds[0].tau_Nm[0], 1.25);
  EXPECT_EQ(cmds[0].tau_Nm[6], -2.5);
  EXPECT_EQ(cmds[0].glove_brake[4], 0.75);
  // The realtime calls allocate nothing (wait_arm included: send, ppoll, recv and the decode).
  {
    robot.send_state(2, 0, 0.7);
    telemand::test::AllocGuard guard;
    std::uint64_t ready = 0;
    tm_status w = TM_DEGRADED;
    for (int i = 0; i < 100 && w != TM_OK; ++i) w = p.api().wait_arm(p.b(), 0, monotonic_ns() + 20'000'000ull, &ready);
    tm_arm_state a{};
    tm_hand_state hs{};
    tm_tracker_state ts{};
    char reason[TM_FAULT_REASON_MAX];
    p.api().read_arm(p.b(), 0, &a);
    p.api().read_ft(p.b(), 0, &ft);
    p.api().read_hand(p.b(), 0, &hs);
    p.api().read_tracker(p.b(), 0, &ts);
    p.api().read_probe(p.b(), 0, &probe);
    p.api().fault_reason(p.b(), 0, TM_SLOT_ARM, reason, sizeof reason);
    p.api().write_arm(p.b(), 0, &c);
    EXPECT_EQ(guard.allocations(), 0u);
    EXPECT_EQ(w, TM_OK);
    EXPECT_EQ(a.q_rad[0], 0.7);
  }
  // The next wait sends the guarded cycle's command; state 3 lost, 4 arrives with an older 1 (stale)
  // and garbage: the newest is kept, the gap counted.
  const std::uint8_t garbage[7] = {1, 2, 3, 4, 5, 6, 7};
  robot.send_raw(garbage, sizeof garbage);
  robot.send_state(4, 0, 0.9);
  robot.send_state(1, 0, 0.1);
  EXPECT_EQ(p.wait(), TM_OK);
  ASSERT_EQ(p.api().read_arm(p.b(), 0, &s), TM_OK);
  EXPECT_EQ(s.q_rad[0], 0.9);
  // Nothing new until the deadline: DEGRADED (a short budget: the outcome is the same however late).
  EXPECT_EQ(p.wait(5'000'000), TM_DEGRADED);
  tm_clock_stats st{};
  ASSERT_EQ(p.api().clock_stats(p.b(), 0, &st), 0);
  EXPECT_EQ(st.states, 4u);       // 0, 1, 2, 4
  EXPECT_EQ(st.states_lost, 1u);  // 3
  EXPECT_EQ(st.commands, 2u);
  EXPECT_EQ(st.device_ticks, 5u);  // the last state's counters (seq 4: ticks 5, taken 4)
  EXPECT_EQ(st.device_taken, 4u);
  EXPECT_EQ(st.success_rate, 0.5);
  EXPECT_EQ(st.recent_success_rate, 0.25);
  // A restarted robot (new session) starts again at seq 0: taken, not stale.
  robot.send_state(0, 0, 0.2, kSession + 1);
  EXPECT_EQ(p.wait(), TM_OK);
  ASSERT_EQ(p.api().read_arm(p.b(), 0, &s), TM_OK);
  EXPECT_EQ(s.q_rad[0], 0.2);
  // The ready time is the state's arrival on this host (the kernel's receive stamp, docs/
  // robot_udp.md), not when wait_arm took it: a state that waited 200 ms in the socket is taken
  // with a ready time before the wait began. (Receive-time stamping would give ready >= wait_from.)
  const std::uint64_t send_from = monotonic_ns();
  robot.send_state(1, 0, 0.3, kSession + 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const std::uint64_t wait_from = monotonic_ns();
  std::uint64_t ready = 0;
  ASSERT_EQ(p.api().wait_arm(p.b(), 0, wait_from + 2'000'000'000ull, &ready), TM_OK);
  EXPECT_LT(ready, wait_from);
  EXPECT_GE(ready + 1'000'000ull, send_from);  // 1 ms for the realtime clock's slew
  p.api().deactivate(p.b());
}

TEST(RobotUdpBackend, AStoppedRobotIsAFaultWithItsReasonUntilRecover) {
  FakeRobot robot;
  Plugin p;
  ASSERT_EQ(p.create(options(robot.port())), "");
  std::thread first([&] {
    while (robot.hellos.load() < 2) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    robot.send_state(0, 0, 0.0);
  });
  char err[256] = "";
  ASSERT_EQ(p.api().activate(p.b(), err, sizeof err), 0) << err;
  first.join();
  robot.send_state(1, 1, 0.0);
  EXPECT_EQ(p.wait(), TM_FAULT);
  tm_arm_state s{};
  EXPECT_EQ(p.api().read_arm(p.b(), 0, &s), TM_FAULT);
  EXPECT_EQ(p.reason(), "communication_constraints_violation: 20 consecutive commands missed");
  tm_clock_stats st{};
  p.api().clock_stats(p.b(), 0, &st);
  EXPECT_EQ(st.stopped, 1u);
  // recover() on the control thread while the arm thread (here: this loop) keeps waiting; the
  // fake robot replies and then sends unstopped states.
  std::atomic<int> rc{-1};
  std::string rerr(256, '\0');
  std::thread control([&] { rc = p.api().recover(p.b(), 0, TM_SLOT_ARM, rerr.data(), rerr.size()); });
  std::uint64_t seq = 2;
  while (rc.load() < 0) {
    robot.send_state(seq++, robot.recovers.load() > 0 ? 0u : 1u, 0.0);
    p.wait(20'000'000);
  }
  control.join();
  EXPECT_EQ(rc.load(), 0) << rerr.c_str();
  robot.send_state(seq++, 0, 0.3);
  EXPECT_EQ(p.wait(), TM_OK);
  EXPECT_EQ(p.api().read_arm(p.b(), 0, &s), TM_OK);
  EXPECT_EQ(s.q_rad[0], 0.3);
}

TEST(RobotUdpBackend, RecoverWithoutAReplyFailsNamingTheRobot) {
  FakeRobot robot;
  Plugin p;
  ASSERT_EQ(p.create("{host: 127.0.0.1, base_port: " + std::to_string(robot.port()) + ", recover_timeout_ms: 200}"),
            "");
  robot.answer_recover = false;
  char err[256] = "";
  EXPECT_EQ(p.api().recover(p.b(), 0, TM_SLOT_ARM, err, sizeof err), 1);
  EXPECT_NE(std::string(err).find("no RECOVER_REPLY from 127.0.0.1:" + std::to_string(robot.port())),
            std::string::npos)
      << err;
}

}  // namespace
