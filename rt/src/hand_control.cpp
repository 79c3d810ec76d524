#include "telemand/rt/hand_control.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace telemand::rt {

const char* finger_name(int finger) noexcept {
  static constexpr const char* kNames[kFingerCount] = {"thumb", "index", "middle", "ring", "little"};
  return finger >= 0 && finger < kFingerCount ? kNames[finger] : "?";
}

namespace {
[[noreturn]] void invalid(const std::string& what) {
  throw std::invalid_argument("hand map: " + what);
}
std::string channel(int i) {
  return "channel " + std::to_string(i + 1);
}
}  // namespace

void validate_hand_map(const HandMapConfig& c) {
  if (c.n_channels < 1 || c.n_channels > kHandChannelsMax) {
    invalid("between 1 and " + std::to_string(kHandChannelsMax) + " channels expected, found " +
            std::to_string(c.n_channels));
  }
  for (int i = 0; i < c.n_channels; ++i) {
    if (!c.map.row(i).allFinite() || !std::isfinite(c.offset_rad[i]))
      invalid(channel(i) + ": non-finite map entry or offset");
    if (!(c.q_min_rad[i] < c.q_max_rad[i])) {
      std::ostringstream o;
      o << channel(i) << ": min_rad < max_rad expected, found " << c.q_min_rad[i] << " and " << c.q_max_rad[i];
      invalid(o.str());
    }
    if (!(c.rate_max_rad_s[i] > 0.0) || !std::isfinite(c.rate_max_rad_s[i]))
      invalid(channel(i) + ": rate_rad_s must be positive");
    if (!(c.current_limit_mA[i] > 0.0)) invalid(channel(i) + ": current_limit_mA must be positive");
    if (c.finger_mask[static_cast<std::size_t>(i)] >> kFingerCount)
      invalid(channel(i) + ": finger mask beyond 5 fingers");
  }
  for (int f = 0; f < kFingerCount; ++f) {
    const double on = c.current_on_mA[static_cast<std::size_t>(f)];
    const double hyst = c.hysteresis_mA[static_cast<std::size_t>(f)];
    double limit = 0.0;
    bool any = false;
    for (int i = 0; i < c.n_channels; ++i) {
      if ((c.finger_mask[static_cast<std::size_t>(i)] >> f) & 1u) {
        limit = std::max(limit, c.current_limit_mA[i]);
        any = true;
      }
    }
    if (!any) continue;  // no channel: the brake of that finger never engages
    if (!(hyst >= 0.0) || !(on > hyst)) {
      std::ostringstream o;
      o << finger_name(f) << ": on_mA > hysteresis_mA >= 0 expected, found " << on << " and " << hyst;
      invalid(o.str());
    }
    if (!(on < limit)) {
      std::ostringstream o;
      o << finger_name(f) << ": on_mA " << on << " not below the current limit " << limit
        << " mA of its channels: the brake could never engage";
      invalid(o.str());
    }
  }
  if (!(c.brake_level >= 0.0 && c.brake_level <= 1.0)) invalid("brake_level must be in [0, 1]");
}

// ------------------------------------------------------------------ mapper ----

void HandMapper::configure(const HandMapConfig& c, double dt_s) {
  validate_hand_map(c);
  if (!(dt_s > 0.0)) invalid("dt_s must be positive");
  c_ = c;
  dt_s_ = dt_s;
  q_prev_.setZero();
  primed_ = false;
}

void HandMapper::reset(std::span<const double> q_hand_rad) noexcept TELEMAND_NONBLOCKING {
  q_prev_.setZero();
  for (int i = 0; i < c_.n_channels; ++i) {
    const double q = i < static_cast<int>(q_hand_rad.size()) && std::isfinite(q_hand_rad[static_cast<std::size_t>(i)])
                         ? q_hand_rad[static_cast<std::size_t>(i)]
                         : c_.q_min_rad[i];
    q_prev_[i] = std::clamp(q, c_.q_min_rad[i], c_.q_max_rad[i]);
  }
  primed_ = true;
}

HandVec HandMapper::unlimited(const GloveVec& q_glove_rad) const noexcept TELEMAND_NONBLOCKING {
  HandVec q = c_.map * q_glove_rad + c_.offset_rad;
  q.tail(kHandChannelsMax - c_.n_channels).setZero();
  return q;
}

bool HandMapper::update(std::span<const double, kGloveJointCount> q_glove_rad,
                        std::span<double> q_cmd_rad) noexcept TELEMAND_NONBLOCKING {
  const Eigen::Map<const GloveVec> g(q_glove_rad.data());
  const bool finite = g.allFinite();
  if (finite) {
    const HandVec target = unlimited(g);
    for (int i = 0; i < c_.n_channels; ++i) {
      const double q = std::clamp(target[i], c_.q_min_rad[i], c_.q_max_rad[i]);
      if (!primed_) {
        q_prev_[i] = q;  // first call without reset(): start at the target
      } else {
        const double step = c_.rate_max_rad_s[i] * dt_s_;
        q_prev_[i] = std::clamp(q, q_prev_[i] - step, q_prev_[i] + step);
      }
    }
    primed_ = true;
  }
  const int n = std::min(c_.n_channels, static_cast<int>(q_cmd_rad.size()));
  for (int i = 0; i < n; ++i) q_cmd_rad[static_cast<std::size_t>(i)] = q_prev_[i];
  return finite;
}

// ------------------------------------------------------------------ brakes ----

void BrakeSwitch::configure(const HandMapConfig& c) {
  validate_hand_map(c);
  c_ = c;
  reset();
}

void BrakeSwitch::reset() noexcept TELEMAND_NONBLOCKING {
  mask_ = 0;
  finger_current_.fill(0.0);
}

std::uint32_t BrakeSwitch::update(std::span<const double> current_mA,
                                  std::span<double, kFingerCount> brake) noexcept TELEMAND_NONBLOCKING {
  const int n = std::min(c_.n_channels, static_cast<int>(current_mA.size()));
  for (int f = 0; f < kFingerCount; ++f) {
    double I = 0.0;
    bool any = false, finite = true;
    for (int i = 0; i < n; ++i) {
      if (((c_.finger_mask[static_cast<std::size_t>(i)] >> f) & 1u) == 0) continue;
      const double c = current_mA[static_cast<std::size_t>(i)];
      if (!std::isfinite(c)) {
        finite = false;
        continue;
      }
      // Motor currents are signed (opening vs closing); the load shows in the magnitude.
      I = std::max(I, std::abs(c));
      any = true;
    }
    const auto fi = static_cast<std::size_t>(f);
    const std::uint32_t bit = 1u << f;
    if (!finite) continue;  // keep the state: a broken reading must not release or engage a brake
    finger_current_[fi] = any ? I : 0.0;
    // Released without contact or below the hysteresis band, engaged above the threshold.
    if (!any || I < c_.current_on_mA[fi] - c_.hysteresis_mA[fi]) {
      mask_ &= ~bit;
    } else if (I > c_.current_on_mA[fi]) {
      mask_ |= bit;
    }
  }
  for (int f = 0; f < kFingerCount; ++f) brake[static_cast<std::size_t>(f)] = on(f) ? c_.brake_level : 0.0;
  return mask_;
}

void HandPoseSlew::configure(const HandMapConfig& c, std::span<const double> open_rad,
                             std::span<const double> closed_rad, double dt_s) {
  n_ = c.n_channels;
  dt_s_ = dt_s;
  for (std::size_t i = 0; i < static_cast<std::size_t>(n_); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    open_[k] = std::clamp(open_rad[i], c.q_min_rad[k], c.q_max_rad[k]);
    closed_[k] = std::clamp(closed_rad[i], c.q_min_rad[k], c.q_max_rad[k]);
    rate_[k] = c.rate_max_rad_s[k];
  }
  started_ = false;
}

void HandPoseSlew::start(const HandVec& q_from_rad) noexcept TELEMAND_NONBLOCKING {
  q_cmd_ = q_from_rad;
  started_ = true;
}

void HandPoseSlew::update(bool closed, std::span<double> q_cmd_rad) noexcept TELEMAND_NONBLOCKING {
  const HandVec& target = closed ? closed_ : open_;
  for (std::size_t i = 0; i < static_cast<std::size_t>(n_); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const double step = rate_[k] * dt_s_;
    q_cmd_[k] += std::clamp(target[k] - q_cmd_[k], -step, step);
    q_cmd_rad[i] = q_cmd_[k];
  }
}

}  // namespace telemand::rt
