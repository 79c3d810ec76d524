// The run report's JSON writer: shm::JsonWriter (shm/json_writer.hpp) in the report style
// (docs/report.md), writing into its own buffer (str()).
#pragma once

#include "telemand/shm/json_writer.hpp"

namespace telemand::daemon {

class Json : public shm::JsonWriter {
 public:
  Json() : shm::JsonWriter(shm::JsonStyle::kReport) {}
};

}  // namespace telemand::daemon
