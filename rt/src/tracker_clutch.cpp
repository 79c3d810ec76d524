#include "telemand/rt/tracker_clutch.hpp"

namespace telemand::rt {

namespace {
bool finite(const Eigen::Isometry3d& T) noexcept {
  return T.matrix().allFinite();
}
}  // namespace

void TrackerClutch::reset(const Eigen::Isometry3d& T_common_hand) noexcept {
  T_goal_ = T_common_hand;
  engaged_ = false;
  button_prev_ = false;
  closed_ = false;
}

const Eigen::Isometry3d& TrackerClutch::update(const Eigen::Isometry3d& T_common_tracker, bool clutch, bool button,
                                               const Eigen::Isometry3d& T_common_hand) noexcept {
  if (button && !button_prev_) closed_ = !closed_;
  button_prev_ = button;
  const bool held = clutch && finite(T_common_tracker);
  if (held && !engaged_) {
    // The press: motion counts from here, applied to where the avatar hand is (not where the last
    // goal was: a hand that lagged or was pushed does not jump back on the next press).
    T_tracker_press_ = T_common_tracker;
    T_hand_press_ = finite(T_common_hand) ? T_common_hand : T_goal_;
  }
  engaged_ = held;
  if (engaged_) {
    T_goal_.translation() =
        T_hand_press_.translation() + (T_common_tracker.translation() - T_tracker_press_.translation());
    T_goal_.linear() = T_common_tracker.linear() * T_tracker_press_.linear().transpose() * T_hand_press_.linear();
  }
  return T_goal_;
}

}  // namespace telemand::rt
