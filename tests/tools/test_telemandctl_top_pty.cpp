// `telemandctl top` on a real terminal (a pseudo-terminal this test owns): it switches to the
// alternate screen, redraws every frame in place (cursor home, each line cleared to its end, the
// rest of the screen cleared; no frame scrolls the terminal), 't' toggles the torque-term table,
// 'q' quits with exit code 0 and the terminal gets back its screen, cursor and line discipline.
// While it runs, its mapping of the state segment is read-only (/proc/<pid>/maps). The segment is
// played by the test (owner, ArmSample rings at about 1 kHz), as in test_telemandctl.cpp.
// Waits are generous bounds on liveness, never measurements.
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ctl_test_support.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace {

namespace shm = telemand::shm;
using namespace ctltest;
using Clock = std::chrono::steady_clock;

std::uint64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

/// The test as the daemon: owns the segment, publishes one ArmSample per arm every millisecond.
class FakeDaemon {
 public:
  explicit FakeDaemon(const std::string& instance)
      : cleanup_(instance), seg_(shm::Segment::create(instance, shm::daemon_ring_specs(false))) {
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      samples_[i] = shm::RingWriter<shm::ArmSample>(seg_.ring(shm::sample_ring_name(static_cast<shm::ArmId>(i))));
    }
    seg_.set_state(shm::SegmentState::kRunning);
    seg_.heartbeat(now_ns());
    thread_ = std::thread([this] { run(); });
  }
  ~FakeDaemon() {
    stop_.store(true);
    thread_.join();
  }
  std::uint64_t cycles() const { return cycles_.load(); }

 private:
  void run() {
    auto next = Clock::now();
    for (std::uint64_t cycle = 0; !stop_.load(); ++cycle) {
      for (std::uint32_t a = 0; a < shm::kNumArms; ++a) {
        shm::ArmSample s{};
        s.stamp_ns = 1'000'000'000ull + cycle * 1'000'000ull;
        s.cycle = cycle;
        s.arm = a;
        s.state = static_cast<std::uint32_t>(shm::ArmState::kTracking);
        s.n_joints = 7;
        for (std::uint32_t j = 0; j < 7; ++j) s.alpha[j] = 1.0;
        s.beta = 1.0;
        s.quat_common_hand[0] = 1.0;
        s.quat_common_goal[0] = 1.0;
        samples_[a].publish(s);
      }
      cycles_.store(cycle + 1);
      seg_.heartbeat(now_ns());
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
    }
  }
  ShmCleanup cleanup_;
  shm::Segment seg_;
  shm::RingWriter<shm::ArmSample> samples_[shm::kNumArms];
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> cycles_{0};
  std::thread thread_;
};

/// telemandctl with stdin, stdout and stderr on the slave side of a pseudo-terminal; the test
/// reads the master side and keeps the slave open to look at its line discipline afterwards.
class PtyCtl {
 public:
  explicit PtyCtl(const std::vector<std::string>& args) {
    winsize ws{};
    ws.ws_row = 60;
    ws.ws_col = 160;
    if (::openpty(&master_, &slave_, nullptr, nullptr, &ws) != 0) throw std::runtime_error("openpty failed");
    // The kernel's default line discipline (canonical input, echo), but "\n" not turned into
    // "\r\n" on output, so the test sees the bytes top writes.
    termios t{};
    ::tcgetattr(slave_, &t);
    t.c_oflag &= ~static_cast<tcflag_t>(ONLCR);
    ::tcsetattr(slave_, TCSANOW, &t);
    ::tcgetattr(slave_, &initial_);
    std::vector<std::string> argv_s = {TELEMANDCTL_PATH};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::setsid();
      ::ioctl(slave_, TIOCSCTTY, 0);
      ::dup2(slave_, 0);
      ::dup2(slave_, 1);
      ::dup2(slave_, 2);
      ::close(master_);
      ::close(slave_);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }
  ~PtyCtl() {
    if (pid_ > 0 && !code_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(master_);
    ::close(slave_);
  }

  pid_t pid() const { return pid_; }
  const termios& initial() const { return initial_; }
  termios current() const {
    termios t{};
    ::tcgetattr(slave_, &t);
    return t;
  }
  void type(const std::string& keys) const { (void)!::write(master_, keys.data(), keys.size()); }
  const std::string& output() const { return out_; }

  /// Reads the terminal until `pred(output)` holds or timeout_s passes.
  template <class Pred>
  bool read_until(double timeout_s, Pred pred) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (!pred(out_)) {
      if (Clock::now() >= end) return false;
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 20) > 0 && (p.revents & POLLIN)) {
        char buf[8192];
        const ssize_t n = ::read(master_, buf, sizeof buf);
        if (n > 0) out_.append(buf, static_cast<std::size_t>(n));
      }
    }
    return true;
  }
  /// Exit code once the process has ended (reading the terminal meanwhile), nullopt on timeout.
  std::optional<int> wait(double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (!code_) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (Clock::now() >= end) return std::nullopt;
      (void)read_until(0.02, [](const std::string&) { return false; });
    }
    (void)read_until(0.1, [](const std::string&) { return false; });  // what it wrote last
    return code_;
  }

 private:
  int master_ = -1, slave_ = -1;
  pid_t pid_ = -1;
  termios initial_{};
  std::string out_;
  std::optional<int> code_;
};

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

// The cycle number top shows for an arm in one frame ("operator_left    tracking      cycle 1234").
std::optional<unsigned long long> shown_cycle(const std::string& frame, const std::string& arm) {
  const auto at = frame.find("\n" + arm + " ");
  if (at == std::string::npos) return std::nullopt;
  const auto c = frame.find("cycle ", at);
  if (c == std::string::npos) return std::nullopt;
  return std::strtoull(frame.c_str() + c + 6, nullptr, 10);
}

}  // namespace

TEST(TelemandctlTopTerminal, RedrawsInPlaceTogglesTermsAndQuitsOnQ) {
  const std::string inst = unique_instance("top_pty");
  FakeDaemon d(inst);
  while (d.cycles() < 10) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  PtyCtl ctl({"--instance", inst, "top"});

  // Frame = ESC[H, lines each ending in ESC[K, then ESC[J. Wait for three complete frames.
  const std::string kHome = "\x1b[H", kClearLine = "\x1b[K\n", kClearRest = "\x1b[J";
  ASSERT_TRUE(ctl.read_until(20.0, [&](const std::string& o) { return count(o, kClearRest) >= 3; })) << ctl.output();
  const std::string& o = ctl.output();
  EXPECT_EQ(o.rfind("\x1b[?1049h\x1b[?25l", 0), 0u) << "alternate screen and hidden cursor first";
  EXPECT_GE(count(o, kHome), 3u);
  // In place: every line of a frame ends by clearing to its end; no bare newline in a frame
  // (a terminal scroll would push the previous frame up instead of overwriting it).
  const auto first = o.find(kHome);
  const auto first_end = o.find(kClearRest, first);
  const std::string frame1 = o.substr(first + kHome.size(), first_end - first - kHome.size());
  EXPECT_EQ(count(frame1, "\n"), count(frame1, kClearLine)) << frame1;
  EXPECT_GE(count(frame1, kClearLine), 8u) << frame1;  // head + at least one line per arm
  EXPECT_NE(frame1.find("[q quits, t torque terms]"), std::string::npos) << frame1;
  // Frames differ: the arms' cycle counters advance from one redraw to the next.
  const auto second = o.find(kHome, first_end);
  const auto second_end = o.find(kClearRest, second);
  const std::string frame2 = o.substr(second, second_end - second);
  for (const char* arm : {"operator_left", "operator_right", "avatar_left", "avatar_right"}) {
    const auto c1 = shown_cycle("\n" + frame1, arm);
    const auto c2 = shown_cycle("\n" + frame2, arm);
    ASSERT_TRUE(c1 && c2) << arm << "\n" << frame1;
    EXPECT_GT(*c2, *c1) << arm;
  }

  // The inspector maps the state segment read-only (shared, no write permission).
  {
    std::ifstream maps("/proc/" + std::to_string(ctl.pid()) + "/maps");
    std::string line;
    std::string mapping;
    while (std::getline(maps, line)) {
      if (line.find("/dev/shm/telemand." + inst) != std::string::npos &&
          line.find("/dev/shm/telemand." + inst + ".req") == std::string::npos) {
        mapping = line;
      }
    }
    ASSERT_FALSE(mapping.empty()) << "no mapping of /dev/shm/telemand." << inst;
    EXPECT_EQ(mapping.substr(mapping.find(' ') + 1, 4), "r--s") << mapping;
  }

  // Raw input while it runs: no echo, no line buffering (a key acts without Enter).
  const termios raw = ctl.current();
  EXPECT_EQ(raw.c_lflag & (ICANON | ECHO), 0u);
  EXPECT_NE(raw.c_lflag & ISIG, 0u) << "Ctrl-C must still raise SIGINT";

  // 't': the per-joint torque-term table appears in a later frame.
  const std::size_t before_t = ctl.output().size();
  ctl.type("t");
  EXPECT_TRUE(ctl.read_until(20.0, [&](const std::string& out) {
    return out.find("\n  tau_cmd ", before_t) != std::string::npos;
  })) << ctl.output().substr(before_t);

  // 'q': exit 0; the terminal is handed back (cursor shown, alternate screen left, line
  // discipline as before).
  ctl.type("q");
  const auto code = ctl.wait(20.0);
  ASSERT_TRUE(code.has_value()) << "top did not quit on 'q'\n" << ctl.output().substr(ctl.output().size() - 2000);
  EXPECT_EQ(*code, 0) << ctl.output();
  const std::string& all = ctl.output();
  const std::string kRestore = "\x1b[?25h\x1b[?1049l";
  ASSERT_GE(all.size(), kRestore.size());
  EXPECT_NE(all.rfind(kRestore), std::string::npos);
  EXPECT_EQ(all.find(kClearRest, all.rfind(kRestore)), std::string::npos) << "a frame after the restore";
  const termios after = ctl.current();
  EXPECT_EQ(after.c_lflag & (ICANON | ECHO), ctl.initial().c_lflag & (ICANON | ECHO));
}

TEST(TelemandctlTopTerminal, CtrlCQuitsAsWellAndRestoresTheTerminal) {
  const std::string inst = unique_instance("top_pty_int");
  FakeDaemon d(inst);
  while (d.cycles() < 10) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  PtyCtl ctl({"--instance", inst, "top"});
  ASSERT_TRUE(ctl.read_until(20.0, [](const std::string& o) { return o.find("\x1b[J") != std::string::npos; }))
      << ctl.output();
  ctl.type("\x03");  // Ctrl-C through the line discipline: SIGINT to the foreground process
  const auto code = ctl.wait(20.0);
  ASSERT_TRUE(code.has_value()) << ctl.output();
  EXPECT_EQ(*code, 0) << ctl.output();
  EXPECT_NE(ctl.output().rfind("\x1b[?25h\x1b[?1049l"), std::string::npos);
  EXPECT_EQ(ctl.current().c_lflag & (ICANON | ECHO), ctl.initial().c_lflag & (ICANON | ECHO));
}
