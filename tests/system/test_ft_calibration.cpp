// `telemandctl calibrate ft avatar_right` end to end, in lockstep time on the ODE simulation: the
// request through the request segment, the daemon moving the arm through the poses, the solve, the
// events, the config file written. The simulated sensor reads the tool's true wrench + bias
// (nominal + a seeded random offset + a slow random walk) + noise (docs/sim_ode.md). Truth:
//   - bias: per pose, the raw mean of the window minus the sim's true wrench over the same window
//     (SimProbe F_sensor_true_hand, moved back from the hand to the sensor frame): bias + noise
//     mean at that time; the estimate is compared with its mean over the poses;
//   - mass and centre of mass: the URDF's inertia of everything beyond ft_link
//     (rt::tool_load_from_urdf, what the sim's tool body is made of).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "telemand/daemon/calibration.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;
namespace fs = std::filesystem;

namespace {

struct ConfigCopy {
  fs::path dir, file;
  ConfigCopy() {
    dir = fs::temp_directory_path() / ("telemand_sys_cal_" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path src = fs::path(TELEMAND_SOURCE_DIR) / "config";
    fs::create_directory_symlink(src / "urdf", dir / "urdf");
    fs::create_directory_symlink(src / "scenarios", dir / "scenarios");
    file = dir / "telemand.yaml";
    fs::copy_file(src / "telemand.yaml", file);
  }
  ~ConfigCopy() { fs::remove_all(dir); }
};

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(FtCalibrationSystem, AvatarRightRecoversTheSimulatedBiasAndTheUrdfLoad) {
  ConfigCopy copy;
  const std::string before = read(copy.file);
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.instance = "test_ft_cal_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(copy.file.string(), ov);
  cfg.scenario_path.clear();  // the virtual operator holds its start pose: the avatar tracks a still goal
  cfg.seed = 7;
  const auto arm = shm::ArmId::kAvatarRight;
  const auto ai = static_cast<std::size_t>(arm);
  const daemon::ArmConfig& a = cfg.arms[ai];
  daemon::Runtime runtime(cfg);
  const shm::Segment& seg = runtime.segment();
  shm::RingReader<shm::Event> events(seg.ring(shm::kEventsRing), true);
  shm::RingReader<shm::SimProbe> probe(seg.ring("sim.avatar_right"));
  shm::RingReader<shm::ArmSample> samples(seg.ring(shm::sample_ring_name(arm)));

  // Settle into tracking (3 s initialisation fade), then ask as telemandctl does.
  runtime.step_lockstep(4000);
  shm::RequestChannel requests = shm::RequestChannel::attach(cfg.instance);
  shm::Request req{};
  req.type = static_cast<std::uint32_t>(shm::RequestType::kCalibrateFt);
  req.arm = static_cast<std::uint32_t>(arm);
  req.sender_pid = static_cast<std::uint32_t>(getpid());
  req.id = 1;
  std::snprintf(req.arg, sizeof req.arg, "ft");
  ASSERT_TRUE(requests.send(req));

  std::vector<shm::SimProbe> probes;
  std::vector<shm::ArmSample> arm_samples;
  std::vector<shm::Event> ev;
  bool done = false, failed = false;
  double t_s = 0.0;
  for (int chunk = 0; chunk < 2000 && !done && !failed; ++chunk) {  // at most 200 s
    runtime.step_lockstep(100);
    runtime.service();
    t_s += 0.1;
    shm::SimProbe p;
    while (probe.try_read(p) == shm::RingReader<shm::SimProbe>::Result::kOk) probes.push_back(p);
    shm::ArmSample s;
    while (samples.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) arm_samples.push_back(s);
    shm::Event e;
    while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
      if (e.arm != static_cast<std::uint32_t>(arm)) continue;
      ev.push_back(e);
      if (e.code == shm::kEventCalibration && std::string(e.text).rfind("done", 0) == 0) done = true;
      if (e.code == shm::kEventCalibrationFailed) failed = true;
    }
  }
  for (const auto& e : ev) std::printf("  event %u: %s\n", e.code, e.text);
  ASSERT_TRUE(done) << "no 'done' event within 200 s";
  std::printf("calibration took %.1f s of simulated time\n", t_s);

  const daemon::FtCalibrationReport* rep = runtime.calibration_report(arm);
  ASSERT_NE(rep, nullptr);
  ASSERT_TRUE(rep->success) << rep->reason;
  ASSERT_EQ(rep->measurements.size(), 20u);
  const rt::FtSolveResult& r = rep->result;
  const rt::FtCalibration& e = r.estimate;

  // Truth of the bias per pose: raw mean minus the true wrench (sensor frame) over the window.
  const auto model = rt::ArmModel::load(a.model);
  const Eigen::Isometry3d T_sensor_hand = model->T_hand_sensor().inverse();
  rt::Vector6 bias_mean = rt::Vector6::Zero();
  double max_true_vs_urdf_N = 0.0;
  rt::FtCalibration load;
  rt::tool_load_from_urdf(a.model.urdf_path, a.model.ft_link, load);
  for (std::size_t i = 0; i < 20; ++i) {
    const daemon::CalibrationStatus& w = rep->windows[i];
    rt::Vector6 true_hand = rt::Vector6::Zero();
    int n = 0;
    for (const auto& p : probes) {
      if (p.stamp_ns < w.t_begin_ns || p.stamp_ns > w.t_end_ns) continue;
      for (int k = 0; k < 6; ++k) true_hand[k] += p.F_sensor_true_hand[k];
      ++n;
    }
    ASSERT_GT(n, 150) << "pose " << i;
    true_hand /= n;
    // No contact while measuring (the pose set keeps the tool off the table and the other arm).
    for (const auto& p : probes) {
      if (p.stamp_ns < w.t_begin_ns || p.stamp_ns > w.t_end_ns) continue;
      EXPECT_LT(Eigen::Vector3d(p.F_contact_common[0], p.F_contact_common[1], p.F_contact_common[2]).norm(), 1e-6)
          << "pose " << i;
    }
    // Hand frame -> sensor frame (torque about the sensor origin).
    const rt::Vector6 true_sensor = rt::transform_wrench(true_hand, T_sensor_hand);
    const rt::Vector6 bias_i = rep->measurements[i].F_sensor_mean - true_sensor;
    bias_mean += bias_i / 20.0;
    // The sim's true wrench is the URDF load's weight (the arm at rest).
    const Eigen::Vector3d w_urdf = load.load_mass_kg * rep->measurements[i].g_sensor;
    max_true_vs_urdf_N = std::max(max_true_vs_urdf_N, (true_sensor.head<3>() - w_urdf).norm());
  }
  std::printf("true bias (mean over poses): f (%.4f %.4f %.4f) N, t (%.5f %.5f %.5f) Nm\n", bias_mean[0], bias_mean[1],
              bias_mean[2], bias_mean[3], bias_mean[4], bias_mean[5]);
  std::printf("estimate:                    f (%.4f %.4f %.4f) N, t (%.5f %.5f %.5f) Nm\n", e.bias_force_N.x(),
              e.bias_force_N.y(), e.bias_force_N.z(), e.bias_torque_Nm.x(), e.bias_torque_Nm.y(), e.bias_torque_Nm.z());
  std::printf("mass %.5f kg (URDF %.5f), com (%.5f %.5f %.5f) m (URDF %.5f %.5f %.5f)\n", e.load_mass_kg,
              load.load_mass_kg, e.load_com_sensor_m.x(), e.load_com_sensor_m.y(), e.load_com_sensor_m.z(),
              load.load_com_sensor_m.x(), load.load_com_sensor_m.y(), load.load_com_sensor_m.z());
  std::printf("residual RMS %.4f N / %.5f Nm, condition %.2f, spread %.1f deg; true vs URDF weight %.4f N\n",
              r.rms_force_N, r.rms_torque_Nm, r.condition, r.direction_spread_rad * 180.0 / M_PI, max_true_vs_urdf_N);
  EXPECT_LT(max_true_vs_urdf_N, 0.02) << "the sim's tool is the URDF's load at rest";
  // Stated tolerances (docs/calibration.md; seed 7 gives 2.3 mN, 0.1 mNm, 0.8 g, 0.07 mm).
  EXPECT_LT((e.bias_force_N - bias_mean.head<3>()).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((e.bias_torque_Nm - bias_mean.tail<3>()).cwiseAbs().maxCoeff(), 0.001);
  EXPECT_NEAR(e.load_mass_kg, load.load_mass_kg, 0.005);
  EXPECT_LT((e.load_com_sensor_m - load.load_com_sensor_m).cwiseAbs().maxCoeff(), 0.001);
  // The bias really is off the configured nominal one (the random offset per start): the
  // calibration had work to do, and the estimate is closer to the truth than the nominal.
  EXPECT_LT((e.bias_force_N - bias_mean.head<3>()).norm(), (a.ft.bias_force_N - bias_mean.head<3>()).norm());

  // Every pose at rest while measured, and the arm back at its start.
  for (const auto& w : rep->windows) EXPECT_LT(w.max_speed_rad_s, 0.01);
  ASSERT_FALSE(arm_samples.empty());
  const shm::ArmSample& last = arm_samples.back();
  for (int j = 0; j < 7; ++j) EXPECT_NEAR(last.q_rad[j], rep->q_start[j], 0.01) << j;

  // The file: the estimate, exactly; comments kept; the previous one as .bak.
  EXPECT_TRUE(rep->config_written);
  EXPECT_EQ(read(copy.file.string() + ".bak"), before);
  const daemon::DaemonConfig back = daemon::load_config(copy.file.string());
  EXPECT_EQ(back.arms[ai].ft.load_mass_kg, e.load_mass_kg);
  EXPECT_EQ(back.arms[ai].ft.bias_force_N, e.bias_force_N);
  EXPECT_EQ(back.arms[ai].ft.bias_torque_Nm, e.bias_torque_Nm);
  EXPECT_EQ(back.arms[ai].ft.load_com_sensor_m, e.load_com_sensor_m);
  EXPECT_NE(read(copy.file).find("# telemand default configuration"), std::string::npos);
}

TEST(FtCalibrationSystem, OperatorArmIsRefusedWithTheReason) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.instance = "test_ft_cal_op_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml", ov);
  cfg.scenario_path.clear();
  daemon::Runtime runtime(cfg);
  // A refusal answers the request: the replies ring (docs/shm.md "Rings of the daemon").
  shm::RingReader<shm::Event> events(runtime.segment().ring(shm::kRepliesRing), true);
  runtime.step_lockstep(100);
  shm::RequestChannel requests = shm::RequestChannel::attach(cfg.instance);
  shm::Request req{};
  req.type = static_cast<std::uint32_t>(shm::RequestType::kCalibrateFt);
  req.arm = static_cast<std::uint32_t>(shm::ArmId::kOperatorLeft);
  req.sender_pid = static_cast<std::uint32_t>(getpid());
  ASSERT_TRUE(requests.send(req));
  runtime.service();
  shm::Event e;
  bool refused = false;
  while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
    if (e.code == shm::kEventCalibrationFailed && e.arm == req.arm) {
      refused = true;
      EXPECT_NE(std::string(e.text).find("operator arms carry the operator's hand"), std::string::npos) << e.text;
    }
  }
  EXPECT_TRUE(refused);
}
