// The `hands:` configuration block: built-in SVH/SIH defaults on hand-worked glove poses, the
// documented YAML equal to the built-in one, overrides and error messages.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "telemand/daemon/config_hands.hpp"

using namespace telemand;
using daemon::ConfigError;
using rt::Finger;
using rt::glove_joint;

namespace {

// sim_ode glove ranges (docs/sim_ode.md), proximal to distal.
rt::GloveVec glove_ranges() {
  rt::GloveVec g;
  g << 0.60, 0.50, 0.70, 0.80,  // thumb
      0.20, 1.20, 1.40, 1.00,   // index
      0.15, 1.30, 1.50, 1.00,   // middle
      0.15, 1.30, 1.50, 1.00,   // ring
      0.20, 1.20, 1.40, 0.90;   // little
  return g;
}

daemon::HandsConfig parse(const std::string& yaml) {
  daemon::MapReader root("test.yaml", YAML::Load(yaml), "");
  daemon::HandsConfig h = daemon::read_hands_config(root);
  root.allow("instance");  // other top-level keys belong to load_config
  root.finish();           // the hands block marked itself known
  return h;
}

std::string error_of(const std::string& yaml) {
  try {
    parse(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

rt::HandVec map_of(const daemon::HandConfig& h, const rt::GloveVec& g) {
  rt::HandMapper m;
  m.configure(h.map, 1e-3);
  return m.unlimited(g);
}

}  // namespace

TEST(HandsConfig, GloveJointNames) {
  EXPECT_EQ(daemon::glove_joint_index("thumb_0"), 0);
  EXPECT_EQ(daemon::glove_joint_index("index_3"), 7);
  EXPECT_EQ(daemon::glove_joint_index("little_2"), 18);
  EXPECT_EQ(daemon::glove_joint_index("little_4"), -1);
  EXPECT_EQ(daemon::glove_joint_index("pinky_1"), -1);
  EXPECT_EQ(daemon::glove_joint_index("index"), -1);
}

TEST(HandsConfig, DefaultsAreSvhRightAndSihLeft) {
  const daemon::HandsConfig h = daemon::default_hands_config();
  EXPECT_EQ(h.right.type, "svh");
  EXPECT_EQ(h.right.map.n_channels, 9);
  EXPECT_EQ(h.left.type, "sih");
  EXPECT_EQ(h.left.map.n_channels, 5);
  // HARDWARE.md: SVH ranges and current limits, in channel order.
  const double range[9] = {0.97, 0.99, 1.33, 0.80, 1.33, 0.80, 0.98, 0.98, 0.58};
  const double limit[9] = {500, 500, 300, 350, 300, 350, 300, 300, 500};
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(h.right.map.q_min_rad[i], 0.0);
    EXPECT_EQ(h.right.map.q_max_rad[i], range[i]) << i;
    EXPECT_EQ(h.right.map.current_limit_mA[i], limit[i]) << i;
  }
  // Closing times: full range in 1 s, the thumb's two channels in 4 s.
  EXPECT_NEAR(h.right.map.rate_max_rad_s[0], 0.97 / 4.0, 1e-12);
  EXPECT_NEAR(h.right.map.rate_max_rad_s[1], 0.99 / 4.0, 1e-12);
  EXPECT_NEAR(h.right.map.rate_max_rad_s[2], 1.33, 1e-12);
  // The SIH's coupled ring+little channel brakes both fingers; opposition and spread none.
  EXPECT_EQ(h.left.map.finger_mask[4], (1u << 3) | (1u << 4));
  EXPECT_EQ(h.left.map.finger_mask[1], 0u);
  EXPECT_EQ(h.right.map.finger_mask[8], 0u);
  EXPECT_EQ(h.right.map.finger_mask[2], 1u << 1);
  EXPECT_EQ(h.right.map.finger_mask[3], 1u << 1);
}

// Open glove: every channel at 0. Glove closed to its full ranges: every channel at its maximum
// (the gains are the channel range over the summed glove ranges, rounded up).
TEST(HandsConfig, DefaultMapsOpenAndClosedGlove) {
  const daemon::HandsConfig h = daemon::default_hands_config();
  for (const daemon::HandConfig* hand : {&h.right, &h.left}) {
    rt::HandMapper m;
    m.configure(hand->map, 1e-3);
    const rt::HandVec open = m.unlimited(rt::GloveVec::Zero());
    const rt::HandVec closed = m.unlimited(glove_ranges());
    for (int i = 0; i < hand->map.n_channels; ++i) {
      EXPECT_EQ(open[i], 0.0) << hand->arm << " " << hand->channel_names[static_cast<std::size_t>(i)];
      EXPECT_GE(closed[i], hand->map.q_max_rad[i])
          << hand->arm << " " << hand->channel_names[static_cast<std::size_t>(i)];
      EXPECT_LT(closed[i], hand->map.q_max_rad[i] + 1e-5)
          << hand->arm << " " << hand->channel_names[static_cast<std::size_t>(i)];
    }
  }
}

// Glove at half of every range (the sim glove at grip 0.5), SVH channels worked by hand:
//   thumb_flexion    0.646667 (0.35 + 0.40)        = 0.48500025
//   thumb_opposition 0.9 (0.30 + 0.25)             = 0.495
//   index_distal     0.554167 (0.70 + 0.50)        = 0.6650004
//   index_proximal   0.666667 * 0.60               = 0.4000002
//   middle_distal    0.532 (0.75 + 0.50)           = 0.665
//   middle_proximal  0.615385 * 0.65               = 0.40000025
//   ring             0.257895 (0.65 + 0.75 + 0.50) = 0.4900005
//   pinky            0.28 (0.60 + 0.70 + 0.45)     = 0.49
//   finger_spread    1.45 (0.10 + 0.10)            = 0.29
// SIH: thumb_flexion 1.0 (0.35 + 0.40) = 0.75; opposition 1.363637 * 0.55 = 0.75000035;
//   index 0.416667 * 1.8 = 0.7500006; middle 0.394737 * 1.9 = 0.7500003;
//   ring_little 0.20548 (1.9 + 1.75) = 0.750002.
TEST(HandsConfig, DefaultMapsOnAHandWorkedGlovePose) {
  const daemon::HandsConfig h = daemon::default_hands_config();
  const rt::GloveVec g = 0.5 * glove_ranges();
  const rt::HandVec r = map_of(h.right, g);
  const double svh[9] = {0.48500025, 0.495, 0.6650004, 0.4000002, 0.665, 0.40000025, 0.4900005, 0.49, 0.29};
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(r[i], svh[i], 1e-12) << h.right.channel_names[static_cast<std::size_t>(i)];
  const rt::HandVec l = map_of(h.left, g);
  const double sih[5] = {0.75, 0.75000035, 0.7500006, 0.7500003, 0.750002};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(l[i], sih[i], 1e-12) << h.left.channel_names[static_cast<std::size_t>(i)];
  // One joint alone: index_1 = 0.9 moves only index_proximal, by 0.666667 * 0.9.
  rt::GloveVec one = rt::GloveVec::Zero();
  one[glove_joint(Finger::kIndex, 1)] = 0.9;
  const rt::HandVec r1 = map_of(h.right, one);
  EXPECT_NEAR(r1[3], 0.6000003, 1e-12);
  EXPECT_NEAR(r1.norm(), 0.6000003, 1e-12);
}

TEST(HandsConfig, DocumentedBlockIsTheBuiltInOne) {
  std::ifstream in(std::string(TELEMAND_SOURCE_DIR) + "/docs/hands.md");
  ASSERT_TRUE(in);
  std::stringstream s;
  s << in.rdbuf();
  const std::string doc = s.str();
  const std::string open = "```yaml\nhands:\n";
  const auto b = doc.find(open);
  ASSERT_NE(b, std::string::npos) << "docs/hands.md has no ```yaml block starting with hands:";
  const auto e = doc.find("```", b + 7);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + 8, e - b - 8), daemon::kDefaultHandsYaml);
}

TEST(HandsConfig, AbsentBlockGivesDefaultsAndOneHandReplacesOnlyItsOwn) {
  const daemon::HandsConfig d = parse("instance: x\n");
  EXPECT_EQ(d.right.map.n_channels, 9);
  EXPECT_EQ(d.left.map.n_channels, 5);
  const daemon::HandsConfig h = parse(
      "hands:\n"
      "  avatar_left:\n"
      "    fingers: {index: {on_mA: 100, hysteresis_mA: 10}}\n"
      "    channels:\n"
      "      - {name: grip, glove: {index_1: 0.5, index_2: 0.25}, offset_rad: 0.1, max_rad: 1.2, rate_rad_s: 2,\n"
      "         current_limit_mA: 400, fingers: [index]}\n");
  EXPECT_EQ(h.left.type, "custom");
  ASSERT_EQ(h.left.map.n_channels, 1);
  EXPECT_EQ(h.left.channel_names[0], "grip");
  EXPECT_EQ(h.left.map.map(0, glove_joint(Finger::kIndex, 1)), 0.5);
  EXPECT_EQ(h.left.map.map(0, glove_joint(Finger::kIndex, 2)), 0.25);
  EXPECT_EQ(h.left.map.map.row(0).sum(), 0.75);
  EXPECT_EQ(h.left.map.offset_rad[0], 0.1);
  EXPECT_EQ(h.left.map.current_on_mA[1], 100.0);
  EXPECT_EQ(h.left.map.hysteresis_mA[1], 10.0);
  EXPECT_EQ(h.right.type, "svh");
  EXPECT_EQ(h.right.map.n_channels, 9);
}

TEST(HandsConfig, ErrorsNameTheKey) {
  const std::string ch =
      "    channels:\n      - {name: c, glove: {index_1: 1}, max_rad: 1, rate_rad_s: 1, current_limit_mA: 300, "
      "fingers: [index]}\n";
  const std::string fingers = "    fingers: {index: {on_mA: 100, hysteresis_mA: 10}}\n";
  EXPECT_NE(error_of("hands:\n  operator_left:\n" + fingers + ch).find("avatar_left or avatar_right"),
            std::string::npos);
  EXPECT_NE(
      error_of(
          "hands:\n  avatar_left:\n" + fingers +
          "    channels:\n      - {name: c, glove: {index_9: 1}, max_rad: 1, rate_rad_s: 1, current_limit_mA: 300}\n")
          .find("index_9"),
      std::string::npos);
  EXPECT_NE(error_of("hands:\n  avatar_left:\n    fingers: {index: {on_mA: 300, hysteresis_mA: 10}}\n" + ch)
                .find("hands.avatar_left.fingers.index.on_mA"),
            std::string::npos);
  EXPECT_NE(error_of("hands:\n  avatar_left:\n" + ch).find("hands.avatar_left.fingers.index"), std::string::npos);
  EXPECT_NE(error_of("hands:\n  avatar_left:\n    fingers: {indx: {on_mA: 100}}\n" + ch).find("indx"),
            std::string::npos);
  EXPECT_NE(error_of("hands:\n  avatar_left:\n" + fingers +
                     "    channels:\n      - {name: c, glove: {index_1: 1}, min_rad: 1, max_rad: 0.5, rate_rad_s: 1, "
                     "current_limit_mA: 300}\n")
                .find("max_rad"),
            std::string::npos);
  EXPECT_NE(
      error_of("hands:\n  avatar_left:\n" + fingers +
               "    channels:\n      - {name: c, glove: {index_1: 1}, max_rad: 1, rate: 1, current_limit_mA: 300}\n")
          .find("rate_rad_s"),
      std::string::npos);
  EXPECT_NE(error_of("hands:\n  avatar_left:\n    fingers: {}\n    channels: []\n").find("channels"),
            std::string::npos);
}
