// The daemon's reader of the `link` config map (docs/link.md, docs/config.md); the configuration
// types are the link library's (telemand/link/link_config.hpp).
#pragma once

#include <string>

#include "telemand/link/link_config.hpp"

namespace telemand::config {
class MapReader;
}  // namespace telemand::config

namespace telemand::daemon {

using config::MapReader;

/// Reads the `link` map (absent keys keep the defaults of LinkConfig); paths relative to base_dir.
/// Throws ConfigError naming file, line, key, expected and found.
LinkConfig parse_link_config(MapReader& link, const std::string& base_dir);

}  // namespace telemand::daemon
