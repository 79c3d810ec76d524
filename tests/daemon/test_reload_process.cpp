// Hot reload of the telemand process as a user drives it: an editor renaming a new file over the
// configuration and one writing it in place (inotify on the directory), SIGHUP, and a
// `telemandctl reload` request through the request segment. Each outcome shows in the event ring
// (codes 30/31, 32 for keys that need a restart) and the log; a rejected file leaves the daemon
// running on its last good set (its arms keep cycling); the daemon exits 0 on SIGTERM afterwards.
// Also the permissions of the daemon's two segments: state 0640 (read-only for the group),
// requests 0660 (group-writable). Runs the daemon in lockstep paced at real time; no root needed.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;
namespace fs = std::filesystem;

namespace {

const std::string kExe = TELEMAND_EXE;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stderr);
    (void)f;
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kExe.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(kExe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

class ReloadProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = "/tmp/telemand_test_reload_process_" + std::to_string(getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/urdf", dir_ + "/urdf");
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios", dir_ + "/scenarios");
    file_ = dir_ + "/telemand.yaml";
    instance_ = "test_reload_proc_" + std::to_string(getpid());
    base_ = slurp(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml");
    base_ = replace(base_, "instance: default", "instance: " + instance_);
    base_ = replace(base_, "clock: realtime", "clock: lockstep");  // paced, below
    base_ = replace(base_, "duration_s: 0", "duration_s: 60\nspeed_factor: 1");
    std::ofstream(file_) << base_;
  }
  void TearDown() override {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    fs::remove_all(dir_);
  }

  // The next reload outcome event (30 or 31) within timeout_s, with its text. A "needs restart"
  // event (32) seen on the way is kept in needs_restart_.
  std::optional<shm::Event> next_outcome(double timeout_s = 10.0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    shm::Event e{};
    while (std::chrono::steady_clock::now() < end) {
      while (events_->try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
        if (e.code == shm::kEventReloadNeedsRestart) needs_restart_ = e;
        if (e.code == shm::kEventReloadAccepted || e.code == shm::kEventReloadRejected) return e;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return std::nullopt;
  }
  // The newest cycle published by an arm (its sample ring).
  std::uint64_t cycle_of(std::uint32_t arm) {
    shm::RingReader<shm::ArmSample> r(segment_->ring(shm::sample_ring_name(static_cast<shm::ArmId>(arm))));
    shm::ArmSample s{};
    return r.read_latest(s) ? s.cycle : 0;
  }
  // The "needs restart" event (32) published right after an outcome, within timeout_s.
  std::optional<shm::Event> needs_restart(double timeout_s = 2.0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    shm::Event e{};
    while (!needs_restart_ && std::chrono::steady_clock::now() < end) {
      while (events_->try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
        if (e.code == shm::kEventReloadNeedsRestart) needs_restart_ = e;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    auto out = needs_restart_;
    needs_restart_.reset();
    return out;
  }

  std::string dir_, file_, instance_, base_;
  pid_t pid_ = -1;
  std::optional<shm::Segment> segment_;
  std::optional<shm::RingReader<shm::Event>> events_;
  std::optional<shm::Event> needs_restart_;
};

}  // namespace

TEST_F(ReloadProcess, FileRenameInPlaceWriteSighupAndRequest) {
  const std::string log = dir_ + "/telemand.log";
  pid_ = spawn({"--config", file_}, log);
  // Attach once the daemon runs (state 1).
  for (int i = 0; i < 1500 && !segment_; ++i) {  // up to 30 s on a loaded machine
    try {
      shm::Segment s = shm::Segment::attach(instance_);
      if (s.header().state.load() == 1) segment_.emplace(std::move(s));
    } catch (const std::exception&) {
    }
    if (!segment_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(segment_) << slurp(log);
  events_.emplace(segment_->ring(shm::kEventsRing));
  // State read-only for the group, requests group-writable (the daemon creates both).
  struct stat st {};
  ASSERT_EQ(::stat(("/dev/shm/telemand." + instance_).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
  ASSERT_EQ(::stat(("/dev/shm/telemand." + instance_ + ".req").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0660u);

  // 1. Rename a new file over the configuration (vim, most "safe save" editors).
  std::ofstream(dir_ + "/.telemand.yaml.new") << replace(base_, "feedback_gain: 2.0", "feedback_gain: 1.5");
  fs::rename(dir_ + "/.telemand.yaml.new", file_);
  auto e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_EQ(e->code, shm::kEventReloadAccepted);
  EXPECT_STREQ(e->text, "set 1: 1 keys: operator.feedback_gain");

  // 2. A bad file written in place: rejected, the daemon keeps set 1.
  std::ofstream(file_, std::ios::trunc) << replace(base_, "init_duration_s: 3.0", "init_duration_s: .nan");
  e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_EQ(e->code, shm::kEventReloadRejected);
  EXPECT_EQ(std::string(e->text).rfind("rejected: telemand.yaml:", 0), 0u) << e->text;
  EXPECT_NE(std::string(e->text).find("avatar.init_duration_s: expected a finite number"), std::string::npos)
      << e->text;

  EXPECT_FALSE(needs_restart(0.2)) << "a rejected file reports nothing else";
  // Still running: every arm's cycle counter advances after the rejection.
  {
    std::uint64_t before[shm::kNumArms];
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) before[i] = cycle_of(i);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) EXPECT_GT(cycle_of(i), before[i]) << i;
  }

  // 3. Fixed in place: set 2.
  std::ofstream(file_, std::ios::trunc) << replace(base_, "feedback_gain: 2.0", "feedback_gain: 1.2");
  e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_STREQ(e->text, "set 2: 1 keys: operator.feedback_gain");

  // 3b. A hot key and a restart-only key together: the hot one applied (set 3), the other
  // reported as needing a restart and not applied.
  std::ofstream(file_, std::ios::trunc) << replace(replace(base_, "feedback_gain: 2.0", "feedback_gain: 1.1"),
                                                   "seed: 1", "seed: 7");
  e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_STREQ(e->text, "set 3: 1 keys: operator.feedback_gain");
  const auto restart = needs_restart();
  ASSERT_TRUE(restart) << slurp(log);
  EXPECT_STREQ(restart->text, "needs restart, not applied: seed");
  // Back to the file of set 2 (feedback_gain 1.2): set 4; seed 1 is the running value again.
  std::ofstream(file_, std::ios::trunc) << replace(base_, "feedback_gain: 2.0", "feedback_gain: 1.2");
  e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_STREQ(e->text, "set 4: 1 keys: operator.feedback_gain");
  EXPECT_FALSE(needs_restart(0.2));

  // 4. SIGHUP: the same path as a request; nothing changed.
  ASSERT_EQ(kill(pid_, SIGHUP), 0);
  e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_EQ(e->code, shm::kEventReloadAccepted);
  EXPECT_EQ(std::string(e->text).rfind("set 4 unchanged (SIGHUP", 0), 0u) << e->text;

  // 5. `telemandctl reload`: a kReload request in the request segment.
  {
    shm::RequestChannel channel = shm::RequestChannel::attach(instance_);
    shm::Request r{};
    r.type = static_cast<std::uint32_t>(shm::RequestType::kReload);
    r.arm = 0xFFFFFFFFu;
    r.sender_pid = static_cast<std::uint32_t>(getpid());
    r.id = (std::uint64_t{r.sender_pid} << 32) | 1u;
    ASSERT_TRUE(channel.send(r));
  }
  e = next_outcome();
  ASSERT_TRUE(e) << slurp(log);
  EXPECT_EQ(std::string(e->text), "set 4 unchanged (telemandctl reload (pid " + std::to_string(getpid()) + "))");

  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(log);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("reload (file change) accepted: parameter set 1, ramping over 1 s: operator.feedback_gain"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("rejected, still running on parameter set 1: " + file_ + ":"), std::string::npos) << text;
  EXPECT_NE(text.find("reload (SIGHUP (pid"), std::string::npos) << text;
  EXPECT_NE(text.find("needs restart, not applied: seed"), std::string::npos) << text;
}
