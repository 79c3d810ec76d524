// The user study's three control modes (docs/modes.md): exoskeleton with force feedback (exo-ff),
// exoskeleton without force or haptic feedback (exo-noff), and tracker mode (a hand-pose input
// device with a clutch, rt/tracker_clutch.hpp). FeedbackGate is the operator arm's share of a mode
// switch: the displayed avatar force (feedback gain and tau_diff together, one factor multiplying
// the operator controller's link_gain input) is ramped to its new value over fade_s, never stepped,
// and the glove brakes are allowed only in exo-ff (exo-noff: no haptic feedback at all; tracker:
// the exoskeleton is not in use).
//
// parse/name are setup; FeedbackGate's update/set_mode are realtime context (noexcept, no
// allocation; set_mode may be called from the arm thread only — the daemon hands the mode over
// through an atomic per arm task and the arm thread calls set_mode at the start of its cycle).
#pragma once

#include <cstdint>
#include <string_view>

#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

enum class ControlMode : std::uint32_t { kExoFf = 0, kExoNoff = 1, kTracker = 2 };

/// A mode switch's ramp time: the operator's force feedback (FeedbackGate) and tracker mode's hold
/// blend (rt::TrackerHold) move over this time, never in a step.
inline constexpr double kModeFadeS = 0.5;

/// "exo-ff", "exo-noff", "tracker".
const char* control_mode_name(ControlMode m) noexcept;
/// Accepts exactly the names above; false otherwise (out unchanged).
bool parse_control_mode(std::string_view name, ControlMode& out) noexcept;

class FeedbackGate {
 public:
  /// Setup: fade_s > 0 (throws std::invalid_argument otherwise), dt_s the cycle. Starts in `initial`
  /// at its full value (gain 1 for exo-ff, else 0).
  void configure(double fade_s, double dt_s, ControlMode initial);
  /// Realtime context.
  void set_mode(ControlMode m) noexcept TELEMAND_NONBLOCKING { mode_ = m; }
  /// One cycle: the force-feedback factor moves toward its target (1 in exo-ff, else 0) by at most
  /// dt_s / fade_s. Returns it. Realtime context.
  double update() noexcept TELEMAND_NONBLOCKING;
  double force_gain() const noexcept { return gain_; }
  /// Glove brakes may engage (exo-ff only; released at once on leaving it).
  bool brakes_allowed() const noexcept { return mode_ == ControlMode::kExoFf; }
  ControlMode mode() const noexcept { return mode_; }
  double step_per_cycle() const noexcept { return step_; }

 private:
  ControlMode mode_ = ControlMode::kExoFf;
  double gain_ = 1.0;
  double step_ = 1.0;
};

}  // namespace telemand::rt
