// udp_impair's command line (tools/udp_impair/include/telemand/udp_impair/options.hpp) maps onto
// the same rt::LinkParams as the daemon's `emulation.<direction>` keys (daemon/src/config_control.cpp):
// the same numbers given both ways give equal parameters and, with the same seed and direction
// number, the same verdict sequence; every key has its option (the key path with '.' and '_' as
// '-', docs/link.md "Link model"). Bad values are refused by both with the key or option named.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/rt/link_model.hpp"
#include "telemand/udp_impair/options.hpp"

namespace {

using telemand::rt::flow_seed;
using telemand::rt::LinkDirection;
using telemand::rt::LinkParams;
using telemand::rt::LinkVerdict;
using telemand::udp_impair::option_name;
using telemand::udp_impair::parse_options;
using telemand::udp_impair::UsageError;

const std::string kSrc = TELEMAND_SOURCE_DIR;

std::string shipped() {
  std::ifstream f(kSrc + "/config/telemand.yaml");
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The shipped configuration with `emulation:` followed by `body` (indented block).
telemand::daemon::DaemonConfig with_emulation(const std::string& body) {
  return telemand::daemon::load_config_text(shipped() + "\nemulation:\n" + body, kSrc + "/config/telemand.yaml");
}

std::vector<std::string> cli(std::vector<std::string> args) {
  args.insert(args.begin(), {"--map", "127.0.0.1:7000=127.0.0.1:7001"});
  return args;
}

TEST(UdpImpairOptions, SameNumbersGiveTheSameParamsAndVerdicts) {
  const auto cfg = with_emulation(
      "  seed: 7\n"
      "  command:\n"
      "    delay_ms: 80\n"
      "    jitter_ms: 40\n"
      "    loss: 0.05\n"
      "    reorder: 0.02\n"
      "    reorder_ms: 3\n"
      "    duplicate: 0.01\n"
      "    burst: {mean_ms: 200, fraction: 0.03, loss: 0.9}\n"
      "    outliers: {probability: 0.001, min_ms: 500, max_ms: 3000}\n");
  const auto o = parse_options(cli({"--delay-ms", "80", "--jitter-ms", "40", "--loss", "0.05", "--reorder", "0.02",
                                    "--reorder-ms", "3", "--duplicate", "0.01", "--burst-mean-ms", "200",
                                    "--burst-fraction", "0.03", "--burst-loss", "0.9", "--outliers-probability",
                                    "0.001", "--outliers-min-ms", "500", "--outliers-max-ms", "3000", "--seed", "7"}));
  EXPECT_EQ(cfg.emulation.command, o.params);
  EXPECT_EQ(cfg.emulation.seed, o.seed);
  EXPECT_EQ(o.params.delay_ms, 80.0);
  EXPECT_EQ(o.params.burst_loss, 0.9);
  EXPECT_EQ(o.params.outlier_max_ms, 3000.0);
  EXPECT_FALSE(cfg.emulation.feedback.active()) << "feedback not configured: ideal";
  // The daemon's commands of the left side are direction 0 (rt::flow_seed(seed, 2 side)), as the
  // forward way of a proxy's first --relay.
  LinkDirection daemon_side(cfg.emulation.command, flow_seed(cfg.emulation.seed, 0));
  LinkDirection proxy_side(o.params, flow_seed(o.seed, 0));
  int lost = 0;
  for (std::uint64_t k = 0; k < 20000; ++k) {
    const LinkVerdict a = daemon_side.admit(k * 1'000'000), b = proxy_side.admit(k * 1'000'000);
    ASSERT_EQ(a.lost, b.lost) << k;
    ASSERT_EQ(a.copies, b.copies) << k;
    ASSERT_EQ(a.release_ns[0], b.release_ns[0]) << k;
    ASSERT_EQ(a.release_ns[1], b.release_ns[1]) << k;
    ASSERT_EQ(a.reordered, b.reordered) << k;
    ASSERT_EQ(a.outlier, b.outlier) << k;
    lost += a.lost ? 1 : 0;
  }
  EXPECT_GT(lost, 0);
}

// Every `emulation.<direction>` key: given alone in the file and as its option, the same field
// moves to the same value (burst keys with their companion and outliers.min_ms with a max_ms, as
// both readers require).
TEST(UdpImpairOptions, EveryKeyHasItsOption) {
  const std::vector<std::pair<std::string, std::string>> keys = {
      {"delay_ms", "12.5"},        {"jitter_ms", "3"},           {"loss", "0.2"},
      {"reorder", "0.1"},          {"reorder_ms", "4"},          {"duplicate", "0.3"},
      {"burst.mean_ms", "150"},    {"burst.fraction", "0.04"},   {"burst.loss", "0.7"},
      {"outliers.probability", "0.01"}, {"outliers.min_ms", "100"}, {"outliers.max_ms", "2500"},
  };
  for (const auto& [key, value] : keys) {
    std::string yaml = "  feedback:\n";
    std::vector<std::string> args;
    const auto dot = key.find('.');
    const std::string group = dot == std::string::npos ? "" : key.substr(0, dot);
    if (group.empty()) {
      yaml += "    " + key + ": " + value + "\n";
    } else {
      yaml += "    " + group + ":\n      " + key.substr(dot + 1) + ": " + value + "\n";
      if (group == "burst" && key != "burst.mean_ms") {
        yaml += "      mean_ms: 100\n";
        args = {"--burst-mean-ms", "100"};
      }
      if (group == "burst" && key != "burst.fraction") {
        yaml += "      fraction: 0.02\n";
        args.insert(args.end(), {"--burst-fraction", "0.02"});
      }
      if (key == "outliers.min_ms") {  // min_ms <= max_ms
        yaml += "      max_ms: 200\n";
        args = {"--outliers-max-ms", "200"};
      }
    }
    args.insert(args.end(), {option_name(key), value});
    const auto cfg = with_emulation(yaml);
    const auto o = parse_options(cli(args));
    EXPECT_EQ(cfg.emulation.feedback, o.params) << key << " / " << option_name(key);
    EXPECT_NE(o.params, LinkParams{}) << key << ": the option changed nothing";
  }
  EXPECT_EQ(option_name("burst.mean_ms"), "--burst-mean-ms");
  EXPECT_EQ(option_name("outliers.max_ms"), "--outliers-max-ms");
}

std::string usage_error(const std::vector<std::string>& args) {
  try {
    (void)parse_options(cli(args));
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(UdpImpairOptions, BadValuesNameTheOption) {
  EXPECT_EQ(usage_error({"--loss", "1.5"}), "--loss: expected a probability in [0, 1], found 1.5");
  EXPECT_EQ(usage_error({"--outliers-max-ms", "6000"}), "--outliers-max-ms: expected ms in [0, 5000], found 6000");
  EXPECT_EQ(usage_error({"--outliers-min-ms", "2000", "--outliers-max-ms", "1000"}),
            "--outliers-max-ms: expected at least outliers.min_ms, found 1000");
  EXPECT_EQ(usage_error({"--burst-mean-ms", "200"}),
            "--burst-mean-ms and --burst-fraction: expected both above 0 (bursts on) or both 0 (off)");
  EXPECT_EQ(usage_error({"--jitter-ms", "x"}), "--jitter-ms: expected a non-negative number, found \"x\"");
  EXPECT_EQ(usage_error({"--burst-lenght", "1"}), "unknown argument \"--burst-lenght\"");
}

TEST(UdpImpairOptions, TheBinaryRefusesABadValueWithExitCode2) {
  const std::string err = testing::TempDir() + "/udp_impair_err.txt";
  const std::string cmd = std::string(TELEMAND_UDP_IMPAIR_EXE) +
                          " --map 127.0.0.1:7000=127.0.0.1:7001 --burst-fraction 1.5 --burst-mean-ms 10 2>" + err;
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream f(err);
  std::stringstream s;
  s << f.rdbuf();
  EXPECT_NE(s.str().find("--burst-fraction: expected a fraction in [0, 0.99], found 1.5"), std::string::npos) << s.str();
}

}  // namespace
