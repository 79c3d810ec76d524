// telemandctl against a segment this test creates and fills with known records: it runs the
// built binary and checks its output against the published values (worked out here, never
// taken from telemandctl's own code).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ctl_test_support.hpp"
#include "telemand/shm/layout.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace {

namespace shm = telemand::shm;
using namespace ctltest;

constexpr const char* kArmNames[shm::kNumArms] = {"operator_left", "operator_right", "avatar_left", "avatar_right"};

std::uint64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

/// Deterministic sample of arm `arm` at cycle `cycle`: every field differs per arm, joint and term.
shm::ArmSample make_sample(std::uint32_t arm, std::uint64_t cycle) {
  shm::ArmSample s{};
  s.stamp_ns = 1'000'000'000ull + cycle * 1'000'000ull;
  s.cycle = cycle;
  s.arm = arm;
  s.state = static_cast<std::uint32_t>(shm::ArmState::kTracking);
  s.n_joints = 7;
  s.flags = 1;
  const double c = static_cast<double>(cycle);
  for (std::uint32_t j = 0; j < shm::kMaxJoints; ++j) {
    const double jd = static_cast<double>(j);
    s.q_rad[j] = 0.5 + 0.001 * c + 0.1 * jd + static_cast<double>(arm);
    s.dq_rad_s[j] = -0.5 * jd + 1e-6 * c;
    s.tau_Nm[j] = 0.25 * jd - static_cast<double>(arm);
    for (std::uint32_t t = 0; t < shm::kNumTorqueTerms; ++t) {
      s.tau_terms_Nm[t][j] = 10.0 * static_cast<double>(t) + jd + 1e-3 * c;
    }
    s.alpha[j] = 1.0 - 0.01 * jd;
    s.d_pos_rad[j] = 0.2 + 0.01 * jd;
    s.d_vel_rad_s[j] = 0.7 - 0.01 * jd;
  }
  s.beta = 0.75;
  const double y = arm % 2 == 0 ? 0.2 : -0.2;
  const double hand[3] = {0.4, y, 1.1};
  for (int k = 0; k < 3; ++k) s.p_common_hand[k] = hand[k];
  // goal - hand = (3, 4, 0) mm: tracking error 5 mm (3-4-5 triangle)
  s.p_common_goal[0] = 0.4 + 0.003;
  s.p_common_goal[1] = y + 0.004;
  s.p_common_goal[2] = 1.1;
  s.quat_common_hand[0] = 1.0;
  s.quat_common_goal[0] = 0.5;
  s.quat_common_goal[1] = 0.5;
  s.quat_common_goal[2] = 0.5;
  s.quat_common_goal[3] = 0.5;
  const double F[6] = {1.0, 2.0, 2.0, 0.1, 0.2, 0.3};       // |f| = 3 N
  const double Ffb[6] = {0.0, 3.0, 4.0, -0.1, -0.2, -0.3};  // |f| = 5 N
  for (int k = 0; k < 6; ++k) {
    s.F_hand[k] = F[k];
    s.F_feedback_hand[k] = Ffb[k];
  }
  s.wake_latency_ns = 10'000 + cycle % 100;
  s.compute_ns = 20'000 + arm;
  s.overruns = cycle / 1000;
  return s;
}

shm::Event make_event(std::uint32_t arm, shm::EventSeverity severity, std::uint32_t code, shm::ArmState from,
                      shm::ArmState to, const std::string& text, std::uint64_t stamp_ns) {
  shm::Event e{};
  e.stamp_ns = stamp_ns;
  e.arm = arm;
  e.severity = static_cast<std::uint32_t>(severity);
  e.code = code;
  e.from_state = static_cast<std::uint32_t>(from);
  e.to_state = static_cast<std::uint32_t>(to);
  std::snprintf(e.text, sizeof e.text, "%s", text.c_str());
  return e;
}

/// The daemon's rings plus its "status" ring (DaemonStatus, capacity 16), which the daemon
/// appends itself; added here only when daemon_ring_specs() does not already list it.
std::vector<shm::RingSpec> specs_with_status(bool with_sim) {
  std::vector<shm::RingSpec> specs = shm::daemon_ring_specs(with_sim);
  for (const auto& s : specs) {
    if (s.name == shm::kStatusRing) return specs;
  }
  specs.push_back(shm::RingSpec::of<shm::DaemonStatus>(shm::kStatusRing, 16));
  return specs;
}

std::vector<shm::RingSpec> specs_without(const std::vector<shm::RingSpec>& in, const std::string& name) {
  std::vector<shm::RingSpec> out;
  for (const auto& s : in) {
    if (s.name != name) out.push_back(s);
  }
  return out;
}

/// The test plays the daemon: owner of the segment, with writers for its rings.
struct FakeDaemon {
  ShmCleanup cleanup;  // declared first: unlinks last, also if the test fails
  shm::Segment seg;
  shm::RingWriter<shm::ArmSample> samples[shm::kNumArms];
  shm::RingWriter<shm::Event> events;
  std::optional<shm::RingWriter<shm::DaemonStatus>> status;

  explicit FakeDaemon(const std::string& instance, const std::vector<shm::RingSpec>& specs)
      : cleanup(instance), seg(shm::Segment::create(instance, specs)) {
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      samples[i] = shm::RingWriter<shm::ArmSample>(seg.ring(shm::sample_ring_name(static_cast<shm::ArmId>(i))));
    }
    events = shm::RingWriter<shm::Event>(seg.ring(shm::kEventsRing));
    for (const auto& e : seg.directory()) {
      if (std::string(e.name) == "status") status.emplace(seg.ring("status"));
    }
    seg.set_state(shm::SegmentState::kRunning);
    seg.heartbeat(now_ns());
  }
  explicit FakeDaemon(const std::string& instance) : FakeDaemon(instance, specs_with_status(true)) {}
};

/// Publishes make_sample() for every arm at about 1 kHz (contiguous cycles from 0) and beats.
class Publisher {
 public:
  explicit Publisher(FakeDaemon& d) : d_(d), thread_([this] { run(); }) {}
  ~Publisher() { stop(); }
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  std::uint64_t cycles() const { return cycles_.load(); }
  void wait_for_cycles(std::uint64_t n) const {
    while (cycles() < n) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

 private:
  void run() {
    auto next = std::chrono::steady_clock::now();
    for (std::uint64_t cycle = 0; !stop_.load(); ++cycle) {
      for (std::uint32_t a = 0; a < shm::kNumArms; ++a) d_.samples[a].publish(make_sample(a, cycle));
      cycles_.store(cycle + 1);
      d_.seg.heartbeat(now_ns());
      next += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(next);
    }
  }
  FakeDaemon& d_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> cycles_{0};
  std::thread thread_;
};

shm::DaemonStatus make_status() {
  shm::DaemonStatus d{};
  d.stamp_ns = 5'000'000'000ull;
  d.clock_mode = 1;  // lockstep
  d.role = 0;        // both
  d.sim_time_ns = 12'345'000'000ull;
  d.wall_time_ns = 24'690'000'000ull;
  d.real_time_factor = 0.5;
  d.arm_mask = 0xF;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    shm::ArmThreadStatus& a = d.arms[i];
    a.state = static_cast<std::uint32_t>(shm::ArmState::kTracking);
    a.sched_fifo = i == 3 ? 0 : 1;
    a.priority = i == 3 ? 0 : static_cast<std::int32_t>(80 + i);
    a.cpu = i == 3 ? -1 : static_cast<std::int32_t>(i);
    a.cycles = 5000 + i;
    a.overruns = i;
    a.wake_p50_ns = 12'300 + 1000 * i;
    a.wake_p99_ns = 45'600 + 1000 * i;
    a.wake_max_ns = 100'200 + 1000 * i;
    a.compute_p50_ns = 30'100 + 100 * i;
    a.compute_p99_ns = 60'200 + 100 * i;
    a.compute_max_ns = 90'300 + 100 * i;
    // Stage k (wait, read, control, write, publish): p50 (k+1) us, p99 10 (k+1) us, max 100 (k+1) us,
    // each + 0.1 i us; 7 + i deadline misses.
    a.deadline_misses = 7 + i;
    for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
      a.stage_p50_ns[k] = 1'000 * (k + 1) + 100 * i;
      a.stage_p99_ns[k] = 10'000 * (k + 1) + 100 * i;
      a.stage_max_ns[k] = 100'000 * (k + 1) + 100 * i;
    }
  }
  std::snprintf(d.config_path, sizeof d.config_path, "%s", "/etc/telemand/test.yaml");
  std::snprintf(d.scenario, sizeof d.scenario, "%s", "peg \"hole\" \\ test");
  return d;
}

std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

/// The documented ArmSample CSV header (docs/telemandctl.md), built independently of the tool.
std::vector<std::string> expected_sample_header() {
  std::vector<std::string> h = {"ring", "stamp_ns", "cycle", "arm", "state", "n_joints", "flags"};
  auto indexed = [&](const std::string& stem, int n) {
    for (int i = 0; i < n; ++i) h.push_back(stem + "_" + std::to_string(i));
  };
  auto named = [&](const std::string& stem, std::initializer_list<const char*> suffixes) {
    for (const char* s : suffixes) h.push_back(stem + "_" + s);
  };
  indexed("q_rad", 8);
  indexed("dq_rad_s", 8);
  indexed("tau_Nm", 8);
  // One stem per TorqueTerm, in index order (records.hpp); tau_diff is term 7 where it exists.
  constexpr const char* kTermStems[] = {"tau_cmd",  "tau_feedback", "tau_limit_op", "tau_limit_avatar",
                                        "tau_null", "tau_coriolis", "tau_init",     "tau_diff"};
  static_assert(shm::kNumTorqueTerms <= std::size(kTermStems));
  for (std::uint32_t t = 0; t < shm::kNumTorqueTerms; ++t) indexed(kTermStems[t], 8);
  indexed("alpha", 8);
  h.push_back("beta");
  indexed("d_pos_rad", 8);
  indexed("d_vel_rad_s", 8);
  named("p_common_hand", {"x", "y", "z"});
  named("quat_common_hand", {"w", "x", "y", "z"});
  named("p_common_goal", {"x", "y", "z"});
  named("quat_common_goal", {"w", "x", "y", "z"});
  named("F_hand", {"fx", "fy", "fz", "tx", "ty", "tz"});
  named("F_feedback_hand", {"fx", "fy", "fz", "tx", "ty", "tz"});
  h.push_back("wake_latency_ns");
  h.push_back("compute_ns");
  h.push_back("overruns");
  // Fields the record gained after these columns were documented follow, in the order of the
  // layout table, by the documented naming rule (docs/telemandctl.md "CSV columns").
  static const std::set<std::string> documented = {"stamp_ns",
                                                   "cycle",
                                                   "arm",
                                                   "state",
                                                   "n_joints",
                                                   "flags",
                                                   "q_rad",
                                                   "dq_rad_s",
                                                   "tau_Nm",
                                                   "tau_terms_Nm",
                                                   "alpha",
                                                   "beta",
                                                   "d_pos_rad",
                                                   "d_vel_rad_s",
                                                   "p_common_hand",
                                                   "quat_common_hand",
                                                   "p_common_goal",
                                                   "quat_common_goal",
                                                   "F_hand",
                                                   "F_feedback_hand",
                                                   "wake_latency_ns",
                                                   "compute_ns",
                                                   "overruns"};
  const shm::RecordLayout* layout = shm::find_layout("ArmSample");
  for (const shm::FieldInfo& f : layout->fields) {
    const std::string name = f.name;
    if (documented.count(name) != 0 || name.rfind("reserved", 0) == 0) continue;
    if (f.count == 1) {
      h.push_back(name);
    } else if (f.elem != shm::ElemType::kF64) {
      indexed(name, static_cast<int>(f.count));
    } else if (f.count == 3) {
      named(name, {"x", "y", "z"});
    } else if (f.count == 6 && name.rfind("F_", 0) == 0) {
      named(name, {"fx", "fy", "fz", "tx", "ty", "tz"});
    } else if (f.count == 4 && name.rfind("quat", 0) == 0) {
      named(name, {"w", "x", "y", "z"});
    } else {
      indexed(name, static_cast<int>(f.count));
    }
  }
  return h;
}

std::string temp_path(const std::string& tag) {
  return "/tmp/telemandctl_test_" + std::to_string(::getpid()) + "_" + tag;
}

bool file_exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

void wait_for_file(const std::string& path) {
  for (int i = 0; i < 2000 && !file_exists(path); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(file_exists(path)) << path << " never appeared";
}

/// Parses "recorded N records (...), lost M" from record's stderr.
void parse_summary(const std::string& err, std::uint64_t& recorded, std::uint64_t& lost) {
  const auto r = err.find("recorded ");
  const auto l = err.find("), lost ");
  ASSERT_NE(r, std::string::npos) << err;
  ASSERT_NE(l, std::string::npos) << err;
  recorded = std::stoull(err.substr(r + 9));
  lost = std::stoull(err.substr(l + 8));
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlErrors, NoDaemonExitsThreeWithMessage) {
  const std::string inst = unique_instance("none");
  ShmCleanup cleanup(inst);
  for (const char* cmd : {"status", "top", "events", "rings"}) {
    const RunResult r = run_ctl({"--instance", inst, cmd});
    EXPECT_EQ(r.exit_code, 3) << cmd;
    EXPECT_TRUE(contains(
        r.err, "telemandctl: no telemand instance '" + inst + "' is running (no /dev/shm/telemand." + inst + ")"))
        << r.err;
  }
}

TEST(TelemandctlErrors, StaleSegmentIsReportedWithThePidOfTheDeadOwner) {
  const std::string inst = unique_instance("stale");
  ShmCleanup cleanup(inst);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Dies without unmapping or unlinking, like a killed daemon; leaves one event behind.
    try {
      shm::Segment seg = shm::Segment::create(inst, shm::daemon_ring_specs(false));
      shm::RingWriter<shm::Event> ev(seg.ring("events"));
      ev.publish(make_event(2, shm::EventSeverity::kError, 9, shm::ArmState::kTracking, shm::ArmState::kFault,
                            "last words", 77));
      seg.heartbeat(now_ns());
      ::_exit(0);
    } catch (...) {
      ::_exit(1);
    }
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);  // reaped: kill(pid, 0) now fails
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  const std::string stale = "daemon pid " + std::to_string(child) + " is not running (stale segment";
  const RunResult st = run_ctl({"--instance", inst, "status"});
  EXPECT_EQ(st.exit_code, 3);
  EXPECT_TRUE(contains(st.err, stale)) << st.err;
  const RunResult rec = run_ctl({"--instance", inst, "record", "--duration", "1", "--out", temp_path("stale.csv")});
  EXPECT_EQ(rec.exit_code, 3);
  EXPECT_TRUE(contains(rec.err, stale)) << rec.err;
  EXPECT_FALSE(file_exists(temp_path("stale.csv")));
  // Post mortem: the dead daemon's events are still printed, then the stale segment is reported.
  const RunResult ev = run_ctl({"--instance", inst, "events"});
  EXPECT_EQ(ev.exit_code, 3);
  EXPECT_TRUE(contains(ev.out, "last words")) << ev.out;
  EXPECT_TRUE(contains(ev.out, "tracking -> fault")) << ev.out;
  EXPECT_TRUE(contains(ev.err, stale)) << ev.err;
}

// docs/shm.md "Liveness": a killed daemon stays a zombie until its parent reaps it, kill(pid, 0)
// succeeds on it and its header still says running; telemandctl reads /proc/<pid>/stat and
// reports it not running with the stale-segment message and exit 3.
TEST(TelemandctlErrors, ZombieOwnerIsReportedNotRunning) {
  const std::string inst = unique_instance("zombie");
  ShmCleanup cleanup(inst);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      shm::Segment seg = shm::Segment::create(inst, specs_with_status(false));
      seg.set_state(shm::SegmentState::kRunning);
      seg.heartbeat(now_ns());
      ::_exit(0);  // no destructor: the segment stays, its header says running
    } catch (...) {
      ::_exit(1);
    }
  }
  siginfo_t info{};
  // WNOWAIT: the child has exited but stays unreaped, a zombie, while telemandctl runs.
  ASSERT_EQ(::waitid(P_PID, static_cast<id_t>(child), &info, WEXITED | WNOWAIT), 0);
  ASSERT_EQ(info.si_code, CLD_EXITED);
  ASSERT_EQ(info.si_status, 0);
  ASSERT_EQ(::kill(child, 0), 0) << "kill(pid, 0) succeeds on a zombie";

  const std::string not_running = "telemandctl: daemon pid " + std::to_string(child) +
                                  " is not running (stale segment /dev/shm/telemand." + inst + ")";
  const RunResult st = run_ctl({"--instance", inst, "status"});
  EXPECT_EQ(st.exit_code, 3);
  EXPECT_TRUE(contains(st.err, not_running)) << st.err;
  EXPECT_EQ(st.out, "");
  const RunResult js = run_ctl({"--instance", inst, "--json", "status"});
  EXPECT_EQ(js.exit_code, 3);
  EXPECT_TRUE(contains(js.err, not_running)) << js.err;

  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
}

TEST(TelemandctlErrors, LayoutVersionAndFingerprintMismatchExitFour) {
  const std::string inst = unique_instance("version");
  FakeDaemon d(inst);
  d.seg.header().layout_version = shm::kLayoutVersion + 41;
  RunResult r = run_ctl({"--instance", inst, "status"});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_TRUE(contains(r.err, "telemandctl: segment of instance '" + inst + "' has layout version " +
                                  std::to_string(shm::kLayoutVersion + 41) + ", this telemandctl understands " +
                                  std::to_string(shm::kLayoutVersion) + "; use the telemandctl of that telemand build"))
      << r.err;

  d.seg.header().layout_version = shm::kLayoutVersion;
  const std::uint64_t foreign = shm::layout_fingerprint() ^ 0x5a5a;
  d.seg.header().layout_fingerprint = foreign;
  r = run_ctl({"--instance", inst, "record", "--duration", "0", "--out", "-"});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_TRUE(contains(r.err, "telemandctl: segment of instance '" + inst + "' has layout fingerprint " +
                                  hex64(foreign) + ", this telemandctl understands " +
                                  hex64(shm::layout_fingerprint()) + "; use the telemandctl of that telemand build"))
      << r.err;
}

/// A segment file written byte by byte from the documented header layout (docs/shm.md
/// "Segment header": magic at 0, layout_version u32 at 8), as another telemand build, a foreign
/// program or a daemon killed while starting would leave it. No process owns it.
void write_segment_file(const std::string& instance, const std::string& magic, std::uint32_t version,
                        std::size_t size = 4096) {
  std::string bytes(size, '\0');
  bytes.replace(0, magic.size(), magic);
  for (int b = 0; b < 4; ++b) bytes[8 + b] = static_cast<char>((version >> (8 * b)) & 0xFF);  // little-endian
  std::ofstream("/dev/shm/telemand." + instance, std::ios::binary) << bytes;
}

TEST(TelemandctlErrors, SegmentFileOfAnotherVersionOrProgramIsRefusedClearly) {
  const std::string inst = unique_instance("file");
  ShmCleanup cleanup(inst);
  write_segment_file(inst, "TELEMAND", 7);
  for (const char* cmd : {"status", "events", "rings", "top", "reload"}) {
    const RunResult r = run_ctl({"--instance", inst, cmd});
    EXPECT_EQ(r.exit_code, 4) << cmd << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "telemandctl: segment of instance '" + inst +
                                    "' has layout version 7, this "
                                    "telemandctl understands " +
                                    std::to_string(shm::kLayoutVersion) +
                                    "; use the telemandctl of that telemand build"))
        << cmd << ": " << r.err;
  }
  const RunResult rec = run_ctl({"--instance", inst, "record", "--duration", "1", "--out", temp_path("v7.csv")});
  EXPECT_EQ(rec.exit_code, 4) << rec.err;
  EXPECT_FALSE(file_exists(temp_path("v7.csv")));

  write_segment_file(inst, "NOTOURS!", shm::kLayoutVersion);
  RunResult r = run_ctl({"--instance", inst, "status"});
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_TRUE(contains(r.err, "/dev/shm/telemand." + inst + " is not a telemand segment")) << r.err;

  // All zeros: a daemon that died before writing its header (or is still starting). After a
  // short wait for the header, "not running yet", exit 3.
  write_segment_file(inst, "", 0);
  r = run_ctl({"--instance", inst, "status"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_TRUE(contains(r.err, "instance '" + inst + "' is not running yet: /dev/shm/telemand." + inst +
                                  " has not been initialised within 2 s"))
      << r.err;
  write_segment_file(inst, "", 0, 16);  // shorter than a header
  r = run_ctl({"--instance", inst, "events"});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_TRUE(contains(r.err, "is not running yet")) << r.err;
}

TEST(TelemandctlErrors, UsageErrorsExitTwo) {
  const std::string inst = unique_instance("usage");
  FakeDaemon d(inst);
  const std::vector<std::vector<std::string>> cases = {
      {"frobnicate"},
      {"--bogus", "status"},
      {"status", "--extra"},
      {"record", "--duration", "1"},                                     // no --out
      {"record", "--duration", "-1", "--out", "-"},                      // negative duration
      {"record", "--out", "-", "--rings", "nosuch"},                     // unknown ring
      {"record", "--out", "-", "--rings", "sample.avatar_left,events"},  // mixed record types
      {"top", "--duration", "x"},
      {"ack", "elbow"},
      {"--instance", "bad/name", "status"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = {"--instance", inst};
    args.insert(args.end(), c.begin(), c.end());
    if (c.size() >= 2 && c[0] == "--instance") args = c;
    const RunResult r = run_ctl(args);
    EXPECT_EQ(r.exit_code, 2) << c[0] << " " << (c.size() > 1 ? c[1] : "") << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "telemandctl: ")) << r.err;
  }
  const RunResult help = run_ctl({"help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_TRUE(contains(help.out, "usage: telemandctl"));
}

TEST(TelemandctlErrors, RingOfUnknownRecordTypeIsIncompatible) {
  const std::string inst = unique_instance("foreign");
  auto specs = shm::daemon_ring_specs(false);
  specs.push_back(shm::RingSpec{"foreign", 64, 16, 0x1234'5678'9abc'def0ull, false});
  FakeDaemon d(inst, specs);
  const RunResult r = run_ctl({"--instance", inst, "record", "--duration", "0", "--out", "-", "--rings", "foreign"});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_TRUE(contains(r.err, "0x123456789abcdef0")) << r.err;
  const RunResult rings = run_ctl({"--instance", inst, "rings"});
  EXPECT_EQ(rings.exit_code, 0);
  EXPECT_TRUE(contains(rings.out, "unknown:0x123456789abcdef0")) << rings.out;
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlStatus, TextShowsThePublishedValues) {
  const std::string inst = unique_instance("status_text");
  FakeDaemon d(inst);
  ASSERT_TRUE(d.status.has_value());
  d.status->publish(make_status());
  Publisher pub(d);
  pub.wait_for_cycles(10);
  const RunResult r = run_ctl({"--instance", inst, "status"});
  pub.stop();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string& o = r.out;
  EXPECT_TRUE(contains(o, "instance   " + inst + " (/dev/shm/telemand." + inst + ", layout version " +
                              std::to_string(shm::kLayoutVersion) + ")"))
      << o;
  EXPECT_TRUE(contains(o, "daemon     pid " + std::to_string(::getpid()) + ", alive, running, heartbeat ")) << o;
  EXPECT_TRUE(contains(o,
                       "clock      lockstep, role both, sim time 12.345 s, wall time 24.690 s, real-time factor "
                       "0.500"))
      << o;
  EXPECT_TRUE(contains(o, "config     /etc/telemand/test.yaml\n")) << o;
  EXPECT_TRUE(contains(o, "scenario   peg \"hole\" \\ test\n")) << o;
  // Every arm, in ArmId order, with its thread figures (priority 80+i, cpu i; arm 3 SCHED_OTHER).
  std::size_t pos = 0;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const std::size_t at = o.find(std::string("\n") + kArmNames[i], pos);
    ASSERT_NE(at, std::string::npos) << kArmNames[i] << "\n" << o;
    pos = at + 1;
    const std::size_t end = o.find("\n\n", pos);
    const std::string block = o.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    EXPECT_TRUE(contains(block, "tracking")) << block;
    if (i == 3) {
      EXPECT_TRUE(contains(block, "thread    SCHED_OTHER priority 0, cpu any")) << block;
    } else {
      EXPECT_TRUE(
          contains(block, "thread    SCHED_FIFO priority " + std::to_string(80 + i) + ", cpu " + std::to_string(i)))
          << block;
    }
    EXPECT_TRUE(contains(block, "cycles    " + std::to_string(5000 + i) + " (")) << block;
    EXPECT_TRUE(contains(block, " Hz), overruns " + std::to_string(i))) << block;
    char wake[96], compute[96];
    // p50/p99/max = 12.3/45.6/100.2 us + i, compute 30.1/60.2/90.3 us + 0.1 i
    std::snprintf(wake, sizeof wake, "wake-up   p50 %.1f us, p99 %.1f us, max %.1f us", 12.3 + i, 45.6 + i, 100.2 + i);
    std::snprintf(compute, sizeof compute, "compute   p50 %.1f us, p99 %.1f us, max %.1f us", 30.1 + 0.1 * i,
                  60.2 + 0.1 * i, 90.3 + 0.1 * i);
    EXPECT_TRUE(contains(block, wake)) << block;
    EXPECT_TRUE(contains(block, compute)) << block;
    EXPECT_TRUE(contains(block, i % 2 == 0 ? "hand      p_common (0.4000, 0.2000, 1.1000) m"
                                           : "hand      p_common (0.4000, -0.2000, 1.1000) m"))
        << block;
    EXPECT_EQ(contains(block, "tracking  error 5.00 mm"), i >= 2) << block;
  }
}

// The per-stage table (docs/telemandctl.md "status"): a header with the five stage names, rows p50,
// p99 and max in µs (9 wide, one decimal), then the deadline misses.
TEST(TelemandctlStatus, TextShowsTheStageTable) {
  const std::string inst = unique_instance("status_stages");
  FakeDaemon d(inst);
  ASSERT_TRUE(d.status.has_value());
  d.status->publish(make_status());
  Publisher pub(d);
  pub.wait_for_cycles(10);
  const RunResult r = run_ctl({"--instance", inst, "status"});
  pub.stop();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string& o = r.out;
  const std::size_t at0 = o.find("\noperator_left");
  const std::size_t at1 = o.find("\noperator_right");
  ASSERT_NE(at0, std::string::npos) << o;
  ASSERT_NE(at1, std::string::npos) << o;
  const std::string left = o.substr(at0, at1 - at0);
  EXPECT_TRUE(contains(left,
                       "  stages         wait      read   control     write   publish\n"
                       "    p50 us        1.0       2.0       3.0       4.0       5.0\n"
                       "    p99 us       10.0      20.0      30.0      40.0      50.0\n"
                       "    max us      100.0     200.0     300.0     400.0     500.0\n"
                       "  deadline misses 7\n"))
      << left;
  const std::string right = o.substr(at1, o.find("\navatar_left") - at1);
  EXPECT_TRUE(contains(right,
                       "    p99 us       10.1      20.1      30.1      40.1      50.1\n"
                       "    max us      100.1     200.1     300.1     400.1     500.1\n"
                       "  deadline misses 8\n"))
      << right;
  EXPECT_TRUE(contains(o, "  deadline misses 10\n")) << o;  // avatar_right, i = 3
  // JSON: the same figures in ns, per stage by name.
  const RunResult j = run_ctl({"--json", "--instance", inst, "status"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  const Json doc = parse_json(j.out);
  const Json& a2 = doc["arms"][2];
  EXPECT_EQ(a2["deadline_misses"].num, 9.0);
  EXPECT_EQ(a2["stages"]["wait"]["p50_ns"].num, 1'200.0);
  EXPECT_EQ(a2["stages"]["read"]["p99_ns"].num, 20'200.0);
  EXPECT_EQ(a2["stages"]["publish"]["max_ns"].num, 500'200.0);
}

TEST(TelemandctlStatus, JsonCarriesThePublishedValues) {
  const std::string inst = unique_instance("status_json");
  FakeDaemon d(inst);
  ASSERT_TRUE(d.status.has_value());
  d.status->publish(make_status());
  Publisher pub(d);
  pub.wait_for_cycles(10);
  const RunResult r = run_ctl({"--json", "--instance", inst, "status"});
  pub.stop();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = parse_json(r.out);
  EXPECT_EQ(j["instance"].str, inst);
  EXPECT_EQ(j["segment"].str, "/dev/shm/telemand." + inst);
  EXPECT_EQ(j["daemon"]["pid"].num, ::getpid());
  EXPECT_TRUE(j["daemon"]["alive"].b);
  EXPECT_EQ(j["daemon"]["state"].str, "running");
  EXPECT_GE(j["daemon"]["heartbeat_age_ms"].num, 0.0);
  EXPECT_TRUE(j["status_ring"].b);
  EXPECT_EQ(j["clock_mode"].str, "lockstep");
  EXPECT_EQ(j["role"].str, "both");
  EXPECT_EQ(j["sim_time_ns"].num, 12'345'000'000.0);
  EXPECT_EQ(j["wall_time_ns"].num, 24'690'000'000.0);
  EXPECT_EQ(j["real_time_factor"].num, 0.5);
  EXPECT_EQ(j["config_path"].str, "/etc/telemand/test.yaml");
  EXPECT_EQ(j["scenario"].str, "peg \"hole\" \\ test");  // escaped and unescaped again
  const Json& arms = j["arms"];
  ASSERT_EQ(arms.arr.size(), 4u);
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const Json& a = arms[i];
    EXPECT_EQ(a["name"].str, kArmNames[i]);
    EXPECT_EQ(a["state"].str, "tracking");
    EXPECT_EQ(a["sched"].str, i == 3 ? "SCHED_OTHER" : "SCHED_FIFO");
    EXPECT_EQ(a["priority"].num, i == 3 ? 0 : 80 + i);
    EXPECT_EQ(a["cpu"].num, i == 3 ? -1.0 : static_cast<double>(i));
    EXPECT_EQ(a["cycles"].num, 5000 + i);
    EXPECT_EQ(a["overruns"].num, i);
    EXPECT_EQ(a["timing_source"].str, "status");
    EXPECT_EQ(a["wake_p50_ns"].num, 12'300 + 1000 * i);
    EXPECT_EQ(a["wake_p99_ns"].num, 45'600 + 1000 * i);
    EXPECT_EQ(a["wake_max_ns"].num, 100'200 + 1000 * i);
    EXPECT_EQ(a["compute_p50_ns"].num, 30'100 + 100 * i);
    EXPECT_EQ(a["compute_p99_ns"].num, 60'200 + 100 * i);
    EXPECT_EQ(a["compute_max_ns"].num, 90'300 + 100 * i);
    // The publisher advanced the cycles during the 200 ms rate window.
    ASSERT_FALSE(a["rate_hz"].is_null());
    EXPECT_GT(a["rate_hz"].num, 0.0);
    EXPECT_EQ(a["p_common_hand_m"][0].num, 0.4);
    EXPECT_EQ(a["p_common_hand_m"][1].num, i % 2 == 0 ? 0.2 : -0.2);
    EXPECT_EQ(a.has("tracking_error_mm"), i >= 2);
    if (i >= 2) {
      EXPECT_NEAR(a["tracking_error_mm"].num, 5.0, 1e-9);
    }
  }
}

TEST(TelemandctlStatus, WithoutStatusRingFiguresComeFromTheSamples) {
  const std::string inst = unique_instance("status_derived");
  FakeDaemon d(inst, specs_without(specs_with_status(false), "status"));
  ASSERT_FALSE(d.status.has_value());
  // 100 cycles of avatar_left with wake-up latency 1..100 us and compute 0.5..50 us:
  // nearest-rank p50 = 50th value, p99 = 99th value.
  for (std::uint64_t k = 0; k < 100; ++k) {
    shm::ArmSample s = make_sample(2, k);
    s.wake_latency_ns = (k + 1) * 1000;
    s.compute_ns = (k + 1) * 500;
    s.overruns = 3;
    d.samples[2].publish(s);
  }
  RunResult r = run_ctl({"--instance", inst, "status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string& o = r.out;
  EXPECT_TRUE(contains(o, "status     no status ring in this segment; figures derived from the arm samples")) << o;
  EXPECT_TRUE(contains(o, "avatar_left      tracking\n")) << o;
  EXPECT_TRUE(contains(o, "operator_left    no samples yet\n")) << o;
  EXPECT_TRUE(contains(o, "thread    scheduling unknown (no status record)")) << o;
  EXPECT_TRUE(contains(o, "cycles    100 (0.0 Hz), overruns 3")) << o;
  EXPECT_TRUE(contains(o, "wake-up   p50 50.0 us, p99 99.0 us, max 100.0 us (last 100 cycles)")) << o;
  EXPECT_TRUE(contains(o, "compute   p50 25.0 us, p99 49.5 us, max 50.0 us (last 100 cycles)")) << o;
  EXPECT_TRUE(contains(o, "tracking  error 5.00 mm")) << o;

  r = run_ctl({"--instance", inst, "--json", "status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = parse_json(r.out);
  EXPECT_FALSE(j["status_ring"].b);
  EXPECT_TRUE(j["clock_mode"].is_null());
  const Json& a = j["arms"][2];
  EXPECT_EQ(a["name"].str, "avatar_left");
  EXPECT_TRUE(a["sched"].is_null());
  EXPECT_EQ(a["cycles"].num, 100);
  EXPECT_EQ(a["rate_hz"].num, 0.0);  // no new cycle within the window
  EXPECT_EQ(a["timing_source"].str, "samples");
  EXPECT_EQ(a["timing_window_cycles"].num, 100);
  EXPECT_EQ(a["wake_p50_ns"].num, 50'000);
  EXPECT_EQ(a["wake_p99_ns"].num, 99'000);
  EXPECT_EQ(a["wake_max_ns"].num, 100'000);
  EXPECT_EQ(a["compute_p99_ns"].num, 49'500);
  EXPECT_NEAR(a["tracking_error_mm"].num, 5.0, 1e-9);
  EXPECT_TRUE(j["arms"][0]["sample_cycle"].is_null());
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlRecord, CapturesEveryPublishedSampleOfEveryArm) {
  const std::string inst = unique_instance("record");
  const std::string csv = temp_path("record.csv");
  FakeDaemon d(inst);
  Publisher pub(d);
  pub.wait_for_cycles(300);  // old records in the rings that must not be recorded
  const std::uint64_t cycles_before = pub.cycles();
  const RunResult r = run_ctl({"--instance", inst, "record", "--duration", "2", "--out", csv});
  const std::uint64_t cycles_after = pub.cycles();
  pub.stop();
  ASSERT_EQ(r.exit_code, 0) << r.err;

  const auto rows = parse_csv(read_file(csv));
  ::unlink(csv.c_str());
  ASSERT_GE(rows.size(), 2u);
  const std::vector<std::string> header = expected_sample_header();
  ASSERT_EQ(rows[0], header);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = i;

  std::map<std::string, std::vector<std::uint64_t>> cycles;  // per ring, in file order
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    ASSERT_EQ(row.size(), header.size()) << "row " << i;
    const std::uint64_t cycle = std::stoull(row[col["cycle"]]);
    const std::string& ring = row[0];
    std::uint32_t arm = shm::kNumArms;
    for (std::uint32_t a = 0; a < shm::kNumArms; ++a) {
      if (ring == std::string("sample.") + kArmNames[a]) arm = a;
    }
    ASSERT_LT(arm, shm::kNumArms) << ring;
    cycles[ring].push_back(cycle);
    // Every value reads back to the published double (shortest round-trip formatting).
    const shm::ArmSample s = make_sample(arm, cycle);
    auto num = [&](const std::string& name) { return std::strtod(row[col.at(name)].c_str(), nullptr); };
    EXPECT_EQ(row[col["arm"]], kArmNames[arm]);
    EXPECT_EQ(row[col["state"]], "tracking");
    EXPECT_EQ(std::stoull(row[col["stamp_ns"]]), s.stamp_ns);
    EXPECT_EQ(row[col["n_joints"]], "7");
    EXPECT_EQ(num("q_rad_3"), s.q_rad[3]);
    EXPECT_EQ(num("dq_rad_s_6"), s.dq_rad_s[6]);
    EXPECT_EQ(num("tau_Nm_1"), s.tau_Nm[1]);
    EXPECT_EQ(num("tau_cmd_0"), s.tau_terms_Nm[shm::kTermCmd][0]);
    EXPECT_EQ(num("tau_limit_avatar_5"), s.tau_terms_Nm[shm::kTermLimitAvatar][5]);
    EXPECT_EQ(num("tau_init_7"), s.tau_terms_Nm[shm::kTermInit][7]);
    EXPECT_EQ(num("alpha_4"), s.alpha[4]);
    EXPECT_EQ(num("beta"), 0.75);
    EXPECT_EQ(num("d_vel_rad_s_2"), s.d_vel_rad_s[2]);
    EXPECT_EQ(num("p_common_goal_y"), s.p_common_goal[1]);
    EXPECT_EQ(num("quat_common_goal_z"), 0.5);
    EXPECT_EQ(num("F_hand_fz"), 2.0);
    EXPECT_EQ(num("F_feedback_hand_tz"), -0.3);
    EXPECT_EQ(std::stoull(row[col["wake_latency_ns"]]), s.wake_latency_ns);
    EXPECT_EQ(std::stoull(row[col["compute_ns"]]), s.compute_ns);
    EXPECT_EQ(std::stoull(row[col["overruns"]]), s.overruns);
    if (HasFailure()) FAIL() << "row " << i;
  }
  ASSERT_EQ(cycles.size(), 4u);
  std::uint64_t total = 0;
  for (const auto& [ring, c] : cycles) {
    ASSERT_FALSE(c.empty()) << ring;
    for (std::size_t k = 1; k < c.size(); ++k) ASSERT_EQ(c[k], c[k - 1] + 1) << ring << " gap after " << c[k - 1];
    // Only records published after attaching, and nothing after the publisher stopped.
    EXPECT_GE(c.front(), cycles_before) << ring;
    EXPECT_LT(c.back(), cycles_after) << ring;
    total += c.size();
  }
  std::uint64_t recorded = 0, lost = 0;
  parse_summary(r.err, recorded, lost);
  EXPECT_EQ(recorded, total);
  EXPECT_EQ(lost, 0u);
  EXPECT_TRUE(contains(r.err, ", lost 0")) << r.err;
  EXPECT_TRUE(contains(r.err, "sample.operator_left " + std::to_string(cycles["sample.operator_left"].size())))
      << r.err;
}

TEST(TelemandctlRecord, LaggingReaderCountsEveryLostRecord) {
  const std::string inst = unique_instance("record_lag");
  const std::string csv = temp_path("lag.csv");
  FakeDaemon d(inst);
  // Polls only every 2.5 s: a burst of 100000 records overruns the 4096-slot ring.
  CtlProcess p({"--instance", inst, "record", "--duration", "1", "--poll-ms", "2500", "--strict", "--rings",
                "sample.avatar_left", "--out", csv});
  wait_for_file(csv);  // the file is opened after the reader exists
  constexpr std::uint64_t kBurst = 100'000;
  for (std::uint64_t k = 0; k < kBurst; ++k) d.samples[2].publish(make_sample(2, k));
  d.seg.heartbeat(now_ns());
  const RunResult r = p.wait();
  EXPECT_EQ(r.exit_code, 1) << r.err;  // --strict with lost records
  const auto rows = parse_csv(read_file(csv));
  ::unlink(csv.c_str());
  ASSERT_GE(rows.size(), 1u);
  std::uint64_t recorded = 0, lost = 0;
  parse_summary(r.err, recorded, lost);
  EXPECT_EQ(recorded, rows.size() - 1);
  EXPECT_GT(lost, 0u);
  EXPECT_EQ(recorded + lost, kBurst);  // every published record is either in the file or counted
  std::uint64_t prev = 0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const std::uint64_t c = std::stoull(rows[i][2]);
    if (i > 1) {
      EXPECT_GT(c, prev);
    }
    prev = c;
  }
}

TEST(TelemandctlRecord, EndsGracefullyWhenTheDaemonDies) {
  const std::string inst = unique_instance("record_death");
  const std::string csv = temp_path("death.csv");
  ShmCleanup cleanup(inst);
  int ready[2];
  ASSERT_EQ(::pipe2(ready, O_CLOEXEC), 0);  // the telemandctl children must not hold it open
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // A daemon that publishes until told to stop (pipe closed), then dies without cleanup.
    ::close(ready[1]);
    try {
      shm::Segment seg = shm::Segment::create(inst, shm::daemon_ring_specs(false));
      shm::RingWriter<shm::ArmSample> w(seg.ring("sample.operator_right"));
      seg.set_state(shm::SegmentState::kRunning);
      std::uint64_t cycle = 0;
      ::fcntl(ready[0], F_SETFL, O_NONBLOCK);
      char c;
      while (::read(ready[0], &c, 1) != 0) {
        w.publish(make_sample(1, cycle++));
        seg.heartbeat(now_ns());
        const timespec ms{0, 1'000'000};
        ::nanosleep(&ms, nullptr);
      }
      ::_exit(0);
    } catch (...) {
      ::_exit(1);
    }
  }
  ::close(ready[0]);
  // Wait until the child's segment is up, then record without a duration limit.
  for (int i = 0; i < 2000; ++i) {
    if (run_ctl({"--instance", inst, "rings"}).exit_code == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CtlProcess rec({"--instance", inst, "record", "--out", csv, "--rings", "sample.operator_right"});
  wait_for_file(csv);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::close(ready[1]);  // the daemon exits
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);  // reaped: its pid is gone
  const RunResult r = rec.wait();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "daemon pid " + std::to_string(child) + " of instance '" + inst + "' went away"))
      << r.err;
  const auto rows = parse_csv(read_file(csv));
  ::unlink(csv.c_str());
  ASSERT_GE(rows.size(), 2u);
  for (std::size_t i = 2; i < rows.size(); ++i) ASSERT_EQ(std::stoull(rows[i][2]), std::stoull(rows[i - 1][2]) + 1);
  std::uint64_t recorded = 0, lost = 0;
  parse_summary(r.err, recorded, lost);
  EXPECT_EQ(recorded, rows.size() - 1);
  EXPECT_EQ(lost, 0u);
}

TEST(TelemandctlRecord, WriteErrorIsReportedWithExitOne) {
  const std::string inst = unique_instance("record_full");
  FakeDaemon d(inst);
  Publisher pub(d);
  // /dev/full: every write fails with ENOSPC, as a full disk would.
  const RunResult r = run_ctl({"--instance", inst, "record", "--duration", "0.5", "--out", "/dev/full"});
  pub.stop();
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "telemandctl: record: writing '/dev/full' failed: No space left on device")) << r.err;
}

TEST(TelemandctlRecord, RecordsEventsGenerically) {
  const std::string inst = unique_instance("record_events");
  const std::string csv = temp_path("events.csv");
  FakeDaemon d(inst);
  d.events.publish(make_event(0, shm::EventSeverity::kInfo, 1, shm::ArmState::kIdle, shm::ArmState::kIdle, "old", 1));
  CtlProcess p({"--instance", inst, "record", "--duration", "0.5", "--rings", "events", "--out", csv});
  wait_for_file(csv);
  d.events.publish(make_event(3, shm::EventSeverity::kWarning, 1, shm::ArmState::kTracking, shm::ArmState::kStopped,
                              "force 52 N > 50 N, \"stop\"", 1'500'000'000));
  d.events.publish(make_event(0xFFFFFFFFu, shm::EventSeverity::kInfo, 99, shm::ArmState::kIdle, shm::ArmState::kIdle,
                              "config reloaded", 1'600'000'000));
  const RunResult r = p.wait();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = parse_csv(read_file(csv));
  ::unlink(csv.c_str());
  const std::vector<std::string> header = {"ring",      "stamp_ns",   "arm",      "severity", "code",
                                           "code_name", "from_state", "to_state", "text"};
  ASSERT_EQ(rows.size(), 3u) << read_file(csv);
  EXPECT_EQ(rows[0], header);
  // Code 1 is kEventStateChange (shm/events.hpp); 99 is no known code.
  EXPECT_EQ(rows[1], (std::vector<std::string>{"events", "1500000000", "avatar_right", "warning", "1", "state_change",
                                               "tracking", "stopped", "force 52 N > 50 N, \"stop\""}));
  EXPECT_EQ(rows[2], (std::vector<std::string>{"events", "1600000000", "daemon", "info", "99", "code#99", "idle",
                                               "idle", "config reloaded"}));
  EXPECT_TRUE(contains(r.err, "recorded 2 records (per ring: events 2), lost 0")) << r.err;
}

// The "link" ring's LinkQuality records are decoded from the shm layout table alone
// (docs/telemandctl.md "CSV columns"): every field, the nested per-side figures as rx_0_*, rx_1_*.
TEST(TelemandctlRecord, RecordsLinkQualityFromTheLayoutTable) {
  const std::string inst = unique_instance("record_link");
  const std::string csv = temp_path("link.csv");
  std::vector<shm::RingSpec> specs = specs_with_status(false);
  specs.push_back(shm::RingSpec::of<shm::LinkQuality>(shm::kLinkRing, 16));
  FakeDaemon d(inst, specs);
  shm::RingWriter<shm::LinkQuality> link(d.seg.ring(shm::kLinkRing));

  const RunResult rings = run_ctl({"--instance", inst, "rings"});
  ASSERT_EQ(rings.exit_code, 0) << rings.err;
  EXPECT_TRUE(contains(rings.out, "link                     LinkQuality")) << rings.out;

  CtlProcess p({"--instance", inst, "record", "--duration", "0.5", "--rings", "link", "--out", csv});
  wait_for_file(csv);
  shm::LinkQuality q{};
  q.stamp_ns = 1'234'000'000;
  q.role = 1;
  q.state = static_cast<std::uint32_t>(shm::LinkState::kUp);
  q.flags = shm::kLinkFlagSecure | shm::kLinkFlagOffsetValid | shm::kLinkFlagSideLeft;
  q.peer_alive = 2;
  q.session = 77;
  q.peer_session = 88;
  q.clock_offset_ns = -5000;
  q.status_rtt_ns = 300000;
  q.cmd_rtt_ms = 1.5;
  q.round_trip_ms = 2.25;
  q.ff_gain[0] = 0.75;
  q.ff_gain[1] = 1.0;
  q.peer_rx_latency_ms = 0.5;
  q.peer_rx_jitter_ms = 0.125;
  q.peer_rx_loss_ratio = 0.0625;
  q.tx[0] = 1000;
  q.tx[1] = 0;
  q.link_downs = 3;
  q.deadline_missed = 4;
  q.liveliness_lost = 5;
  q.last_down_ns = 999;
  q.rx[0].received = 990;
  q.rx[0].lost = 10;
  q.rx[0].latency_mean_ms = 0.25;
  q.rx[0].window_samples = 100;
  q.rx[1].invalid = 7;
  link.publish(q);
  const RunResult r = p.wait();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto rows = parse_csv(read_file(csv));
  ::unlink(csv.c_str());
  ASSERT_EQ(rows.size(), 2u);

  std::vector<std::string> header = {"ring", "stamp_ns", "role", "state", "flags", "peer_alive", "session",
                                     "peer_session", "clock_offset_ns", "status_rtt_ns", "cmd_rtt_ms",
                                     "round_trip_ms", "ff_gain_0", "ff_gain_1", "peer_rx_latency_ms",
                                     "peer_rx_jitter_ms", "peer_rx_loss_ratio", "tx_0", "tx_1", "link_downs",
                                     "deadline_missed", "liveliness_lost", "last_down_ns"};
  const char* const rx_fields[] = {"received",       "lost",           "out_of_order",   "duplicates",
                                   "stale",          "foreign",        "invalid",        "latency_mean_ms",
                                   "latency_p50_ms", "latency_p99_ms", "latency_max_ms", "jitter_ms",
                                   "loss_ratio",     "age_ms",         "window_samples"};
  for (int side = 0; side < 2; ++side) {
    for (const char* f : rx_fields) header.push_back("rx_" + std::to_string(side) + "_" + f);
  }
  EXPECT_EQ(rows[0], header);
  ASSERT_EQ(rows[1].size(), header.size());
  std::map<std::string, std::string> row;
  for (std::size_t i = 0; i < header.size(); ++i) row[header[i]] = rows[1][i];
  EXPECT_EQ(row["ring"], "link");
  EXPECT_EQ(row["stamp_ns"], "1234000000");
  EXPECT_EQ(row["role"], "1");
  EXPECT_EQ(row["state"], "1");
  EXPECT_EQ(row["flags"], "7");
  EXPECT_EQ(row["clock_offset_ns"], "-5000");
  EXPECT_EQ(row["cmd_rtt_ms"], "1.5");
  EXPECT_EQ(row["ff_gain_0"], "0.75");
  EXPECT_EQ(row["ff_gain_1"], "1");
  EXPECT_EQ(row["peer_rx_loss_ratio"], "0.0625");
  EXPECT_EQ(row["tx_0"], "1000");
  EXPECT_EQ(row["last_down_ns"], "999");
  EXPECT_EQ(row["rx_0_received"], "990");
  EXPECT_EQ(row["rx_0_lost"], "10");
  EXPECT_EQ(row["rx_0_latency_mean_ms"], "0.25");
  EXPECT_EQ(row["rx_0_window_samples"], "100");
  EXPECT_EQ(row["rx_1_invalid"], "7");
  EXPECT_EQ(row["rx_1_received"], "0");
  EXPECT_TRUE(contains(r.err, "recorded 1 records (per ring: link 1), lost 0")) << r.err;
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlTop, OnceFrameShowsEveryArm) {
  const std::string inst = unique_instance("top");
  FakeDaemon d(inst);
  ASSERT_TRUE(d.status.has_value());
  d.status->publish(make_status());
  Publisher pub(d);
  pub.wait_for_cycles(10);
  const RunResult r = run_ctl({"--instance", inst, "top", "--once"});
  const RunResult j = run_ctl({"--instance", inst, "--json", "top", "--once"});
  const RunResult live = run_ctl({"--instance", inst, "top", "--duration", "0.5"});
  pub.stop();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find("\x1b["), std::string::npos) << "no terminal control codes when not on a terminal";
  for (const char* name : kArmNames) EXPECT_TRUE(contains(r.out, std::string("\n") + name + " ")) << r.out;
  // Values of make_sample(): alpha_j = 1 - 0.01 j (min 0.94 over 7 joints), beta 0.75, F_hand
  // (1, 2, 2 | 0.1, 0.2, 0.3), |f| 3 N; F_feedback (0, 3, 4 | -0.1, -0.2, -0.3), |f| 5 N; tracking
  // error 5 mm (avatars only).
  EXPECT_TRUE(contains(r.out,
                       "  alpha            1.000    0.990    0.980    0.970    0.960    0.950    0.940   "
                       "min 0.940  beta 0.750"))
      << r.out;
  EXPECT_TRUE(contains(r.out,
                       "  F_hand        fx    1.00 fy    2.00 fz    2.00 N  tx   0.100 ty   0.200 tz   0.300 Nm"
                       "   |f| 3.00 N"))
      << r.out;
  EXPECT_TRUE(contains(r.out,
                       "  F_feedback    fx    0.00 fy    3.00 fz    4.00 N  tx  -0.100 ty  -0.200 tz  -0.300 Nm"
                       "   |f| 5.00 N"))
      << r.out;
  std::size_t track_lines = 0;
  for (std::size_t at = r.out.find("tracking error 5.00 mm"); at != std::string::npos;
       at = r.out.find("tracking error 5.00 mm", at + 1)) {
    ++track_lines;
  }
  EXPECT_EQ(track_lines, 2u) << r.out;  // avatar_left, avatar_right
  EXPECT_TRUE(contains(r.out, "  terms Nm      cmd ")) << r.out;
  // Wake-up 10.000..10.099 us: every cycle in the 10-20 us bucket; compute 20 us: 20-50 us.
  EXPECT_TRUE(contains(r.out, "  hist wake us  <5:0 <10:0 <20:")) << r.out;
  EXPECT_TRUE(contains(r.out, "  hist comp us  <5:0 <10:0 <20:0 <50:")) << r.out;
  EXPECT_TRUE(contains(r.out, "lockstep")) << r.out;
  // The stage block from the status record: stage names, p99 (with the deadline misses) and max in µs.
  EXPECT_TRUE(contains(r.out,
                       "  stages us          wait      read   control     write   publish   deadline misses\n"
                       "    p99              10.0      20.0      30.0      40.0      50.0   7\n"
                       "    max             100.0     200.0     300.0     400.0     500.0\n"))
      << r.out;

  // --terms: one row per torque term with its per-joint values.
  const RunResult t = run_ctl({"--instance", inst, "top", "--once", "--terms"});
  ASSERT_EQ(t.exit_code, 0) << t.err;
  for (const char* term :
       {"tau_cmd", "tau_feedback", "tau_limit_op", "tau_limit_avatar", "tau_null", "tau_coriolis", "tau_init"}) {
    EXPECT_TRUE(contains(t.out, std::string("\n  ") + term + " ")) << term << "\n" << t.out;
  }

  ASSERT_EQ(j.exit_code, 0) << j.err;
  const Json frame = parse_json(j.out);
  ASSERT_EQ(frame["arms"].arr.size(), 4u);
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const Json& a = frame["arms"][i];
    EXPECT_EQ(a["name"].str, kArmNames[i]);
    const double cycle = a["cycle"].num;
    ASSERT_EQ(a["q_deg"].arr.size(), 7u);
    // q_rad[2] = 0.5 + 0.001 cycle + 0.2 + arm, in degrees
    const double q2_rad = 0.5 + 0.001 * cycle + 0.1 * 2 + i;
    EXPECT_NEAR(a["q_deg"][2].num, q2_rad * 180.0 / std::numbers::pi, 1e-9);
    EXPECT_NEAR(a["F_feedback_N"].num, 5.0, 1e-12);
    EXPECT_EQ(a["beta"].num, 0.75);
    // Torque terms per joint: tau_terms[t][j] = 10 t + j + 0.001 cycle.
    const Json& terms = a["tau_terms_Nm"];
    ASSERT_EQ(terms["tau_cmd"].arr.size(), 7u);
    EXPECT_NEAR(terms["tau_cmd"][3].num, 3.0 + 1e-3 * cycle, 1e-9);
    EXPECT_NEAR(terms["tau_coriolis"][6].num, 50.0 + 6.0 + 1e-3 * cycle, 1e-9);
    EXPECT_NEAR(a["alpha"][6].num, 0.94, 1e-12);
    EXPECT_EQ(a["F_hand"][2].num, 2.0);
    EXPECT_EQ(a["F_feedback_hand"][5].num, -0.3);
    // Histograms over the cycles read: all wake-ups in [10, 20) us, all compute times in [20, 50) us.
    const double cycles_read = a["frame_cycles"].num;
    EXPECT_GT(cycles_read, 0.0);
    ASSERT_EQ(a["wake_hist"]["bounds_us"].arr.size(), 8u);
    EXPECT_EQ(a["wake_hist"]["bounds_us"][2].num, 20.0);
    for (std::size_t b = 0; b < 9; ++b) {
      EXPECT_EQ(a["wake_hist"]["counts"][b].num, b == 2 ? cycles_read : 0.0) << b;
      EXPECT_EQ(a["compute_hist"]["counts"][b].num, b == 3 ? cycles_read : 0.0) << b;
    }
    if (i >= 2) {
      EXPECT_NEAR(a["tracking_error_mm"].num, 5.0, 1e-9);
    } else {
      EXPECT_FALSE(a.has("tracking_error_mm"));
    }
    EXPECT_EQ(a["deadline_misses"].num, 7.0 + i);
    EXPECT_EQ(a["stages"]["control"]["p99_ns"].num, 30'000.0 + 100 * i);
  }

  ASSERT_EQ(live.exit_code, 0) << live.err;
  EXPECT_TRUE(contains(live.out, "avatar_right")) << live.out;
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlEvents, PrintsFromTheOldestTextAndJson) {
  const std::string inst = unique_instance("events");
  FakeDaemon d(inst);
  d.events.publish(make_event(2, shm::EventSeverity::kWarning, 1, shm::ArmState::kTracking, shm::ArmState::kStopped,
                              "force 52 N > 50 N", 2'000'000'000));
  d.events.publish(make_event(0xFFFFFFFFu, shm::EventSeverity::kInfo, 10, shm::ArmState::kIdle, shm::ArmState::kIdle,
                              "reload: gains \"soft\"", 3'500'000'000));
  RunResult r = run_ctl({"--instance", inst, "events"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto first = r.out.find("avatar_left");
  const auto second = r.out.find("daemon");
  ASSERT_NE(first, std::string::npos) << r.out;
  ASSERT_NE(second, std::string::npos) << r.out;
  EXPECT_LT(first, second);
  EXPECT_TRUE(contains(r.out, "2.000000  avatar_left")) << r.out;
  // Codes 1 and 10 are kEventStateChange and kEventDaemonStart (shm/events.hpp).
  EXPECT_TRUE(contains(r.out, "warning  1   state_change     tracking -> stopped  force 52 N > 50 N\n")) << r.out;
  EXPECT_TRUE(contains(r.out, "info     10  daemon_start      reload: gains \"soft\"\n")) << r.out;

  r = run_ctl({"--instance", inst, "--json", "events"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<Json> lines;
  std::size_t start = 0;
  for (std::size_t nl; (nl = r.out.find('\n', start)) != std::string::npos; start = nl + 1) {
    lines.push_back(parse_json(r.out.substr(start, nl - start)));
  }
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["stamp_ns"].num, 2e9);
  EXPECT_EQ(lines[0]["arm"].str, "avatar_left");
  EXPECT_EQ(lines[0]["severity"].str, "warning");
  EXPECT_EQ(lines[0]["from_state"].str, "tracking");
  EXPECT_EQ(lines[0]["to_state"].str, "stopped");
  EXPECT_EQ(lines[0]["code"].num, 1);
  EXPECT_EQ(lines[0]["code_name"].str, "state_change");
  EXPECT_EQ(lines[1]["arm"].str, "daemon");
  EXPECT_EQ(lines[1]["text"].str, "reload: gains \"soft\"");
}

// Answers to requests (replies ring) and events, merged by stamp: each ring keeps its order, equal
// stamps show the events ring first; --json names the ring of each line.
TEST(TelemandctlEvents, MergesRepliesWithEventsByTime) {
  const std::string inst = unique_instance("events_replies");
  FakeDaemon d(inst);
  shm::RingWriter<shm::Event> replies(d.seg.ring(shm::kRepliesRing));
  d.events.publish(make_event(0xFFFFFFFFu, shm::EventSeverity::kInfo, 10, shm::ArmState::kIdle, shm::ArmState::kIdle,
                              "running: clock realtime", 1'000'000'000));
  replies.publish(make_event(0xFFFFFFFFu, shm::EventSeverity::kInfo, 14, shm::ArmState::kIdle, shm::ArmState::kIdle,
                             "mode 'exo-noff' from pid 7: applied", 2'000'000'000));
  d.events.publish(make_event(2, shm::EventSeverity::kError, 1, shm::ArmState::kTracking, shm::ArmState::kStopped,
                              "force 52 N > 50 N", 3'000'000'000));
  replies.publish(make_event(0xFFFFFFFFu, shm::EventSeverity::kWarning, 15, shm::ArmState::kIdle, shm::ArmState::kIdle,
                             "dropped 9 requests: 9 over the rate limit, 0 ring full; 9 since start", 3'000'000'000));
  replies.publish(make_event(0xFFFFFFFFu, shm::EventSeverity::kInfo, 6, shm::ArmState::kIdle, shm::ArmState::kIdle,
                             "ack from pid 7: avatar_left", 3'500'000'000));
  RunResult r = run_ctl({"--instance", inst, "events"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> want = {
      "1.000000  daemon          info     10  daemon_start      running: clock realtime\n",
      "2.000000  daemon          info     14  mode_changed      mode 'exo-noff' from pid 7: applied\n",
      "3.000000  avatar_left     error    1   state_change     tracking -> stopped  force 52 N > 50 N\n",
      "3.000000  daemon          warning  15  requests_dropped  dropped 9 requests: 9 over the rate limit, 0 ring "
      "full; 9 since start\n",
      "3.500000  daemon          info     6   ack               ack from pid 7: avatar_left\n"};
  std::size_t at = 0;
  for (const std::string& line : want) {
    const std::size_t found = r.out.find(line, at);
    ASSERT_NE(found, std::string::npos) << line << "in\n" << r.out;
    at = found + line.size();
  }
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 5) << r.out;

  r = run_ctl({"--instance", inst, "--json", "events"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<Json> lines;
  std::size_t start = 0;
  for (std::size_t nl; (nl = r.out.find('\n', start)) != std::string::npos; start = nl + 1) {
    lines.push_back(parse_json(r.out.substr(start, nl - start)));
  }
  ASSERT_EQ(lines.size(), 5u);
  const char* rings[] = {"events", "replies", "events", "replies", "replies"};
  const double codes[] = {10, 14, 1, 15, 6};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(lines[i]["ring"].str, rings[i]) << i;
    EXPECT_EQ(lines[i]["code"].num, codes[i]) << i;
  }
}

TEST(TelemandctlEvents, FollowPrintsNewEventsUntilTheDaemonStops) {
  const std::string inst = unique_instance("events_follow");
  FakeDaemon d(inst);
  CtlProcess p({"--instance", inst, "events", "--follow"});
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  d.events.publish(make_event(1, shm::EventSeverity::kError, 2, shm::ArmState::kTracking, shm::ArmState::kFault,
                              "backend fault", 4'000'000'000));
  d.seg.set_state(shm::SegmentState::kStopped);  // the daemon shuts down
  const RunResult r = p.wait();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "operator_right  error    2   backend_fault    tracking -> fault  backend fault"))
      << r.out;
  EXPECT_TRUE(contains(r.err, "went away")) << r.err;
}

// Output that cannot be written (/dev/full: every write fails with ENOSPC, as on a full disk) is
// a failure with a message, not exit 0.
TEST(TelemandctlOutput, WriteErrorsExitOneNamingTheCommand) {
  const std::string inst = unique_instance("out_full");
  FakeDaemon d(inst);
  d.status->publish(make_status());
  d.events.publish(make_event(2, shm::EventSeverity::kWarning, 1, shm::ArmState::kTracking, shm::ArmState::kStopped,
                              "force 52 N > 50 N", 2'000'000'000));
  for (int k = 0; k < 3; ++k) {
    for (std::uint32_t a = 0; a < shm::kNumArms; ++a) d.samples[a].publish(make_sample(a, static_cast<std::uint64_t>(k)));
  }
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"status"}, "status"},         {{"--json", "status"}, "status"}, {{"events"}, "events"},
      {{"--json", "events"}, "events"}, {{"rings"}, "rings"},           {{"top", "--once"}, "top"},
      {{"--json", "top", "--once"}, "top"},
  };
  for (const auto& [args, command] : cases) {
    std::vector<std::string> argv = {"--instance", inst};
    argv.insert(argv.end(), args.begin(), args.end());
    CtlProcess p(argv, "/dev/full");
    const RunResult r = p.wait();
    EXPECT_EQ(r.exit_code, 1) << args.back() << ": " << r.err;
    EXPECT_TRUE(contains(r.err, "telemandctl: " + command + ": cannot write to standard output: No space left on device"))
        << args.back() << ": " << r.err;
  }
  // help has no daemon to talk to; its text is output all the same.
  CtlProcess help({"help"}, "/dev/full");
  const RunResult h = help.wait();
  EXPECT_EQ(h.exit_code, 1) << h.err;
  EXPECT_TRUE(contains(h.err, "telemandctl: cannot write to standard output: No space left on device")) << h.err;
  // record to stdout: the CSV's own write check.
  CtlProcess rec({"--instance", inst, "record", "--duration", "0.2", "--out", "-"}, "/dev/full");
  const RunResult rr = rec.wait();
  EXPECT_EQ(rr.exit_code, 1) << rr.err;
  EXPECT_TRUE(contains(rr.err, "No space left on device")) << rr.err;
}

TEST(TelemandctlOutput, FollowEndsWithExitOneWhenItsOutputFails) {
  const std::string inst = unique_instance("follow_full");
  FakeDaemon d(inst);
  CtlProcess p({"--instance", inst, "events", "--follow"}, "/dev/full");
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  d.events.publish(make_event(1, shm::EventSeverity::kError, 2, shm::ArmState::kTracking, shm::ArmState::kFault,
                              "backend fault", 4'000'000'000));
  // The daemon goes away a little later: a follower that ignored the failed write would now end
  // with exit 0; one that noticed it has ended already, or ends at its final drain.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  d.seg.set_state(shm::SegmentState::kStopped);
  const RunResult r = p.wait();
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "telemandctl: events --follow: cannot write to standard output: No space left on device"))
      << r.err;
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlRings, ListsTheDaemonRings) {
  const std::string inst = unique_instance("rings");
  FakeDaemon d(inst);
  for (int k = 0; k < 5; ++k) d.samples[0].publish(make_sample(0, static_cast<std::uint64_t>(k)));
  const RunResult r = run_ctl({"--instance", inst, "--json", "rings"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = parse_json(r.out);
  std::map<std::string, const Json*> by_name;
  for (const Json& ring : j["rings"].arr) by_name[ring["name"].str] = &ring;
  const std::map<std::string, std::string> expected = {{"cmd.left", "TeleopCommand"},
                                                       {"cmd.right", "TeleopCommand"},
                                                       {"fb.left", "AvatarFeedback"},
                                                       {"fb.right", "AvatarFeedback"},
                                                       {"sample.operator_left", "ArmSample"},
                                                       {"sample.avatar_right", "ArmSample"},
                                                       {"sim.avatar_left", "SimProbe"},
                                                       {"events", "Event"},
                                                       {"status", "DaemonStatus"}};
  for (const auto& [name, type] : expected) {
    ASSERT_TRUE(by_name.count(name)) << name << "\n" << r.out;
    EXPECT_EQ((*by_name[name])["record"].str, type) << name;
  }
  EXPECT_EQ((*by_name["sample.operator_left"])["published"].num, 5);
  EXPECT_EQ((*by_name["sample.operator_left"])["capacity"].num, 4096);
  EXPECT_TRUE((*by_name["events"])["multi_writer"].b);
}

// ---------------------------------------------------------------------------------------------

TEST(TelemandctlRequests, AckModeReloadReachTheRequestChannel) {
  const std::string inst = unique_instance("requests");
  FakeDaemon d(inst);
  RunResult r = run_ctl({"--instance", inst, "reload"});
  EXPECT_EQ(r.exit_code, 3) << r.err;  // the daemon has no request channel
  EXPECT_TRUE(contains(r.err, "accepts no requests")) << r.err;

  shm::RequestChannel channel = shm::RequestChannel::create(inst);
  r = run_ctl({"--instance", inst, "ack", "avatar_left"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  shm::Request req{};
  ASSERT_TRUE(channel.try_pop(req));
  EXPECT_EQ(req.type, static_cast<std::uint32_t>(shm::RequestType::kAck));
  EXPECT_EQ(req.arm, 2u);
  EXPECT_EQ(req.sender_pid, static_cast<std::uint32_t>(r.pid));
  EXPECT_EQ(req.id >> 32, static_cast<std::uint64_t>(r.pid));

  r = run_ctl({"--instance", inst, "mode", "tracker"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(channel.try_pop(req));
  EXPECT_EQ(req.type, static_cast<std::uint32_t>(shm::RequestType::kMode));
  EXPECT_STREQ(req.arg, "tracker");

  r = run_ctl({"--instance", inst, "--json", "reload"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(parse_json(r.out)["request"].str, "reload");
  ASSERT_TRUE(channel.try_pop(req));
  EXPECT_EQ(req.type, static_cast<std::uint32_t>(shm::RequestType::kReload));
  EXPECT_EQ(req.arm, 0xFFFFFFFFu);
  EXPECT_FALSE(channel.try_pop(req));
}

}  // namespace
