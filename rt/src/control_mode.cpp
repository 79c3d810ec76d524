#include "telemand/rt/control_mode.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace telemand::rt {

const char* control_mode_name(ControlMode m) noexcept {
  switch (m) {
    case ControlMode::kExoFf:
      return "exo-ff";
    case ControlMode::kExoNoff:
      return "exo-noff";
    case ControlMode::kTracker:
      return "tracker";
  }
  return "unknown";
}

bool parse_control_mode(std::string_view name, ControlMode& out) noexcept {
  for (ControlMode m : {ControlMode::kExoFf, ControlMode::kExoNoff, ControlMode::kTracker}) {
    if (name == control_mode_name(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

void FeedbackGate::configure(double fade_s, double dt_s, ControlMode initial) {
  if (!(fade_s > 0.0) || !std::isfinite(fade_s) || !(dt_s > 0.0)) {
    throw std::invalid_argument("control mode fade: expected fade_s > 0 and dt_s > 0, found fade_s " +
                                std::to_string(fade_s) + ", dt_s " + std::to_string(dt_s));
  }
  step_ = std::min(1.0, dt_s / fade_s);
  mode_ = initial;
  gain_ = initial == ControlMode::kExoFf ? 1.0 : 0.0;
}

double FeedbackGate::update() noexcept TELEMAND_NONBLOCKING {
  const double target = mode_ == ControlMode::kExoFf ? 1.0 : 0.0;
  gain_ = target > gain_ ? std::min(target, gain_ + step_) : std::max(target, gain_ - step_);
  return gain_;
}

}  // namespace telemand::rt
