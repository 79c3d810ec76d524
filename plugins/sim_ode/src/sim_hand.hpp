// Simulated avatar hands: the Schunk SVH type (right, 9 channels) and the SIH type (left, 5
// channels), docs/sim_ode.md "Hands".
//
// The phalanges are collision capsules ON THE TOOL BODY whose offsets follow the finger joints every
// step; the finger joints themselves are integrated here by a quasi-static, torque-limited
// position servo per channel. Why not jointed ODE bodies: dWorldStep factorises each island's
// constraint matrix densely, and 15 hinged phalanges on an arm raise that arm's step from ~6 us to
// ~125 us (measured, ODE 0.16) -- far over the budget. As geoms on the tool body every finger
// contact is a contact of the tool: it loads the wrist F/T sensor and tau_ext in the same step,
// and a fingertip pressed on the table is as rigid as the hand. The contact forces on each
// phalanx are projected on the finger joints (tau = a . (r x f)) and summed per channel with the
// coupling ratios: that is the load the channel's motor holds, giving its current (I = tau / k_t)
// and, above the current limit, the finger yields.
//
// Setup code builds a HandDesc (make_hand); SimHand's per-step functions are realtime context
// (fixed-size arrays, no allocation).
#pragma once

#include <ode/ode.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "telemand/plugins/backend_abi.h"
#include "urdf_arm.hpp"

namespace telemand::sim_ode {

enum class HandType { kSvh, kSih };

inline constexpr int kMaxHandLinks = 20;
inline constexpr int kMaxHandDepth = 5;  // joints from the palm to a fingertip
inline constexpr int kMaxDrives = 2;     // channels driving one joint

struct HandChannel {
  std::string name;
  double range_rad = 0.0;         // [0, range]; 0 = open
  double current_limit_mA = 0.0;  // = the torque limit through k_t
  double force_slope_N_mA = 0.0;  // fingertip force per mA (HARDWARE.md; [EST] where none)
  double close_time_s = 1.0;      // full range at the velocity limit
  int finger = 0;                 // 0 thumb, 1 index, 2 middle, 3 ring, 4 little; -1 spread
  // derived by make_hand
  double lever_m = 0.0;          // first joint it drives -> that finger's tip (open pose)
  double k_t_Nm_mA = 0.0;        // force_slope * lever: joint torque per mA
  double torque_limit_Nm = 0.0;  // k_t * current_limit
  double v_max_rad_s = 0.0;      // range / close_time
};

struct HandLink {
  int parent = -1;  // -1: the palm
  Eigen::Isometry3d T_parent_joint =
      Eigen::Isometry3d::Identity();                // joint frame at q = 0 in the parent link (palm) frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();  // unit, joint frame
  int n_drive = 0;
  std::array<int, kMaxDrives> channel{};
  std::array<double, kMaxDrives> ratio{};  // joint angle = sum ratio * channel angle
  double length_m = 0.0;                   // along the link z: the next joint (or the tip) is at z = length
  // Collision capsule along the link z, its segment from z = 0 to z = capsule_m (a tip's cap ends
  // at the fingertip); radius 0: no geom.
  double radius_m = 0.0, capsule_m = 0.0;
  int finger = 0;
  std::string name;
};

struct HandDesc {
  HandType type = HandType::kSvh;
  std::vector<HandChannel> channels;
  std::vector<HandLink> links;  // parents before children
  GeomDesc palm;                // the palm box, T_frame_geom in the palm (hand) frame
  double finger_length_m = 0.0;
};

const char* hand_type_name(HandType t) noexcept;

/// The hand laid out in the palm (hand) frame -- z approach, x palm normal, y = z x x; the thumb
/// on +y for the right (SVH) hand, -y for the left (SIH) -- inside the URDF hand collision box
/// [box_lo, box_hi] (palm-frame extents): palm box up to the finger bases, fingers to the box end.
HandDesc make_hand(HandType type, const Eigen::Vector3d& box_lo, const Eigen::Vector3d& box_hi);

struct HandModelOptions {
  double contact_stiffness_N_m = 2e5;  // per contact point (for the channels' contact stiffness)
  double current_noise_mA = 0.0;
  double servo_gain_1_s = 20.0;            // free motion: dq = K (q_cmd - q), limited to v_max
  double servo_stiffness_error_rad = 0.1;  // position error at which the servo torque saturates
  double friction_fraction = 0.08;         // Coulomb friction, fraction of the torque limit
  double viscous_fraction = 0.04;          // extra at v_max, fraction of the torque limit
  double current_filter_hz = 20.0;         // first-order low-pass of the current reading (0: off)
  double step_s = 1e-3;                    // physics step
};

class SimHand {
 public:
  /// Setup: geoms[i] is the collision geom of links[i] (nullptr where the link has none),
  /// attached to `tool`; T_body_palm = the palm frame in the tool body's frame.
  void configure(HandDesc desc, const std::array<dGeomID, kMaxHandLinks>& geoms, const Eigen::Isometry3d& T_body_palm,
                 const HandModelOptions& options);

  const HandDesc& desc() const noexcept { return desc_; }
  int n_channels() const noexcept { return n_channels_; }

  /// Before the physics step: advance each channel toward q_cmd (clamped to its range) with the
  /// load of the last step, pose the phalanx geoms, keep the joint axes and anchors (world) for
  /// the contact projection, clear the load accumulators. Realtime context.
  void pre_step(const double* q_cmd, double h, const Eigen::Isometry3d& T_world_palm) noexcept;

  /// A contact force f_w at p_w (normal n_w) on link `link`'s geom. Realtime context.
  void add_contact(int link, const Eigen::Vector3d& p_w, const Eigen::Vector3d& f_w,
                   const Eigen::Vector3d& n_w) noexcept;

  /// After the step: channel loads, motor torques and currents. Realtime context.
  void post_step() noexcept;

  double q(int c) const noexcept { return q_[static_cast<std::size_t>(c)]; }
  double current_mA(int c) const noexcept { return current_mA_[static_cast<std::size_t>(c)]; }
  /// Load torque on channel c (positive: pushing the finger open), last step.
  double load_Nm(int c) const noexcept { return load_Nm_[static_cast<std::size_t>(c)]; }
  bool in_contact(int c) const noexcept { return contact_[static_cast<std::size_t>(c)]; }
  double current_noise_mA() const noexcept { return options_.current_noise_mA; }

 private:
  HandDesc desc_;
  HandModelOptions options_;
  int n_links_ = 0, n_channels_ = 0;
  double current_alpha_ = 1.0;
  std::array<dGeomID, kMaxHandLinks> geoms_{};
  Eigen::Isometry3d T_body_palm_ = Eigen::Isometry3d::Identity();
  std::array<std::array<int, kMaxHandDepth>, kMaxHandLinks> chain_{};  // link, parent, ... (joints up to the palm)
  std::array<int, kMaxHandLinks> chain_len_{};

  std::array<double, TM_MAX_HAND_CHANNELS> q_{}, dq_{}, current_mA_{}, load_Nm_{}, stiffness_{}, tau_ext_{};
  std::array<double, TM_MAX_HAND_CHANNELS> k_eff_{}, q_prev_{};  // felt stiffness, q at the last load
  std::array<bool, TM_MAX_HAND_CHANNELS> contact_{}, contact_acc_{};
  std::array<double, TM_MAX_HAND_CHANNELS> q_cmd_{};
  std::array<Eigen::Vector3d, kMaxHandLinks> anchor_w_{}, axis_w_{};
  std::array<Eigen::Isometry3d, kMaxHandLinks> T_palm_link_{}, T_palm_joint_{};
  bool posed_ = false;  // geoms posed at least once
};

}  // namespace telemand::sim_ode
