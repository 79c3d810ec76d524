// Scenario files: the schema of docs/scenarios.md read through the strict YAML reader.
#include "telemand/config/scenario_file.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <sstream>
#include <vector>

#include "telemand/config/yaml_reader.hpp"

namespace telemand::config {
namespace {

using rt::HandKeyframe;
using rt::HandTrack;
using rt::Scenario;
using rt::ScenarioEvent;
using rt::ScenarioEventType;
using rt::ScenarioFrame;
using rt::ScenarioSide;

std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// Refuses every key of `m` but `keys` before any value is read (a misspelt key is the error to
// report, not the required key it leaves missing).
void only(MapReader& m, std::initializer_list<const char*> keys) {
  for (const char* k : keys) m.allow(k);
  m.finish();
}

Eigen::Vector3d vector3(MapReader& m, const std::string& key, double bound, const std::string& note) {
  const std::vector<double> v = m.numbers(key, 3, std::nullopt, -bound, bound, note);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

ScenarioSide side_of(int i) { return i == 0 ? ScenarioSide::kLeft : ScenarioSide::kRight; }
const char* side_name(ScenarioSide s) { return s == ScenarioSide::kLeft ? "left" : "right"; }

// The peak speed of a minimum-jerk move over d in T: 1.875 d / T (ds/dtau at tau = 1/2).
constexpr double kMinimumJerkPeak = 1.875;

// A wave (docs/scenarios.md "Waves"): n cycles of amplitude A along a common-frame axis about the
// previous keyframe's position, as minimum-jerk moves between the turning points — a quarter cycle
// out to +A, 2n - 1 half cycles between +A and -A, a quarter cycle back — so every move peaks at
// 7.5 A f and the hand is at rest only at the turning points. Orientation, grip and the tracker's
// levels are held.
void append_wave(MapReader& w, HandTrack& track) {
  only(w, {"amplitude_m", "frequency_hz", "axis", "cycles"});
  const double a = w.number("amplitude_m", std::nullopt, 1e-3, 0.5, "m");
  const double f = w.number("frequency_hz", std::nullopt, 0.05, 5.0, "Hz");
  const std::string axis = w.choice("axis", {"x", "y", "z"});
  const long n = w.integer("cycles", std::nullopt, 1, 100);
  const HandKeyframe start = track.keyframes.back();
  Eigen::Vector3d e = Eigen::Vector3d::Zero();
  e[axis == "x" ? 0 : axis == "y" ? 1 : 2] = 1.0;
  for (const double sign : {1.0, -1.0}) {
    const Eigen::Vector3d p = start.xyz_m + sign * a * e;
    if (p.cwiseAbs().maxCoeff() > kScenarioWorkspace_m) {
      w.fail("amplitude_m", "a number that keeps the wave in [-2, 2] m (the scenario workspace) about " +
                                format_number(start.xyz_m[0]) + ", " + format_number(start.xyz_m[1]) + ", " +
                                format_number(start.xyz_m[2]),
             w.found("amplitude_m"));
    }
  }
  const double period = 1.0 / f;
  HandKeyframe kf = start;
  double t = start.t_s + 0.25 * period;
  for (long half = 0; half < 2 * n; ++half) {
    kf.t_s = t;
    kf.xyz_m = start.xyz_m + (half % 2 == 0 ? a : -a) * e;
    track.keyframes.push_back(kf);
    t += 0.5 * period;
  }
  kf.t_s = start.t_s + static_cast<double>(n) * period;
  kf.xyz_m = start.xyz_m;
  track.keyframes.push_back(kf);
}

// A hand track (section "hands") or a tracker track (section "trackers": clutch/button instead of grip).
HandTrack parse_hand(MapReader& h, bool tracker) {
  only(h, {"frame", "keyframes"});
  HandTrack track;
  track.scripted = true;
  if (h.has("frame")) {
    track.frame = h.choice("frame", {"start", "common"}) == "start" ? ScenarioFrame::kStart : ScenarioFrame::kCommon;
  }
  std::vector<MapReader> keyframes = h.maps("keyframes", 1);
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    MapReader& k = keyframes[i];
    if (i == 0 && k.has("wave")) {
      k.fail("wave", "a first keyframe with t_s: 0 (a wave starts at the previous keyframe's pose)", k.found("wave"));
    }
    if (i > 0 && k.has("wave")) {
      only(k, {"wave"});
      MapReader w = k.map("wave");
      append_wave(w, track);
      continue;
    }
    if (tracker) {
      only(k, {"t_s", "peak_speed_m_s", "xyz_m", "rpy_rad", "clutch", "button"});
    } else {
      only(k, {"t_s", "peak_speed_m_s", "xyz_m", "rpy_rad", "grip"});
    }
    HandKeyframe kf;
    if (i == 0) {
      if (k.has("peak_speed_m_s")) {
        k.fail("peak_speed_m_s", "no speed in the first keyframe (it is the start pose at t_s: 0)",
               k.found("peak_speed_m_s"));
      }
      kf.t_s = k.number("t_s", std::nullopt, 0.0, 0.0, "the first keyframe starts the scenario");
      if (track.frame == ScenarioFrame::kCommon) {
        for (const char* key : {"xyz_m", "rpy_rad"}) {
          if (!k.has(key)) {
            k.fail(key, "a list of 3 finite numbers (frame \"common\" needs an absolute start)", k.found(key));
          }
        }
      }
    } else {
      const HandKeyframe& prev = track.keyframes.back();
      kf = prev;  // omitted fields keep the previous keyframe's value
      if (k.has("peak_speed_m_s")) {
        // The move's duration from its peak speed: a minimum-jerk move over d peaks at 1.875 d / T.
        if (k.has("t_s")) {
          k.fail("peak_speed_m_s", "either t_s or peak_speed_m_s (the speed sets the time)", k.found("peak_speed_m_s"));
        }
        const double v = k.number("peak_speed_m_s", std::nullopt, 1e-3, 5.0, "m/s");
        const Eigen::Vector3d to =
            k.has("xyz_m") ? vector3(k, "xyz_m", kScenarioWorkspace_m, "the scenario workspace") : prev.xyz_m;
        const double d = (to - prev.xyz_m).norm();
        if (!(d > 0.0)) {
          k.fail("peak_speed_m_s", "a keyframe whose xyz_m differs from the previous one (the speed sets the time of the move)",
                 k.found("peak_speed_m_s"));
        }
        kf.t_s = prev.t_s + kMinimumJerkPeak * d / v;
      } else {
        const std::string expected = "a number > " + format_number(prev.t_s) + " (times must increase)";
        if (!k.has("t_s")) k.fail("t_s", expected + ", or peak_speed_m_s", k.found("t_s"));
        const double t = k.number("t_s", std::nullopt, -1e300, 1e6);
        if (!(t > prev.t_s)) k.fail("t_s", expected, k.found("t_s"));
        kf.t_s = t;
      }
    }
    if (k.has("xyz_m")) kf.xyz_m = vector3(k, "xyz_m", kScenarioWorkspace_m, "the scenario workspace");
    if (k.has("rpy_rad")) kf.rpy_rad = vector3(k, "rpy_rad", kScenarioAngleBound_rad, "rpy angles");
    if (!tracker) kf.grip = k.number("grip", kf.grip, 0.0, 1.0);
    if (tracker) {
      kf.clutch = k.boolean("clutch", kf.clutch);
      kf.button = k.boolean("button", kf.button);
    }
    kf.quat = Eigen::Quaterniond(rt::rpy_to_matrix(kf.rpy_rad));
    if (!track.keyframes.empty() && track.keyframes.back().quat.dot(kf.quat) < 0.0) {
      kf.quat.coeffs() = -kf.quat.coeffs();  // same rotation; makes slerp take the short way
    }
    track.keyframes.push_back(kf);
  }
  return track;
}

// device_fault: a fault the fault_inject backend plays in one slot of one arm (docs/scenarios.md).
ScenarioEvent parse_device_fault(MapReader& e) {
  only(e, {"type", "start_s", "duration_s", "arm", "slot", "fault", "value"});
  ScenarioEvent ev;
  ev.type = ScenarioEventType::kDeviceFault;
  ev.arm = e.choice("arm", {"operator_left", "operator_right", "avatar_left", "avatar_right"});
  const std::vector<std::string> slots = {"arm", "ft_sensor", "hand", "glove", "tracker"};
  const std::string slot = e.choice("slot", slots);
  ev.slot = static_cast<std::uint32_t>(std::find(slots.begin(), slots.end(), slot) - slots.begin());
  const std::vector<std::string> kinds = {"fault", "degraded", "nan", "stale", "stall", "wrong_size", "slow"};
  const std::string kind = e.choice("fault", kinds);
  ev.fault = static_cast<std::uint32_t>(std::find(kinds.begin(), kinds.end(), kind) - kinds.begin());
  if (kind == "wrong_size" && slot != "arm" && slot != "hand") {
    e.fail("fault", "wrong_size only for slot arm or hand (the records with a size field)",
           "wrong_size for slot " + slot);
  }
  ev.start_s = e.number("start_s", std::nullopt, 0.0, 1e6);
  ev.duration_s = e.number("duration_s", 0.0, 0.0, 1e6);
  if (kind == "stall" && ev.duration_s < 1e-9) {
    e.fail("duration_s", "a finite number > 0 for a stall (the time the call blocks)", e.found("duration_s"));
  }
  if (kind == "slow") {
    ev.value = e.number("value", std::nullopt, 0.0, 1e4);
    if (ev.value < 1e-9) e.fail("value", "the time per call in ms, > 0", e.found("value"));
  } else if (e.has("value")) {
    e.fail("value", "no value (only fault: slow takes one, ms per call)", e.found("value"));
  }
  return ev;
}

ScenarioEvent parse_event(MapReader& e) {
  if (e.has("type") && e.choice("type", {"link_drop", "feedback_drop", "device_fault"}) == "device_fault") {
    return parse_device_fault(e);
  }
  only(e, {"type", "start_s", "duration_s", "side"});
  ScenarioEvent ev;
  ev.type = e.choice("type", {"link_drop", "feedback_drop"}) == "link_drop" ? ScenarioEventType::kLinkDrop
                                                                            : ScenarioEventType::kFeedbackDrop;
  ev.start_s = e.number("start_s", std::nullopt, 0.0, 1e6);
  ev.duration_s = e.number("duration_s", std::nullopt, 0.0, 1e6);
  if (ev.duration_s < 1e-9) e.fail("duration_s", "a finite number > 0", e.found("duration_s"));
  if (e.has("side")) {
    if (e.choice("side", {"left", "right"}) == "left") {
      ev.right = false;
    } else {
      ev.left = false;
    }
  }
  return ev;
}

Scenario parse_root(const YAML::Node& root, const std::string& source) {
  MapReader top(source, root, "");
  only(top, {"name", "duration_s", "hands", "trackers", "events"});

  Scenario s;
  s.source = source;
  s.name = top.string("name");
  if (s.name.empty()) top.fail("name", "a non-empty string", top.found("name"));

  double last_keyframe_s = 0.0;
  for (const bool tracker : {false, true}) {
    const char* section = tracker ? "trackers" : "hands";
    if (!top.has(section)) continue;
    MapReader sides = top.map(section);
    only(sides, {"left", "right"});
    auto& tracks = tracker ? s.trackers : s.hands;
    for (int i = 0; i < 2; ++i) {
      const std::string side = side_name(side_of(i));
      if (!sides.has(side)) continue;
      MapReader h = sides.map(side);
      tracks[static_cast<std::size_t>(i)] = parse_hand(h, tracker);
      last_keyframe_s = std::max(last_keyframe_s, tracks[static_cast<std::size_t>(i)].keyframes.back().t_s);
    }
  }
  for (auto* tracks : {&s.hands, &s.trackers}) {
    for (auto& h : *tracks) {
      if (!h.scripted) h.keyframes.assign(1, HandKeyframe{});  // hold the start pose
    }
  }

  if (top.has("duration_s")) {
    const double min = std::max(last_keyframe_s, 1e-3);
    s.duration_s = top.number("duration_s", std::nullopt, min, 1e6, "not before the last keyframe");
  } else {
    if (last_keyframe_s <= 0.0) {
      top.fail("duration_s", "a number > 0 (no keyframe gives the length)", top.found("duration_s"));
    }
    s.duration_s = last_keyframe_s;
  }

  for (MapReader& e : top.maps("events")) s.events.push_back(parse_event(e));
  return s;
}

}  // namespace

// ------------------------------------------------------------------------------- parsing ------

Scenario parse_scenario(const std::string& yaml_text, const std::string& source) {
  // Every error is the reader's ConfigError ("file:line:col: key: expected ..., found ..."),
  // syntax and the reader's limits (nesting, alias expansion, duplicate or non-scalar keys, a
  // second document) included.
  try {
    return parse_root(parse_yaml_text(yaml_text, source, kMaxScenarioBytes), source);
  } catch (const ConfigError& e) {
    throw ScenarioError(e.what());
  }
}

Scenario load_scenario(const std::string& path) {
  std::string text;
  try {
    text = read_config_file(path, kMaxScenarioBytes);
  } catch (const ConfigError& e) {
    throw ScenarioError(e.what());
  }
  return parse_scenario(text, path);
}

}  // namespace telemand::config
