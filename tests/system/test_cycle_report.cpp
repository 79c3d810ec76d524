// The run report's per-stage figures (docs/report.md `arms.<arm>.stages`, `deadline_misses`),
// from a whole-daemon lockstep run of the demo scenario. Expected relations, from where the cycle
// stamps its stages (docs/ARCHITECTURE.md "The cycle's stages"):
//   - read, control, write and publish tile the cycle from its first clock reading to the end of
//     publish, all inside the lockstep clock's measured call of the cycle (compute_ns): per cycle
//     their sum is <= the compute time, so the sum of their means is <= the mean compute time;
//     the call adds only a function dispatch around them, so the sum is more than half of it;
//   - lockstep has no timer wait (wait 0 in every cycle) and no deadline (no miss is counted).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <regex>
#include <string>

#include "system_util.hpp"
#include "telemand/daemon/runtime.hpp"

using namespace telemand;

namespace {

struct StageFigures {
  double p50 = -1, p99 = -1, p999 = -1, max = -1, mean = -1;
};

// The text of one arm's object in the report (up to the next arm or the end of "arms").
std::string arm_block(const std::string& report, const std::string& arm) {
  const std::size_t at = report.find("\"" + arm + "\": {\"state\"");
  if (at == std::string::npos) return {};
  std::size_t end = report.find("\"requests\": {", at);
  for (const char* other : {"operator_left", "operator_right", "avatar_left", "avatar_right"}) {
    if (other == arm) continue;
    const std::size_t o = report.find(std::string("\"") + other + "\": {\"state\"", at);
    if (o != std::string::npos && o < end) end = o;
  }
  return report.substr(at, end - at);
}

bool stage(const std::string& block, const std::string& name, StageFigures& f) {
  const std::regex re("\"" + name +
                      "\": \\{\"p50_ns\": ([0-9]+), \"p99_ns\": ([0-9]+), \"p999_ns\": ([0-9]+), \"max_ns\": "
                      "([0-9]+), \"mean_ns\": ([-0-9.eE+]+)\\}");
  std::smatch m;
  if (!std::regex_search(block, m, re)) return false;
  f = {std::stod(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4]), std::stod(m[5])};
  return true;
}

double compute_mean(const std::string& block) {
  const std::regex re(
      "\"compute_ns\": \\{\"median\": [0-9]+, \"p99\": [0-9]+, \"p999\": [0-9]+, \"max\": [0-9]+, \"mean\": "
      "([-0-9.eE+]+)\\}");
  std::smatch m;
  return std::regex_search(block, m, re) ? std::stod(m[1]) : -1.0;
}

}  // namespace

TEST(CycleReport, StagesAreReportedPerArmAndFitInsideTheComputeTime) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("demo.yaml", "cycle_report");
  cfg.duration_s = 2.0;
  daemon::Runtime runtime(std::move(cfg));
  const std::atomic<bool> stop{false};
  ASSERT_EQ(runtime.run(stop), 0);
  const std::string report = runtime.report_json();
  for (const char* arm : {"operator_left", "operator_right", "avatar_left", "avatar_right"}) {
    const std::string block = arm_block(report, arm);
    ASSERT_FALSE(block.empty()) << arm << "\n" << report;
    EXPECT_NE(block.find("\"deadline_misses\": 0,"), std::string::npos) << block;
    EXPECT_NE(block.find("\"stages\": {\"wait\": {"), std::string::npos) << block;
    StageFigures wait, read, control, write, publish;
    ASSERT_TRUE(stage(block, "wait", wait)) << block;
    ASSERT_TRUE(stage(block, "read", read)) << block;
    ASSERT_TRUE(stage(block, "control", control)) << block;
    ASSERT_TRUE(stage(block, "write", write)) << block;
    ASSERT_TRUE(stage(block, "publish", publish)) << block;
    EXPECT_EQ(wait.max, 0.0) << block;
    EXPECT_EQ(wait.mean, 0.0) << block;
    const double compute = compute_mean(block);
    ASSERT_GT(compute, 0.0) << block;
    const double sum = read.mean + control.mean + write.mean + publish.mean;
    // %.9g in the report: each mean is exact to 1e-8 relative; 1 ns covers the rounding.
    EXPECT_LE(sum, compute + 1.0) << arm << ": stages " << sum << " ns, compute " << compute << " ns";
    EXPECT_GT(sum, 0.5 * compute) << arm << ": stages " << sum << " ns, compute " << compute << " ns";
    // The control law is the cycle's work: its stage is not empty.
    EXPECT_GT(control.mean, 0.0) << block;
    EXPECT_GE(control.max, control.mean) << block;
  }
}
