#include "telemand/daemon/config_hands.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

namespace telemand::daemon {

// Derivation (docs/hands.md): each channel sums the glove joints that move the same way and scales
// them so that the glove's full flexion (sim_ode glove ranges: thumb 0.60 0.50 0.70 0.80; index
// 0.20 1.20 1.40 1.00; middle, ring 0.15 1.30 1.50 1.00; little 0.20 1.20 1.40 0.90 rad) reaches
// the channel's full range (gains rounded up in the 6th digit, the limit clamps). SVH ranges,
// current limits and closing times from HARDWARE.md (full range in about 1 s, thumb 4 s); the SIH
// numbers are our estimates. Brake thresholds: about 2 N at the SVH fingertips by HARDWARE.md's
// current-to-force lines (index distal 0.014 I - 0.07: 150 mA -> 2.0 N; thumb 0.015 I - 1.543:
// 250 mA -> 2.2 N), half or less of each finger's current limit.
const char* const kDefaultHandsYaml = R"(hands:
  avatar_right:                 # Schunk SVH type, 9 channels
    type: svh
    brake_level: 1.0            # glove brake command when on (0..1)
    fingers:                    # brake on above on_mA, off below on_mA - hysteresis_mA
      thumb:  {on_mA: 250, hysteresis_mA: 50}
      index:  {on_mA: 150, hysteresis_mA: 40}
      middle: {on_mA: 150, hysteresis_mA: 40}
      ring:   {on_mA: 150, hysteresis_mA: 40}
      little: {on_mA: 150, hysteresis_mA: 40}
    channels:                   # q = sum(gain * glove joint) + offset_rad, clamped, rate-limited
      - {name: thumb_flexion,    glove: {thumb_2: 0.646667, thumb_3: 0.646667}, max_rad: 0.97, rate_rad_s: 0.2425, current_limit_mA: 500, fingers: [thumb]}
      - {name: thumb_opposition, glove: {thumb_0: 0.9, thumb_1: 0.9},           max_rad: 0.99, rate_rad_s: 0.2475, current_limit_mA: 500, fingers: []}
      - {name: index_distal,     glove: {index_2: 0.554167, index_3: 0.554167}, max_rad: 1.33, rate_rad_s: 1.33,   current_limit_mA: 300, fingers: [index]}
      - {name: index_proximal,   glove: {index_1: 0.666667},                    max_rad: 0.80, rate_rad_s: 0.80,   current_limit_mA: 350, fingers: [index]}
      - {name: middle_distal,    glove: {middle_2: 0.532, middle_3: 0.532},     max_rad: 1.33, rate_rad_s: 1.33,   current_limit_mA: 300, fingers: [middle]}
      - {name: middle_proximal,  glove: {middle_1: 0.615385},                   max_rad: 0.80, rate_rad_s: 0.80,   current_limit_mA: 350, fingers: [middle]}
      - {name: ring,             glove: {ring_1: 0.257895, ring_2: 0.257895, ring_3: 0.257895}, max_rad: 0.98, rate_rad_s: 0.98, current_limit_mA: 300, fingers: [ring]}
      - {name: pinky,            glove: {little_1: 0.28, little_2: 0.28, little_3: 0.28},       max_rad: 0.98, rate_rad_s: 0.98, current_limit_mA: 300, fingers: [little]}
      - {name: finger_spread,    glove: {index_0: 1.45, little_0: 1.45},        max_rad: 0.58, rate_rad_s: 0.58,   current_limit_mA: 500, fingers: []}
  avatar_left:                  # Schunk SIH type, 5 channels (numbers estimated, docs/hands.md)
    type: sih
    brake_level: 1.0
    fingers:
      thumb:  {on_mA: 300, hysteresis_mA: 75}
      index:  {on_mA: 300, hysteresis_mA: 75}
      middle: {on_mA: 300, hysteresis_mA: 75}
      ring:   {on_mA: 300, hysteresis_mA: 75}
      little: {on_mA: 300, hysteresis_mA: 75}
    channels:
      - {name: thumb_flexion,    glove: {thumb_2: 1.0, thumb_3: 1.0},           max_rad: 1.5, rate_rad_s: 1.5,  current_limit_mA: 750, fingers: [thumb]}
      - {name: thumb_opposition, glove: {thumb_0: 1.363637, thumb_1: 1.363637}, max_rad: 1.5, rate_rad_s: 0.75, current_limit_mA: 750, fingers: []}
      - {name: index,            glove: {index_1: 0.416667, index_2: 0.416667, index_3: 0.416667},    max_rad: 1.5, rate_rad_s: 1.5, current_limit_mA: 750, fingers: [index]}
      - {name: middle,           glove: {middle_1: 0.394737, middle_2: 0.394737, middle_3: 0.394737}, max_rad: 1.5, rate_rad_s: 1.5, current_limit_mA: 750, fingers: [middle]}
      - {name: ring_little,      glove: {ring_1: 0.20548, ring_2: 0.20548, ring_3: 0.20548, little_1: 0.20548, little_2: 0.20548, little_3: 0.20548}, max_rad: 1.5, rate_rad_s: 1.5, current_limit_mA: 750, fingers: [ring, little]}
)";

int glove_joint_index(const std::string& name) {
  const auto us = name.rfind('_');
  if (us == std::string::npos || us + 2 != name.size()) return -1;
  const char k = name[us + 1];
  if (k < '0' || k > '3') return -1;
  const std::string finger = name.substr(0, us);
  for (int f = 0; f < rt::kFingerCount; ++f) {
    if (finger == rt::finger_name(f)) return 4 * f + (k - '0');
  }
  return -1;
}

namespace {

// A number as a message quotes it: as short as the file would write it (150, not 150.000000).
std::string text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

int finger_index(const std::string& name) {
  for (int f = 0; f < rt::kFingerCount; ++f) {
    if (name == rt::finger_name(f)) return f;
  }
  return -1;
}

HandConfig read_hand(MapReader r, const std::string& arm) {
  HandConfig h;
  h.present = true;
  h.arm = arm;
  h.type = r.choice("type", {"svh", "sih", "custom"}, std::string("custom"));
  rt::HandMapConfig& c = h.map;
  c.brake_level = r.number("brake_level", 1.0, 0.0, 1.0);

  YAML::Node channels = r.raw("channels");
  if (!channels.IsDefined() || !channels.IsSequence() || channels.size() == 0) {
    r.fail("channels", "a list of 1 to " + std::to_string(rt::kHandChannelsMax) + " channel maps",
           channels.IsDefined() ? describe(channels) : "nothing");
  }
  if (channels.size() > static_cast<std::size_t>(rt::kHandChannelsMax)) {
    r.fail("channels", "at most " + std::to_string(rt::kHandChannelsMax) + " channels", describe(channels));
  }
  c.n_channels = static_cast<int>(channels.size());
  for (int i = 0; i < c.n_channels; ++i) {
    const std::string path = r.path() + ".channels[" + std::to_string(i) + "]";
    YAML::Node item = channels[static_cast<std::size_t>(i)];
    if (!item.IsMap()) r.fail("channels", "each channel a map (name, glove, max_rad, ...)", describe(item));
    MapReader ch(r.file(), item, path);
    h.channel_names.push_back(ch.string("name"));
    MapReader g = ch.map("glove");
    for (const std::string& joint : g.keys()) {
      const int j = glove_joint_index(joint);
      if (j < 0) {
        g.fail(joint, "a glove joint <finger>_<0..3>, finger one of thumb, index, middle, ring, little",
               "\"" + printable(joint) + "\"");
      }
      c.map(i, j) = g.number(joint, std::nullopt, -100.0, 100.0);
    }
    g.finish();
    c.offset_rad[i] = ch.number("offset_rad", 0.0, -10.0, 10.0);
    c.q_min_rad[i] = ch.number("min_rad", 0.0, -10.0, 10.0);
    c.q_max_rad[i] = ch.number("max_rad", std::nullopt, -10.0, 10.0);
    if (!(c.q_max_rad[i] > c.q_min_rad[i])) {
      std::ostringstream o;
      o << c.q_max_rad[i];
      ch.fail("max_rad", "a value above min_rad (" + text(c.q_min_rad[i]) + ")", o.str());
    }
    c.rate_max_rad_s[i] = ch.number("rate_rad_s", std::nullopt, 1e-6, 1000.0);
    c.current_limit_mA[i] = ch.number("current_limit_mA", std::nullopt, 1e-3, 1e6);
    std::uint8_t mask = 0;
    for (const std::string& f : ch.strings("fingers", std::vector<std::string>{})) {
      const int fi = finger_index(f);
      if (fi < 0)
        ch.fail("fingers", "finger names among thumb, index, middle, ring, little", "\"" + printable(f) + "\"");
      mask = static_cast<std::uint8_t>(mask | (1u << fi));
    }
    c.finger_mask[static_cast<std::size_t>(i)] = mask;
    ch.finish();
  }

  MapReader fingers = r.map("fingers");
  for (const std::string& f : fingers.keys()) {
    if (finger_index(f) < 0)
      fingers.fail(f, "a finger among thumb, index, middle, ring, little", "\"" + printable(f) + "\"");
  }
  for (int f = 0; f < rt::kFingerCount; ++f) {
    const std::string name = rt::finger_name(f);
    bool used = false;
    double limit = 0.0;
    for (int i = 0; i < c.n_channels; ++i) {
      if ((c.finger_mask[static_cast<std::size_t>(i)] >> f) & 1u) {
        used = true;
        limit = std::max(limit, c.current_limit_mA[i]);
      }
    }
    if (!fingers.has(name)) {
      if (used) fingers.fail(name, "on_mA and hysteresis_mA for a finger that channels report currents for", "nothing");
      continue;
    }
    MapReader fr = fingers.map(name);
    const double on = fr.number("on_mA", std::nullopt, 0.0, 1e6);
    const double hyst = fr.number("hysteresis_mA", 0.0, 0.0, 1e6);
    if (!(on > hyst)) fr.fail("hysteresis_mA", "a value below on_mA (" + text(on) + ")", text(hyst));
    if (used && !(on < limit)) {
      fr.fail("on_mA", "a threshold below the current limit of the finger's channels (" + text(limit) + " mA)",
              text(on));
    }
    c.current_on_mA[static_cast<std::size_t>(f)] = on;
    c.hysteresis_mA[static_cast<std::size_t>(f)] = hyst;
    fr.finish();
  }
  fingers.finish();
  r.finish();
  try {
    rt::validate_hand_map(c);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(r.file() + ": " + r.path() + ": " + e.what());
  }
  return h;
}

HandsConfig read_hands_block(MapReader hands, HandsConfig base) {
  for (const std::string& key : hands.keys()) {
    if (key != "avatar_left" && key != "avatar_right") {
      hands.fail(key, "a hand of an avatar arm: avatar_left or avatar_right", "\"" + printable(key) + "\"");
    }
  }
  if (hands.has("avatar_left")) base.left = read_hand(hands.map("avatar_left"), "avatar_left");
  if (hands.has("avatar_right")) base.right = read_hand(hands.map("avatar_right"), "avatar_right");
  hands.finish();
  return base;
}

}  // namespace

HandsConfig default_hands_config() {
  static const HandsConfig defaults = [] {
    MapReader root("<built-in hands defaults>", YAML::Load(kDefaultHandsYaml), "");
    HandsConfig h = read_hands_block(root.map("hands"), HandsConfig{});
    root.finish();
    return h;
  }();
  return defaults;
}

HandsConfig read_hands_config(MapReader& root) {
  if (!root.has("hands")) {
    root.allow("hands");
    return default_hands_config();
  }
  return read_hands_block(root.map("hands"), default_hands_config());
}

}  // namespace telemand::daemon
