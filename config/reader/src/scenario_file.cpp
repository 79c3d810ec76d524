// Scenario files: the schema of docs/scenarios.md read through the strict YAML reader.
#include "telemand/config/scenario_file.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <iterator>
#include <sstream>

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

// ---------------------------------------------------------------- strict YAML reading --------

std::string shown(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return node.Scalar().empty() ? "an empty value" : node.Scalar();
  if (node.IsSequence()) return "a sequence of " + std::to_string(node.size());
  return "a map";
}

std::string position(const std::string& source, const YAML::Mark& mark) {
  std::string s = "scenario " + source;
  if (mark.line >= 0) s += ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
  return s;
}

std::string format_number(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// One map being read: knows its dotted path, the mark to cite when a key is missing, and which
// keys are allowed, so that finish() can reject the rest.
class MapView {
 public:
  MapView(const std::string& source, const YAML::Node& node, std::string path, const YAML::Mark& mark)
      : source_(source), node_(node), path_(std::move(path)), mark_(mark) {}

  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  [[noreturn]] void fail_at(const YAML::Mark& mark, const std::string& key, const std::string& expected,
                            const std::string& found) const {
    throw ScenarioError(position(source_, mark) + ": " + key_path(key) + ": expected " + expected + ", found " +
                        found);
  }
  [[noreturn]] void fail(const std::string& key, const std::string& expected) const {
    const YAML::Node n = node_[key];
    fail_at(n.IsDefined() ? n.Mark() : mark_, key, expected, n.IsDefined() ? shown(n) : "no such key");
  }

  bool has(const std::string& key) const { return node_[key].IsDefined(); }
  YAML::Node get(const std::string& key) const { return node_[key]; }
  const YAML::Mark& mark() const { return mark_; }

  /// Every key must be one of `allowed`.
  void only(std::initializer_list<const char*> allowed) const {
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      const std::string key = it->first.Scalar();
      if (std::none_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; })) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        throw ScenarioError(position(source_, it->first.Mark()) + ": " + key_path(key) +
                            ": unknown key; expected one of: " + list);
      }
    }
  }

  double number(const std::string& key, double min, double max, const std::string& expected) const {
    const YAML::Node n = node_[key];
    double v = 0.0;
    if (!n.IsDefined() || !n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) || v < min ||
        v > max) {
      fail(key, expected);
    }
    return v;
  }

  /// Three finite numbers, each within [-bound, bound] (`what` names the bound in messages).
  Eigen::Vector3d vector3(const std::string& key, double bound, const std::string& what) const {
    const YAML::Node n = node_[key];
    if (!n.IsSequence() || n.size() != 3) fail(key, "a sequence of 3 numbers");
    Eigen::Vector3d v;
    for (std::size_t i = 0; i < 3; ++i) {
      double x = 0.0;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], x) || !std::isfinite(x) || x < -bound ||
          x > bound) {
        fail_at(n[i].Mark(), key + "[" + std::to_string(i) + "]",
                "a finite number in [" + format_number(-bound) + ", " + format_number(bound) + "] (" + what + ")",
                shown(n[i]));
      }
      v(static_cast<Eigen::Index>(i)) = x;
    }
    return v;
  }

  bool boolean(const std::string& key) const {
    const YAML::Node n = node_[key];
    bool v = false;
    if (!n.IsDefined() || !n.IsScalar() || !YAML::convert<bool>::decode(n, v)) fail(key, "true or false");
    return v;
  }

  std::string string(const std::string& key) const {
    const YAML::Node n = node_[key];
    if (!n.IsDefined() || !n.IsScalar() || n.Scalar().empty()) fail(key, "a non-empty string");
    return n.Scalar();
  }

  MapView map(const std::string& key, const std::string& sub_path) const {
    const YAML::Node n = node_[key];
    if (!n.IsMap()) fail(key, "a map");
    return MapView(source_, n, sub_path, n.Mark());
  }

 private:
  const std::string& source_;
  YAML::Node node_;
  std::string path_;
  YAML::Mark mark_;
};

ScenarioSide side_of(int i) { return i == 0 ? ScenarioSide::kLeft : ScenarioSide::kRight; }
const char* side_name(ScenarioSide s) { return s == ScenarioSide::kLeft ? "left" : "right"; }

// A hand track (section "hands") or a tracker track (section "trackers": clutch/button instead of grip).
HandTrack parse_hand(const MapView& hands, const std::string& side, const std::string& source,
                     const std::string& section = "hands") {
  const bool tracker = section == "trackers";
  const MapView h = hands.map(side, section + "." + side);
  h.only({"frame", "keyframes"});
  HandTrack track;
  track.scripted = true;
  if (h.has("frame")) {
    const std::string f = h.string("frame");
    if (f == "start") {
      track.frame = ScenarioFrame::kStart;
    } else if (f == "common") {
      track.frame = ScenarioFrame::kCommon;
    } else {
      h.fail("frame", "\"start\" or \"common\"");
    }
  }
  const YAML::Node seq = h.get("keyframes");
  if (!seq.IsSequence() || seq.size() == 0) h.fail("keyframes", "a non-empty sequence of keyframes");
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const std::string path = h.key_path("keyframes") + "[" + std::to_string(i) + "]";
    const YAML::Node kn = seq[i];
    if (!kn.IsMap()) {
      throw ScenarioError(position(source, kn.Mark()) + ": " + path + ": expected a map {t_s, xyz_m, rpy_rad, " +
                          (tracker ? "clutch, button" : "grip") + "}, found " + shown(kn));
    }
    const MapView k(source, kn, path, kn.Mark());
    if (tracker) {
      k.only({"t_s", "xyz_m", "rpy_rad", "clutch", "button"});
    } else {
      k.only({"t_s", "xyz_m", "rpy_rad", "grip"});
    }
    HandKeyframe kf;
    if (i == 0) {
      if (!k.has("t_s")) k.fail("t_s", "0 (the first keyframe starts the scenario)");
      kf.t_s = k.number("t_s", 0.0, 0.0, "0 (the first keyframe starts the scenario)");
      if (track.frame == ScenarioFrame::kCommon) {
        if (!k.has("xyz_m")) k.fail("xyz_m", "a sequence of 3 numbers (frame \"common\" needs an absolute start)");
        if (!k.has("rpy_rad")) k.fail("rpy_rad", "a sequence of 3 numbers (frame \"common\" needs an absolute start)");
      }
    } else {
      const HandKeyframe& prev = track.keyframes.back();
      kf = prev;  // omitted fields keep the previous keyframe's value
      const std::string expected = "a number > " + format_number(prev.t_s) + " (times must increase)";
      if (!k.has("t_s")) k.fail("t_s", expected);
      const YAML::Node tn = k.get("t_s");
      double t = 0.0;
      if (!tn.IsScalar() || !YAML::convert<double>::decode(tn, t) || !std::isfinite(t) || !(t > prev.t_s) ||
          t > 1e6) {
        k.fail("t_s", expected);
      }
      kf.t_s = t;
    }
    if (k.has("xyz_m")) kf.xyz_m = k.vector3("xyz_m", kScenarioWorkspace_m, "the scenario workspace");
    if (k.has("rpy_rad")) kf.rpy_rad = k.vector3("rpy_rad", kScenarioAngleBound_rad, "rpy angles");
    if (k.has("grip")) kf.grip = k.number("grip", 0.0, 1.0, "a number in [0, 1]");
    if (k.has("clutch")) kf.clutch = k.boolean("clutch");
    if (k.has("button")) kf.button = k.boolean("button");
    kf.quat = Eigen::Quaterniond(rt::rpy_to_matrix(kf.rpy_rad));
    if (!track.keyframes.empty() && track.keyframes.back().quat.dot(kf.quat) < 0.0) {
      kf.quat.coeffs() = -kf.quat.coeffs();  // same rotation; makes slerp take the short way
    }
    track.keyframes.push_back(kf);
  }
  return track;
}

ScenarioEvent parse_event(const YAML::Node& en, std::size_t i, const std::string& source) {
  const std::string path = "events[" + std::to_string(i) + "]";
  if (!en.IsMap()) {
    throw ScenarioError(position(source, en.Mark()) + ": " + path + ": expected a map {type, start_s, duration_s}, found " +
                        shown(en));
  }
  const MapView e(source, en, path, en.Mark());
  e.only({"type", "start_s", "duration_s", "side"});
  ScenarioEvent ev;
  const std::string type = e.has("type") ? e.string("type") : "";
  if (type == "link_drop") {
    ev.type = ScenarioEventType::kLinkDrop;
  } else if (type == "feedback_drop") {
    ev.type = ScenarioEventType::kFeedbackDrop;
  } else {
    e.fail("type", "\"link_drop\" or \"feedback_drop\"");
  }
  ev.start_s = e.number("start_s", 0.0, 1e6, "a number >= 0");
  ev.duration_s = e.number("duration_s", 1e-9, 1e6, "a number > 0");
  if (e.has("side")) {
    const std::string side = e.string("side");
    if (side == "left") {
      ev.right = false;
    } else if (side == "right") {
      ev.left = false;
    } else {
      e.fail("side", "\"left\" or \"right\" (omit the key for both sides)");
    }
  }
  return ev;
}

}  // namespace

// ------------------------------------------------------------------------------- parsing ------

Scenario parse_scenario(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = parse_yaml_text(yaml_text, source, kMaxScenarioBytes);
  } catch (const YamlSyntaxError& e) {
    throw ScenarioError(position(source, e.mark()) + ": invalid YAML: " + e.detail());
  } catch (const ConfigError& e) {
    // The reader's limits (nesting, alias expansion, duplicate or non-scalar keys, a second
    // document): its message already names file:line:col and the key path.
    throw ScenarioError(std::string("scenario ") + e.what());
  }
  if (!root.IsMap()) {
    throw ScenarioError(position(source, root.Mark()) + ": expected a map with keys name, duration_s, hands, trackers, events; found " +
                        shown(root));
  }
  const MapView top(source, root, "", root.Mark());
  top.only({"name", "duration_s", "hands", "trackers", "events"});

  Scenario s;
  s.source = source;
  s.name = top.string("name");

  double last_keyframe_s = 0.0;
  if (top.has("hands")) {
    const MapView hands = top.map("hands", "hands");
    hands.only({"left", "right"});
    for (int i = 0; i < 2; ++i) {
      const std::string side = side_name(side_of(i));
      if (!hands.has(side)) continue;
      s.hands[static_cast<std::size_t>(i)] = parse_hand(hands, side, source);
      last_keyframe_s = std::max(last_keyframe_s, s.hands[static_cast<std::size_t>(i)].keyframes.back().t_s);
    }
  }
  if (top.has("trackers")) {
    const MapView trackers = top.map("trackers", "trackers");
    trackers.only({"left", "right"});
    for (int i = 0; i < 2; ++i) {
      const std::string side = side_name(side_of(i));
      if (!trackers.has(side)) continue;
      s.trackers[static_cast<std::size_t>(i)] = parse_hand(trackers, side, source, "trackers");
      last_keyframe_s = std::max(last_keyframe_s, s.trackers[static_cast<std::size_t>(i)].keyframes.back().t_s);
    }
  }
  for (auto* tracks : {&s.hands, &s.trackers}) {
    for (auto& h : *tracks) {
      if (!h.scripted) h.keyframes.assign(1, HandKeyframe{});  // hold the start pose
    }
  }

  if (top.has("duration_s")) {
    const double min = std::max(last_keyframe_s, 1e-3);
    s.duration_s = top.number("duration_s", min, 1e6,
                              "a number >= " + format_number(min) + " (not before the last keyframe)");
  } else {
    if (last_keyframe_s <= 0.0) top.fail("duration_s", "a number > 0 (no keyframe gives the length)");
    s.duration_s = last_keyframe_s;
  }

  if (top.has("events")) {
    const YAML::Node ev = top.get("events");
    if (!ev.IsSequence()) top.fail("events", "a sequence of events");
    for (std::size_t i = 0; i < ev.size(); ++i) s.events.push_back(parse_event(ev[i], i, source));
  }
  return s;
}

Scenario load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError("scenario " + path + ": cannot open the file");
  std::string text;
  text.resize(kMaxScenarioBytes + 1);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  const auto n = static_cast<std::size_t>(in.gcount());
  if (in.bad()) throw ScenarioError("scenario " + path + ": read error");
  if (n > kMaxScenarioBytes) {
    throw ScenarioError("scenario " + path + ": larger than " + std::to_string(kMaxScenarioBytes) +
                        " bytes; refusing to parse it");
  }
  text.resize(n);
  return parse_scenario(text, path);
}

}  // namespace telemand::config
