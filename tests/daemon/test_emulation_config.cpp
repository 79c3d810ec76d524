// The `emulation` configuration (docs/config.md "emulation"): the per-direction keys into
// rt::LinkParams, the legacy constant delays, the seed, and the strict reader's errors (file:line:col,
// the key's dotted path, what was expected, what was found).
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "telemand/daemon/config.hpp"

namespace {

using telemand::daemon::DaemonConfig;
using telemand::daemon::load_config_text;

const std::string kSrc = TELEMAND_SOURCE_DIR;

std::string shipped() {
  std::ifstream f(kSrc + "/config/telemand.yaml");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

int shipped_lines() {
  const std::string s = shipped();
  int n = 0;
  for (const char c : s) n += c == '\n' ? 1 : 0;
  return n;
}

DaemonConfig load(const std::string& body) {
  return load_config_text(shipped() + "\nemulation:\n" + body, kSrc + "/config/telemand.yaml");
}

std::string error_of(const std::string& body) {
  try {
    (void)load(body);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(EmulationConfig, DefaultsAreAnIdealLink) {
  const DaemonConfig cfg = load_config_text(shipped(), kSrc + "/config/telemand.yaml");
  EXPECT_FALSE(cfg.emulation.command.active());
  EXPECT_FALSE(cfg.emulation.feedback.active());
  EXPECT_EQ(cfg.emulation.seed, 1U);
}

TEST(EmulationConfig, LegacyKeysAreTheConstantPart) {
  const DaemonConfig cfg = load("  command_delay_ms: 30\n  feedback_delay_ms: 20\n");
  EXPECT_EQ(cfg.emulation.command.delay_ms, 30.0);
  EXPECT_EQ(cfg.emulation.feedback.delay_ms, 20.0);
  EXPECT_EQ(cfg.emulation.command.jitter_ms, 0.0);
  // ... and combine with the new keys of the direction.
  const DaemonConfig c2 = load("  command_delay_ms: 30\n  command: {loss: 0.05}\n");
  EXPECT_EQ(c2.emulation.command.delay_ms, 30.0);
  EXPECT_EQ(c2.emulation.command.loss, 0.05);
}

TEST(EmulationConfig, EveryKeyOfADirection) {
  const DaemonConfig cfg = load(
      "  seed: 99\n"
      "  feedback:\n"
      "    delay_ms: 800\n"
      "    jitter_ms: 50\n"
      "    loss: 0.2\n"
      "    reorder: 0.01\n"
      "    reorder_ms: 5\n"
      "    duplicate: 0.02\n"
      "    burst: {mean_ms: 200, fraction: 0.05, loss: 0.8}\n"
      "    outliers: {probability: 0.002, min_ms: 1000, max_ms: 3000}\n");
  const auto& f = cfg.emulation.feedback;
  EXPECT_EQ(cfg.emulation.seed, 99U);
  EXPECT_EQ(f.delay_ms, 800.0);
  EXPECT_EQ(f.jitter_ms, 50.0);
  EXPECT_EQ(f.loss, 0.2);
  EXPECT_EQ(f.reorder, 0.01);
  EXPECT_EQ(f.reorder_ms, 5.0);
  EXPECT_EQ(f.duplicate, 0.02);
  EXPECT_EQ(f.burst_mean_ms, 200.0);
  EXPECT_EQ(f.burst_fraction, 0.05);
  EXPECT_EQ(f.burst_loss, 0.8);
  EXPECT_EQ(f.outlier_probability, 0.002);
  EXPECT_EQ(f.outlier_min_ms, 1000.0);
  EXPECT_EQ(f.outlier_max_ms, 3000.0);
  EXPECT_FALSE(cfg.emulation.command.active());
}

TEST(EmulationConfig, ErrorsNameFileLineKeyExpectedAndFound) {
  const int base = shipped_lines() + 2;  // the line of "emulation:" is base, its first key base + 1
  const std::string file = kSrc + "/config/telemand.yaml:";
  {
    const std::string e = error_of("  command:\n    loss: 1.5\n");
    EXPECT_NE(e.find(file + std::to_string(base + 2) + ":11"), std::string::npos) << e;
    EXPECT_NE(e.find("emulation.command.loss"), std::string::npos) << e;
    EXPECT_NE(e.find("[0, 1]"), std::string::npos) << e;
    EXPECT_NE(e.find("1.5"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("  command_delay_ms: 30\n  command: {delay_ms: 40}\n");
    EXPECT_NE(e.find("emulation.command.delay_ms"), std::string::npos) << e;
    EXPECT_NE(e.find("either emulation.command_delay_ms or emulation.command.delay_ms"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("  feedback:\n    burst: {mean_ms: 200}\n");
    EXPECT_NE(e.find("emulation.feedback.burst.fraction"), std::string::npos) << e;
    EXPECT_NE(e.find("mean_ms 200 and fraction 0"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("  feedback:\n    outliers: {probability: 0.1, min_ms: 2000, max_ms: 1000}\n");
    EXPECT_NE(e.find("emulation.feedback.outliers.max_ms"), std::string::npos) << e;
    EXPECT_NE(e.find("at least outliers.min_ms (2000)"), std::string::npos) << e;
  }
  {
    const std::string e = error_of("  command:\n    jiter_ms: 5\n");
    EXPECT_NE(e.find("jiter_ms"), std::string::npos) << e;
    EXPECT_NE(e.find(file + std::to_string(base + 2)), std::string::npos) << e;
  }
  {
    const std::string e = error_of("  command:\n    outliers: {max_ms: 6000}\n");
    EXPECT_NE(e.find("emulation.command.outliers.max_ms"), std::string::npos) << e;
    EXPECT_NE(e.find("6000"), std::string::npos) << e;
  }
}

}  // namespace
