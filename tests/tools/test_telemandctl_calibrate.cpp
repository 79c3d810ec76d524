// telemandctl calibrate ft <arm>: the test plays the daemon (segment, request channel, event
// ring) and answers the request the way docs/telemandctl.md describes: progress and result events
// (code 20) for the arm, a refusal (21), an old daemon's "not supported" (13); the command's
// output and exit code are checked against what was published.
#include <gtest/gtest.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "ctl_test_support.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace {

namespace shm = telemand::shm;
using namespace ctltest;

constexpr std::uint32_t kAvatarLeft = 2;
constexpr std::uint32_t kNoArm = 0xFFFFFFFFu;

std::uint64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

shm::Event event(std::uint32_t arm, std::uint32_t code, shm::EventSeverity sev, const std::string& text) {
  shm::Event e{};
  e.stamp_ns = now_ns();
  e.arm = arm;
  e.code = code;
  e.severity = static_cast<std::uint32_t>(sev);
  std::snprintf(e.text, sizeof e.text, "%s", text.c_str());
  return e;
}

/// A daemon whose request handler is `answer` (called on its own thread for every request), given
/// the events ring's writer, or with in_replies the replies ring's (where the daemon puts refusals).
class RespondingDaemon {
 public:
  using Answer = std::function<void(const shm::Request&, shm::RingWriter<shm::Event>&)>;
  RespondingDaemon(const std::string& instance, Answer answer, bool in_replies = false)
      : cleanup_(instance),
        seg_(shm::Segment::create(instance, shm::daemon_ring_specs(false))),
        channel_(shm::RequestChannel::create(instance)),
        events_(seg_.ring(in_replies ? shm::kRepliesRing : shm::kEventsRing)),
        answer_(std::move(answer)) {
    seg_.set_state(shm::SegmentState::kRunning);
    seg_.heartbeat(now_ns());
    thread_ = std::thread([this] { loop(); });
  }
  ~RespondingDaemon() {
    stop_.store(true);
    thread_.join();
  }
  std::vector<shm::Request> requests() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return requests_;
  }
  shm::RingWriter<shm::Event>& events() { return events_; }

 private:
  void loop() {
    while (!stop_.load()) {
      seg_.heartbeat(now_ns());
      shm::Request r{};
      while (channel_.try_pop(r)) {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          requests_.push_back(r);
        }
        answer_(r, events_);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  ShmCleanup cleanup_;
  shm::Segment seg_;
  shm::RequestChannel channel_;
  shm::RingWriter<shm::Event> events_;
  Answer answer_;
  mutable std::mutex mutex_;
  std::vector<shm::Request> requests_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace

TEST(TelemandctlCalibrate, PrintsTheArmsCalibrationEventsUntilTheResult) {
  const std::string inst = unique_instance("calib_ok");
  RespondingDaemon d(inst, [](const shm::Request& r, shm::RingWriter<shm::Event>& ev) {
    if (r.type != static_cast<std::uint32_t>(shm::RequestType::kCalibrateFt)) return;
    // Unrelated events in between are not part of the answer.
    ev.publish(event(kAvatarLeft, 1, shm::EventSeverity::kInfo, "tracking -> holding"));
    ev.publish(event(r.arm, 20, shm::EventSeverity::kInfo, "started: 12 poses"));
    ev.publish(event(3, 20, shm::EventSeverity::kInfo, "pose 1/12 (avatar_right, not ours)"));
    ev.publish(event(r.arm, 20, shm::EventSeverity::kInfo, "pose 12/12, 400 samples"));
    ev.publish(event(r.arm, 20, shm::EventSeverity::kInfo, "done: bias (1.20, -0.80, 2.50) N, mass 0.730 kg"));
    ev.publish(event(r.arm, 20, shm::EventSeverity::kInfo, "after the result: not printed"));
  });
  const RunResult r = run_ctl({"--instance", inst, "calibrate", "ft", "avatar_left", "--timeout", "20"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "sent 'calibrate ft avatar_left' to instance '" + inst + "'")) << r.out;
  EXPECT_TRUE(contains(r.out, "avatar_left     info     calibration          started: 12 poses")) << r.out;
  EXPECT_TRUE(contains(r.out, "pose 12/12, 400 samples")) << r.out;
  EXPECT_TRUE(contains(r.out, "done: bias (1.20, -0.80, 2.50) N, mass 0.730 kg")) << r.out;
  EXPECT_FALSE(contains(r.out, "not ours")) << r.out;
  EXPECT_FALSE(contains(r.out, "tracking -> holding")) << r.out;
  EXPECT_FALSE(contains(r.out, "after the result")) << r.out;
  const auto reqs = d.requests();
  ASSERT_EQ(reqs.size(), 1u);
  EXPECT_EQ(reqs[0].type, static_cast<std::uint32_t>(shm::RequestType::kCalibrateFt));
  EXPECT_EQ(reqs[0].arm, kAvatarLeft);
  EXPECT_STREQ(reqs[0].arg, "ft");
  EXPECT_EQ(reqs[0].sender_pid, static_cast<std::uint32_t>(r.pid));

  // --json: one object per event line, the fields of `events --json`.
  const RunResult j = run_ctl({"--instance", inst, "--json", "calibrate", "ft", "avatar_left", "--timeout", "20"});
  EXPECT_EQ(j.exit_code, 0) << j.err;
  std::vector<Json> lines;
  std::size_t start = 0;
  while (start < j.out.size()) {
    const std::size_t nl = j.out.find('\n', start);
    lines.push_back(parse_json(j.out.substr(start, nl - start)));
    start = nl + 1;
  }
  ASSERT_EQ(lines.size(), 3u) << j.out;
  EXPECT_EQ(lines[0]["code_name"].str, "calibration");
  EXPECT_EQ(lines[0]["arm"].str, "avatar_left");
  EXPECT_EQ(lines[2]["text"].str, "done: bias (1.20, -0.80, 2.50) N, mass 0.730 kg");
}

TEST(TelemandctlCalibrate, RefusalAndUnsupportedRequestExitFive) {
  const std::string inst = unique_instance("calib_refused");
  RespondingDaemon d(inst, [](const shm::Request& r, shm::RingWriter<shm::Event>& ev) {
    if (r.arm == kAvatarLeft) {
      ev.publish(event(r.arm, 21, shm::EventSeverity::kWarning, "refused: arm is tracking; hold it first"));
    } else {
      // What a daemon without calibration support answers (runtime.cpp handle_requests).
      ev.publish(
          event(kNoArm, 13, shm::EventSeverity::kWarning,
                "request 'calibrate ft' from pid " + std::to_string(r.sender_pid) + ": not supported by this version"));
    }
  });
  RunResult r = run_ctl({"--instance", inst, "calibrate", "ft", "avatar_left", "--timeout", "20"});
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_TRUE(contains(r.out, "calibration_failed   refused: arm is tracking; hold it first")) << r.out;
  EXPECT_TRUE(contains(r.err,
                       "telemandctl: calibrate ft avatar_left: the daemon refused or aborted the calibration: "
                       "refused: arm is tracking; hold it first"))
      << r.err;

  r = run_ctl({"--instance", inst, "calibrate", "ft", "operator_right", "--timeout", "20"});
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_TRUE(contains(r.out, "request_rejected")) << r.out;
  EXPECT_TRUE(contains(r.err, "not supported by this version")) << r.err;
}

// The daemon answers a refused request in its replies ring (docs/shm.md "Rings of the daemon").
TEST(TelemandctlCalibrate, RefusalInTheRepliesRingExitsFive) {
  const std::string inst = unique_instance("calib_reply");
  RespondingDaemon d(
      inst,
      [](const shm::Request& r, shm::RingWriter<shm::Event>& replies) {
        replies.publish(event(r.arm, 21, shm::EventSeverity::kWarning,
                              "refused: operator arms carry the operator's hand (calibration.ft.allow_operator_arms)"));
      },
      /*in_replies=*/true);
  const RunResult r = run_ctl({"--instance", inst, "calibrate", "ft", "operator_left", "--timeout", "20"});
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_TRUE(contains(r.out, "operator_left   warning  calibration_failed   refused: operator arms carry")) << r.out;
  EXPECT_TRUE(contains(r.err, "the daemon refused or aborted the calibration: refused: operator arms")) << r.err;
}

TEST(TelemandctlCalibrate, NoAnswerTimesOutAndUsageErrors) {
  const std::string inst = unique_instance("calib_silent");
  RespondingDaemon d(inst, [](const shm::Request&, shm::RingWriter<shm::Event>& ev) {
    // Someone else's rejected request is not our answer.
    ev.publish(event(kNoArm, 13, shm::EventSeverity::kWarning, "request 'mode x' from pid 1: not supported"));
  });
  RunResult r = run_ctl({"--instance", inst, "calibrate", "ft", "avatar_left", "--timeout", "0.5"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "calibrate ft avatar_left: no result within 0.5 s (--timeout)")) << r.err;
  for (const std::vector<std::string>& args : {std::vector<std::string>{"calibrate"},
                                               {"calibrate", "torque", "avatar_left"},
                                               {"calibrate", "ft"},
                                               {"calibrate", "ft", "elbow"},
                                               {"calibrate", "ft", "avatar_left", "--timeout", "soon"}}) {
    std::vector<std::string> full = {"--instance", inst};
    full.insert(full.end(), args.begin(), args.end());
    r = run_ctl(full);
    EXPECT_EQ(r.exit_code, 2) << r.err;
  }
  const std::string none = unique_instance("calib_none");
  ShmCleanup cleanup(none);
  r = run_ctl({"--instance", none, "calibrate", "ft", "avatar_left"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_TRUE(contains(r.err, "no telemand instance '" + none + "' is running")) << r.err;
}
