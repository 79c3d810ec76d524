// Hand control (paper, "Hand Control"): the operator's glove gives 20 finger joint angles (5 fingers
// x 4, proximal to distal); a configured linear map selects and scales them onto the avatar hand's
// channels (right: Schunk SVH type, 9 channels; left: Schunk SIH type, 5), followed by per-channel
// position and rate limits. The hand's motor currents come back; per finger, a current threshold
// with hysteresis switches the glove's brake for that finger ("The SenseGlove brake system is
// switched on or off depending on a pre-defined current threshold").
//
// HandMapper runs in the avatar arm thread, BrakeSwitch in the operator arm thread of the same
// side. HandPoseSlew is tracker mode's hand (docs/modes.md): instead of the glove map, the hand moves
// to a configured open or closed pose, each channel at its rate limit, avatar arm thread. configure() is setup
// (validates, throws std::invalid_argument naming the channel/finger); everything else is realtime context: fixed size,
// noexcept, no allocation.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>

#include "telemand/shm/realtime.hpp"

namespace telemand::rt {

inline constexpr int kGloveJointCount = 20;  // 5 fingers x 4 angles
inline constexpr int kHandChannelsMax = 12;  // capacity (SVH uses 9, SIH 5)
inline constexpr int kFingerCount = 5;

enum class Finger : int { kThumb = 0, kIndex = 1, kMiddle = 2, kRing = 3, kLittle = 4 };
/// "thumb", "index", "middle", "ring", "little".
const char* finger_name(int finger) noexcept;
/// Glove joint index of (finger, k): 4 * finger + k, k = 0..3 proximal to distal.
constexpr int glove_joint(Finger f, int k) noexcept {
  return 4 * static_cast<int>(f) + k;
}

using GloveVec = Eigen::Matrix<double, kGloveJointCount, 1>;
using HandVec = Eigen::Matrix<double, kHandChannelsMax, 1>;
using HandMapMatrix = Eigen::Matrix<double, kHandChannelsMax, kGloveJointCount>;

/// One hand's mapping, limits and brake switching (config: hands.<avatar arm>, docs/hands.md).
struct HandMapConfig {
  int n_channels = 0;
  HandMapMatrix map = HandMapMatrix::Zero();  // q_channel = map * q_glove + offset; rows >= n unused
  HandVec offset_rad = HandVec::Zero();
  HandVec q_min_rad = HandVec::Zero();
  HandVec q_max_rad = HandVec::Zero();
  HandVec rate_max_rad_s = HandVec::Zero();    // > 0
  HandVec current_limit_mA = HandVec::Zero();  // the channel's motor current limit (validation)
  /// Bit f set: the channel's current counts for finger f's brake (SIH's coupled ring+little
  /// channel sets two bits; spread/opposition channels none).
  std::array<std::uint8_t, kHandChannelsMax> finger_mask{};
  /// Brake of finger f on when its current (largest |I| over its channels) exceeds on_mA[f],
  /// off again when it falls below on_mA[f] - hysteresis_mA[f].
  std::array<double, kFingerCount> current_on_mA{};
  std::array<double, kFingerCount> hysteresis_mA{};
  double brake_level = 1.0;  // glove brake command when on (0..1)
};

/// Throws std::invalid_argument naming the channel or finger at fault (limits ordered, rates
/// positive, finite map, thresholds above their hysteresis and below the channels' current limit).
void validate_hand_map(const HandMapConfig& c);

/// Glove joints -> hand channel targets.
class HandMapper {
 public:
  /// Setup.
  void configure(const HandMapConfig& c, double dt_s);
  /// Starts the rate limit from these channel positions (the hand's measured ones), clamped into
  /// the limits. Realtime context.
  void reset(std::span<const double> q_hand_rad) noexcept TELEMAND_NONBLOCKING;
  /// q = clamp(map q_glove + offset, q_min, q_max), then |q - q_prev| <= rate_max * dt per call.
  /// Non-finite glove input: the previous targets are kept and false is returned. Writes
  /// n_channels() entries. Realtime context.
  bool update(std::span<const double, kGloveJointCount> q_glove_rad,
              std::span<double> q_cmd_rad) noexcept TELEMAND_NONBLOCKING;
  /// The map alone (before limits). Realtime context.
  HandVec unlimited(const GloveVec& q_glove_rad) const noexcept TELEMAND_NONBLOCKING;
  int n_channels() const noexcept { return c_.n_channels; }
  const HandVec& q_cmd() const noexcept { return q_prev_; }

 private:
  HandMapConfig c_;
  double dt_s_ = 1e-3;
  HandVec q_prev_ = HandVec::Zero();
  bool primed_ = false;
};

/// Hand motor currents -> glove brakes, per finger with hysteresis.
class BrakeSwitch {
 public:
  /// Setup.
  void configure(const HandMapConfig& c);
  /// All brakes off. Realtime context.
  void reset() noexcept TELEMAND_NONBLOCKING;
  /// Updates each finger's state from the channel currents (n_channels() entries; a non-finite
  /// current leaves that finger's state unchanged) and writes the brake levels (brake_level or 0).
  /// Returns the on-mask (bit f: finger f braked). Realtime context.
  std::uint32_t update(std::span<const double> current_mA,
                       std::span<double, kFingerCount> brake) noexcept TELEMAND_NONBLOCKING;
  bool on(int finger) const noexcept { return (mask_ >> finger) & 1u; }
  std::uint32_t mask() const noexcept { return mask_; }
  /// The current that decided finger f's state in the last update.
  double finger_current_mA(int finger) const noexcept { return finger_current_[static_cast<std::size_t>(finger)]; }

 private:
  HandMapConfig c_;
  std::uint32_t mask_ = 0;
  std::array<double, kFingerCount> finger_current_{};
};

/// Tracker mode's hand: an open and a closed pose, approached channel by channel at the channels'
/// rate limits from where the pose command starts.
class HandPoseSlew {
 public:
  /// Setup: c.n_channels values in each pose (the caller checks the count), clamped into the
  /// channels' limits; the rates are c.rate_max_rad_s.
  void configure(const HandMapConfig& c, std::span<const double> open_rad, std::span<const double> closed_rad,
                 double dt_s);
  /// The pose command starts at q_from_rad (the hand's last command: no jump). Realtime context.
  void start(const HandVec& q_from_rad) noexcept TELEMAND_NONBLOCKING;
  /// The next pose command starts afresh (start() again). Realtime context.
  void stop() noexcept TELEMAND_NONBLOCKING { started_ = false; }
  bool started() const noexcept { return started_; }
  /// One cycle toward the closed (or open) pose: each channel moves by at most rate * dt_s. Writes
  /// n_channels() entries. Realtime context.
  void update(bool closed, std::span<double> q_cmd_rad) noexcept TELEMAND_NONBLOCKING;
  int n_channels() const noexcept { return n_; }
  const HandVec& q_cmd() const noexcept { return q_cmd_; }
  const HandVec& open_rad() const noexcept { return open_; }
  const HandVec& closed_rad() const noexcept { return closed_; }

 private:
  int n_ = 0;
  double dt_s_ = 1e-3;
  HandVec open_ = HandVec::Zero(), closed_ = HandVec::Zero(), rate_ = HandVec::Zero(), q_cmd_ = HandVec::Zero();
  bool started_ = false;
};

}  // namespace telemand::rt
