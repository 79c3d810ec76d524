// docs/shm.md is complete enough for an independent reader: tests/shm/shm_reader.py (stdlib
// Python, written from the document only) attaches to a segment made here and must print the
// records published here, and must recompute the layout fingerprint from the document's tables.
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "shm/ring_test_util.hpp"

namespace telemand::shm {
namespace {

struct ReaderRun {
  int exit_code = -1;
  std::vector<std::string> lines;
};

bool have_python() {
  return std::system("python3 -c 'import mmap, struct' >/dev/null 2>&1") == 0;
}

ReaderRun run_reader(const std::string& args) {
  const std::string cmd = std::string("python3 ") + TELEMAND_SOURCE_DIR + "/tests/shm/shm_reader.py " + args + " 2>&1";
  ReaderRun run;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return run;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) {
    std::string line(buf);
    if (!line.empty() && line.back() == '\n') line.pop_back();
    run.lines.push_back(line);
  }
  const int status = pclose(p);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

ArmSample known_sample(std::uint64_t i) {
  ArmSample s{};
  s.stamp_ns = 1'000'000'000 + i * 1'000'000;
  s.cycle = 100 + i;
  s.arm = static_cast<std::uint32_t>(ArmId::kAvatarLeft);
  s.state = static_cast<std::uint32_t>(ArmState::kTracking);
  s.n_joints = 7;
  s.q_rad[0] = 0.5 + static_cast<double>(i);
  s.tau_terms_Nm[kTermInit][7] = -1.25 * static_cast<double>(i);
  s.beta = 0.125 * static_cast<double>(i);
  s.p_common_goal[2] = 3.0 + 0.001 * static_cast<double>(i);
  s.F_feedback_hand[5] = -7.5 + static_cast<double>(i);
  s.overruns = 3 * i;
  return s;
}

std::string expected_line(std::uint64_t i) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "record cycle=%llu stamp_ns=%llu arm=avatar_left state=tracking n_joints=7 q_rad0=%.6f "
                "tau_terms_Nm67=%.6f beta=%.6f p_common_goal2=%.6f F_feedback_hand5=%.6f overruns=%llu",
                static_cast<unsigned long long>(100 + i),
                static_cast<unsigned long long>(1'000'000'000 + i * 1'000'000), 0.5 + static_cast<double>(i),
                -1.25 * static_cast<double>(i), 0.125 * static_cast<double>(i), 3.0 + 0.001 * static_cast<double>(i),
                -7.5 + static_cast<double>(i), static_cast<unsigned long long>(3 * i));
  return buf;
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(PythonReader, ReadsTheDaemonSegmentFromTheDocumentAlone) {
  if (!have_python()) GTEST_SKIP() << "python3 not available";
  const std::string inst = test::unique_instance("py");
  Segment seg = Segment::create(inst, daemon_ring_specs(true));
  seg.set_state(SegmentState::kRunning);
  seg.heartbeat(777);
  RingWriter<ArmSample> left(seg.ring(sample_ring_name(ArmId::kAvatarLeft)));
  RingWriter<ArmSample> right(seg.ring(sample_ring_name(ArmId::kAvatarRight)));
  for (std::uint64_t i = 0; i < 5; ++i) {
    left.publish(known_sample(i));
    right.publish(test::numbered_sample(i));  // decoys in the neighbouring ring
  }
  const ReaderRun run =
      run_reader("--instance " + inst + " --ring sample.avatar_left --doc " + TELEMAND_SOURCE_DIR + "/docs/shm.md");
  ASSERT_EQ(run.exit_code, 0) << (run.lines.empty() ? "" : run.lines.back());
  ASSERT_EQ(run.lines.size(), 8u);
  EXPECT_TRUE(
      contains(run.lines[0], "header magic=TELEMAND version=6 header_size=192 owner_pid=" + std::to_string(getpid()) +
                                 " ring_count=14 instance=" + inst + " state=1 heartbeat_ns=777 "))
      << run.lines[0];
  EXPECT_TRUE(contains(run.lines[0], "fingerprint_check=ok")) << run.lines[0];
  char hex[32];
  std::snprintf(hex, sizeof hex, "fingerprint=0x%016llx", static_cast<unsigned long long>(layout_fingerprint()));
  EXPECT_TRUE(contains(run.lines[0], hex)) << run.lines[0];
  EXPECT_EQ(run.lines[1],
            "ring name=sample.avatar_left capacity=4096 record_size=1520 stride=1536 flags=0 write_index=5 "
            "type_fingerprint_check=ok");
  for (std::uint64_t i = 0; i < 5; ++i) EXPECT_EQ(run.lines[2 + i], expected_line(i));
  EXPECT_EQ(run.lines[7], "summary read=5 lost=0");
}

TEST(PythonReader, FollowsTicketsAcrossTheWrap) {
  if (!have_python()) GTEST_SKIP() << "python3 not available";
  const std::string inst = test::unique_instance("pywrap");
  Segment seg = Segment::create(inst, {RingSpec::of<Event>(kEventsRing, 4, true), RingSpec::of<ArmSample>("s", 8)});
  RingWriter<ArmSample> w(seg.ring("s"));
  for (std::uint64_t i = 0; i < 21; ++i) w.publish(known_sample(i));
  const ReaderRun run = run_reader("--instance " + inst + " --ring s");
  ASSERT_EQ(run.exit_code, 0) << (run.lines.empty() ? "" : run.lines.back());
  ASSERT_EQ(run.lines.size(), 11u);
  EXPECT_TRUE(contains(run.lines[0], "fingerprint_check=skipped"));
  EXPECT_TRUE(contains(run.lines[1], "capacity=8 record_size=1520 stride=1536 flags=0 write_index=21"));
  for (std::uint64_t k = 0; k < 8; ++k) EXPECT_EQ(run.lines[2 + k], expected_line(13 + k));  // newest 8: 13..20
  EXPECT_EQ(run.lines[10], "summary read=8 lost=0");
}

TEST(PythonReader, ReportsMissingSegmentAndWrongRingType) {
  if (!have_python()) GTEST_SKIP() << "python3 not available";
  const std::string inst = test::unique_instance("pymiss");
  EXPECT_EQ(run_reader("--instance " + inst).exit_code, 2);
  Segment seg = Segment::create(inst, {RingSpec::of<SimProbe>(sim_ring_name(ArmId::kAvatarLeft), 4)});
  const ReaderRun run = run_reader("--instance " + inst + " --ring sim.avatar_left");
  EXPECT_EQ(run.exit_code, 4);
  EXPECT_EQ(run_reader("--instance " + inst + " --ring nope").exit_code, 4);
}

// The daemon's two Event rings, read from the document's Event table and merged by stamp_ns:
// replies (answers to requests) interleave with the events by time, each ring in its own order.
TEST(PythonReader, ReadsEventsAndRepliesMergedByTime) {
  if (!have_python()) GTEST_SKIP() << "python3 not available";
  const std::string inst = test::unique_instance("pyevents");
  Segment seg = Segment::create(inst, daemon_ring_specs(false));
  RingWriter<Event> events(seg.ring(kEventsRing));
  RingWriter<Event> replies(seg.ring(kRepliesRing));
  auto event = [](std::uint64_t stamp_ns, std::uint32_t arm, std::uint32_t code, std::uint32_t sev, const char* text) {
    Event e{};
    e.stamp_ns = stamp_ns;
    e.arm = arm;
    e.code = code;
    e.severity = sev;
    e.from_state = static_cast<std::uint32_t>(ArmState::kTracking);
    e.to_state = static_cast<std::uint32_t>(code == 1 ? ArmState::kStopped : ArmState::kTracking);
    std::snprintf(e.text, sizeof e.text, "%s", text);
    return e;
  };
  events.publish(event(1'000, 0xFFFFFFFFu, 10, 0, "running: clock lockstep"));
  events.publish(event(3'000, 2, 1, 2, "force 52 N > 50 N"));
  replies.publish(event(2'000, 0xFFFFFFFFu, 14, 0, "mode 'exo-noff' from pid 7: applied"));
  replies.publish(
      event(3'000, 0xFFFFFFFFu, 15, 1, "dropped 5 requests: 5 over the rate limit, 0 ring full; 5 since start"));
  const ReaderRun run =
      run_reader("--instance " + inst + " --ring events,replies --doc " + TELEMAND_SOURCE_DIR + "/docs/shm.md");
  ASSERT_EQ(run.exit_code, 0) << (run.lines.empty() ? "" : run.lines.back());
  ASSERT_EQ(run.lines.size(), 8u);
  EXPECT_TRUE(contains(run.lines[0], "fingerprint_check=ok")) << run.lines[0];
  EXPECT_EQ(run.lines[1],
            "ring name=events capacity=1024 record_size=128 stride=192 flags=1 write_index=2 "
            "type_fingerprint_check=ok");
  EXPECT_EQ(run.lines[2],
            "ring name=replies capacity=1024 record_size=128 stride=192 flags=1 write_index=2 "
            "type_fingerprint_check=ok");
  EXPECT_EQ(run.lines[3],
            "event stamp_ns=1000 arm=daemon severity=info code=10 from_state=tracking "
            "to_state=tracking text=running: clock lockstep");
  EXPECT_EQ(run.lines[4],
            "event stamp_ns=2000 arm=daemon severity=info code=14 from_state=tracking "
            "to_state=tracking text=mode 'exo-noff' from pid 7: applied");
  // Equal stamps: the ring named first (events) first.
  EXPECT_EQ(run.lines[5],
            "event stamp_ns=3000 arm=avatar_left severity=error code=1 from_state=tracking "
            "to_state=stopped text=force 52 N > 50 N");
  EXPECT_EQ(run.lines[6],
            "event stamp_ns=3000 arm=daemon severity=warning code=15 from_state=tracking "
            "to_state=tracking text=dropped 5 requests: 5 over the rate limit, 0 ring full; 5 since start");
  EXPECT_EQ(run.lines[7], "summary read=4 lost=0");
}

}  // namespace
}  // namespace telemand::shm
