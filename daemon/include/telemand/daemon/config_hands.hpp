// The `hands:` block of the configuration (docs/hands.md): per avatar arm, the linear map from the
// operator's 20 glove joints to the hand's channels, channel limits, and the per-finger current
// thresholds that switch the operator glove's brakes. Absent hands get the built-in defaults
// (right: Schunk SVH type, 9 channels; left: Schunk SIH type, 5 channels).
#pragma once

#include <string>
#include <vector>

#include "telemand/daemon/yaml_reader.hpp"
#include "telemand/rt/hand_control.hpp"

namespace telemand::daemon {

struct HandConfig {
  bool present = false;
  std::string arm;                         // avatar arm: "avatar_left" | "avatar_right"
  std::string type;                        // "svh" | "sih" | "custom" (informative)
  std::vector<std::string> channel_names;  // n_channels entries
  rt::HandMapConfig map;
};

struct HandsConfig {
  HandConfig left;   // hands.avatar_left  (its glove: operator_left)
  HandConfig right;  // hands.avatar_right (its glove: operator_right)
};

/// The defaults as YAML text, the `hands:` block exactly as docs/hands.md shows it.
extern const char* const kDefaultHandsYaml;

/// Reads root's optional `hands` key (marks it known): each hand given replaces that hand's
/// default completely; a hand not given keeps its default. Validates every map (channel limits,
/// rates, thresholds) and throws ConfigError naming file, line, column and key. Call from
/// load_config: `cfg.hands = read_hands_config(root);`.
HandsConfig read_hands_config(MapReader& root);

/// The built-in defaults (kDefaultHandsYaml parsed).
HandsConfig default_hands_config();

/// Glove joint name "<finger>_<k>" (thumb, index, middle, ring, little; k = 0..3 proximal to
/// distal) -> index 0..19, or -1.
int glove_joint_index(const std::string& name);

}  // namespace telemand::daemon
