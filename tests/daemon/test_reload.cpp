// Hot reload (daemon/include/telemand/daemon/reload.hpp) without a running daemon: key
// classification, the diff, accepted / rejected / needs-restart outcomes with their events, the
// merge that keeps restart-class values, per-joint checks against the running models, and the
// triggers: inotify on the directory (in-place write, rename over the file, debounce of a burst),
// queued requests.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/reload.hpp"
#include "telemand/shm/events.hpp"

using namespace telemand;
using namespace telemand::daemon;
namespace fs = std::filesystem;

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A copy of the shipped configuration in a temporary directory beside links to its urdf/ and
// scenarios/, edited by the tests through replace().
class ReloadTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = "/tmp/telemand_test_reload_" + std::to_string(getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/urdf", dir_ + "/urdf");
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios", dir_ + "/scenarios");
    file_ = dir_ + "/telemand.yaml";
    original_ = slurp(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml");
    write(original_);
    start_ = load_config(file_);
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      if (arm_selected(start_, i)) models_[i] = load_arm_model(start_, start_.arms[i]);
    }
  }
  void TearDown() override {
    reloader_.reset();
    fs::remove_all(dir_);
  }

  void write(const std::string& text) { std::ofstream(file_, std::ios::trunc) << text; }
  static std::string replace(std::string text, const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return text;
  }

  Reloader& reloader() {
    if (!reloader_) {
      Reloader::Setup s;
      s.running = start_;
      for (std::uint32_t i = 0; i < shm::kNumArms; ++i) s.models[i] = models_[i].get();
      s.log = [this](const char* level, const std::string& m) {
        std::lock_guard<std::mutex> l(mutex_);
        log_ += std::string(level) + ": " + m + "\n";
      };
      s.event = [this](std::uint32_t code, shm::EventSeverity severity, const std::string& text) {
        std::lock_guard<std::mutex> l(mutex_);
        events_.emplace_back(code, text);
        severities_.push_back(severity);
      };
      s.apply = [this](const DaemonConfig& next, std::uint64_t generation) {
        std::lock_guard<std::mutex> l(mutex_);
        applied_.emplace_back(next, generation);
      };
      reloader_ = std::make_unique<Reloader>(s);
    }
    return *reloader_;
  }
  std::size_t applied_count() {
    std::lock_guard<std::mutex> l(mutex_);
    return applied_.size();
  }
  bool wait_for_reloads(std::uint64_t n, double timeout_s = 10.0) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    auto total = [&] {
      return reloader().count(ReloadOutcome::Result::kAccepted) + reloader().count(ReloadOutcome::Result::kUnchanged) +
             reloader().count(ReloadOutcome::Result::kRejected);
    };
    while (total() < n && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return total() >= n;
  }

  std::string dir_, file_, original_;
  DaemonConfig start_;
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models_;
  std::unique_ptr<Reloader> reloader_;
  std::mutex mutex_;
  std::string log_;
  std::vector<std::pair<std::uint32_t, std::string>> events_;
  std::vector<shm::EventSeverity> severities_;
  std::vector<std::pair<DaemonConfig, std::uint64_t>> applied_;
};

// The shipped file with operator.feedback_gain 2.0 -> 1.5 (a hot key), and the point where a save
// of it is cut in two: before avatar_right's ft_calibration. The first part alone is a valid
// configuration in which avatar_right's F/T biases and q_null fall back to their defaults (0 and
// q_initial): exactly what a half-written file did to a running daemon.
struct TwoPartFile {
  std::string whole, first, second;
  explicit TwoPartFile(const std::string& original) {
    whole = original;
    const auto gain = whole.find("feedback_gain: 2.0");
    whole.replace(gain, 18, "feedback_gain: 1.5");
    const auto cut = whole.rfind("    ft_calibration:");
    first = whole.substr(0, cut);
    second = whole.substr(cut);
  }
};

// Every parameter set handed to the arms is the whole file's: gain 1.5 and avatar_right's biases
// as the file gives them (config/telemand.yaml: [1.2, -0.8, 2.5] N, [0.04, -0.03, 0.015] Nm).
void expect_only_whole_sets(const std::vector<std::pair<DaemonConfig, std::uint64_t>>& applied) {
  for (const auto& [cfg, generation] : applied) {
    EXPECT_DOUBLE_EQ(cfg.operator_params.feedback_gain, 1.5) << "set " << generation;
    const rt::FtCalibration& ft = cfg.arms[3].ft;
    EXPECT_DOUBLE_EQ(ft.bias_force_N.x(), 1.2) << "set " << generation << " has avatar_right's half-written biases";
    EXPECT_DOUBLE_EQ(ft.bias_force_N.y(), -0.8) << "set " << generation;
    EXPECT_DOUBLE_EQ(ft.bias_force_N.z(), 2.5) << "set " << generation;
    EXPECT_DOUBLE_EQ(ft.bias_torque_Nm.z(), 0.015) << "set " << generation;
  }
}

}  // namespace

TEST(ReloadKeys, Classification) {
  for (const char* k : {"operator.feedback_gain", "operator.null_stiffness_Nm_rad", "avatar.stiffness", "avatar.damping",
                        "avatar.command_timeout_ms", "avatar.safety.force_N", "avatar.safety.enabled",
                        "operator.limit_avoidance.t_p_deg", "operator.predictive_model.ik.max_iterations",
                        "operator.predictive_model.limit_avoidance.gamma_p_Nm_rad", "operator.predictive_model.map_lambda",
                        "arms.avatar_left.q_null", "arms.operator_right.dtau_max_Nm_s",
                        "arms.avatar_right.ft_calibration.bias_force_N", "reload.ramp_s", "reload.debounce_ms"}) {
    EXPECT_EQ(classify_key(k), KeyClass::kHot) << k;
  }
  for (const char* k : {"instance", "clock", "role", "seed", "scenario", "loop_scenario", "duration_s", "speed_factor",
                        "realtime.period_us", "realtime.sim.priority", "backend.plugin", "backend.options",
                        "arms.avatar_left.urdf", "arms.avatar_left.tip_link", "arms.avatar_left.q_initial",
                        "arms.avatar_left.rt.priority", "arms.avatar_left.hand_xyz", "operator.limit_avoidance.enabled",
                        "operator.predictive_model.enabled", "operator.predictive_model.velocity_cutoff_hz",
                        "operator.observer.window_length", "operator.observer.v_max", "operator.force_difference.enabled",
                        "operator.force_difference.cutoff_hz", "avatar.safety.filter_hz", "emulation.command_delay_ms",
                        "link.deadline_ms", "hands.avatar_left.type", "calibration.ft.poses", "reload.watch",
                        "unknown.future.key"}) {
    EXPECT_EQ(classify_key(k), KeyClass::kRestart) << k;
  }
}

TEST(ReloadKeys, ChangedKeysIncludeAddedAndRemoved) {
  KeyTable a{{"x", {"1", ""}}, {"y", {"2", ""}}, {"z", {"3", ""}}};
  KeyTable b{{"x", {"1", ""}}, {"y", {"5", ""}}, {"w", {"0", ""}}};
  EXPECT_EQ(changed_keys(a, b), (std::vector<std::string>{"w", "y", "z"}));
  EXPECT_TRUE(changed_keys(a, a).empty());
}

TEST(ReloadKeys, ShortErrorDropsTheDirectory) {
  EXPECT_EQ(short_error("/etc/telemand/telemand.yaml:3:4: clock: bad", "/etc/telemand/telemand.yaml"),
            "telemand.yaml:3:4: clock: bad");
}

TEST_F(ReloadTest, UnchangedFileIsNoChange) {
  const ReloadOutcome o = reloader().reload("test");
  EXPECT_EQ(o.result, ReloadOutcome::Result::kUnchanged) << o.error;
  EXPECT_EQ(applied_count(), 0u);
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].first, shm::kEventReloadAccepted);
}

TEST_F(ReloadTest, HotKeysAppliedWithTheirNames) {
  std::string t = replace(original_, "feedback_gain: 2.0", "feedback_gain: 1.5");
  t = replace(t, "stiffness: [1000, 1000, 1000, 60, 60, 60]", "stiffness: [1200, 1000, 1000, 60, 60, 60]");
  t = replace(t, "avatar:\n", "reload: {ramp_s: 0.5}\navatar:\n");
  write(t);
  const ReloadOutcome o = reloader().reload("test");
  ASSERT_EQ(o.result, ReloadOutcome::Result::kAccepted) << o.error;
  EXPECT_EQ(o.applied, (std::vector<std::string>{"avatar.stiffness", "operator.feedback_gain", "reload.ramp_s"}));
  EXPECT_TRUE(o.needs_restart.empty());
  EXPECT_EQ(o.generation, 1u);
  EXPECT_DOUBLE_EQ(o.ramp_s, 0.5);
  ASSERT_EQ(applied_count(), 1u);
  EXPECT_DOUBLE_EQ(applied_[0].first.operator_params.feedback_gain, 1.5);
  EXPECT_DOUBLE_EQ(applied_[0].first.avatar_params.stiffness(0, 0), 1200.0);
  EXPECT_DOUBLE_EQ(applied_[0].first.avatar_params.stiffness(1, 1), 1000.0);
  EXPECT_EQ(applied_[0].second, 1u);
  EXPECT_DOUBLE_EQ(reloader().running().operator_params.feedback_gain, 1.5);
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].first, shm::kEventReloadAccepted);
  EXPECT_EQ(events_[0].second, "set 1: 3 keys: avatar.stiffness, operator.feedback_gain, reload.ramp_s");
  EXPECT_NE(log_.find("accepted: parameter set 1, ramping over 0.5 s"), std::string::npos) << log_;
  // The same file again: nothing more to apply.
  EXPECT_EQ(reloader().reload("again").result, ReloadOutcome::Result::kUnchanged);
}

TEST_F(ReloadTest, RestartKeysReportedAndNotApplied) {
  std::string t = replace(original_, "seed: 1", "seed: 7");
  t = replace(t, "instance: default", "instance: other");
  t = replace(t, "period_us: 1000", "period_us: 500");
  t = replace(t, "feedback_gain: 2.0", "feedback_gain: 1.0");
  write(t);
  const ReloadOutcome o = reloader().reload("test");
  ASSERT_EQ(o.result, ReloadOutcome::Result::kAccepted) << o.error;
  EXPECT_EQ(o.applied, (std::vector<std::string>{"operator.feedback_gain"}));
  // The arms' deadline phases default to fractions of the period: their effective values change too.
  EXPECT_EQ(o.needs_restart,
            (std::vector<std::string>{"arms.avatar_left.rt.phase_us", "arms.avatar_right.rt.phase_us",
                                      "arms.operator_left.rt.phase_us", "arms.operator_right.rt.phase_us", "instance",
                                      "realtime.period_us", "seed"}));
  ASSERT_EQ(applied_count(), 1u);
  const DaemonConfig& merged = applied_[0].first;
  EXPECT_EQ(merged.instance, "default");
  EXPECT_EQ(merged.seed, 1u);
  EXPECT_EQ(merged.period_ns, 1'000'000u);
  EXPECT_DOUBLE_EQ(merged.operator_params.feedback_gain, 1.0);
  ASSERT_EQ(events_.size(), 2u);
  EXPECT_EQ(events_[1].first, shm::kEventReloadNeedsRestart);
  EXPECT_EQ(events_[1].second.rfind("needs restart, not applied: arms.avatar_left.rt.phase_us, ", 0), 0u) << events_[1].second;
  // Still differing from what runs: reported again by the next reload, nothing applied.
  const ReloadOutcome again = reloader().reload("again");
  EXPECT_EQ(again.result, ReloadOutcome::Result::kUnchanged);
  EXPECT_EQ(again.needs_restart.size(), 7u);
  EXPECT_EQ(applied_count(), 1u);
}

TEST_F(ReloadTest, RejectedFileChangesNothing) {
  write(replace(original_, "damping: [80, 80, 80, 4, 4, 4]", "damping: [80, 80, 80, -4, 4, 4]"));
  const ReloadOutcome o = reloader().reload("test");
  EXPECT_EQ(o.result, ReloadOutcome::Result::kRejected);
  EXPECT_NE(o.error.find(file_ + ":"), std::string::npos) << o.error;
  EXPECT_NE(o.error.find("avatar.damping: expected a positive-definite matrix"), std::string::npos) << o.error;
  EXPECT_EQ(applied_count(), 0u);
  EXPECT_EQ(reloader().generation(), 0u);
  EXPECT_EQ(changed_keys(reloader().running().keys, start_.keys).size(), 0u);
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].first, shm::kEventReloadRejected);
  EXPECT_TRUE(std::regex_search(events_[0].second, std::regex(R"(^rejected: telemand\.yaml:\d+:\d+: avatar\.damping)")))
      << events_[0].second;
  EXPECT_LE(events_[0].second.size() + 1, sizeof(shm::Event::text) + 200);  // truncated by the ring, not here
  EXPECT_NE(log_.find("rejected, still running on parameter set 0"), std::string::npos) << log_;
  // Fixed: accepted.
  write(replace(original_, "feedback_gain: 2.0", "feedback_gain: 2.5"));
  EXPECT_EQ(reloader().reload("fixed").result, ReloadOutcome::Result::kAccepted);
}

TEST_F(ReloadTest, PerJointArraysCheckedAgainstTheRunningModel) {
  const std::string q = "q_null: [1.142086, -0.511067, 0.077323, -2.700917, -2.293203, 1.828640, 2.321242]";
  write(replace(original_, q, "q_null: [1.142086, -0.511067, 0.077323, -2.700917, -2.293203, 1.828640]"));
  const ReloadOutcome o = reloader().reload("test");
  ASSERT_EQ(o.result, ReloadOutcome::Result::kRejected);
  EXPECT_TRUE(std::regex_search(o.error, std::regex(R"(telemand\.yaml:\d+:\d+: arms\.avatar_left\.q_null: expected 7 values)")))
      << o.error;
  write(replace(original_, q, "q_null: [1.142086, -0.511067, 0.077323, -0.01, -2.293203, 1.828640, 2.321242]"));
  const ReloadOutcome beyond = reloader().reload("test");
  ASSERT_EQ(beyond.result, ReloadOutcome::Result::kRejected);
  EXPECT_NE(beyond.error.find("arms.avatar_left.q_null[3]: expected a joint position within the limits"), std::string::npos)
      << beyond.error;
  write(replace(original_, q, "q_null: [1.142086, -0.511067, 0.077323, -2.5, -2.293203, 1.828640, 2.321242]"));
  const ReloadOutcome ok = reloader().reload("test");
  ASSERT_EQ(ok.result, ReloadOutcome::Result::kAccepted) << ok.error;
  EXPECT_EQ(ok.applied, (std::vector<std::string>{"arms.avatar_left.q_null"}));
  EXPECT_DOUBLE_EQ(applied_[0].first.arms[2].q_null_rad[3], -2.5);
}

TEST_F(ReloadTest, AnArmWithANewModelWaitsForTheRestartEntirely) {
  // avatar_right's chain ends elsewhere (a model change): its new q_null waits with it; the other
  // arms' hot keys apply.
  std::string t = replace(original_, "    tip_link: right_palm\n    ft_link: right_ft_sensor\n    hand_xyz: [0, 0, 0]\n    hand_rpy: [0, 0, 0]\n    q_initial: [-1.703111",
                          "    tip_link: right_palm\n    ft_link: right_ft_sensor\n    hand_xyz: [0, 0, 0.01]\n    hand_rpy: [0, 0, 0]\n    q_initial: [-1.703111");
  t = replace(t, "q_null: [-1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355]",
              "q_null: [-1.703111, -0.590478, 0.428922, -2.5, 2.411194, 1.614012, -0.588355]");
  t = replace(t, "q_null: [1.142086, -0.511067, 0.077323, -2.700917, -2.293203, 1.828640, 2.321242]",
              "q_null: [1.142086, -0.511067, 0.077323, -2.5, -2.293203, 1.828640, 2.321242]");
  write(t);
  const ReloadOutcome o = reloader().reload("test");
  ASSERT_EQ(o.result, ReloadOutcome::Result::kAccepted) << o.error;
  EXPECT_EQ(o.applied, (std::vector<std::string>{"arms.avatar_left.q_null"}));
  EXPECT_EQ(o.needs_restart, (std::vector<std::string>{"arms.avatar_right.hand_xyz", "arms.avatar_right.q_null"}));
  EXPECT_DOUBLE_EQ(applied_[0].first.arms[3].q_null_rad[3], -2.762773);
  EXPECT_DOUBLE_EQ(applied_[0].first.arms[3].model.hand_xyz.z(), 0.0);
}

// The watcher (reload.debounce_ms: 500 ms by default). Waits poll generously; nothing asserts a
// wall-clock deadline.
TEST_F(ReloadTest, WatcherSeesAnInPlaceWrite) {
  reloader().start(nullptr);
  write(replace(original_, "feedback_gain: 2.0", "feedback_gain: 1.1"));  // truncate + write, as `echo >`
  ASSERT_TRUE(wait_for_reloads(1));
  EXPECT_DOUBLE_EQ(reloader().running().operator_params.feedback_gain, 1.1);
  reloader().stop();
  EXPECT_NE(log_.find("reload (file change) accepted"), std::string::npos) << log_;
}

TEST_F(ReloadTest, WatcherSeesAFileRenamedOverTheConfig) {
  reloader().start(nullptr);
  // vim's default and most "safe save" editors: write a new file, rename it over the old one.
  std::ofstream(dir_ + "/.telemand.yaml.swp") << replace(original_, "feedback_gain: 2.0", "feedback_gain: 1.2");
  fs::rename(dir_ + "/.telemand.yaml.swp", file_);
  ASSERT_TRUE(wait_for_reloads(1));
  EXPECT_DOUBLE_EQ(reloader().running().operator_params.feedback_gain, 1.2);
  // And again: the watch is on the directory, so the replaced inode does not matter.
  std::ofstream(dir_ + "/.telemand.yaml.swp") << replace(original_, "feedback_gain: 2.0", "feedback_gain: 1.3");
  fs::rename(dir_ + "/.telemand.yaml.swp", file_);
  ASSERT_TRUE(wait_for_reloads(2));
  EXPECT_DOUBLE_EQ(reloader().running().operator_params.feedback_gain, 1.3);
}

TEST_F(ReloadTest, WatcherIgnoresOtherFilesOfTheDirectory) {
  reloader().start(nullptr);
  std::ofstream(dir_ + "/notes.txt") << "x";
  std::ofstream(dir_ + "/telemand.yaml.bak") << "x";
  EXPECT_FALSE(wait_for_reloads(1, 0.5));
}

TEST_F(ReloadTest, WatcherDebouncesABurstOfWrites) {
  reloader().start(nullptr);
  // 20 writes 2 ms apart: one reload after the quiet time (two if the writer is descheduled for
  // longer than the debounce), with the last content.
  for (int i = 0; i < 20; ++i) {
    write(replace(original_, "feedback_gain: 2.0", "feedback_gain: 1." + std::to_string(30 + i)));
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(wait_for_reloads(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_LE(applied_count(), 2u);
  EXPECT_DOUBLE_EQ(reloader().running().operator_params.feedback_gain, 1.49);
}

TEST_F(ReloadTest, RequestsRunOnTheWatcherThread) {
  write(replace(original_, "feedback_gain: 2.0", "feedback_gain: 1.7"));
  Reloader& r = reloader();
  r.start(nullptr);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the write above predates the watch
  r.request("request from pid 1");
  ASSERT_TRUE(wait_for_reloads(1));
  r.stop();
  EXPECT_DOUBLE_EQ(r.running().operator_params.feedback_gain, 1.7);
  EXPECT_NE(log_.find("reload (request from pid 1) accepted"), std::string::npos) << log_;
}

// A writer that keeps the file open between two writes 200 ms apart: the first half is in the
// file, valid YAML, for 200 ms, far longer than a quiet time of 100 ms.
TEST_F(ReloadTest, WatcherWaitsForTheWriterToCloseTheFile) {
  const TwoPartFile file(original_);
  reloader().start(nullptr);
  {
    std::ofstream f(file_, std::ios::trunc);
    f << file.first;
    f.flush();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    f << file.second;
  }
  ASSERT_TRUE(wait_for_reloads(1));
  // Room for a second (late) reload to show up before the sets are judged.
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(start_.reload.debounce_ms) + 300));
  reloader().stop();
  std::lock_guard<std::mutex> l(mutex_);
  EXPECT_EQ(applied_.size(), 1u) << log_;
  expect_only_whole_sets(applied_);
  EXPECT_EQ(log_.find("gone from"), std::string::npos) << log_;
}

// The same with a quiet time far shorter than the pause: only the close counts.
TEST_F(ReloadTest, WatcherWaitsForTheCloseWhateverTheQuietTime) {
  original_ += "\nreload:\n  debounce_ms: 10\n";
  write(original_);
  start_ = load_config(file_);
  ASSERT_DOUBLE_EQ(start_.reload.debounce_ms, 10.0);
  const TwoPartFile file(original_);
  reloader().start(nullptr);
  {
    std::ofstream f(file_, std::ios::trunc);
    f << file.first;
    f.flush();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    f << file.second;
  }
  ASSERT_TRUE(wait_for_reloads(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  reloader().stop();
  std::lock_guard<std::mutex> l(mutex_);
  EXPECT_EQ(applied_.size(), 1u) << log_;
  expect_only_whole_sets(applied_);
}

// A save in two steps, each closing the file, 200 ms apart (write, then append): read once,
// whole, because the default quiet time (500 ms) outlasts the pause. If this process was held up
// for longer than the quiet time between the two steps the watcher rightly read the first one;
// the test cannot judge that run and says so.
TEST_F(ReloadTest, WatcherReadsATwoStepSaveOnceWhole) {
  ASSERT_DOUBLE_EQ(start_.reload.debounce_ms, 500.0);  // the default (docs/config.md)
  const TwoPartFile file(original_);
  reloader().start(nullptr);
  std::ofstream(file_, std::ios::trunc) << file.first;
  const auto first_closed = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::ofstream(file_, std::ios::app) << file.second;
  const auto gap_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - first_closed).count();
  ASSERT_TRUE(wait_for_reloads(1));
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  reloader().stop();
  if (gap_ms >= start_.reload.debounce_ms) GTEST_SKIP() << "the two steps were " << gap_ms << " ms apart";
  std::lock_guard<std::mutex> l(mutex_);
  EXPECT_EQ(applied_.size(), 1u) << log_;
  expect_only_whole_sets(applied_);
}

TEST_F(ReloadTest, KeysThatVanishedFromTheFileAreNamed) {
  const TwoPartFile file(original_);
  // The first part alone (a save cut short, or lines deleted): avatar_right's ft_calibration
  // (two keys) and q_null are gone (q_null's default is q_initial, the value the file gave).
  write(file.first);
  const ReloadOutcome o = reloader().reload("test");
  ASSERT_EQ(o.result, ReloadOutcome::Result::kAccepted) << o.error;
  EXPECT_EQ(o.vanished, (std::vector<std::string>{"arms.avatar_right.ft_calibration.bias_force_N",
                                                  "arms.avatar_right.ft_calibration.bias_torque_Nm",
                                                  "arms.avatar_right.q_null"}));
  // Applied: what changed, the gain and both biases, plus mass_kg and com_m, which the key table
  // holds only while the file has an ft_calibration map (a key leaving the table is a change).
  EXPECT_EQ(o.applied, (std::vector<std::string>{"arms.avatar_right.ft_calibration.bias_force_N",
                                                 "arms.avatar_right.ft_calibration.bias_torque_Nm",
                                                 "arms.avatar_right.ft_calibration.com_m",
                                                 "arms.avatar_right.ft_calibration.mass_kg", "operator.feedback_gain"}));
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].first, shm::kEventReloadAccepted);
  EXPECT_EQ(severities_[0], shm::EventSeverity::kWarning);
  // 31 + 45 characters and " +2 more": the second name (47) would not fit in 95.
  EXPECT_EQ(events_[0].second, "set 1: 5 keys; gone from file: arms.avatar_right.ft_calibration.bias_force_N +2 more");
  EXPECT_LE(events_[0].second.size(), sizeof(shm::Event::text) - 1);
  EXPECT_NE(log_.find("warning: reload (test): 3 keys gone from telemand.yaml, their defaults apply (restart-class "
                      "ones at the next start): arms.avatar_right.ft_calibration.bias_force_N, "
                      "arms.avatar_right.ft_calibration.bias_torque_Nm, arms.avatar_right.q_null"),
            std::string::npos)
      << log_;

  // Read again: nothing vanished since the last file.
  const ReloadOutcome again = reloader().reload("test");
  EXPECT_EQ(again.result, ReloadOutcome::Result::kUnchanged);
  EXPECT_TRUE(again.vanished.empty());
  ASSERT_EQ(events_.size(), 2u);
  EXPECT_EQ(severities_[1], shm::EventSeverity::kInfo);

  // A rejected file leaves the comparison where it was: the keys it lacks are not "gone".
  write(replace(file.first, "feedback_gain: 1.5", "feedback_gain: lots"));
  EXPECT_EQ(reloader().reload("test").result, ReloadOutcome::Result::kRejected);
  write(file.first);
  EXPECT_TRUE(reloader().reload("test").vanished.empty());

  // The whole file back: its keys return, none vanished; the usual event.
  write(file.whole);
  const ReloadOutcome whole = reloader().reload("test");
  ASSERT_EQ(whole.result, ReloadOutcome::Result::kAccepted) << whole.error;
  EXPECT_TRUE(whole.vanished.empty());
  EXPECT_EQ(events_.back().second.rfind("set 2: 4 keys: arms.avatar_right.ft_calibration.bias_force_N, ", 0), 0u)
      << events_.back().second;
  EXPECT_EQ(severities_.back(), shm::EventSeverity::kInfo);

  // An unchanged outcome names vanished keys too: a line equal to its default deleted.
  write(replace(file.whole, "  feedback_gain: 1.5", "  feedback_gain: 2.0"));
  ASSERT_EQ(reloader().reload("test").result, ReloadOutcome::Result::kAccepted);
  std::string without_gain = replace(file.whole, "  feedback_gain: 1.5", "");
  write(without_gain);
  const ReloadOutcome unchanged = reloader().reload("test");
  EXPECT_EQ(unchanged.result, ReloadOutcome::Result::kUnchanged);
  EXPECT_EQ(unchanged.vanished, (std::vector<std::string>{"operator.feedback_gain"}));
  EXPECT_EQ(events_.back().second, "set 3 unchanged; gone from file: operator.feedback_gain");
}
