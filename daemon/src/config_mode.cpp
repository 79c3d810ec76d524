// Control-mode keys (docs/modes.md): `mode:` — the mode the daemon starts in
// (telemandctl mode switches it at runtime) — and `tracker:` — tracker mode's open and closed hand
// poses per avatar hand, one value per channel of that hand's model (hands.<arm>.channels), each
// within the channel's limits. Both need a restart (not in reload.cpp's hot list): a running mode
// is changed with telemandctl mode, not by editing the file.
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"

namespace telemand::daemon {

namespace {

std::string number_text(double v) {
  std::string s = std::to_string(v);
  while (s.size() > 1 && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

// One pose key (open_rad or closed_rad) of one hand: n_channels values within the channel limits.
std::vector<double> read_pose(MapReader& r, const std::string& key, const HandConfig& hand,
                              const std::vector<double>& fallback) {
  const auto n = static_cast<std::size_t>(hand.map.n_channels);
  std::vector<double> q = r.numbers(key, n, fallback, -10.0, 10.0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const double lo = hand.map.q_min_rad[k], hi = hand.map.q_max_rad[k];
    if (q[i] < lo || q[i] > hi) {
      const std::string name = i < hand.channel_names.size() ? hand.channel_names[i] : "channel " + std::to_string(i);
      r.fail(key,
             "channel " + std::to_string(i) + " (" + name + ") within its limits [" + number_text(lo) + ", " +
                 number_text(hi) + "] rad (hands." + hand.arm + ".channels)",
             number_text(q[i]));
    }
  }
  return q;
}

}  // namespace

void read_mode_config(MapReader& root, const HandsConfig& hands, ModeConfig& out) {
  const std::string mode = root.choice("mode", {"exo-ff", "exo-noff", "tracker"}, std::string("exo-ff"));
  rt::parse_control_mode(mode, out.initial);
  MapReader t = root.map("tracker");
  for (const HandConfig* hand : {&hands.left, &hands.right}) {
    const bool left = hand == &hands.left;
    const char* arm = left ? "avatar_left" : "avatar_right";
    t.allow(arm);
    TrackerHandPoses& p = left ? out.left : out.right;
    if (!hand->present || hand->map.n_channels <= 0) {
      if (t.has(arm)) t.fail(arm, "no tracker hand poses (hands." + std::string(arm) + " has no hand)", "a map");
      continue;
    }
    // Defaults: open = every channel at its lower limit, closed = at its upper limit (the channel
    // servos are current-limited, so a hand closing on an object stops on it).
    std::vector<double> lo, hi;
    for (int i = 0; i < hand->map.n_channels; ++i) {
      lo.push_back(hand->map.q_min_rad[i]);
      hi.push_back(hand->map.q_max_rad[i]);
    }
    MapReader h = t.map(arm);
    p.open_rad = read_pose(h, "open_rad", *hand, lo);
    p.closed_rad = read_pose(h, "closed_rad", *hand, hi);
    h.finish();
  }
  t.finish();
}

}  // namespace telemand::daemon
