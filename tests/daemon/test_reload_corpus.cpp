// The bad-configuration corpus (tests/data/config_bad) on hot reload: a lockstep daemon runs on a
// good file; each bad file in turn replaces it and is reloaded. Every one is rejected with its
// expected message (the same as at start), the outcome event says rejected, no parameter set
// reaches any arm, and the daemon keeps running (cycles advance, no arm faulted). A good edit at
// the end is accepted and reaches every arm.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;
using namespace telemand::daemon;
namespace fs = std::filesystem;

namespace {

const std::string kSrc = TELEMAND_SOURCE_DIR;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
  return s;
}

struct Case {
  std::string name, text, expect;
};

std::vector<Case> corpus() {
  std::vector<Case> out;
  for (const auto& e : fs::directory_iterator(kSrc + "/tests/data/config_bad")) {
    if (e.path().extension() != ".yaml") continue;
    std::string expect = slurp(fs::path(e.path()).replace_extension(".expect").string());
    while (!expect.empty() && (expect.back() == '\n' || expect.back() == '\r')) expect.pop_back();
    out.push_back({e.path().stem().string(), slurp(e.path().string()), expect});
  }
  std::sort(out.begin(), out.end(), [](const Case& a, const Case& b) { return a.name < b.name; });
  // Generated: over the size cap, and nesting far beyond it.
  out.push_back({"generated_huge", "x: " + std::string(2 << 20, '['), "(file): expected at most 1048576 bytes, found more"});
  out.push_back({"generated_deep", "x: " + std::string(200000, '[') + std::string(200000, ']'),
                 "expected at most 32 levels of nested maps and lists"});
  return out;
}

}  // namespace

TEST(ReloadCorpus, EveryBadFileRejectedWhileTheDaemonRunsOnItsLastGoodSet) {
  // <tmp>/tests/data/config_bad/telemand.yaml beside <tmp>/config -> the source config/: the
  // corpus files' relative paths (../../../config/urdf/..., ../arm6.urdf) resolve as in the source
  // tree.
  const std::string root = "/tmp/telemand_test_reload_corpus_" + std::to_string(getpid());
  fs::remove_all(root);
  fs::create_directories(root + "/tests/data/config_bad");
  fs::create_directory_symlink(kSrc + "/config", root + "/config");
  fs::create_symlink(kSrc + "/tests/data/arm6.urdf", root + "/tests/data/arm6.urdf");  // arm6_* cases
  for (const char* dir : {"urdf", "scenarios"}) {  // the URDF variants and scenarios of the corpus
    fs::create_directory_symlink(kSrc + "/tests/data/config_bad/" + dir, root + "/tests/data/config_bad/" + dir);
  }
  const std::string file = root + "/tests/data/config_bad/telemand.yaml";
  std::string good = slurp(kSrc + "/config/telemand.yaml");
  good = replace_all(good, "urdf/", "../../../config/urdf/");
  good = replace_all(good, "scenario: scenarios/", "scenario: ../../../config/scenarios/");
  good = replace_all(good, "instance: default", "instance: test_reload_corpus_" + std::to_string(getpid()));
  good = replace_all(good, "clock: realtime", "clock: lockstep");
  std::ofstream(file) << good;

  Runtime runtime(load_config(file));
  shm::RingReader<shm::Event> events(runtime.segment().ring(shm::kEventsRing));
  runtime.step_lockstep(100);
  const auto cycles_before = runtime.elapsed_s();

  const auto cases = corpus();
  ASSERT_GE(cases.size(), 42u);
  for (const auto& c : cases) {
    { std::ofstream(file, std::ios::trunc | std::ios::binary) << c.text; }
    const ReloadOutcome o = runtime.reload("corpus " + c.name);
    EXPECT_EQ(o.result, ReloadOutcome::Result::kRejected) << c.name;
    EXPECT_NE(o.error.find(c.expect), std::string::npos) << c.name << "\n expected: " << c.expect << "\n got:      " << o.error;
    EXPECT_EQ(o.error.rfind(file + ":", 0), 0u) << c.name << ": " << o.error;
    // The outcome event of this reload.
    shm::Event e{}, last{};
    bool seen = false;
    while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
      if (e.code == shm::kEventReloadAccepted || e.code == shm::kEventReloadRejected ||
          e.code == shm::kEventReloadNeedsRestart) {
        last = e;
        seen = true;
      }
    }
    ASSERT_TRUE(seen) << c.name;
    EXPECT_EQ(last.code, shm::kEventReloadRejected) << c.name << ": " << last.text;
    EXPECT_EQ(std::string(last.text).rfind("rejected: telemand.yaml:", 0), 0u) << c.name << ": " << last.text;
    // Still running on the start set: nothing reached any arm.
    runtime.step_lockstep(20);
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      const auto p = runtime.param_stats(i);
      EXPECT_EQ(p.taken, 0u) << c.name << " arm " << i;
      EXPECT_EQ(p.generation, 0u) << c.name << " arm " << i;
    }
  }
  EXPECT_NEAR(runtime.elapsed_s() - cycles_before, 0.020 * static_cast<double>(cases.size()), 1e-9);

  // A good edit: accepted, every arm takes it.
  { std::ofstream(file, std::ios::trunc) << replace_all(good, "feedback_gain: 2.0", "feedback_gain: 1.5"); }
  const ReloadOutcome ok = runtime.reload("fixed");
  ASSERT_EQ(ok.result, ReloadOutcome::Result::kAccepted) << ok.error;
  EXPECT_EQ(ok.applied, (std::vector<std::string>{"operator.feedback_gain"}));
  runtime.step_lockstep(5);
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    EXPECT_EQ(runtime.param_stats(i).taken, 1u) << i;
    EXPECT_EQ(runtime.param_stats(i).generation, 1u) << i;
    EXPECT_EQ(runtime.param_stats(i).refused, 0u) << i;
  }
  const std::string report = runtime.report_json();
  EXPECT_EQ(report.find("\"state\":\"fault\""), std::string::npos) << report;
  fs::remove_all(root);
}
