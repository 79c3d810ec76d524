// The daemon's names for the strict YAML reader (config/reader, telemand/config/yaml_reader.hpp):
// the configuration schema (config*.cpp, link_config.cpp, calibration, reload) reads through it.
#pragma once

#include "telemand/config/yaml_reader.hpp"

namespace telemand::daemon {

using config::ConfigError;
using config::describe;
using config::edit_distance;
using config::KeyInfo;
using config::KeyTable;
using config::kMaxConfigBytes;
using config::kMaxConfigDepth;
using config::kMaxConfigNodes;
using config::load_yaml_file;
using config::load_yaml_text;
using config::location;
using config::MapReader;
using config::one_line;
using config::printable;
using config::read_config_file;

}  // namespace telemand::daemon
