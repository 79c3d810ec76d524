// telemandctl metrics (docs/telemandctl.md "metrics"): a hand-made CSV of arm samples whose answers
// are known by construction — the avatar hand is the operator hand 30 ms later, the avatar's wrist
// force carries a 2 N sinusoid at 6 Hz, the operator's fed-back force 0.5 N at 12 Hz — and the
// command's usage errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <string>

#include "ctl_test_support.hpp"

namespace {

using namespace ctltest;

std::string temp_path(const std::string& tag) {
  return "/tmp/telemandctl_metrics_test_" + std::to_string(::getpid()) + "_" + tag;
}

constexpr const char* kHeader =
    "ring,stamp_ns,cycle,arm,state,p_common_hand_x,p_common_hand_y,p_common_hand_z,F_hand_fx,F_hand_fy,F_hand_fz,"
    "F_feedback_hand_fx,F_feedback_hand_fy,F_feedback_hand_fz\n";

double hand_x(double t) { return 0.1 * std::sin(2.0 * M_PI * 0.5 * t); }

// 5000 cycles of 1 ms; the avatar initialises for the first 500, then tracks.
std::string write_csv() {
  const std::string path = temp_path("run.csv");
  std::FILE* f = std::fopen(path.c_str(), "w");
  std::fputs(kHeader, f);
  for (int c = 0; c < 5000; ++c) {
    const double t = c * 1e-3;
    const long long stamp = 1'000'000'000LL + c * 1'000'000LL;
    std::fprintf(f, "sample.operator_left,%lld,%d,operator_left,tracking,%.17g,0.2,0.1,0,0,0,0,0,%.17g\n", stamp, c,
                 hand_x(t), 0.5 * std::sin(2.0 * M_PI * 12.0 * t));
    std::fprintf(f, "sample.avatar_left,%lld,%d,avatar_left,%s,%.17g,0.2,0.1,0,0,%.17g,0,0,0\n", stamp, c,
                 c < 500 ? "initialising" : "tracking", hand_x(t - 0.030), 5.0 + 2.0 * std::sin(2.0 * M_PI * 6.0 * t));
    std::fprintf(f, "events,%lld,%d,daemon,\"a, quoted text\"\n", stamp, c);  // another ring: skipped
  }
  std::fclose(f);
  return path;
}

double number_after(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return NAN;
  return std::stod(m[1]);
}

}  // namespace

TEST(TelemandctlMetrics, KnownDelayAndOscillationsOfAHandMadeRecording) {
  const std::string csv = write_csv();
  const RunResult r = run_ctl({"metrics", csv});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("left: 5000 avatar cycles, longest tracking run: 4500 cycles from cycle 500"), std::string::npos)
      << r.out;
  EXPECT_EQ(r.out.find("right:"), std::string::npos) << r.out;  // no right arms recorded
  EXPECT_NEAR(number_after(r.out, R"(temporal-shift latency: ([0-9.]+) ms)"), 30.0, 0.05) << r.out;
  EXPECT_NEAR(number_after(r.out, R"(mean error ([0-9.]+) mm there)"), 0.0, 0.005) << r.out;
  EXPECT_NEAR(number_after(r.out, R"(period ([0-9.]+) ms)"), 1.0, 1e-6) << r.out;
  // 4500 - 200 samples compared for every shift.
  EXPECT_NE(r.out.find("shifts 0..200 ms, 4300 samples"), std::string::npos) << r.out;
  // The avatar's z force: 2 N at 6 Hz on a 5 N offset; x and y are 0.
  EXPECT_NEAR(number_after(r.out, R"(F_hand\), largest 2-30 Hz sinusoid: x ([0-9.]+) N)"), 0.0, 1e-6) << r.out;
  EXPECT_NEAR(number_after(r.out, R"(F_hand\).*z ([0-9.]+) N at)"), 2.0, 0.02) << r.out;
  EXPECT_NEAR(number_after(r.out, R"(F_hand\).*z [0-9.]+ N at ([0-9.]+) Hz)"), 6.0, 0.02) << r.out;
  EXPECT_NEAR(number_after(r.out, R"(F_feedback_hand\).*z ([0-9.]+) N at)"), 0.5, 0.005) << r.out;
  EXPECT_NEAR(number_after(r.out, R"(F_feedback_hand\).*z [0-9.]+ N at ([0-9.]+) Hz)"), 12.0, 0.02) << r.out;
  // A smaller shift range: the 30 ms delay is beyond 20 ms, so the best shift is the range's end.
  const RunResult short_range = run_ctl({"metrics", csv, "--max-shift-ms", "20"});
  ASSERT_EQ(short_range.exit_code, 0) << short_range.err;
  EXPECT_NEAR(number_after(short_range.out, R"(temporal-shift latency: ([0-9.]+) ms)"), 20.0, 1e-9) << short_range.out;
  std::remove(csv.c_str());
}

TEST(TelemandctlMetrics, UsageErrorsNameTheProblem) {
  const RunResult none = run_ctl({"metrics"});
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.err.find("metrics: which CSV file? (telemandctl metrics FILE.csv)"), std::string::npos) << none.err;

  const std::string bad_header = temp_path("header.csv");
  std::ofstream(bad_header) << "ring,stamp_ns,cycle,arm,state\n";
  const RunResult h = run_ctl({"metrics", bad_header});
  EXPECT_EQ(h.exit_code, 2);
  EXPECT_NE(h.err.find(":1: expected the ArmSample columns of telemandctl record --rings sample.* (docs/telemandctl.md "
                       "\"CSV columns\"), found no column 'p_common_hand_x'"),
            std::string::npos)
      << h.err;

  const std::string bad_cell = temp_path("cell.csv");
  std::ofstream(bad_cell) << kHeader << "sample.avatar_left,1000,x,avatar_left,tracking,0,0,0,0,0,0,0,0,0\n";
  const RunResult c = run_ctl({"metrics", bad_cell});
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_NE(c.err.find("cell.csv:2: column 3: expected a number, found 'x'"), std::string::npos) << c.err;

  const std::string one_arm = temp_path("one.csv");
  std::ofstream(one_arm) << kHeader << "sample.avatar_left,1000,0,avatar_left,tracking,0,0,0,0,0,0,0,0,0\n";
  const RunResult o = run_ctl({"metrics", one_arm});
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_NE(o.err.find("no side with both arms recorded"), std::string::npos) << o.err;

  const RunResult missing = run_ctl({"metrics", temp_path("nonexistent.csv")});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("metrics: cannot open"), std::string::npos) << missing.err;
  for (const auto& p : {bad_header, bad_cell, one_arm}) std::remove(p.c_str());
}
