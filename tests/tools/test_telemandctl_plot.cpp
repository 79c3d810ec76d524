// telemandctl plot: a CSV recorded by telemandctl record from samples this test publishes is
// drawn with gnuplot into a PNG whose signature and IHDR size (PNG spec, section 5) are checked
// byte by byte; series and point counts against what was published; usage errors; a missing
// gnuplot is a clear error.
#include <gtest/gtest.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

#include "ctl_test_support.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace {

namespace shm = telemand::shm;
using namespace ctltest;

std::uint64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string temp_path(const std::string& tag) {
  return "/tmp/telemandctl_plot_test_" + std::to_string(::getpid()) + "_" + tag;
}

bool gnuplot_available() {
  return std::system("command -v gnuplot > /dev/null 2>&1") == 0;
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

/// Checks the 8-byte PNG signature and the IHDR chunk that must follow it.
void expect_png(const std::string& path, std::uint32_t width, std::uint32_t height) {
  const std::string png = read_file(path);
  ASSERT_GE(png.size(), 33u) << path;
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(be32(png, 8), 13u);  // IHDR data length
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(be32(png, 16), width);
  EXPECT_EQ(be32(png, 20), height);
  EXPECT_NE(png.find("IEND"), std::string::npos);
}

/// Records `cycles` samples of two arms published at about 1 kHz: q_rad_0 is a ramp, q_rad_1 a
/// sine, the other joints zero. Returns the CSV path.
std::string record_two_arms(const std::string& tag, std::uint64_t cycles) {
  const std::string inst = unique_instance("plot_" + tag);
  const std::string csv = temp_path(tag + ".csv");
  ShmCleanup cleanup(inst);
  shm::Segment seg = shm::Segment::create(inst, shm::daemon_ring_specs(false));
  shm::RingWriter<shm::ArmSample> w0(seg.ring(shm::sample_ring_name(shm::ArmId::kOperatorLeft)));
  shm::RingWriter<shm::ArmSample> w2(seg.ring(shm::sample_ring_name(shm::ArmId::kAvatarLeft)));
  seg.set_state(shm::SegmentState::kRunning);
  seg.heartbeat(now_ns());
  CtlProcess rec({"--instance", inst, "record", "--rings", "sample.operator_left,sample.avatar_left", "--out", csv});
  for (int i = 0; i < 2000 && ::access(csv.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (std::uint64_t c = 0; c < cycles; ++c) {
    for (std::uint32_t arm : {0u, 2u}) {
      shm::ArmSample s{};
      s.stamp_ns = 7'000'000'000ull + c * 1'000'000ull;
      s.cycle = c;
      s.arm = arm;
      s.state = static_cast<std::uint32_t>(shm::ArmState::kTracking);
      s.n_joints = 7;
      s.q_rad[0] = 0.001 * static_cast<double>(c) + arm;
      s.q_rad[1] = std::sin(0.01 * static_cast<double>(c));
      (arm == 0 ? w0 : w2).publish(s);
    }
    seg.heartbeat(now_ns());
    if (c % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  rec.signal(SIGINT);
  const RunResult r = rec.wait();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "recorded " + std::to_string(2 * cycles) + " records")) << r.err;
  return csv;
}

}  // namespace

TEST(TelemandctlPlot, DrawsTheRecordedSeriesIntoAPngOfTheRequestedSize) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot is not installed (Debian package gnuplot-nox)";
  const std::string csv = record_two_arms("size", 1500);
  const std::string png = temp_path("size.png");
  RunResult r = run_ctl(
      {"plot", csv, "--out", png, "--columns", "q_rad_0,q_rad_1", "--size", "800x450", "--title", "it's a test"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_png(png, 800, 450);
  // Two rings x two columns; every row is one point of each of its ring's series.
  EXPECT_TRUE(contains(r.err, "plotted 4 series (6000 points) from 3000 rows")) << r.err;

  // The default choice: q_rad_* without the all-zero joints 2..7: again 2 x 2 series; the
  // default size 1200x700.
  r = run_ctl({"plot", csv, "--out", png});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_png(png, 1200, 700);
  EXPECT_TRUE(contains(r.err, "plotted 4 series (6000 points)")) << r.err;

  // One ring, reduced to a min/max envelope of at most 100 points per series.
  r = run_ctl({"plot", csv, "--out", png, "--rings", "sample.avatar_left", "--columns", "q_rad_1", "--max-points",
               "100", "--x", "cycle"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_png(png, 1200, 700);
  EXPECT_TRUE(contains(r.err, "plotted 1 series")) << r.err;
  const auto open = r.err.find("series (");
  ASSERT_NE(open, std::string::npos) << r.err;
  const std::uint64_t points = std::stoull(r.err.substr(open + 8));
  EXPECT_LE(points, 100u) << r.err;
  EXPECT_GE(points, 50u) << r.err;
  EXPECT_TRUE(contains(r.err, "from 1500 rows")) << r.err;
  ::unlink(csv.c_str());
  ::unlink(png.c_str());
}

TEST(TelemandctlPlot, UsageErrorsNameTheProblem) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot is not installed (Debian package gnuplot-nox)";
  const std::string csv = temp_path("usage.csv");
  std::ofstream(csv) << "ring,stamp_ns,cycle,state,q_rad_0\nsample.avatar_left,1000,0,tracking,0.5\n"
                        "sample.avatar_left,2000,1,holding,0.6\n";
  const std::string png = temp_path("usage.png");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"plot", csv}, "plot: --out FILE.png is required"},
      {{"plot", "--out", png}, "plot: which CSV file?"},
      {{"plot", csv, "--out", png, "--columns", "q_rad_9"}, "plot: column 'q_rad_9' is not a column of"},
      {{"plot", csv, "--out", png, "--columns", "state"}, "column 'state' is not numeric ('tracking')"},
      {{"plot", csv, "--out", png, "--x", "nope"}, "--x column 'nope' is not a column of"},
      {{"plot", csv, "--out", png, "--size", "big"}, "--size expects WIDTHxHEIGHT"},
      {{"plot", csv, "--out", png, "--rings", "sample.operator_left"}, "has no data rows of the chosen rings"},
  };
  for (const auto& c : cases) {
    const RunResult r = run_ctl(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.message << ": " << r.err;
    EXPECT_TRUE(contains(r.err, c.message)) << r.err;
  }
  const RunResult missing = run_ctl({"plot", temp_path("nonexistent.csv"), "--out", png});
  EXPECT_EQ(missing.exit_code, 1) << missing.err;
  EXPECT_TRUE(contains(missing.err, "plot: cannot read")) << missing.err;
  ::unlink(csv.c_str());
  ::unlink(png.c_str());
}

TEST(TelemandctlPlot, MissingGnuplotIsAClearError) {
  const std::string csv = temp_path("nognuplot.csv");
  std::ofstream(csv) << "ring,stamp_ns,q_rad_0\nsample.avatar_left,1000,0.5\n";
  const char* old = std::getenv("PATH");
  const std::string saved = old != nullptr ? old : "";
  ::setenv("PATH", "/nonexistent-telemand-test", 1);  // the child inherits it; telemandctl is run by path
  const RunResult r = run_ctl({"plot", csv, "--out", temp_path("nognuplot.png")});
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(contains(r.err,
                       "telemandctl: plot: gnuplot not found on PATH; install it (Debian: apt-get install "
                       "gnuplot-nox)"))
      << r.err;
  ::unlink(csv.c_str());
}
