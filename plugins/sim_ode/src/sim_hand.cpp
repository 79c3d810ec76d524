#include "sim_hand.hpp"

#include <algorithm>
#include <cmath>

#include "side_world.hpp"

namespace telemand::sim_ode {
namespace {

// Channel tables. SVH: HARDWARE.md (ranges, current limits, fingertip force slopes; thumb
// opposition and finger spread have no force formula: 0.015 and 0.010 N/mA [EST]). Order = the
// maker's driver (thumb flexion, thumb opposition, index distal, index proximal, middle distal,
// middle proximal, ring, pinky, finger spread). SIH [EST, as docs/hands.md]: five channels of
// 0..1.5 rad, 750 mA, 0.012 N/mA (about 9 N at the index tip), full range in 1 s (opposition 2 s).
std::vector<HandChannel> svh_channels() {
  return {
      {"thumb_flexion", 0.97, 500, 0.015, 4.0, 0},  {"thumb_opposition", 0.99, 500, 0.015, 4.0, 0},
      {"index_distal", 1.33, 300, 0.014, 1.0, 1},   {"index_proximal", 0.80, 350, 0.015, 1.0, 1},
      {"middle_distal", 1.33, 300, 0.014, 1.0, 2},  {"middle_proximal", 0.80, 350, 0.015, 1.0, 2},
      {"ring", 0.98, 300, 0.007, 1.0, 3},           {"pinky", 0.98, 300, 0.005, 1.0, 4},
      {"finger_spread", 0.58, 500, 0.010, 1.0, -1},
  };
}

std::vector<HandChannel> sih_channels() {
  return {
      {"thumb_flexion", 1.5, 750, 0.012, 1.0, 0}, {"thumb_opposition", 1.5, 750, 0.012, 2.0, 0},
      {"index", 1.5, 750, 0.012, 1.0, 1},         {"middle", 1.5, 750, 0.012, 1.0, 2},
      {"ring_little", 1.5, 750, 0.012, 1.0, 3},
  };
}

Eigen::Isometry3d at(const Eigen::Vector3d& p, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p;
  T.linear() = R;
  return T;
}

struct Drive {
  int channel;
  double ratio;
};

// radius > 0: a capsule over z in [0, length] ([0, length - radius] for a tip, so that its cap
// ends at the fingertip).
int add_link(HandDesc& h, const std::string& name, int parent, const Eigen::Isometry3d& T_parent_joint,
             const Eigen::Vector3d& axis, std::initializer_list<Drive> drives, double length, double radius, bool tip,
             int finger) {
  HandLink l;
  l.name = name;
  l.parent = parent;
  l.T_parent_joint = T_parent_joint;
  l.axis = axis.normalized();
  for (const Drive& d : drives) {
    l.channel[static_cast<std::size_t>(l.n_drive)] = d.channel;
    l.ratio[static_cast<std::size_t>(l.n_drive)] = d.ratio;
    ++l.n_drive;
  }
  l.length_m = length;
  l.radius_m = radius;
  l.capsule_m = std::max(tip ? length - radius : length, 1e-4);
  l.finger = finger;
  h.links.push_back(l);
  return static_cast<int>(h.links.size()) - 1;
}

}  // namespace

const char* hand_type_name(HandType t) noexcept {
  return t == HandType::kSvh ? "svh" : "sih";
}

HandDesc make_hand(HandType type, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const bool svh = type == HandType::kSvh;
  HandDesc h;
  h.type = type;
  h.channels = svh ? svh_channels() : sih_channels();
  const double s = svh ? 1.0 : -1.0;  // thumb side: +y right hand, -y left hand

  // Fingers take the distal end of the URDF box (which covers palm and fingers): 0.095 m (SVH),
  // 0.085 m (SIH), at most 60 % of the box length. Phalanges 45 / 30 / 25 % of the finger.
  const double box_len = hi.z() - lo.z();
  const double L = std::min(svh ? 0.095 : 0.085, 0.6 * box_len);
  h.finger_length_m = L;
  const double z_base = hi.z() - L;
  const double t = std::min(svh ? 0.018 : 0.016, 0.8 * (hi.x() - lo.x()));  // finger diameter
  const double w = hi.y() - lo.y(), yc = 0.5 * (hi.y() + lo.y());
  const double r = 0.5 * std::min(t, std::max(0.25 * w - 0.003, 0.005));  // finger capsule radius
  const double x_f = hi.x() - 0.002 - r;  // finger axis: its surface 2 mm inside the palm surface

  h.palm.type = GeomType::kBox;
  h.palm.size = Eigen::Vector3d(hi.x() - lo.x(), w, z_base - lo.z());
  h.palm.T_frame_geom = at(Eigen::Vector3d(0.5 * (hi.x() + lo.x()), yc, 0.5 * (z_base + lo.z())));
  h.palm.link = "(palm)";

  const Eigen::Vector3d X = Eigen::Vector3d::UnitX(), Y = Eigen::Vector3d::UnitY();
  const double l1 = 0.45 * L, l2 = 0.30 * L, l3 = 0.25 * L;
  const auto finger = [&](int f, const char* name, std::initializer_list<Drive> abduction, Drive proximal, Drive middle,
                          Drive distal) {
    const double y = yc + s * (0.5 * w - (f - 0.5) * 0.25 * w);  // f = 1 (index) .. 4 (little)
    int parent = -1;
    Eigen::Isometry3d T0 = at(Eigen::Vector3d(x_f, y, z_base));
    if (abduction.size() > 0) {
      // Spread about the palm normal at the knuckle (a link without geometry).
      parent = add_link(h, std::string(name) + "_abduction", -1, T0, X, abduction, 0.0, 0.0, false, f);
      T0 = Eigen::Isometry3d::Identity();
    }
    const int p = add_link(h, std::string(name) + "_proximal", parent, T0, Y, {proximal}, l1, r, false, f);
    const int m =
        add_link(h, std::string(name) + "_middle", p, at(Eigen::Vector3d(0, 0, l1)), Y, {middle}, l2, r, false, f);
    add_link(h, std::string(name) + "_distal", m, at(Eigen::Vector3d(0, 0, l2)), Y, {distal}, l3, r, true, f);
  };

  // Thumb: base on the palm side near the thumb edge, pointing forward and out in the palm plane
  // (z_l = (0, 0.5 s, 1) normalised, x_l = palm normal). Opposition turns it about the palm's
  // approach axis so that it swings in front of the palm (+x); flexion curls it toward +x_l.
  {
    const double lm = 0.30 * L, lp = 0.28 * L, ld = 0.22 * L;
    const Eigen::Vector3d zl = Eigen::Vector3d(0, 0.5 * s, 1.0).normalized();
    const Eigen::Vector3d& xl = X;
    const Eigen::Vector3d yl = zl.cross(xl);
    Eigen::Matrix3d R;
    R << xl, yl, zl;
    const Eigen::Vector3d base(x_f, yc + s * (0.5 * w - 0.006), lo.z() + 0.45 * (z_base - lo.z()));
    const Eigen::Vector3d opp_axis_joint = R.transpose() * Eigen::Vector3d(0, 0, -s);
    const int opp_channel = 1, flex_channel = 0;
    const double flex_ratio = svh ? 1.0 : 0.6;
    const double tr = r + 0.001;  // a slightly thicker thumb
    const int m =
        add_link(h, "thumb_metacarpal", -1, at(base, R), opp_axis_joint, {{opp_channel, 1.0}}, lm, tr, false, 0);
    const int p = add_link(h, "thumb_proximal", m, at(Eigen::Vector3d(0, 0, lm)), Y, {{flex_channel, flex_ratio}}, lp,
                           tr, false, 0);
    add_link(h, "thumb_distal", p, at(Eigen::Vector3d(0, 0, lp)), Y, {{flex_channel, flex_ratio}}, ld, tr, true, 0);
  }
  if (svh) {
    // Spread: index toward the thumb side, ring and pinky away from it (rotation about +x turns
    // the finger toward -y), middle fixed.
    finger(1, "index", {{8, -0.5 * s}}, {3, 1.0}, {2, 1.0}, {2, 0.8});
    finger(2, "middle", {}, {5, 1.0}, {4, 1.0}, {4, 0.8});
    finger(3, "ring", {{8, 0.5 * s}}, {6, 1.0}, {6, 1.0}, {6, 0.8});
    finger(4, "pinky", {{8, 1.0 * s}}, {7, 1.0}, {7, 1.0}, {7, 0.8});
  } else {
    finger(1, "index", {}, {2, 0.6}, {2, 0.6}, {2, 0.4});
    finger(2, "middle", {}, {3, 0.6}, {3, 0.6}, {3, 0.4});
    finger(3, "ring", {}, {4, 0.6}, {4, 0.6}, {4, 0.4});
    finger(4, "little", {}, {4, 0.6}, {4, 0.6}, {4, 0.4});
  }

  // Lever of each channel: from the first joint it drives to the tip of that joint's finger.
  for (std::size_t c = 0; c < h.channels.size(); ++c) {
    HandChannel& ch = h.channels[c];
    int first = -1;
    for (std::size_t i = 0; i < h.links.size() && first < 0; ++i) {
      for (int d = 0; d < h.links[i].n_drive; ++d) {
        if (h.links[i].channel[static_cast<std::size_t>(d)] == static_cast<int>(c)) first = static_cast<int>(i);
      }
    }
    double lever = 0.0;
    // Down the chain: every later link of the same finger whose parent chain contains `first`.
    for (std::size_t i = static_cast<std::size_t>(std::max(first, 0)); i < h.links.size(); ++i) {
      bool below = false;
      for (int k = static_cast<int>(i); k >= 0; k = h.links[static_cast<std::size_t>(k)].parent)
        below = below || k == first;
      if (below) lever += h.links[i].length_m;
    }
    ch.lever_m = lever;
    ch.k_t_Nm_mA = ch.force_slope_N_mA * lever;
    ch.torque_limit_Nm = ch.k_t_Nm_mA * ch.current_limit_mA;
    ch.v_max_rad_s = ch.range_rad / ch.close_time_s;
  }
  return h;
}

void SimHand::configure(HandDesc desc, const std::array<dGeomID, kMaxHandLinks>& geoms,
                        const Eigen::Isometry3d& T_body_palm, const HandModelOptions& options) {
  desc_ = std::move(desc);
  options_ = options;
  geoms_ = geoms;
  T_body_palm_ = T_body_palm;
  current_alpha_ = options.current_filter_hz > 0.0
                       ? 1.0 - std::exp(-2.0 * 3.141592653589793 * options.current_filter_hz * options.step_s)
                       : 1.0;
  n_links_ = static_cast<int>(desc_.links.size());
  n_channels_ = static_cast<int>(desc_.channels.size());
  if (n_links_ > kMaxHandLinks || n_channels_ > TM_MAX_HAND_CHANNELS)
    throw SimError("hand: too many links or channels");
  for (int i = 0; i < n_links_; ++i) {
    int len = 0;
    for (int k = i; k >= 0; k = desc_.links[static_cast<std::size_t>(k)].parent) {
      if (len == kMaxHandDepth) throw SimError("hand: finger chain deeper than " + std::to_string(kMaxHandDepth));
      chain_[static_cast<std::size_t>(i)][static_cast<std::size_t>(len++)] = k;
    }
    chain_len_[static_cast<std::size_t>(i)] = len;
  }
  q_.fill(0.0);
  q_prev_.fill(0.0);
  k_eff_.fill(0.0);
  q_cmd_.fill(0.0);
  pre_step(q_cmd_.data(), 1e-3, Eigen::Isometry3d::Identity());  // geoms at the open pose
}

void SimHand::pre_step(const double* q_cmd, double h, const Eigen::Isometry3d& T_world_palm) noexcept {
  // 1. Channels. Free (no contact on the channel's phalanges): a velocity-limited position servo.
  //    In contact: a massless finger whose motor torque, a saturating P servo
  //    tau_s = clamp(K_p (q_cmd - q), +-tau_max), balances the load. With the stiffness K of the
  //    load about the channel, the step that halves the imbalance is
  //    dq h = (tau_s - tau_load) / (2 K). K is what the finger feels: the contact points'
  //    stiffness k (n . dp/dq)^2 in series with whatever holds the object -- often the arm's
  //    impedance, hundreds of times softer -- so it is estimated from the observed load change
  //    per angle change, bounded above by the contact points' stiffness (stable for any object)
  //    and starting there at a new contact. Beyond tau_max the finger yields (back-driven).
  bool moved = !posed_;
  for (int c = 0; c < n_channels_; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const HandChannel& ch = desc_.channels[k];
    q_cmd_[k] = std::clamp(q_cmd[k], 0.0, ch.range_rad);
    const double err = q_cmd_[k] - q_[k];
    // Velocity-limited, proportional near the target, with a small floor and no overshoot, so
    // that the target is reached exactly in finite time.
    const double speed =
        std::min({ch.v_max_rad_s, options_.servo_gain_1_s * std::abs(err) + 0.02 * ch.v_max_rad_s, std::abs(err) / h});
    const double dq_free = err >= 0.0 ? speed : -speed;
    double dq = dq_free;
    if (contact_[k]) {
      const double K_p = ch.torque_limit_Nm / options_.servo_stiffness_error_rad;
      const double tau_s = std::clamp(K_p * err, -ch.torque_limit_Nm, ch.torque_limit_Nm);
      const double dq_c =
          std::clamp(0.5 * (tau_s - load_Nm_[k]) / (k_eff_[k] * h + 1e-12), -ch.v_max_rad_s, ch.v_max_rad_s);
      if (dq_c >= 0.0 && dq_free >= 0.0) {
        dq = std::min(dq_c, dq_free);
      } else if (dq_c <= 0.0 && dq_free <= 0.0) {
        dq = std::max(dq_c, dq_free);
      } else {
        dq = dq_c;  // the load wins over the servo: the finger yields
      }
    }
    const double q_new = std::clamp(q_[k] + dq * h, 0.0, ch.range_rad);
    dq_[k] = (q_new - q_[k]) / h;
    moved = moved || q_new != q_[k];
    q_[k] = q_new;
  }

  // 2. Finger kinematics in the palm frame and the geoms on the tool body (only when a channel
  //    moved); joint axes and anchors in the world (every step: the palm moves).
  const Eigen::Matrix3d R_wp = T_world_palm.linear();
  for (int i = 0; i < n_links_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const HandLink& l = desc_.links[k];
    if (moved) {
      double angle = 0.0;
      for (int d = 0; d < l.n_drive; ++d) {
        angle +=
            l.ratio[static_cast<std::size_t>(d)] * q_[static_cast<std::size_t>(l.channel[static_cast<std::size_t>(d)])];
      }
      T_palm_joint_[k] =
          (l.parent < 0 ? Eigen::Isometry3d::Identity() : T_palm_link_[static_cast<std::size_t>(l.parent)]) *
          l.T_parent_joint;
      T_palm_link_[k] = T_palm_joint_[k] * Eigen::AngleAxisd(angle, l.axis);
    }
    anchor_w_[k] = T_world_palm * T_palm_joint_[k].translation();
    axis_w_[k] = R_wp * (T_palm_joint_[k].linear() * l.axis);
    if (moved && geoms_[k] != nullptr) {
      Eigen::Isometry3d T_link_geom = Eigen::Isometry3d::Identity();
      T_link_geom.translation().z() = 0.5 * l.capsule_m;
      const Eigen::Isometry3d T = T_body_palm_ * T_palm_link_[k] * T_link_geom;
      dMatrix3 R;
      to_ode(T.linear(), R);
      dGeomSetOffsetPosition(geoms_[k], T.translation().x(), T.translation().y(), T.translation().z());
      dGeomSetOffsetRotation(geoms_[k], R);
    }
  }
  posed_ = true;
  tau_ext_.fill(0.0);
  stiffness_.fill(0.0);
  contact_acc_.fill(false);
}

void SimHand::add_contact(int link, const Eigen::Vector3d& p_w, const Eigen::Vector3d& f_w,
                          const Eigen::Vector3d& n_w) noexcept {
  if (link < 0 || link >= n_links_) return;
  std::array<double, TM_MAX_HAND_CHANNELS> g{};
  std::array<bool, TM_MAX_HAND_CHANNELS> touched{};
  const auto li = static_cast<std::size_t>(link);
  for (int j = 0; j < chain_len_[li]; ++j) {
    const auto jl = static_cast<std::size_t>(chain_[li][static_cast<std::size_t>(j)]);
    const HandLink& l = desc_.links[jl];
    const Eigen::Vector3d r = p_w - anchor_w_[jl];
    const double tau = axis_w_[jl].dot(r.cross(f_w));  // external torque about the joint
    const double dn = n_w.dot(axis_w_[jl].cross(r));   // normal motion of the point per rad
    for (int d = 0; d < l.n_drive; ++d) {
      const auto c = static_cast<std::size_t>(l.channel[static_cast<std::size_t>(d)]);
      const double ratio = l.ratio[static_cast<std::size_t>(d)];
      tau_ext_[c] += ratio * tau;
      g[c] += ratio * dn;
      touched[c] = true;
    }
  }
  for (int c = 0; c < n_channels_; ++c) {
    const auto k = static_cast<std::size_t>(c);
    if (!touched[k]) continue;
    stiffness_[k] += options_.contact_stiffness_N_m * g[k] * g[k];
    contact_acc_[k] = true;
  }
}

void SimHand::post_step() noexcept {
  for (int c = 0; c < n_channels_; ++c) {
    const auto k = static_cast<std::size_t>(c);
    const HandChannel& ch = desc_.channels[k];
    const double tau_max = ch.torque_limit_Nm;
    // Load the motor holds: the external torque pushing the finger open (flexion is +).
    const double load = -tau_ext_[k];
    // Stiffness the finger feels (see pre_step): up at once, down by 10 % per step.
    const double k_geom = std::max(stiffness_[k], 1e-6);
    const double k_min = tau_max / 0.5;
    if (contact_acc_[k] && !contact_[k]) {
      k_eff_[k] = k_geom;
    } else if (contact_acc_[k]) {
      const double dq = q_[k] - q_prev_[k];
      if (std::abs(dq) > 1e-7) {
        const double k_obs = (load - load_Nm_[k]) / dq;
        k_eff_[k] = k_obs > k_eff_[k] ? std::min(k_obs, k_geom) : std::max({k_obs, 0.98 * k_eff_[k], k_min});
      }
      k_eff_[k] = std::min(k_eff_[k], k_geom);
    }
    q_prev_[k] = q_[k];
    load_Nm_[k] = load;
    contact_[k] = contact_acc_[k];
    const double K_p = tau_max / options_.servo_stiffness_error_rad;
    const double tau_s = std::clamp(K_p * (q_cmd_[k] - q_[k]), -tau_max, tau_max);
    double tau_m = std::clamp(load, -tau_max, tau_max);
    // At a stop the stop takes what exceeds the servo torque (the open stop pushes closed only).
    if (q_[k] <= 0.0 && load >= tau_s) tau_m = tau_s;
    if (q_[k] >= ch.range_rad && load <= tau_s) tau_m = tau_s;
    // Gear friction while moving (Coulomb, smoothed, plus viscous): free-motion current.
    const double v = dq_[k];
    const double tau_f = tau_max * (options_.friction_fraction * std::tanh(v / 0.05) +
                                    options_.viscous_fraction * v / std::max(ch.v_max_rad_s, 1e-9));
    const double tau = std::clamp(tau_m + tau_f, -tau_max, tau_max);
    // The driver's current reading: first-order low-pass (contacts with a light object come and
    // go from step to step while the finger pushes it).
    current_mA_[k] += current_alpha_ * (tau / ch.k_t_Nm_mA - current_mA_[k]);
  }
}

}  // namespace telemand::sim_ode
