// Configuration loading: the shipped file is valid; bad files are rejected with file, line,
// column, key, what was expected and what was found.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <unistd.h>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"

using namespace telemand::daemon;

namespace {

const std::string kSrc = TELEMAND_SOURCE_DIR;

std::string write_temp(const std::string& name, const std::string& text) {
  const std::string dir = "/tmp/telemand_test_config_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

std::string arms_block() {
  // Minimal valid arms from the shipped avatar/operator URDFs.
  std::string s = "arms:\n";
  const char* names[] = {"operator_left", "operator_right", "avatar_left", "avatar_right"};
  for (const char* n : names) {
    const bool op = std::string(n).rfind("operator", 0) == 0;
    const std::string side = std::string(n).find("left") != std::string::npos ? "left" : "right";
    s += std::string("  ") + n + ":\n";
    s += "    urdf: " + kSrc + (op ? "/config/urdf/operator_station.urdf\n" : "/config/urdf/avatar.urdf\n");
    s += std::string("    root_link: ") + (op ? "operator_station\n" : "avatar_torso\n");
    s += "    base_link: " + side + "_panda_link0\n";
    s += "    tip_link: " + side + "_palm\n";
    s += "    ft_link: " + side + "_ft_sensor\n";
    s += "    q_initial: [0, -0.5, 0, -2.0, 0, 1.6, 0.7]\n";
  }
  return s;
}

std::string error_of(const std::string& text) {
  const std::string path = write_temp("bad.yaml", text);
  try {
    (void)load_config(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Config, ShippedConfigurationIsValid) {
  const DaemonConfig cfg = load_config(kSrc + "/config/telemand.yaml");
  for (const auto& a : cfg.arms) {
    EXPECT_TRUE(a.present) << a.name;
  }
  EXPECT_EQ(cfg.backend.plugin, "sim_ode");
  EXPECT_FALSE(cfg.scenario_path.empty());
  EXPECT_NO_THROW(check_config(cfg));
}

TEST(Config, MinimalFileGetsDefaults) {
  const DaemonConfig cfg = load_config(write_temp("min.yaml", arms_block()));
  EXPECT_EQ(cfg.instance, "default");
  EXPECT_EQ(cfg.clock, ClockMode::kRealtime);
  EXPECT_EQ(cfg.period_ns, 1'000'000u);
  EXPECT_DOUBLE_EQ(cfg.avatar_params.stiffness(0, 0), 1500.0);
  EXPECT_DOUBLE_EQ(cfg.avatar_params.command_timeout_s, 0.1);
  // Phases staggered through the period: 200, 400, 600, 800 µs.
  EXPECT_EQ(cfg.arms[0].rt.phase_ns, 200'000u);
  EXPECT_EQ(cfg.arms[3].rt.phase_ns, 800'000u);
}

// The observer's frequency (docs/config.md observer.frequency_hz): bin k = round(f · N · T).
TEST(Config, ObserverFrequencyPicksTheBin) {
  auto bin_of = [](const std::string& extra) { return load_config(write_temp("obs.yaml", arms_block() + extra)).operator_params.observer.bin; };
  EXPECT_EQ(bin_of(""), 3);  // 5.7 Hz · 512 · 1 ms = 2.92: the paper's "4th frequency", 5.86 Hz
  EXPECT_EQ(bin_of("operator:\n  observer: {frequency_hz: 7.8}\n"), 4);                      // 3.99
  EXPECT_EQ(bin_of("operator:\n  observer: {frequency_hz: 17.6}\n"), 9);                     // 9.01
  EXPECT_EQ(bin_of("operator:\n  observer: {window_length: 1024, frequency_hz: 5.7}\n"), 6);  // 5.84
  EXPECT_EQ(bin_of("realtime: {period_us: 2000}\noperator:\n  observer: {frequency_hz: 5.7}\n"), 6);  // 5.84
  EXPECT_EQ(bin_of("operator:\n  observer: {bin: 4}\n"), 4);  // the older key, as before
  EXPECT_EQ(load_config(kSrc + "/config/telemand.yaml").operator_params.observer.bin, 3);
  const std::string both = error_of(arms_block() + "operator:\n  observer: {bin: 4, frequency_hz: 5.7}\n");
  EXPECT_TRUE(std::regex_search(both, std::regex(R"(operator\.observer\.frequency_hz: expected either frequency_hz or bin \(frequency_hz picks the bin\), found "5\.7")")))
      << both;
  // Bins 1 .. 255 at N 512, 1 ms: 0.977 .. 499.0 Hz (half a bin spacing of 1.953125 Hz beyond).
  const std::string low = error_of(arms_block() + "operator:\n  observer: {frequency_hz: 0.9}\n");
  EXPECT_TRUE(std::regex_search(low, std::regex(R"(operator\.observer\.frequency_hz: expected a frequency whose bin round\(f · N · period\) lies in \[1, 255\] \(0\.976562 to 499\.023 Hz at N 512, period 1 ms\), found "0\.9")")))
      << low;
  const std::string typo = error_of(arms_block() + "operator:\n  observer: {frequency: 5.7}\n");
  EXPECT_NE(typo.find("operator.observer.frequency: unknown key; did you mean 'frequency_hz'?"), std::string::npos) << typo;
}

TEST(Config, UnknownKeySuggestsNearest) {
  const std::string e = error_of(arms_block() + "avatar:\n  stifness: [1, 1, 1, 1, 1, 1]\n");
  EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("avatar.stifness: unknown key; did you mean 'stiffness'?"), std::string::npos) << e;
}

TEST(Config, ErrorsNameLineColumnKeyExpectedAndFound) {
  struct Case {
    std::string text;
    std::string expect;  // regex
  };
  const std::vector<Case> cases = {
      {arms_block() + "clock: fast\n", R"(bad\.yaml:30:8: clock: expected one of realtime, lockstep, found "fast")"},
      {arms_block() + "avatar:\n  init_duration_s: .nan\n", R"(bad\.yaml:31:20: avatar\.init_duration_s: expected a finite number in \[0, 60\], found ".nan")"},
      {arms_block() + "avatar:\n  init_duration_s: -1\n", R"(avatar\.init_duration_s: expected a finite number in \[0, 60\], found "-1")"},
      {arms_block() + "avatar:\n  stiffness: [1, 1, 1, 1]\n", R"(avatar\.stiffness: expected a list of 6 \(diagonal\) or 36)"},
      {arms_block() + "avatar:\n  stiffness: [1, 1, -1, 1, 1, 1]\n", R"(avatar\.stiffness: expected a positive-definite matrix)"},
      {arms_block() + "operator:\n  feedback_gain: [1]\n", R"(operator\.feedback_gain: expected a finite number .* found a list of 1 entries)"},
      {arms_block() + "realtime:\n  period_us: abc\n", R"(realtime\.period_us: expected a finite number)"},
      {arms_block() + "seed: 1.5\n", R"(seed: expected an integer)"},
      {arms_block() + "scenario: nowhere.yaml\n", R"(scenario: expected an existing scenario file, found .*nowhere\.yaml.*no such file)"},
      {"arms: [1, 2]\n", R"(bad\.yaml:1:7: arms: expected a map of keys, found a list of 2 entries)"},
      {"clock: [\n", R"(bad\.yaml:\d+:\d+: clock\[0\]: expected valid YAML, found a syntax error)"},
      {"arms:\n  avatar_left:\n    urdf: /nonexistent.urdf\n", R"(arms\.avatar_left\.urdf: expected an existing URDF file)"},
      {arms_block() + "arms2: {}\n", R"(arms2: unknown key; did you mean 'arms'\?)"},
      {"instance: x\n", R"(bad\.yaml:1:1: arms: expected at least one pair of arms .* found none)"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_TRUE(std::regex_search(e, std::regex(c.expect))) << "expected /" << c.expect << "/\n got: " << e;
  }
}

TEST(Config, HugeFileRefusedBeforeParsing) {
  std::string big(2 << 20, '#');
  const std::string e = error_of(big);
  EXPECT_NE(e.find("larger than the 1048576 byte limit"), std::string::npos) << e;
}

TEST(Config, JointArraysCheckedAgainstTheModel) {
  std::string text = arms_block();
  text = std::regex_replace(text, std::regex("q_initial: \\[0, -0.5, 0, -2.0, 0, 1.6, 0.7\\]"), "q_initial: [0, 0, 0]",
                            std::regex_constants::format_first_only);
  const DaemonConfig cfg = load_config(write_temp("sizes.yaml", text));
  try {
    check_config(cfg);
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("arms.operator_left.q_initial: expected 7 values"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("found 3"), std::string::npos) << e.what();
  }
}

TEST(Config, ArraySizesFollowEachArmsOwnModel) {
  // avatar_left swapped for the 6-joint arm of tests/data/arm6.urdf (joints j1..j6, base_link ->
  // tool): 6 values are right for it while the other arms keep 7; 7 values are refused for it.
  const std::string six = "    urdf: " + kSrc +
                          "/tests/data/arm6.urdf\n    root_link: base_link\n"
                          "    base_link: base_link\n    tip_link: tool\n";
  auto with_avatar_left = [&](const std::string& q_lines) {
    std::string text = arms_block();
    const auto from = text.find("  avatar_left:\n");
    const auto to = text.find("  avatar_right:\n");
    return text.substr(0, from) + "  avatar_left:\n" + six + q_lines + text.substr(to);
  };
  const DaemonConfig ok =
      load_config(write_temp("arm6_ok.yaml", with_avatar_left("    q_initial: [0, 0.3, 0.5, 0, 0.4, 0]\n"
                                                              "    dtau_max_Nm_s: [500, 500, 500, 500, 500, 500]\n")));
  EXPECT_NO_THROW(check_config(ok));
  EXPECT_EQ(ok.arms[2].q_initial_rad.size(), 6u);
  EXPECT_EQ(ok.arms[3].q_initial_rad.size(), 7u);

  const DaemonConfig bad =
      load_config(write_temp("arm6_bad.yaml", with_avatar_left("    q_initial: [0, 0, 0, 0, 0, 0, 0]\n")));
  try {
    check_config(bad);
    FAIL() << "7 values accepted for a 6-joint arm";
  } catch (const ConfigError& e) {
    EXPECT_TRUE(std::regex_search(
        e.what(),
        std::regex(
            R"(arm6_bad\.yaml:\d+:\d+: arms\.avatar_left\.q_initial: expected 6 values \(the chain base_link -> tool of .*arm6\.urdf has 6 moving joints\), found 7)")))
        << e.what();
  }
}

// one_line(): what ConfigError applies to every message. Hand-worked byte strings.
TEST(Config, MessagesAreOneLineOfValidUtf8) {
  EXPECT_EQ(one_line("plain text: 1.5"), "plain text: 1.5");
  EXPECT_EQ(one_line("a\rb\nc\td\x7f"), "a\\x0db\\x0ac\\x09d\\x7f");
  // Valid UTF-8 stays: "Ü" (c3 9c), "€" (e2 82 ac), U+1F600 (f0 9f 98 80).
  EXPECT_EQ(one_line("/home/J\xc3\x9crgen/\xe2\x82\xac/\xf0\x9f\x98\x80"), "/home/J\xc3\x9crgen/\xe2\x82\xac/\xf0\x9f\x98\x80");
  // Not UTF-8: a lone continuation byte, 0xff, a truncated sequence at the end, an overlong
  // "/" (c0 af), an encoded surrogate U+D800 (ed a0 80), and U+110000 (f4 90 80 80).
  EXPECT_EQ(one_line("x\x80y\xffz\xe2\x82"), "x\\x80y\\xffz\\xe2\\x82");
  EXPECT_EQ(one_line("\xc0\xaf"), "\\xc0\\xaf");
  EXPECT_EQ(one_line("\xed\xa0\x80"), "\\xed\\xa0\\x80");
  EXPECT_EQ(one_line("\xf4\x90\x80\x80"), "\\xf4\\x90\\x80\\x80");
  // C1 controls, valid UTF-8 but control characters: NEL U+0085, CSI U+009B; U+00A0 stays.
  EXPECT_EQ(one_line("a\xc2\x85"
                     "b\xc2\x9b"
                     "c\xc2\xa0"),
            "a\\xc2\\x85b\\xc2\\x9bc\xc2\xa0");
  // The constructor applies it.
  EXPECT_STREQ(ConfigError("f.yaml:1:1: k\r: bad").what(), "f.yaml:1:1: k\\x0d: bad");
  // A key with a CR, a control byte and 0xff from a file ends up escaped in the message.
  const std::string path = write_temp("ctl_key.yaml", std::string("hands:\n  tp:er\x13\x13\r\x13\xff\xff: {}\n"));
  try {
    (void)load_config(path);
    FAIL() << "accepted a hands key that is no avatar arm";
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\r'), std::string::npos) << msg;
    EXPECT_NE(msg.find("hands.tp:er\\x13\\x13\\x0d\\x13\\xff\\xff: expected a hand of an avatar arm"), std::string::npos)
        << msg;
  }
}
