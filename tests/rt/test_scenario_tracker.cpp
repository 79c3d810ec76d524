// Scenario `trackers:` (tracker mode's scripted input device, docs/scenarios.md): parsing, the
// levels of clutch and button, the pose blend on hand-worked values, errors.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "telemand/config/scenario_file.hpp"
#include "telemand/rt/scenario.hpp"

using namespace telemand::rt;
using namespace telemand::config;

namespace {

const char* kText = R"(name: t
trackers:
  right:
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0]}
      - {t_s: 1.0, clutch: true}
      - {t_s: 3.0, xyz_m: [0.2, 0, 0], rpy_rad: [0, 0, 0.4]}
      - {t_s: 3.5, button: true}
      - {t_s: 3.6, button: false, clutch: false}
)";

std::string error_of(const std::string& text) {
  try {
    parse_scenario(text, "s.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(ScenarioTracker, LevelsHoldFromTheirKeyframeAndThePoseBlendsAsAHand) {
  const Scenario s = parse_scenario(kText, "t.yaml");
  EXPECT_DOUBLE_EQ(s.duration_s, 3.6);  // the trackers' last keyframe gives the length
  EXPECT_TRUE(s.trackers[1].scripted);
  EXPECT_FALSE(s.trackers[0].scripted);
  EXPECT_FALSE(s.hands[1].scripted);
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.translation() = Eigen::Vector3d(0.4, -0.2, 1.0);
  HandSample h;
  const auto at = [&](double t) {
    s.sample_tracker(ScenarioSide::kRight, t, start, h);
    return h;
  };
  EXPECT_FALSE(at(0.5).clutch);
  EXPECT_TRUE(at(1.0).clutch);  // from the keyframe's time on
  EXPECT_FALSE(at(1.0).button);
  // Halfway through 1..3 s: s(1/2) = 1/2 of the minimum jerk blend: x = 0.4 + 0.1, yaw 0.2.
  const HandSample mid = at(2.0);
  EXPECT_NEAR((mid.p_m - Eigen::Vector3d(0.5, -0.2, 1.0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(mid.quat).angle(), 0.2, 1e-12);
  EXPECT_TRUE(mid.clutch);
  EXPECT_TRUE(at(3.55).button);
  EXPECT_TRUE(at(3.55).clutch);
  EXPECT_FALSE(at(3.6).button);
  EXPECT_FALSE(at(10.0).clutch);  // after the last keyframe: its levels
  EXPECT_NEAR((at(10.0).p_m - Eigen::Vector3d(0.6, -0.2, 1.0)).norm(), 0.0, 1e-12);
  EXPECT_FALSE(at(-1.0).clutch);
  // The left side is not scripted: start pose, nothing pressed.
  s.sample_tracker(ScenarioSide::kLeft, 2.0, start, h);
  EXPECT_NEAR((h.p_m - start.translation()).norm(), 0.0, 1e-12);
  EXPECT_FALSE(h.clutch || h.button);
}

TEST(ScenarioTracker, ErrorsNameTheKey) {
  const std::string g = error_of("name: t\ntrackers:\n  right:\n    keyframes:\n      - {t_s: 0, grip: 0.5}\n");
  EXPECT_NE(g.find("s.yaml:5:18: trackers.right.keyframes[0].grip: unknown key (expected one of: button, clutch, "
                   "peak_speed_m_s, rpy_rad, t_s, xyz_m)"),
            std::string::npos)
      << g;
  const std::string e = error_of("name: t\ntrackers:\n  right:\n    keyframes:\n      - {t_s: 0, clutch: maybe}\n");
  EXPECT_NE(e.find("trackers.right.keyframes[0].clutch: expected true or false, found \"maybe\""), std::string::npos)
      << e;
  const std::string h = error_of("name: t\nhands:\n  right:\n    keyframes:\n      - {t_s: 0, clutch: true}\n");
  EXPECT_NE(h.find("hands.right.keyframes[0].clutch: unknown key"), std::string::npos) << h;
  const std::string m = error_of("name: t\ntrackers:\n  middle: {}\n");
  EXPECT_NE(m.find("trackers.middle: unknown key (expected one of: left, right)"), std::string::npos) << m;
}
