// One ODE world (operator side or avatar side): world, collision space, contact joints with a
// fixed pool of feedback records, and the environment (table and objects on the avatar side).
// Construction is setup code; step() runs once per physics step on the simulation thread.
#pragma once

#include <ode/ode.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "telemand/sim_ode/options.hpp"
#include "urdf_arm.hpp"

namespace telemand::sim_ode {

/// Attached to every dynamic body (dBodySetData): which arm and which body of it.
struct BodyTag {
  int arm = -1;    // -1: an environment object
  int index = -1;  // 0..n-1: link moved by joint index; n: the tool (hand) body
};

/// Collision categories (dGeomSetCategoryBits): bit i for arm i, then static robot parts and the
/// environment.
inline constexpr unsigned long kStaticRobotBit = 1ul << 29;
inline constexpr unsigned long kEnvironmentBit = 1ul << 30;
inline constexpr int kMaxArms = 16;

/// Attached to geoms that need more than the defaults (dGeomSetData): own friction, or which
/// phalanx of a simulated hand the geom is.
struct GeomTag {
  double mu = -1.0;    // < 0: contact.mu
  int hand_link = -1;  // >= 0: link index in the arm's SimHand
};

struct ContactRecord {
  dBodyID body1 = nullptr, body2 = nullptr;
  dGeomID geom1 = nullptr, geom2 = nullptr;  // geom1 belongs to body1
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, world frame
  dJointFeedback* feedback = nullptr;                // force/torque on body1/body2 after the step (world frame)
};

void to_ode(const Eigen::Matrix3d& R, dMatrix3 out) noexcept;
Eigen::Matrix3d from_ode_rotation(const dReal* R) noexcept;
inline Eigen::Vector3d from_ode(const dReal* v) noexcept {
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

class SideWorld {
 public:
  SideWorld(const SimOptions& options, const SideWorldOptions& side, bool avatar);
  ~SideWorld();
  SideWorld(const SideWorld&) = delete;
  SideWorld& operator=(const SideWorld&) = delete;

  dWorldID world() const noexcept { return world_; }
  dSpaceID space() const noexcept { return space_; }
  bool avatar() const noexcept { return avatar_; }
  const Eigen::Isometry3d& T_world_root() const noexcept { return T_world_root_; }
  /// Gravity in the root (common) frame.
  Eigen::Vector3d gravity_root() const noexcept;

  /// Creates a collision geom from a description, attached to `body` (or static when null),
  /// T_body_geom relative to the body frame (or the world frame when static), in `space` (the
  /// world's top space when null).
  dGeomID add_geom(const GeomDesc& g, dBodyID body, const Eigen::Isometry3d& T_body_geom, unsigned long category,
                   unsigned long collide, dSpaceID space = nullptr);

  /// The sub-space holding arm `arm`'s geoms: pairs inside it are never tested (no
  /// self-collision), and the broad phase tests the arm's geoms only when its bounding box
  /// meets another arm's, the table's or an object's.
  dSpaceID arm_space(int arm);

  /// Builds the table and the objects (avatar world). Palms: start palm positions of the avatar
  /// arms in the common frame; arm_link_geoms: the arm links' geoms (the table is kept clear of
  /// them); arm_geoms: all arm geoms including the hands (objects are checked against them).
  /// held_low_z_common: the lowest point of a held object at the start pose (common frame), if
  /// any; the default table top stays 2 cm below it.
  void build_environment(const AvatarWorldOptions& o, const std::vector<Eigen::Vector3d>& palms_common,
                         const std::vector<dGeomID>& arm_link_geoms, const std::vector<dGeomID>& arm_geoms,
                         unsigned long all_arm_bits, std::optional<double> held_low_z_common,
                         std::vector<std::string>& notes);

  /// Static boxes (avatar_world.obstacles), colliding with the arms, hands and objects.
  void build_obstacles(const std::vector<ObstacleOptions>& obstacles, const std::vector<dGeomID>& arm_geoms,
                       unsigned long all_arm_bits, std::vector<std::string>& notes);

  /// Tags `geom`: its own Coulomb friction (mu >= 0; a contact between two such geoms uses the
  /// smaller, with one of them its value, else contact.mu) and/or a hand link index.
  void set_geom_tag(dGeomID geom, double mu, int hand_link = -1);

  /// Collision detection, contact joints, dWorldStep(h). Realtime context as far as ODE allows
  /// (contact joints come from a joint group that reuses its memory).
  void step(double h) noexcept;

  const ContactRecord* contacts() const noexcept { return records_.data(); }
  int contact_count() const noexcept { return n_records_; }
  std::uint64_t contacts_without_feedback() const noexcept { return overflow_; }
  double table_top_z_common() const noexcept { return table_top_z_; }
  const std::vector<dBodyID>& objects() const noexcept { return objects_; }

 private:
  static void near_callback(void* data, dGeomID g1, dGeomID g2);
  void collide_pair(dGeomID g1, dGeomID g2) noexcept;
  dBodyID add_object_body(const Eigen::Isometry3d& T_common_body, double mass_kg, const dMass& mass);

  bool avatar_;
  ContactOptions contact_;
  dWorldID world_ = nullptr;
  dSpaceID space_ = nullptr;
  dJointGroupID contact_group_ = nullptr;
  Eigen::Isometry3d T_world_root_ = Eigen::Isometry3d::Identity();
  double soft_erp_ = 0.2, soft_cfm_ = 1e-5;
  std::vector<dJointFeedback> feedback_pool_;
  std::vector<ContactRecord> records_;
  int n_records_ = 0;
  std::uint64_t overflow_ = 0;
  double table_top_z_ = 0.0;
  std::vector<dBodyID> objects_;
  std::array<dSpaceID, kMaxArms> arm_spaces_{};
  std::deque<GeomTag> geom_tags_;  // dGeomSetData targets (stable addresses)
};

}  // namespace telemand::sim_ode
