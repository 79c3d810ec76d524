// The 1 kHz arm cycle allocates nothing: ArmTask::cycle (backend reads/writes, wrench correction,
// controller, ring exchange, ArmSample) of all four arms under the allocation-counting guard, for
// 10,000 cycles of the reach/press scenario with the ODE backend. The simulation step runs outside
// the guard (it is the plant, not the controller).
#include <gtest/gtest.h>

#include <unistd.h>

#include "arm_task.hpp"
#include "common/alloc_guard.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/shm/segment.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand;

TEST(CycleAlloc, FourArmCyclesAllocateNothing) {
  daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml");
  const std::string instance = "test_alloc_" + std::to_string(getpid());
  std::vector<shm::RingSpec> rings = shm::daemon_ring_specs(true);
  shm::Segment seg = shm::Segment::create(instance, rings);

  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models;
  std::vector<tm_arm_desc> descs;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const auto& a = cfg.arms[i];
    models[i] = rt::ArmModel::load(a.model);
    tm_arm_desc d{};
    d.name = a.name.c_str();
    d.side = a.side.c_str();
    d.urdf_path = a.model.urdf_path.c_str();
    d.root_link = a.model.root_link.c_str();
    d.base_link = a.model.base_link.c_str();
    d.tip_link = a.model.tip_link.c_str();
    d.ft_link = a.model.ft_link.c_str();
    for (std::size_t k = 0; k < a.q_initial_rad.size(); ++k) d.q_initial_rad[k] = a.q_initial_rad[k];
    d.n_joints = static_cast<std::uint32_t>(models[i]->n_joints());
    descs.push_back(d);
  }
  const std::string scenario = std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios/reach_press.yaml";
  tm_backend_config bc{};
  bc.struct_size = sizeof(bc);
  bc.arm_count = static_cast<std::uint32_t>(descs.size());
  bc.arms = descs.data();
  bc.backend_yaml = cfg.backend.options_yaml.c_str();
  bc.config_dir = cfg.dir.c_str();
  bc.scenario_path = scenario.c_str();
  bc.seed = 7;
  auto backend = plugins::Backend::load("sim_ode", {TELEMAND_PLUGIN_DIR}, bc);

  std::vector<std::unique_ptr<daemon::ArmTask>> tasks;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    daemon::ArmTask::Setup s;
    s.id = static_cast<shm::ArmId>(i);
    s.backend_index = i;
    s.backend = backend.get();
    s.model = models[i].get();
    auto t = std::make_unique<daemon::ArmTask>(s, seg);
    const rt::ArmModel& m = *models[i];
    rt::TorqueLimits lim{m.limits().tau_max_Nm, rt::JointVec::Constant(m.n_joints(), 1000.0)};
    rt::NullSpaceParams ns;
    ns.q_null_rad = rt::JointVec::Zero(m.n_joints());
    for (int k = 0; k < m.n_joints(); ++k) ns.q_null_rad[k] = cfg.arms[i].q_null_rad[static_cast<std::size_t>(k)];
    if (t->is_operator()) {
      rt::OperatorParams p = cfg.operator_params;
      p.limits = lim;
      p.null_space = ns;
      t->configure_operator(p);
    } else {
      rt::AvatarParams p = cfg.avatar_params;
      p.limits = lim;
      p.null_space = ns;
      t->configure_avatar(p);
    }
    rt::JointVec q0(m.n_joints());
    for (int k = 0; k < m.n_joints(); ++k) q0[k] = cfg.arms[i].q_initial_rad[static_cast<std::size_t>(k)];
    t->reset(q0);
    tasks.push_back(std::move(t));
  }

  std::uint64_t allocations = 0;
  const std::uint64_t period = 1'000'000;
  for (std::uint64_t k = 0; k < 10'000; ++k) {
    rt::CycleInfo ci{k, k * period, k * period, 0, period};
    {
      test::AllocGuard guard;
      for (auto& t : tasks) t->cycle(ci);
      allocations += guard.allocations();
    }
    ASSERT_NE(backend->step((k + 1) * period, period), TM_FAULT);
  }
  EXPECT_EQ(allocations, 0u);
  // The cycles did real work: the avatar arms went through initialisation into tracking.
  EXPECT_EQ(tasks[2]->state(), shm::ArmState::kTracking);
  EXPECT_EQ(tasks[3]->state(), shm::ArmState::kTracking);
}
