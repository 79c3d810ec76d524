// Scenario support in the avatar world (docs/scenarios.md): static obstacles (a rigid wall for the
// "high-five" safety stop) and an object held rigidly by an avatar hand (the "vase placed
// harshly"). The arms are driven by a Cartesian spring-damper written here (tau = J^T F; the
// backend adds gravity compensation for the URDF arm and hand only). Expected values come from
// the URDF inertials (read with urdfdom here), the configured object and statics.
#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "sim_rig.hpp"

namespace telemand::test {
namespace {

constexpr double kG = 9.81;

Eigen::Isometry3d urdf_pose(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  return T;
}

/// The avatar hand as the URDF describes it, in the palm (hand) frame: mass, CoM, collision box.
struct HandFromUrdf {
  double m_kg = 0.0;
  Eigen::Vector3d c_palm = Eigen::Vector3d::Zero();
  Eigen::Isometry3d T_palm_box = Eigen::Isometry3d::Identity();
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();
};

HandFromUrdf hand_from_urdf(const std::string& urdf_path, const std::string& prefix) {
  const auto model = urdf::parseURDFFile(urdf_path);
  const auto hand = model->getLink(prefix + "hand");
  const auto palm = model->getLink(prefix + "palm");
  const Eigen::Isometry3d T_hand_palm = urdf_pose(palm->parent_joint->parent_to_joint_origin_transform);
  HandFromUrdf h;
  h.m_kg = hand->inertial->mass;
  h.c_palm = T_hand_palm.inverse() * urdf_pose(hand->inertial->origin).translation();
  const auto& col = hand->collision_array.front();
  h.T_palm_box = T_hand_palm.inverse() * urdf_pose(col->origin);
  const auto& box = static_cast<const urdf::Box&>(*col->geometry);
  h.box_size = Eigen::Vector3d(box.dim.x, box.dim.y, box.dim.z);
  return h;
}

std::string ideal(const std::string& more) {
  return std::string(kIdealSensorOptions) + more;
}

std::string vec(const Eigen::Vector3d& v) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), "[%.6f, %.6f, %.6f]", v.x(), v.y(), v.z());
  return buf;
}

// ------------------------------------------------------------------------------ obstacles ----

// The hand pressed forward into a vertical wall with a pure force: in static equilibrium the
// wall pushes back with exactly that force, the arm's external-wrench estimate agrees, and the
// wrist sensor minus the hand's URDF load sees it.
TEST(SimOdeScene, HandPressedIntoAWallInStaticEquilibrium) {
  const ArmSpec spec = panda_arm("avatar_right");
  const HandFromUrdf hand = hand_from_urdf(spec.urdf, "right_");
  Eigen::Isometry3d T0;
  SimConfig({spec}).model(0)->fk(joint_vec(spec.q.data(), 7), T0);
  // The fingertips reach ~0.11 m in front of the palm; the wall face 4 cm beyond that.
  const double face_x = T0.translation().x() + 0.15;
  const std::string opts = ideal(
      "avatar_world: {table: {enabled: false}, obstacles: [{name: wall, size_m: [0.06, 0.8, "
      "0.8], xyz_m: " +
      vec(Eigen::Vector3d(face_x + 0.03, T0.translation().y(), T0.translation().z())) + ", mu: 0.6}]}\n");
  Rig rig(spec, opts);
  constexpr double kPush = 30.0;
  Vec6 F_cmd = Vec6::Zero(), F_contact = Vec6::Zero(), F_ext = Vec6::Zero(), F_true = Vec6::Zero();
  int averaged = 0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-3;
    Eigen::Vector3d goal = rig.T0().translation();
    goal.x() += 0.08 * std::min(1.0, t / 1.0);
    Eigen::Vector3d force = Eigen::Vector3d::Constant(NAN);
    if (t >= 1.2) force.x() = kPush;
    const Vec6 F = rig.cycle(goal, Eigen::Vector3d::Zero(), 800.0, 80.0, force);
    if (t >= 2.5) {
      F_cmd += F;
      F_contact += vec6(rig.probe().F_contact_common);
      F_ext += vec6(rig.state().F_ext_root);
      F_true += vec6(rig.probe().F_sensor_true_hand);
      ++averaged;
    }
  }
  F_cmd /= averaged;
  F_contact /= averaged;
  F_ext /= averaged;
  F_true /= averaged;
  std::printf("wall press: commanded Fx %.2f N, contact [%.2f %.2f %.2f] N, F_ext [%.2f %.2f %.2f] N\n", F_cmd.x(),
              F_contact.x(), F_contact.y(), F_contact.z(), F_ext.x(), F_ext.y(), F_ext.z());
  EXPECT_NEAR(F_cmd.x(), kPush, 0.5);
  // The wall's reaction balances the commanded force (the friction of mu 0.6 takes the small
  // lateral and vertical commanded parts).
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(F_contact(i), -F_cmd(i), 0.3) << "force " << i;
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(F_contact(i), -F_cmd(i), 0.05) << "torque " << i - 3;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(F_ext(i), F_contact(i), 0.5) << "F_ext force " << i;
  // Sensor (true wrench at the palm, hand frame) minus the hand's weight = contact in the hand frame.
  const Eigen::Matrix3d R = rig.T().linear();
  const Eigen::Vector3d w_hand = R.transpose() * Eigen::Vector3d(0, 0, -kG * hand.m_kg);
  const Eigen::Vector3d ext_F = F_true.head<3>() - w_hand;
  const Eigen::Vector3d ext_M = F_true.tail<3>() - hand.c_palm.cross(w_hand);
  const Eigen::Vector3d c_F = R.transpose() * F_contact.head<3>(), c_M = R.transpose() * F_contact.tail<3>();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ext_F(i), c_F(i), 0.3) << "sensor force " << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ext_M(i), c_M(i), 0.05) << "sensor torque " << i;
}

// The "high-five": the hand slaps down at >= 1.5 m/s (1.5 mm per 1 ms step) onto a rigid slab
// only 5 cm thick. It must not pass through: the deepest point of the hand's collision box stays
// within a few mm of the slab's surface, and the impact shows as a large contact force, in the
// wrist sensor and in tau_ext.
TEST(SimOdeScene, FastHandDoesNotTunnelThroughAThinObstacle) {
  const ArmSpec spec = panda_arm("avatar_left");
  const HandFromUrdf hand = hand_from_urdf(spec.urdf, "left_");
  Eigen::Isometry3d T0;
  SimConfig({spec}).model(0)->fk(joint_vec(spec.q.data(), 7), T0);
  // Slab surface 5.5 cm below the start palm, 2 cm below the hand (whose box reaches 3.5 cm
  // below the palm centre on the palm side).
  const double top_z = T0.translation().z() - 0.055, thickness = 0.05;
  const Eigen::Vector3d centre(T0.translation().x(), T0.translation().y(), top_z - 0.5 * thickness);
  const std::string opts =
      ideal("avatar_world: {table: {enabled: false}, obstacles: [{name: slab, size_m: [0.6, 0.6, " +
            std::to_string(thickness) + "], xyz_m: " + vec(centre) + "}]}\n");
  Rig rig(spec, opts);
  constexpr double kSpeed = 1.6;
  const Eigen::Vector3d p0 = rig.T0().translation();
  double max_depth = -1.0, speed_at_impact = 0.0, max_contact = 0.0, max_ft = 0.0, max_tau_ext = 0.0;
  bool touched = false;
  // The box corners in the palm frame.
  std::vector<Eigen::Vector3d> corners;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d u((c & 1) ? 0.5 : -0.5, (c & 2) ? 0.5 : -0.5, (c & 4) ? 0.5 : -0.5);
    corners.push_back(hand.T_palm_box * Eigen::Vector3d(u.cwiseProduct(hand.box_size)));
  }
  tm_ft_sample ft_rest{};
  for (int k = 0; k < 2400; ++k) {
    const double t = k * 1e-3;
    // Lift 0.15 m within 1 s, then the goal rushes down at kSpeed to 5 cm below the surface.
    Eigen::Vector3d goal = p0, v_goal = Eigen::Vector3d::Zero();
    const double lift = 0.15;
    if (t < 1.0) {
      goal.z() += lift * t;
      v_goal.z() = lift;
    } else if (t < 1.5) {
      goal.z() += lift;
    } else {
      const double z = p0.z() + lift - kSpeed * (t - 1.5);
      const double z_end = top_z - 0.05;
      goal.z() = std::max(z, z_end);
      v_goal.z() = z > z_end ? -kSpeed : 0.0;
    }
    const Vec6 F = rig.cycle(goal, v_goal, 3000.0, 150.0);
    (void)F;
    if (k == 1450) ft_rest = rig.ft();
    double lowest = 1e9;
    for (const auto& c : corners) lowest = std::min(lowest, (rig.T() * c).z());
    const double contact = vec6(rig.probe().F_contact_common).head<3>().norm();
    if (!touched && contact > 1.0) {
      touched = true;
      speed_at_impact = -rig.V().z();
    }
    max_depth = std::max(max_depth, top_z - lowest);
    max_contact = std::max(max_contact, contact);
    max_ft = std::max(max_ft, (vec6(rig.ft().F_sensor) - vec6(ft_rest.F_sensor)).head<3>().norm());
    double tau = 0.0;
    for (int i = 0; i < 7; ++i) tau = std::max(tau, std::abs(rig.state().tau_ext_Nm[i]));
    if (k > 1450) max_tau_ext = std::max(max_tau_ext, tau);
  }
  std::printf(
      "slap: speed at impact %.2f m/s, deepest point %.2f mm into the slab, max contact %.0f N, max F/T change "
      "%.0f N, max |tau_ext| %.1f Nm\n",
      speed_at_impact, 1e3 * max_depth, max_contact, max_ft, max_tau_ext);
  ASSERT_TRUE(touched);
  EXPECT_GE(speed_at_impact, 1.5);
  EXPECT_LT(max_depth, 0.005) << "the hand sank into (or through) the slab";
  EXPECT_GT(max_contact, 300.0);
  EXPECT_GT(max_ft, 100.0);
  EXPECT_GT(max_tau_ext, 20.0);
}

// ---------------------------------------------------------------------------- held object ----

// The object's placement in the hand frame used by the held-object tests: hanging below the
// palm-down palm (hand x = palm normal), its axis along x.
constexpr double kVaseR = 0.045, kVaseH = 0.20, kVaseM = 0.4, kVaseOffsetX = 0.14;
std::string held_vase(const std::string& arm) {
  return "held_object: {enabled: true, shape: cylinder, size_m: [0.045, 0.20, 0], mass_kg: 0.4, arm: " + arm +
         ", offset_xyz_m: [0.14, 0, 0], offset_rpy_rad: [0, 1.5707963267948966, 0]}";
}

struct HoldResult {
  Vec6 F_true = Vec6::Zero();                       // probe: true wrist wrench at the palm, hand frame
  Vec6 F_ext = Vec6::Zero();                        // arm estimate, root frame, at the palm
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // root -> hand at the end
};

HoldResult hold(const ArmSpec& spec, const std::string& avatar_world) {
  Rig rig(spec, ideal("avatar_world: " + avatar_world + "\n"));
  HoldResult r;
  int averaged = 0;
  for (int k = 0; k < 2000; ++k) {
    rig.cycle(rig.T0().translation(), Eigen::Vector3d::Zero(), 800.0, 80.0);
    if (k >= 1500) {
      r.F_true += vec6(rig.probe().F_sensor_true_hand);
      r.F_ext += vec6(rig.state().F_ext_root);
      ++averaged;
    }
  }
  r.F_true /= averaged;
  r.F_ext /= averaged;
  r.R = rig.T().linear();
  return r;
}

// Held still in the air: the wrist sensor carries hand + object (weights and moments from the
// URDF inertial and the configured object), and the object's weight, not in the URDF load that
// gravity compensation and the daemon's load correction use, is an external wrench m g.
TEST(SimOdeScene, HeldObjectWeightInTheWristSensorAndTauExt) {
  const ArmSpec spec = panda_arm("avatar_left");
  const HandFromUrdf hand = hand_from_urdf(spec.urdf, "left_");
  const HoldResult with = hold(spec, "{table: {enabled: false}, " + held_vase("avatar_left") + "}");
  const HoldResult without = hold(spec, "{table: {enabled: false}}");

  const Eigen::Vector3d g_hand = with.R.transpose() * Eigen::Vector3d(0, 0, -kG);
  const Eigen::Vector3d c_obj(kVaseOffsetX, 0, 0);
  Vec6 expected;
  expected.head<3>() = (hand.m_kg + kVaseM) * g_hand;
  expected.tail<3>() = hand.c_palm.cross(hand.m_kg * g_hand) + c_obj.cross(kVaseM * g_hand);
  std::printf(
      "held: sensor (hand frame) [%.3f %.3f %.3f | %.4f %.4f %.4f], expected [%.3f %.3f %.3f | %.4f %.4f "
      "%.4f]\n",
      with.F_true(0), with.F_true(1), with.F_true(2), with.F_true(3), with.F_true(4), with.F_true(5), expected(0),
      expected(1), expected(2), expected(3), expected(4), expected(5));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(with.F_true(i), expected(i), 0.02) << "force " << i;
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(with.F_true(i), expected(i), 0.003) << "torque " << i - 3;
  // The difference to the empty hand is the object's weight m g, pointing down (root frame).
  const Eigen::Vector3d dF_root = with.R * with.F_true.head<3>() - without.R * without.F_true.head<3>();
  EXPECT_NEAR(dF_root.x(), 0.0, 0.02);
  EXPECT_NEAR(dF_root.y(), 0.0, 0.02);
  EXPECT_NEAR(dF_root.z(), -kVaseM * kG, 0.02);
  // tau_ext / F_ext: the unmodelled payload's weight at the palm (force, and moment of the
  // offset CoM), as a Franka reports an unconfigured load.
  const Eigen::Vector3d W(0, 0, -kVaseM * kG);
  const Eigen::Vector3d M = (with.R * c_obj).cross(W);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(with.F_ext(i), W(i), 0.05) << "F_ext force " << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(with.F_ext(i + 3), M(i), 0.02) << "F_ext torque " << i;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(without.F_ext(i), 0.0, 0.02) << "empty hand F_ext " << i;

  // Default offset: against the palm side of the hand's box, on the palm normal through the
  // palm centre: the object's centre at (box reach along x + half the height, 0, 0).
  const HoldResult by_default = hold(spec, "{table: {enabled: false}, held_object: {enabled: true, arm: avatar_left}}");
  const double reach = hand.T_palm_box.translation().x() + 0.5 * hand.box_size.x();
  const Eigen::Vector3d c_default(reach + 0.5 * kVaseH, 0, 0);
  const Eigen::Vector3d M_default = hand.c_palm.cross(hand.m_kg * g_hand) + c_default.cross(kVaseM * g_hand);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(by_default.F_true(i + 3), M_default(i), 0.003) << "default offset " << i;
}

// Lowered onto the table and pressed down with a pure force: the object, not the hand, touches
// the table; the table carries the commanded force plus the object's (uncompensated) weight; the
// wrist sensor minus the load (hand + object) equals the contact wrench. The free-standing vase
// is enabled at the same time and is a separate body.
TEST(SimOdeScene, HeldObjectContactWithTheTable) {
  const ArmSpec spec = panda_arm("avatar_right");
  const HandFromUrdf hand = hand_from_urdf(spec.urdf, "right_");
  Eigen::Isometry3d T0;
  SimConfig({spec}).model(0)->fk(joint_vec(spec.q.data(), 7), T0);
  // Table top 3 cm below the object's lowest point at the start (object axis along the palm
  // normal, which the working pose tilts 15 deg from vertical; the lowest point is on the rim).
  const Eigen::Matrix3d R0 = T0.linear();
  const Eigen::Vector3d axis = R0.col(0);  // object axis (hand x) in the root frame
  const Eigen::Vector3d c0 = T0.translation() + R0 * Eigen::Vector3d(kVaseOffsetX, 0, 0);
  const double low0 = c0.z() - (0.5 * kVaseH * std::abs(axis.z()) + kVaseR * std::sqrt(1.0 - axis.z() * axis.z()));
  const double top = low0 - 0.03;
  Rig rig(spec,
          ideal("avatar_world: {table: {top_z_m: " + std::to_string(top) + "}, " + held_vase("avatar_right") + "}\n"));
  constexpr double kPush = 10.0;
  Vec6 F_cmd = Vec6::Zero(), F_contact = Vec6::Zero(), F_true = Vec6::Zero();
  double palm_z = 0.0;
  int averaged = 0;
  for (int k = 0; k < 3500; ++k) {
    const double t = k * 1e-3;
    Eigen::Vector3d goal = rig.T0().translation();
    goal.z() -= 0.06 * std::min(1.0, t / 1.0);
    Eigen::Vector3d force = Eigen::Vector3d::Constant(NAN);
    if (t >= 1.5) force.z() = -kPush;
    const Vec6 F = rig.cycle(goal, Eigen::Vector3d::Zero(), 800.0, 80.0, force);
    if (t >= 3.0) {
      F_cmd += F;
      F_contact += vec6(rig.probe().F_contact_common);
      F_true += vec6(rig.probe().F_sensor_true_hand);
      palm_z += rig.T().translation().z();
      ++averaged;
    }
  }
  F_cmd /= averaged;
  F_contact /= averaged;
  F_true /= averaged;
  palm_z /= averaged;
  std::printf("held on table: contact [%.2f %.2f %.2f] N, palm %.3f m above the top\n", F_contact.x(), F_contact.y(),
              F_contact.z(), palm_z - top);
  // Only the object reaches the table: the palm stays ~0.14 m + half the object above it.
  EXPECT_GT(palm_z - top, 0.15);
  // Statics: contact + commanded force + object weight = 0 (the hand's weight is compensated).
  EXPECT_NEAR(F_contact.z(), kPush + kVaseM * kG, 0.3);
  EXPECT_NEAR(F_contact.x(), -F_cmd.x(), 0.3);
  EXPECT_NEAR(F_contact.y(), -F_cmd.y(), 0.3);
  // Sensor minus hand and object load = contact, both at the palm in the hand frame.
  const Eigen::Matrix3d R = rig.T().linear();
  const Eigen::Vector3d g_hand = R.transpose() * Eigen::Vector3d(0, 0, -kG);
  const Eigen::Vector3d c_obj(kVaseOffsetX, 0, 0);
  const Eigen::Vector3d load_F = (hand.m_kg + kVaseM) * g_hand;
  const Eigen::Vector3d load_M = hand.c_palm.cross(hand.m_kg * g_hand) + c_obj.cross(kVaseM * g_hand);
  const Eigen::Vector3d ext_F = F_true.head<3>() - load_F, ext_M = F_true.tail<3>() - load_M;
  const Eigen::Vector3d c_F = R.transpose() * F_contact.head<3>(), c_M = R.transpose() * F_contact.tail<3>();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ext_F(i), c_F(i), 0.3) << "sensor force " << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(ext_M(i), c_M(i), 0.05) << "sensor torque " << i;
}

TEST(SimOdeScene, OptionErrors) {
  const ArmSpec spec = panda_arm("avatar_left");
  const auto error = [&](const std::string& options) {
    SimConfig cfg({spec}, options);
    try {
      cfg.load();
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(
      error("avatar_world: {held_object: {enabled: true, arm: operator_left}}")
          .find(
              "avatar_world.held_object.arm: expected the name of an avatar arm (avatar_left), found 'operator_left'"),
      std::string::npos);
  EXPECT_NE(error("avatar_world: {held_object: {shape: sphere}}")
                .find("held_object.shape: expected one of cylinder, box, found \"sphere\""),
            std::string::npos);
  EXPECT_NE(error("avatar_world: {obstacles: [{name: wall, xyz_m: [1, 0, 0]}]}").find("obstacles[0].size_m: expected"),
            std::string::npos);
  EXPECT_NE(error("avatar_world: {obstacles: [{name: w, size_m: [1, 1, 1], xyz_m: [1, 0, 0], colour: red}]}")
                .find("obstacles[0].colour: unknown key"),
            std::string::npos);
  EXPECT_NE(error("avatar_world: {obstacles: {name: w}}")
                .find("avatar_world.obstacles: expected a list of maps, found a map"),
            std::string::npos);
}

}  // namespace
}  // namespace telemand::test
