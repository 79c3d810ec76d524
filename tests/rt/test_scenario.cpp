// Scenario parser and sampler: valid and invalid files, minimum-jerk values worked out by hand,
// velocities against finite differences, shipped scenarios.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "common/alloc_guard.hpp"
#include "telemand/config/scenario_file.hpp"
#include "telemand/rt/scenario.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

namespace telemand::rt {
namespace {

using config::kMaxScenarioBytes;
using config::load_scenario;
using config::parse_scenario;
using config::ScenarioError;

constexpr double kPi = 3.14159265358979323846;

class TempFile {
 public:
  explicit TempFile(const std::string& text, const std::string& name = "scenario.yaml") {
    dir_ = std::filesystem::temp_directory_path() /
           ("telemand_scn_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / name).string();
    std::ofstream(path_) << text;
  }
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  std::filesystem::path dir_;
  std::string path_;
};

std::string load_error(const std::string& text, std::string* path_out = nullptr) {
  TempFile f(text);
  if (path_out) *path_out = f.path();
  try {
    load_scenario(f.path());
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kValid = R"(name: test
duration_s: 5.0
hands:
  left:
    frame: start
    keyframes:
      - {t_s: 0.0, xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0], grip: 0.0}
      - {t_s: 1.0}
      - {t_s: 3.0, xyz_m: [0.2, 0, 0], rpy_rad: [0, 0, 1.5707963267948966], grip: 1.0}
  right:
    frame: common
    keyframes:
      - {t_s: 0.0, xyz_m: [0.4, -0.2, -0.3], rpy_rad: [0, 0, 0]}
      - {t_s: 2.0, xyz_m: [0.4, -0.4, -0.3]}
events:
  - {type: link_drop, start_s: 2.0, duration_s: 1.0}
  - {type: feedback_drop, start_s: 4.0, duration_s: 0.5, side: right}
)";

TEST(Scenario, ParsesValidFile) {
  TempFile f(kValid);
  const Scenario s = load_scenario(f.path());
  EXPECT_EQ(s.name, "test");
  EXPECT_DOUBLE_EQ(s.duration_s, 5.0);
  const HandTrack& l = s.hands[0];
  ASSERT_TRUE(l.scripted);
  EXPECT_EQ(l.frame, ScenarioFrame::kStart);
  ASSERT_EQ(l.keyframes.size(), 3u);
  // Omitted fields keep the previous keyframe's values.
  EXPECT_EQ(l.keyframes[1].xyz_m, Eigen::Vector3d::Zero());
  EXPECT_DOUBLE_EQ(l.keyframes[1].grip, 0.0);
  EXPECT_DOUBLE_EQ(l.keyframes[2].xyz_m.x(), 0.2);
  EXPECT_DOUBLE_EQ(l.keyframes[2].grip, 1.0);
  const HandTrack& r = s.hands[1];
  EXPECT_EQ(r.frame, ScenarioFrame::kCommon);
  EXPECT_DOUBLE_EQ(r.keyframes[1].xyz_m.y(), -0.4);
  EXPECT_DOUBLE_EQ(r.keyframes[1].xyz_m.z(), -0.3);  // kept from keyframe 0
  ASSERT_EQ(s.events.size(), 2u);
  EXPECT_EQ(s.events[0].type, ScenarioEventType::kLinkDrop);
  EXPECT_TRUE(s.events[0].left && s.events[0].right);
  EXPECT_EQ(s.events[1].type, ScenarioEventType::kFeedbackDrop);
  EXPECT_FALSE(s.events[1].left);
  EXPECT_TRUE(s.events[1].right);
}

// A device_fault event (docs/scenarios.md "events"): arm, slot (tm_slot_kind order: arm 0,
// ft_sensor 1, hand 2, glove 3, tracker 4), fault (tm_fault_kind order: fault 0, degraded 1, nan 2,
// stale 3, stall 4, wrong_size 5, slow 6), window and value as written.
TEST(Scenario, ParsesDeviceFaultEvents) {
  const Scenario s = parse_scenario(
      "name: a\nduration_s: 9\nevents:\n"
      "  - {type: device_fault, arm: avatar_left, slot: ft_sensor, fault: nan, start_s: 4, duration_s: 1}\n"
      "  - {type: device_fault, arm: operator_right, slot: tracker, fault: slow, value: 12.5, start_s: 2}\n",
      "faults.yaml");
  ASSERT_EQ(s.events.size(), 2u);
  EXPECT_EQ(s.events[0].type, ScenarioEventType::kDeviceFault);
  EXPECT_EQ(s.events[0].arm, "avatar_left");
  EXPECT_EQ(s.events[0].slot, 1u);
  EXPECT_EQ(s.events[0].fault, 2u);
  EXPECT_DOUBLE_EQ(s.events[0].start_s, 4.0);
  EXPECT_DOUBLE_EQ(s.events[0].duration_s, 1.0);
  EXPECT_EQ(s.events[1].arm, "operator_right");
  EXPECT_EQ(s.events[1].slot, 4u);
  EXPECT_EQ(s.events[1].fault, 6u);
  EXPECT_DOUBLE_EQ(s.events[1].value, 12.5);
  EXPECT_DOUBLE_EQ(s.events[1].duration_s, 0.0) << "default: to the end";
  // Not a link event: no side is dropped by it.
  EXPECT_FALSE(s.event_active(ScenarioEventType::kLinkDrop, ScenarioSide::kLeft, 4.5));
}

TEST(Scenario, ErrorNamesFileLineColumnKeyExpectedAndFound) {
  std::string path;
  const std::string msg = load_error(R"(name: demo
hands:
  left:
    keyframes:
      - {t_s: 0.0}
      - {t_s: 1.5}
      - {t_s: 1.0}
)",
                                     &path);
  EXPECT_EQ(msg,
            path + ":7:15: hands.left.keyframes[2].t_s: expected a number > 1.5 (times must increase), found \"1.0\"");
}

TEST(Scenario, UnknownKeysAreErrors) {
  const std::string m1 = load_error("name: a\nduraton_s: 3\n");
  EXPECT_NE(m1.find(":2:1: duraton_s: unknown key; did you mean 'duration_s'?"), std::string::npos) << m1;
  const std::string m2 = load_error("name: a\nhands:\n  left:\n    frme: start\n    keyframes: [{t_s: 0}]\n");
  EXPECT_NE(m2.find(":4:5: hands.left.frme: unknown key"), std::string::npos) << m2;
  const std::string m3 = load_error("name: a\nhands:\n  middle: {keyframes: [{t_s: 0}]}\n");
  EXPECT_NE(m3.find("hands.middle: unknown key (expected one of: left, right)"), std::string::npos) << m3;
  const std::string m4 = load_error("name: a\nhands:\n  left:\n    keyframes:\n      - {t_s: 0, xyz: [0, 0, 0]}\n");
  EXPECT_NE(m4.find(":5:18: hands.left.keyframes[0].xyz: unknown key"), std::string::npos) << m4;
}

TEST(Scenario, InvalidValuesAreExplained) {
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"duration_s: 3\n", ":1:1: name: expected a string, found nothing (required key missing)"},
      {"name: a\nhands:\n  left:\n    frame: tool\n    keyframes: [{t_s: 0}]\n",
       ":4:12: hands.left.frame: expected one of start, common, found \"tool\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0.5}]\n",
       "hands.left.keyframes[0].t_s: expected a finite number in [0, 0] (the first keyframe starts the scenario), "
       "found \"0.5\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, grip: 1.5}]\n",
       "hands.left.keyframes[0].grip: expected a finite number in [0, 1], found \"1.5\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, xyz_m: [0, 1]}]\n",
       "hands.left.keyframes[0].xyz_m: expected a list of 3 finite numbers in [-2, 2] (the scenario workspace), found "
       "a list of 2 entries"},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, xyz_m: [0, x, 1]}]\n",
       "hands.left.keyframes[0].xyz_m[1]: expected a finite number in [-2, 2] (the scenario workspace), found \"x\""},
      // The workspace bound (docs/scenarios.md): each coordinate in [-2, 2] m, each angle in [-2 pi, 2 pi];
      // each file is valid but for the value out of bounds.
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {t_s: 1, xyz_m: [1e308, 0, 0]}]\n",
       ":4:44: hands.left.keyframes[1].xyz_m[0]: expected a finite number in [-2, 2] (the scenario workspace), found "
       "\"1e308\""},
      {"name: a\nhands:\n  right:\n    frame: common\n    keyframes: [{t_s: 0, xyz_m: [0.4, -2.001, 0], rpy_rad: [0, "
       "0, 0]}, {t_s: 1}]\n",
       "hands.right.keyframes[0].xyz_m[1]: expected a finite number in [-2, 2] (the scenario workspace), found "
       "\"-2.001\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, rpy_rad: [0, 6.3, 0]}, {t_s: 1}]\n",
       "hands.left.keyframes[0].rpy_rad[1]: expected a finite number in [-6.28319, 6.28319] (rpy angles), found "
       "\"6.3\""},
      {"name: a\ntrackers:\n  left:\n    keyframes: [{t_s: 0, xyz_m: [0, 0, -1e9]}, {t_s: 1}]\n",
       "trackers.left.keyframes[0].xyz_m[2]: expected a finite number in [-2, 2] (the scenario workspace), found "
       "\"-1e9\""},
      {"name: a\nhands:\n  left:\n    keyframes: []\n",
       "hands.left.keyframes: expected a non-empty list of maps, found a list of 0 entries"},
      {"name: a\nhands:\n  left:\n    frame: common\n    keyframes: [{t_s: 0, xyz_m: [0, 0, 0]}]\n",
       "hands.left.keyframes[0].rpy_rad: expected a list of 3 finite numbers (frame \"common\" needs an absolute "
       "start), found nothing (required key missing)"},
      {"name: a\nduration_s: 2\nhands:\n  left:\n    keyframes: [{t_s: 0}, {t_s: 3}]\n",
       ":2:13: duration_s: expected a finite number in [3, 1e+06] (not before the last keyframe), found \"2\""},
      {"name: a\n",
       "duration_s: expected a number > 0 (no keyframe gives the length), found nothing (required key missing)"},
      {"name: a\nduration_s: 2\nevents:\n  - {type: link_lost, start_s: 1, duration_s: 1}\n",
       ":4:12: events[0].type: expected one of link_drop, feedback_drop, device_fault, found \"link_lost\""},
      // device_fault events (docs/scenarios.md "events"): each file valid but for the one key.
      {"name: a\nduration_s: 2\nevents:\n  - {type: device_fault, arm: avatar_middle, slot: arm, fault: nan, "
       "start_s: 1}\n",
       "events[0].arm: expected one of operator_left, operator_right, avatar_left, avatar_right, found "
       "\"avatar_middle\""},
      {"name: a\nduration_s: 2\nevents:\n  - {type: device_fault, arm: avatar_left, slot: ft_sensor, fault: "
       "wrong_size, start_s: 1}\n",
       "events[0].fault: expected wrong_size only for slot arm or hand (the records with a size field), found "
       "wrong_size for slot ft_sensor"},
      {"name: a\nduration_s: 2\nevents:\n  - {type: device_fault, arm: avatar_left, slot: arm, fault: stall, "
       "start_s: 1}\n",
       "events[0].duration_s: expected a finite number > 0 for a stall (the time the call blocks), found"},
      {"name: a\nduration_s: 2\nevents:\n  - {type: device_fault, arm: avatar_left, slot: hand, fault: slow, "
       "start_s: 1}\n",
       "events[0].value: expected a finite number in [0, 10000], found nothing (required key missing)"},
      {"name: a\nduration_s: 2\nevents:\n  - {type: device_fault, arm: avatar_left, slot: hand, fault: nan, "
       "start_s: 1, value: 3}\n",
       "events[0].value: expected no value (only fault: slow takes one, ms per call), found \"3\""},
      {"name: a\nduration_s: 2\nevents:\n  - {type: device_fault, arm: avatar_left, slot: hand, fault: nan, "
       "start_s: 1, side: left}\n",
       "events[0].side"},
      {"name: a\nduration_s: 2\nevents:\n  - {type: link_drop, start_s: 1, duration_s: 0}\n",
       "events[0].duration_s: expected a finite number > 0, found \"0\""},
      {"name: a\nduration_s: 2\nevents:\n  - {type: link_drop, start_s: 1, duration_s: 1, side: both}\n",
       "events[0].side: expected one of left, right, found \"both\""},
      {"name: a\nduration_s: 2\nevents: {type: link_drop}\n", "events: expected a list of maps, found a map"},
      {"name: [a\n", "expected valid YAML, found a syntax error"},
      {"- a\n- b\n", ":1:1: (top level): expected a map of keys, found a list of 2 entries"},
  };
  for (const Case& c : cases) {
    const std::string msg = load_error(c.text);
    EXPECT_NE(msg.find(c.expected), std::string::npos) << "input:\n" << c.text << "message: " << msg;
  }
}

// The bound itself is inside the workspace: [-2, 2] m and [-2 pi, 2 pi] rad are closed intervals.
TEST(Scenario, TargetsOnTheWorkspaceBoundAreAccepted) {
  const Scenario s = parse_scenario(
      "name: a\nhands:\n  left:\n    frame: common\n"
      "    keyframes: [{t_s: 0, xyz_m: [2, -2, 2], rpy_rad: [6.283185307179586, -6.283185307179586, 0]},"
      " {t_s: 1, xyz_m: [-2, 2, -2]}]\n",
      "bound.yaml");
  EXPECT_EQ(s.hands[0].keyframes[0].xyz_m, Eigen::Vector3d(2, -2, 2));
}

TEST(Scenario, RefusesMissingAndOversizedFiles) {
  try {
    load_scenario("/nonexistent/dir/x.yaml");
    FAIL();
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.yaml: cannot open"), std::string::npos);
  }
  std::string big = "name: big\nduration_s: 1\n";
  big += "# " + std::string(kMaxScenarioBytes, 'x') + "\n";
  const std::string msg = load_error(big);
  EXPECT_NE(msg.find(":1:1: (file): expected at most 1048576 bytes, found more"), std::string::npos) << msg;
}

TEST(Scenario, MinimumJerkHandValues) {
  double s = 0, ds = 0;
  minimum_jerk(0.5, s, ds);
  EXPECT_DOUBLE_EQ(s, 0.5);
  EXPECT_DOUBLE_EQ(ds, 1.875);
  minimum_jerk(0.25, s, ds);  // 10/64 - 15/256 + 6/1024; 30/16 (1 - 1/2 + 1/16)
  EXPECT_DOUBLE_EQ(s, 0.103515625);
  EXPECT_DOUBLE_EQ(ds, 1.0546875);
  minimum_jerk(-1.0, s, ds);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(ds, 0.0);
  minimum_jerk(2.0, s, ds);
  EXPECT_EQ(s, 1.0);
  EXPECT_EQ(ds, 0.0);
}

TEST(Scenario, SamplesPositionOrientationVelocityAndGrip) {
  TempFile f(kValid);
  const Scenario sc = load_scenario(f.path());
  Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  T_start.translation() = Eigen::Vector3d(0.3, 0.25, -0.2);
  T_start.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).toRotationMatrix();

  HandSample h;
  // t = 1.5: segment [1, 3], tau = 0.25 -> s = 0.103515625, ds/dt = 1.0546875 / 2.
  sc.sample(ScenarioSide::kLeft, 1.5, T_start, h);
  EXPECT_NEAR(h.p_m.x(), 0.3 + 0.2 * 0.103515625, 1e-12);
  EXPECT_NEAR(h.p_m.y(), 0.25, 1e-12);
  EXPECT_NEAR(h.v_m_s.x(), 0.2 * 1.0546875 / 2.0, 1e-12);
  EXPECT_NEAR(h.grip, 0.103515625, 1e-12);
  // Orientation: yaw 0 -> pi/2 about the common z, applied on top of the start orientation.
  const Eigen::Matrix3d R_expected =
      Eigen::AngleAxisd(0.103515625 * kPi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T_start.linear();
  EXPECT_LT((h.quat.toRotationMatrix() - R_expected).norm(), 1e-12);
  EXPECT_NEAR(h.w_rad_s.z(), 1.0546875 / 2.0 * kPi / 2, 1e-12);
  EXPECT_NEAR(h.w_rad_s.head<2>().norm(), 0.0, 1e-12);

  // Hold before the first keyframe's blend and after the last one.
  sc.sample(ScenarioSide::kLeft, 0.5, T_start, h);
  EXPECT_NEAR((h.p_m - T_start.translation()).norm(), 0.0, 1e-15);
  EXPECT_EQ(h.v_m_s.norm(), 0.0);
  sc.sample(ScenarioSide::kLeft, 4.0, T_start, h);
  EXPECT_NEAR(h.p_m.x(), 0.5, 1e-12);
  EXPECT_EQ(h.v_m_s.norm(), 0.0);
  EXPECT_DOUBLE_EQ(h.grip, 1.0);

  // Frame "common" ignores the start pose.
  sc.sample(ScenarioSide::kRight, 1.0, T_start, h);  // tau 0.5
  EXPECT_NEAR(h.p_m.y(), -0.3, 1e-12);
  EXPECT_NEAR(h.p_m.x(), 0.4, 1e-12);
  EXPECT_NEAR(h.v_m_s.y(), -0.2 * 1.875 / 2.0, 1e-12);
}

TEST(Scenario, VelocitiesMatchFiniteDifferences) {
  const Scenario sc = parse_scenario(R"(name: fd
hands:
  left:
    keyframes:
      - {t_s: 0, xyz_m: [0, 0, 0], rpy_rad: [0.1, -0.2, 0.3]}
      - {t_s: 1.7, xyz_m: [0.1, -0.05, 0.2], rpy_rad: [0.9, 0.4, -1.2]}
      - {t_s: 2.5, xyz_m: [-0.1, 0.0, 0.1], rpy_rad: [-0.3, 0.2, 2.5]}
)",
                                     "inline");
  Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  T_start.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const double h = 1e-6;
  for (double t = 0.05; t < 2.5; t += 0.173) {
    HandSample a, b, c;
    sc.sample(ScenarioSide::kLeft, t - h, T_start, a);
    sc.sample(ScenarioSide::kLeft, t, T_start, b);
    sc.sample(ScenarioSide::kLeft, t + h, T_start, c);
    const Eigen::Vector3d v_fd = (c.p_m - a.p_m) / (2 * h);
    const Eigen::AngleAxisd dR(c.quat.toRotationMatrix() * a.quat.toRotationMatrix().transpose());
    const Eigen::Vector3d w_fd = dR.angle() * dR.axis() / (2 * h);
    EXPECT_LT((v_fd - b.v_m_s).norm(), 1e-6) << "t = " << t;
    EXPECT_LT((w_fd - b.w_rad_s).norm(), 1e-6) << "t = " << t;
  }
}

// Human-like motion (docs/scenarios.md "Human-like motion"): a move given by its peak speed.
// Minimum jerk over d in T: x(T/2) = d/2, peak speed ds/dtau(1/2)/T · d = 1.875 d/T, velocity and
// acceleration zero at both ends. d = 0.2 m at 0.5 m/s -> T = 1.875 · 0.2 / 0.5 = 0.75 s.
TEST(Scenario, PeakSpeedSetsTheMoveDuration) {
  const Scenario sc = parse_scenario(
      "name: fast\nhands:\n  left:\n    keyframes:\n      - {t_s: 0}\n      - {t_s: 1.0}\n"
      "      - {peak_speed_m_s: 0.5, xyz_m: [0.12, 0.16, 0]}\n      - {t_s: 2.5}\n",
      "fast.yaml");
  const auto& kf = sc.hands[0].keyframes;
  ASSERT_EQ(kf.size(), 4u);
  EXPECT_NEAR(kf[2].t_s, 1.75, 1e-12);  // 1.0 + 0.75
  EXPECT_NEAR(sc.duration_s, 2.5, 1e-12);
  const Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d u(0.6, 0.8, 0.0);  // the move's direction (0.12, 0.16) / 0.2
  HandSample h;
  sc.sample(ScenarioSide::kLeft, 1.0 + 0.375, T0, h);  // T/2
  EXPECT_NEAR((h.p_m - 0.1 * u).norm(), 0.0, 1e-12);
  EXPECT_NEAR(h.v_m_s.norm(), 0.5, 1e-12);
  EXPECT_NEAR(h.v_m_s.dot(u), 0.5, 1e-12);
  // The peak over the move, sampled every 0.1 ms, is the one at T/2.
  double peak = 0.0;
  for (int i = 0; i <= 7500; ++i) {
    sc.sample(ScenarioSide::kLeft, 1.0 + 1e-4 * i, T0, h);
    peak = std::max(peak, h.v_m_s.norm());
  }
  EXPECT_NEAR(peak, 0.5, 1e-9);
  // Ends at rest: velocity 0 and acceleration ~0 (central difference of the velocity over ±1 µs;
  // minimum jerk's acceleration is 60 tau (1 - tau)(1 - 2 tau) d/T², 1.7e-4 m/s² at 1 µs).
  for (const double t_end : {1.0, 1.75}) {
    sc.sample(ScenarioSide::kLeft, t_end, T0, h);
    EXPECT_NEAR(h.v_m_s.norm(), 0.0, 1e-12) << t_end;
    HandSample a, b;
    sc.sample(ScenarioSide::kLeft, t_end - 1e-6, T0, a);
    sc.sample(ScenarioSide::kLeft, t_end + 1e-6, T0, b);
    EXPECT_LT((b.v_m_s - a.v_m_s).norm() / 2e-6, 1e-3) << t_end;
  }
  sc.sample(ScenarioSide::kLeft, 1.75, T0, h);
  EXPECT_NEAR((h.p_m - 0.2 * u).norm(), 0.0, 1e-12);
}

// A wave of A = 0.05 m at 2 Hz, 2 cycles along y from the keyframe at 1 s (xyz [0.1, 0, 0]):
// turning points +A at 1.125 s, -A at 1.375, +A at 1.625, -A at 1.875 s, back at 2.0 s; the
// half swings peak at 1.875 · 2A / (T/2) = 7.5 A f = 0.75 m/s at the centre, as do the quarter
// moves (1.875 A / (T/4)).
TEST(Scenario, WaveIsMinimumJerkSwingsBetweenTurningPoints) {
  const Scenario sc = parse_scenario(
      "name: wave\nhands:\n  right:\n    keyframes:\n      - {t_s: 0}\n      - {t_s: 1.0, xyz_m: [0.1, 0, 0], grip: "
      "0.5}\n      - wave: {amplitude_m: 0.05, frequency_hz: 2.0, axis: y, cycles: 2}\n      - {t_s: 3.0}\n",
      "wave.yaml");
  const auto& kf = sc.hands[1].keyframes;
  ASSERT_EQ(kf.size(), 2u + 5u + 1u);
  const double times[] = {1.125, 1.375, 1.625, 1.875, 2.0};
  const double ys[] = {0.05, -0.05, 0.05, -0.05, 0.0};
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(kf[2 + i].t_s, times[i], 1e-12) << i;
    EXPECT_NEAR(kf[2 + i].xyz_m.y(), ys[i], 1e-12) << i;
    EXPECT_NEAR(kf[2 + i].xyz_m.x(), 0.1, 1e-12) << i;
    EXPECT_DOUBLE_EQ(kf[2 + i].grip, 0.5) << i;
  }
  const Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
  HandSample h;
  sc.sample(ScenarioSide::kRight, 1.25, T0, h);  // centre of the first half swing, going -y
  EXPECT_NEAR(h.p_m.y(), 0.0, 1e-12);
  EXPECT_NEAR(h.v_m_s.y(), -0.75, 1e-12);
  sc.sample(ScenarioSide::kRight, 1.0625, T0, h);  // middle of the first quarter move
  EXPECT_NEAR(h.p_m.y(), 0.025, 1e-12);
  EXPECT_NEAR(h.v_m_s.y(), 0.75, 1e-12);
  sc.sample(ScenarioSide::kRight, 1.625, T0, h);  // a turning point: at rest
  EXPECT_NEAR(h.p_m.y(), 0.05, 1e-12);
  EXPECT_NEAR(h.v_m_s.norm(), 0.0, 1e-12);
  sc.sample(ScenarioSide::kRight, 2.5, T0, h);  // after the wave: back where it started
  EXPECT_NEAR((h.p_m - Eigen::Vector3d(0.1, 0, 0)).norm(), 0.0, 1e-12);
}

TEST(Scenario, HumanLikeMotionErrorsNameTheKey) {
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {t_s: 1, peak_speed_m_s: 0.5, xyz_m: [0.1, 0, 0]}]\n",
       ":4:52: hands.left.keyframes[1].peak_speed_m_s: expected either t_s or peak_speed_m_s (the speed sets the "
       "time), found \"0.5\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, xyz_m: [0.1, 0, 0]}, {peak_speed_m_s: 0.5, xyz_m: [0.1, "
       "0, 0]}]\n",
       "hands.left.keyframes[1].peak_speed_m_s: expected a keyframe whose xyz_m differs from the previous one (the "
       "speed sets the time of the move), found \"0.5\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {peak_speed_m_s: 0, xyz_m: [0.1, 0, 0]}]\n",
       "hands.left.keyframes[1].peak_speed_m_s: expected a finite number in [0.001, 5] (m/s), found \"0\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, peak_speed_m_s: 1}]\n",
       "hands.left.keyframes[0].peak_speed_m_s: expected no speed in the first keyframe"},
      {"name: a\nhands:\n  left:\n    keyframes: [{xyz_m: [0, 0, 0]}, {t_s: 1}]\n",
       "hands.left.keyframes[0].t_s: expected a finite number in [0, 0]"},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {xyz_m: [0.1, 0, 0]}]\n",
       "hands.left.keyframes[1].t_s: expected a number > 0 (times must increase), or peak_speed_m_s, found nothing"},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {wave: {amplitude_m: 0.1, frequency_hz: 1, axis: w, "
       "cycles: 2}}]\n",
       ":4:76: hands.left.keyframes[1].wave.axis: expected one of x, y, z, found \"w\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {wave: {amplitude_m: 0.1, frequency_hz: 1, axis: y, "
       "cycles: 0}}]\n",
       "hands.left.keyframes[1].wave.cycles: expected an integer in [1, 100], found \"0\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {wave: {amplitude_m: 0.1, frequency_hz: 1, axis: y}}]\n",
       "hands.left.keyframes[1].wave.cycles: expected an integer in [1, 100], found nothing (required key missing)"},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {wave: {amplitude_m: 0.1, frequency_hz: 1, axis: y, "
       "cycles: 1}, t_s: 2}]\n",
       "hands.left.keyframes[1].t_s: unknown key"},
      {"name: a\nhands:\n  left:\n    frame: common\n    keyframes: [{t_s: 0, xyz_m: [0, 1.95, 0], rpy_rad: [0, 0, "
       "0]}, {wave: {amplitude_m: 0.1, frequency_hz: 1, axis: y, cycles: 1}}]\n",
       "hands.left.keyframes[1].wave.amplitude_m: expected a number that keeps the wave in [-2, 2] m (the scenario "
       "workspace) about 0, 1.95, 0, found \"0.1\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0}, {wave: {amplitude_m: 0.1, frequency_hz: 1, axis: y, "
       "cycles: 1}}, {t_s: 0.5}]\n",
       "hands.left.keyframes[2].t_s: expected a number > 1 (times must increase), found \"0.5\""},
      {"name: a\nhands:\n  left:\n    keyframes: [{t_s: 0, wave: {amplitude_m: 0.1}}]\n",
       "hands.left.keyframes[0].wave: expected a first keyframe with t_s: 0"},
  };
  for (const Case& c : cases) {
    const std::string msg = load_error(c.text);
    EXPECT_NE(msg.find(c.expected), std::string::npos) << "input:\n" << c.text << "message: " << msg;
  }
}

TEST(Scenario, UnscriptedSideHoldsStartPose) {
  const Scenario sc = parse_scenario("name: x\nduration_s: 2\nhands:\n  left:\n    keyframes: [{t_s: 0}]\n", "x");
  EXPECT_FALSE(sc.hands[1].scripted);
  Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  T_start.translation() = Eigen::Vector3d(1, 2, 3);
  HandSample h;
  sc.sample(ScenarioSide::kRight, 1.0, T_start, h);
  EXPECT_EQ(h.p_m, Eigen::Vector3d(1, 2, 3));
}

TEST(Scenario, TimeLoopsAndEventsApplyPerSide) {
  TempFile f(kValid);
  const Scenario sc = load_scenario(f.path());
  EXPECT_DOUBLE_EQ(sc.scenario_time(7.5, true), 2.5);
  EXPECT_DOUBLE_EQ(sc.scenario_time(7.5, false), 7.5);
  EXPECT_DOUBLE_EQ(sc.scenario_time(-1.0, true), 0.0);
  EXPECT_FALSE(sc.event_active(ScenarioEventType::kLinkDrop, ScenarioSide::kLeft, 1.99));
  EXPECT_TRUE(sc.event_active(ScenarioEventType::kLinkDrop, ScenarioSide::kLeft, 2.0));
  EXPECT_TRUE(sc.event_active(ScenarioEventType::kLinkDrop, ScenarioSide::kRight, 2.99));
  EXPECT_FALSE(sc.event_active(ScenarioEventType::kLinkDrop, ScenarioSide::kRight, 3.0));
  EXPECT_TRUE(sc.event_active(ScenarioEventType::kFeedbackDrop, ScenarioSide::kRight, 4.2));
  EXPECT_FALSE(sc.event_active(ScenarioEventType::kFeedbackDrop, ScenarioSide::kLeft, 4.2));
}

TEST(Scenario, SamplingAllocatesNothing) {
  TempFile f(kValid);
  const Scenario sc = load_scenario(f.path());
  const Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  HandSample h;
  double sum = 0.0;
  const telemand::test::AllocGuard guard;
  for (int i = 0; i < 1000; ++i) {
    const double t = sc.scenario_time(i * 0.013, true);
    sc.sample(i % 2 ? ScenarioSide::kLeft : ScenarioSide::kRight, t, T_start, h);
    sum += h.p_m.x() + (sc.event_active(ScenarioEventType::kLinkDrop, ScenarioSide::kLeft, t) ? 1 : 0);
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(sum));
}

// The shipped scenarios parse and say what docs/scenarios.md promises.
TEST(Scenario, ShippedScenariosParse) {
  const std::string dir = std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios/";
  for (const char* name : {"demo.yaml", "reach_press.yaml", "link_loss.yaml"}) {
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(dir + name);
    EXPECT_GT(s.duration_s, 5.0);
    EXPECT_TRUE(s.hands[0].scripted);
    EXPECT_TRUE(s.hands[1].scripted);
  }
  const Scenario rp = load_scenario(dir + "reach_press.yaml");
  for (const HandTrack& h : rp.hands) {
    double x_max = 0, y_abs_max = 0, z_min = 0;
    for (const HandKeyframe& k : h.keyframes) {
      x_max = std::max(x_max, k.xyz_m.x());
      y_abs_max = std::max(y_abs_max, std::abs(k.xyz_m.y()));
      z_min = std::min(z_min, k.xyz_m.z());
    }
    EXPECT_DOUBLE_EQ(x_max, 0.20);
    EXPECT_DOUBLE_EQ(y_abs_max, 0.15);
    EXPECT_DOUBLE_EQ(z_min, -0.15);
    EXPECT_EQ(h.keyframes.back().xyz_m, Eigen::Vector3d::Zero());  // back at the start
  }
  // fast_reach.yaml (docs/scenarios.md): 0.25 m at 0.5 m/s takes 1.875 · 0.25 / 0.5 = 0.9375 s; the
  // outward reach of |(0.05, 0.15)| = 0.158114 m takes 0.592927 s; the wave (2 cycles at 1.25 Hz
  // from 9.5 s) adds 5 keyframes and ends at 11.1 s.
  const Scenario fr = load_scenario(dir + "fast_reach.yaml");
  EXPECT_DOUBLE_EQ(fr.duration_s, 12.5);
  for (const HandTrack& h : fr.hands) {
    ASSERT_EQ(h.keyframes.size(), 16u);
    EXPECT_NEAR(h.keyframes[2].t_s, 4.4375, 1e-12);
    EXPECT_NEAR(h.keyframes[4].t_s, 6.4375, 1e-12);
    EXPECT_NEAR(h.keyframes[6].t_s, 7.0 + 1.875 * std::sqrt(0.05 * 0.05 + 0.15 * 0.15) / 0.5, 1e-12);
    EXPECT_NEAR(h.keyframes[10].t_s, 9.5 + 0.2, 1e-12);  // the first turning point, a quarter period in
    EXPECT_NEAR(h.keyframes[10].xyz_m.z(), 0.05, 1e-12);
    EXPECT_NEAR(h.keyframes[14].t_s, 11.1, 1e-12);
    EXPECT_EQ(h.keyframes[14].xyz_m, Eigen::Vector3d::Zero());
  }
  const Scenario ll = load_scenario(dir + "link_loss.yaml");
  ASSERT_EQ(ll.events.size(), 1u);
  EXPECT_EQ(ll.events[0].type, ScenarioEventType::kLinkDrop);
  EXPECT_DOUBLE_EQ(ll.events[0].duration_s, 1.0);
}

}  // namespace
}  // namespace telemand::rt
