// Scenario files (config/scenarios/*.yaml, format in docs/scenarios.md): reading and validating
// them into an rt::Scenario, through the strict YAML reader (yaml_reader.hpp: anchors and
// aliases, limits on size, nesting and alias expansion, duplicate keys refused). Setup code
// (allocates, throws ScenarioError naming file:line:column and key); the Scenario's sampling is
// realtime context (telemand/rt/scenario.hpp).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

#include "telemand/rt/scenario.hpp"

namespace telemand::config {

/// A scenario file that cannot be read; its message is the reader's (ConfigError's) message.
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Files are read into memory up to this size before parsing; larger files are refused.
inline constexpr std::size_t kMaxScenarioBytes = 1 << 20;

/// Workspace bound of keyframe positions (docs/scenarios.md): each coordinate of `xyz_m` lies in
/// [-2, 2] m, in both frames. A Panda reaches 0.855 m from its base and a human hand about as far
/// from the shoulder, so every reachable palm pose lies within about 1.2 m of the common frame and
/// within 1.8 m of the start pose; targets far beyond (e.g. 1e308 m, which overflows the virtual
/// human's spring force) are refused by the parser.
inline constexpr double kScenarioWorkspace_m = 2.0;
/// Bound of each `rpy_rad` angle: 2 pi (every orientation has angles in [-pi, pi]).
inline constexpr double kScenarioAngleBound_rad = 6.283185307179586;

/// Reads and validates a scenario file (see docs/scenarios.md) with config::MapReader. Throws
/// ScenarioError with the reader's message: "<file>:<line>:<col>: <key>: expected ..., found ..."
/// or "...: <key>: unknown key; did you mean '...'?".
rt::Scenario load_scenario(const std::string& path);

/// Same, from text already in memory; `source` names it in messages.
rt::Scenario parse_scenario(const std::string& yaml_text, const std::string& source);

}  // namespace telemand::config
