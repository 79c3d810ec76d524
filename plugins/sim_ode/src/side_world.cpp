#include "side_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "telemand/rt/scenario.hpp"

namespace telemand::sim_ode {
namespace {

constexpr int kMaxPerPairCap = 32;

// The single tag of every environment object (arm -1).
BodyTag g_environment_tag{-1, -1};  // read only; non-const for dBodySetData

}  // namespace

void to_ode(const Eigen::Matrix3d& R, dMatrix3 out) noexcept {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out[r * 4 + c] = R(r, c);
    out[r * 4 + 3] = 0.0;
  }
}

Eigen::Matrix3d from_ode_rotation(const dReal* R) noexcept {
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M(r, c) = R[r * 4 + c];
  }
  return M;
}

SideWorld::SideWorld(const SimOptions& options, const SideWorldOptions& side, bool avatar)
    : avatar_(avatar), contact_(options.contact) {
  T_world_root_.translation() = side.root_xyz_m;
  T_world_root_.linear() = rt::rpy_to_matrix(side.root_rpy_rad);

  world_ = dWorldCreate();
  dWorldSetGravity(world_, 0.0, 0.0, -9.81);
  dWorldSetERP(world_, options.world.erp);
  dWorldSetCFM(world_, options.world.cfm);
  dWorldSetContactSurfaceLayer(world_, 1e-4);
  dWorldSetAutoDisableFlag(world_, 0);
  // dWorldStep's working memory is kept between steps and grows when an island needs more (an
  // arm touching the table adds contact rows): reserve enough up front so that the first
  // contacts do not allocate in the cycle. The dense LCP of an island with m rows needs about
  // 8 m^2 bytes; 4 MiB cover ~700 rows (four arms and dozens of contacts in one island).
  dWorldStepReserveInfo reserve{};
  reserve.struct_size = sizeof(reserve);
  reserve.reserve_factor = 1.5f;
  reserve.reserve_minimum = 4u << 20;
  dWorldSetStepMemoryReservationPolicy(world_, &reserve);
  // Simple space: O(n^2) broad phase over a few dozen geoms, deterministic order, and no
  // allocation during collision (dHashSpace allocates per call).
  space_ = dSimpleSpaceCreate(nullptr);
  contact_group_ = dJointGroupCreate(0);

  // Contact as a spring-damper per contact point (ODE manual, "Soft constraint and constraint
  // force mixing"): ERP = h kp / (h kp + kd), CFM = 1 / (h kp + kd).
  const double h = options.world.step_s;
  const double kp = options.contact.stiffness_N_m;
  const double kd = options.contact.damping_Ns_m;
  soft_erp_ = h * kp / (h * kp + kd);
  soft_cfm_ = 1.0 / (h * kp + kd);

  feedback_pool_.resize(static_cast<std::size_t>(options.contact.max_contacts));
  records_.resize(static_cast<std::size_t>(options.contact.max_contacts));
}

SideWorld::~SideWorld() {
  if (contact_group_) dJointGroupDestroy(contact_group_);
  if (space_) dSpaceDestroy(space_);  // destroys the geoms it contains (cleanup mode on)
  if (world_) dWorldDestroy(world_);  // destroys bodies and joints
}

Eigen::Vector3d SideWorld::gravity_root() const noexcept {
  return T_world_root_.linear().transpose() * Eigen::Vector3d(0.0, 0.0, -9.81);
}

dSpaceID SideWorld::arm_space(int arm) {
  dSpaceID& s = arm_spaces_[static_cast<std::size_t>(arm)];
  if (s == nullptr) s = dSimpleSpaceCreate(space_);  // destroyed with the top space
  return s;
}

dGeomID SideWorld::add_geom(const GeomDesc& g, dBodyID body, const Eigen::Isometry3d& T, unsigned long category,
                            unsigned long collide, dSpaceID space) {
  if (space == nullptr) space = space_;
  dGeomID geom = nullptr;
  switch (g.type) {
    case GeomType::kBox:
      geom = dCreateBox(space, g.size.x(), g.size.y(), g.size.z());
      break;
    case GeomType::kCylinder:
      geom = dCreateCylinder(space, g.size.x(), g.size.y());
      break;
    case GeomType::kSphere:
      geom = dCreateSphere(space, g.size.x());
      break;
    case GeomType::kCapsule:
      geom = dCreateCapsule(space, g.size.x(), g.size.y());
      break;
  }
  dMatrix3 R;
  to_ode(T.linear(), R);
  if (body != nullptr) {
    dGeomSetBody(geom, body);
    dGeomSetOffsetPosition(geom, T.translation().x(), T.translation().y(), T.translation().z());
    dGeomSetOffsetRotation(geom, R);
  } else {
    dGeomSetPosition(geom, T.translation().x(), T.translation().y(), T.translation().z());
    dGeomSetRotation(geom, R);
  }
  dGeomSetCategoryBits(geom, category);
  dGeomSetCollideBits(geom, collide);
  return geom;
}

dBodyID SideWorld::add_object_body(const Eigen::Isometry3d& T_common_body, double /*mass_kg*/, const dMass& mass) {
  dBodyID b = dBodyCreate(world_);
  dBodySetMass(b, &mass);
  const Eigen::Isometry3d T = T_world_root_ * T_common_body;
  dBodySetPosition(b, T.translation().x(), T.translation().y(), T.translation().z());
  dMatrix3 R;
  to_ode(T.linear(), R);
  dBodySetRotation(b, R);
  dBodySetData(b, &g_environment_tag);
  // Resting objects drop out of the solver (a resting box on the table costs more than an arm)
  // until something enabled touches them.
  dBodySetAutoDisableFlag(b, 1);
  // Thresholds on the mean over 20 steps: a cylinder standing on a box keeps jittering at
  // ~1e-3 rad/s (ODE's cylinder-box contact points alternate).
  dBodySetAutoDisableAverageSamplesCount(b, 20);
  dBodySetAutoDisableLinearThreshold(b, 0.005);
  dBodySetAutoDisableAngularThreshold(b, 0.02);
  dBodySetAutoDisableSteps(b, 50);
  dBodySetAutoDisableTime(b, 0.0);
  objects_.push_back(b);
  return b;
}

void SideWorld::build_environment(const AvatarWorldOptions& o, const std::vector<Eigen::Vector3d>& palms,
                                  const std::vector<dGeomID>& arm_link_geoms, const std::vector<dGeomID>& arm_geoms,
                                  unsigned long all_arm_bits, std::optional<double> held_low_z,
                                  std::vector<std::string>& notes) {
  if (!o.table.enabled) return;
  const unsigned long env_collide = all_arm_bits | kEnvironmentBit;
  Eigen::Vector3d palm_min = Eigen::Vector3d::Constant(0.0), palm_mean = Eigen::Vector3d::Zero();
  if (!palms.empty()) {
    palm_min = palms.front();
    for (const auto& p : palms) {
      palm_min = palm_min.cwiseMin(p);
      palm_mean += p;
    }
    palm_mean /= static_cast<double>(palms.size());
  }
  double default_top = palm_min.z() - o.table.clearance_m;
  if (held_low_z && *held_low_z - 0.02 < default_top) {
    default_top = *held_low_z - 0.02;
    if (!o.table.top_z_m) {
      notes.push_back("avatar_world.table: default top lowered to z = " + std::to_string(default_top) +
                      " m (common frame), 2 cm below the held object at the start pose");
    }
  }
  table_top_z_ = o.table.top_z_m.value_or(default_top);
  const Eigen::Vector2d size = o.table.size_xy_m;

  Eigen::Vector2d center;
  if (o.table.center_xy_m) {
    center = *o.table.center_xy_m;
  } else {
    // Near edge 0.15 m behind the rearmost palm, then pushed forward until no arm link that
    // reaches below the table top (plus 1 cm) overlaps the table at the start pose.
    double near_x = palm_min.x() - 0.15;
    const double low_z = table_top_z_ + 0.01;
    const double y_lo = palm_mean.y() - 0.5 * size.y(), y_hi = palm_mean.y() + 0.5 * size.y();
    const Eigen::Isometry3d T_root_world = T_world_root_.inverse();
    for (dGeomID g : arm_link_geoms) {
      dReal aabb[6];
      dGeomGetAABB(g, aabb);
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
      Eigen::Vector3d hi = -lo;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d pw(aabb[(corner & 1) ? 1 : 0], aabb[(corner & 2) ? 3 : 2], aabb[(corner & 4) ? 5 : 4]);
        const Eigen::Vector3d pc = T_root_world * pw;
        lo = lo.cwiseMin(pc);
        hi = hi.cwiseMax(pc);
      }
      if (lo.z() < low_z && hi.x() > near_x && hi.y() > y_lo && lo.y() < y_hi) near_x = hi.x() + 0.02;
    }
    if (!palms.empty() && near_x > palm_min.x() - 0.03) {
      notes.push_back(
          "avatar_world.table: arm links reach below the table top at the start pose; table near edge "
          "moved to x = " +
          std::to_string(near_x) + " m (common frame), in front of a palm");
    }
    center = Eigen::Vector2d(near_x + 0.5 * size.x(), palm_mean.y());
  }

  // The table is a box from the floor (world z = 0) up to its top.
  const double top_world = (T_world_root_ * Eigen::Vector3d(0, 0, table_top_z_)).z();
  const double height = std::max(top_world, 0.05);
  GeomDesc table;
  table.type = GeomType::kBox;
  table.size = Eigen::Vector3d(size.x(), size.y(), height);
  Eigen::Isometry3d T_common_table = Eigen::Isometry3d::Identity();
  T_common_table.translation() = Eigen::Vector3d(center.x(), center.y(), table_top_z_ - 0.5 * height);
  add_geom(table, nullptr, T_world_root_ * T_common_table, kEnvironmentBit, env_collide);

  // Objects between the hands (middle line), further forward than the palms; none lies on a
  // hand's way straight down. With a single arm: 0.25 m beside its palm, towards the midline.
  const double gap = 5e-4;  // start just above the table
  double objects_y = palm_mean.y();
  if (palms.size() == 1) objects_y = palm_mean.y() + (palm_mean.y() > 0.0 ? -0.25 : 0.25);
  const auto place = [&](const ObjectOptions& oo, double dx, double half_height) {
    const Eigen::Vector2d xy = oo.xy_m.value_or(Eigen::Vector2d(palm_mean.x() + dx, objects_y));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(xy.x(), xy.y(), table_top_z_ + half_height + gap);
    T.linear() = Eigen::AngleAxisd(oo.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return T;
  };
  if (o.vase.enabled) {
    const double r = o.vase.size_m.x(), h = o.vase.size_m.y();
    dMass m;
    dMassSetCylinderTotal(&m, o.vase.mass_kg, 3, r, h);
    dBodyID b = add_object_body(place(o.vase, 0.05, 0.5 * h), o.vase.mass_kg, m);
    GeomDesc g;
    g.type = GeomType::kCylinder;
    g.size = Eigen::Vector3d(r, h, 0);
    add_geom(g, b, Eigen::Isometry3d::Identity(), kEnvironmentBit, env_collide);
  }
  if (o.hole_part.enabled) {
    const double a = o.hole_part.size_m.x(), hole = o.hole_part.size_m.y(), h = o.hole_part.size_m.z();
    const double w = 0.5 * (a - hole);  // wall thickness
    const double off = 0.5 * hole + 0.5 * w;
    struct Wall {
      Eigen::Vector3d size, pos;
    };
    const Wall walls[4] = {
        {{a, w, h}, {0, off, 0}}, {{a, w, h}, {0, -off, 0}}, {{w, hole, h}, {off, 0, 0}}, {{w, hole, h}, {-off, 0, 0}}};
    const double volume = 2 * a * w * h + 2 * w * hole * h;
    dMass total;
    dMassSetZero(&total);
    for (const Wall& wall : walls) {
      dMass m;
      const double v = wall.size.prod();
      dMassSetBoxTotal(&m, o.hole_part.mass_kg * v / volume, wall.size.x(), wall.size.y(), wall.size.z());
      dMassTranslate(&m, wall.pos.x(), wall.pos.y(), wall.pos.z());
      dMassAdd(&total, &m);
    }
    // Symmetric: the CoM is the centre; ODE wants it at the body origin exactly.
    dMassTranslate(&total, -total.c[0], -total.c[1], -total.c[2]);
    dBodyID b = add_object_body(place(o.hole_part, 0.18, 0.5 * h), o.hole_part.mass_kg, total);
    for (const Wall& wall : walls) {
      GeomDesc g;
      g.type = GeomType::kBox;
      g.size = wall.size;
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.translation() = wall.pos;
      add_geom(g, b, T, kEnvironmentBit, env_collide);
    }
  }
  if (o.bar.enabled) {
    const Eigen::Vector3d s = o.bar.size_m;
    dMass m;
    dMassSetBoxTotal(&m, o.bar.mass_kg, s.x(), s.y(), s.z());
    dBodyID b = add_object_body(place(o.bar, 0.32, 0.5 * s.z()), o.bar.mass_kg, m);
    GeomDesc g;
    g.type = GeomType::kBox;
    g.size = s;
    add_geom(g, b, Eigen::Isometry3d::Identity(), kEnvironmentBit, env_collide);
  }

  // Objects that overlap an arm at the start pose would be pushed away at the first step.
  for (dBodyID obj : objects_) {
    for (dGeomID og = dBodyGetFirstGeom(obj); og != nullptr; og = dBodyGetNextGeom(og)) {
      for (dGeomID ag : arm_geoms) {
        dContactGeom c;
        if (dCollide(og, ag, 1, &c, sizeof(c)) > 0) {
          notes.push_back("avatar_world: an object overlaps an arm at the start pose; set its xy_m");
          return;
        }
      }
    }
  }
}

void SideWorld::set_geom_tag(dGeomID geom, double mu, int hand_link) {
  geom_tags_.push_back(GeomTag{mu, hand_link});
  dGeomSetData(geom, &geom_tags_.back());
}

void SideWorld::build_obstacles(const std::vector<ObstacleOptions>& obstacles, const std::vector<dGeomID>& arm_geoms,
                                unsigned long all_arm_bits, std::vector<std::string>& notes) {
  for (const ObstacleOptions& ob : obstacles) {
    GeomDesc g;
    g.type = GeomType::kBox;
    g.size = ob.size_m;
    Eigen::Isometry3d T_common_box = Eigen::Isometry3d::Identity();
    T_common_box.translation() = ob.xyz_m;
    T_common_box.linear() = rt::rpy_to_matrix(ob.rpy_rad);
    // Static geometry (no body): rigid and immovable; its contacts are the soft contact model
    // against the arm's bodies. A box-box or box-capsule test reports the penetration depth of
    // the deepest points, so a hand moving 1.5 mm per step into a wall >= 5 cm thick is pushed
    // back out, never through (tests/plugins/test_sim_ode_scene.cpp).
    dGeomID geom = add_geom(g, nullptr, T_world_root_ * T_common_box, kEnvironmentBit, all_arm_bits | kEnvironmentBit);
    if (ob.mu) set_geom_tag(geom, *ob.mu);
    for (dGeomID ag : arm_geoms) {
      dContactGeom c;
      if (dCollide(geom, ag, 1, &c, sizeof(c)) > 0) {
        notes.push_back("avatar_world.obstacles: '" + ob.name + "' overlaps an arm at the start pose");
        break;
      }
    }
  }
}

void SideWorld::near_callback(void* data, dGeomID g1, dGeomID g2) {
  if (dGeomIsSpace(g1) || dGeomIsSpace(g2)) {
    dSpaceCollide2(g1, g2, data, &SideWorld::near_callback);  // an arm's sub-space vs the rest
    return;
  }
  static_cast<SideWorld*>(data)->collide_pair(g1, g2);
}

void SideWorld::collide_pair(dGeomID g1, dGeomID g2) noexcept {
  dBodyID b1 = dGeomGetBody(g1);
  dBodyID b2 = dGeomGetBody(g2);
  if (b1 == b2) return;
  // Nothing to do between static geometry and disabled (resting) objects.
  if ((b1 == nullptr || !dBodyIsEnabled(b1)) && (b2 == nullptr || !dBodyIsEnabled(b2))) return;
  if (b1 != nullptr && b2 != nullptr && dAreConnectedExcluding(b1, b2, dJointTypeContact)) return;
  dContactGeom geoms[kMaxPerPairCap];
  const int max_n = std::min(contact_.max_per_pair, kMaxPerPairCap);
  const int n = dCollide(g1, g2, max_n, geoms, sizeof(dContactGeom));
  if (n == 0) return;
  const auto* t1 = static_cast<const GeomTag*>(dGeomGetData(g1));
  const auto* t2 = static_cast<const GeomTag*>(dGeomGetData(g2));
  const double mu1 = t1 != nullptr ? t1->mu : -1.0, mu2 = t2 != nullptr ? t2->mu : -1.0;
  double mu = contact_.mu;
  if (mu1 >= 0.0 && mu2 >= 0.0) {
    mu = std::min(mu1, mu2);
  } else if (mu1 >= 0.0 || mu2 >= 0.0) {
    mu = std::max(mu1, mu2);
  }
  for (int i = 0; i < n; ++i) {
    dContact c;
    c.geom = geoms[i];
    c.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
    c.surface.mu = mu;
    c.surface.soft_erp = soft_erp_;
    c.surface.soft_cfm = soft_cfm_;
    c.surface.bounce = 0.0;
    c.surface.bounce_vel = 0.0;
    c.fdir1[0] = c.fdir1[1] = c.fdir1[2] = c.fdir1[3] = 0.0;
    dJointID j = dJointCreateContact(world_, contact_group_, &c);
    dJointAttach(j, b1, b2);
    if (n_records_ < static_cast<int>(records_.size())) {
      ContactRecord& r = records_[static_cast<std::size_t>(n_records_)];
      r.body1 = b1;
      r.body2 = b2;
      r.geom1 = g1;
      r.geom2 = g2;
      r.p_world = Eigen::Vector3d(c.geom.pos[0], c.geom.pos[1], c.geom.pos[2]);
      r.normal = Eigen::Vector3d(c.geom.normal[0], c.geom.normal[1], c.geom.normal[2]);
      r.feedback = &feedback_pool_[static_cast<std::size_t>(n_records_)];
      dJointSetFeedback(j, r.feedback);
      ++n_records_;
    } else {
      ++overflow_;
    }
  }
}

void SideWorld::step(double h) noexcept {
  dJointGroupEmpty(contact_group_);
  n_records_ = 0;
  dSpaceCollide(space_, this, &SideWorld::near_callback);
  dWorldStep(world_, h);
}

}  // namespace telemand::sim_ode
