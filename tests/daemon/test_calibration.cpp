// The daemon's F/T calibration procedure without the rest of the daemon: the arm-thread driver and
// the non-realtime sequencer around a toy arm (decoupled joint inertias, exactly integrated) whose
// wrist sensor reads bias + load + noise from an independent kinematic chain (urdfdom/Eigen, not
// our FK). Checks the event sequence, the estimate, the config file written, the arm handed back
// where it started, and the failure paths (refusals, settle timeout, stale sensor, residual).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "../rt/model_reference.hpp"
#include "common/alloc_guard.hpp"
#include "telemand/daemon/calibration.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/shm/events.hpp"

TELEMAND_DEFINE_ALLOC_GUARD();

using namespace telemand;
namespace fs = std::filesystem;

namespace {

struct Event {
  std::uint32_t code, severity;
  std::string text;
};

rt::ArmModelSpec spec(bool right = true) {
  rt::ArmModelSpec s;
  s.urdf_path = std::string(TELEMAND_SOURCE_DIR) + "/config/urdf/avatar.urdf";
  s.root_link = "avatar_torso";
  const std::string p = right ? "right_" : "left_";
  s.base_link = p + "panda_link0";
  s.tip_link = p + "palm";
  s.ft_link = p + "ft_sensor";
  return s;
}

rt::FtCalibration truth() {
  rt::FtCalibration t;
  t.bias_force_N = Eigen::Vector3d(1.7, -0.3, 2.1);
  t.bias_torque_Nm = Eigen::Vector3d(0.05, -0.01, 0.02);
  t.load_mass_kg = 1.3;
  t.load_com_sensor_m = Eigen::Vector3d(0.0, 0.0, 0.095);
  return t;
}

// A scratch copy of config/ so the written file can be loaded back.
struct ConfigCopy {
  fs::path dir, file;
  ConfigCopy() {
    dir = fs::temp_directory_path() / ("telemand_cal_" + std::to_string(getpid()) + "_" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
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

// Toy arm + sensor + driver + sequencer, stepped at 1 kHz; the sequencer polled every 10 ms.
struct Rig {
  std::unique_ptr<rt::ArmModel> model = rt::ArmModel::load(spec());
  telemand::test::ReferenceChain sensor_chain{spec().urdf_path, "avatar_torso", "right_ft_sensor"};
  daemon::CalibrationDriver driver;
  std::unique_ptr<daemon::FtCalibrationSequencer> seq;
  std::vector<Event> events;
  rt::FtCalibration cal = truth();
  rt::JointVec q, dq, tau;
  std::uint64_t now_ns = 0, ft_seq = 0;
  int released = 0;
  std::uint64_t cycle_allocations = 0;
  std::mt19937 rng{3};
  std::normal_distribution<double> nd{0.0, 1.0};
  // Disturbances for the failure paths.
  bool shake = false;  // the arm never comes to rest
  bool sensor_frozen = false;
  int push_pose = -1;  // the sensor reads an extra 3 N while measuring this pose (0-based)

  Rig(daemon::CalibrationConfig cfg, const std::string& config_file, bool operator_arm = false) {
    rt::JointMotionParams p = rt::default_joint_motion_params(*model);
    p.coriolis = false;  // the toy arm has no coupling
    driver.configure(*model, p, 1e-3, cfg.move_timeout_s);
    daemon::FtCalibrationSequencer::Setup s;
    s.arm_name = "avatar_right";
    s.model_spec = spec();
    s.operator_arm = operator_arm;
    s.config = cfg;
    s.config_file = config_file;
    s.driver = &driver;
    s.event = [this](std::uint32_t code, std::uint32_t sev, const std::string& text) {
      EXPECT_LT(text.size(), 96u) << text;
      events.push_back({code, sev, text});
    };
    s.log = [](const char*, const std::string&) {};
    seq = std::make_unique<daemon::FtCalibrationSequencer>(s);
    q.resize(7);
    q << -1.703111, -0.590478, 0.428922, -2.762773, 2.411194, 1.614012, -0.588355;  // q_initial
    dq.setZero(7);
    tau.setZero(7);
  }

  rt::Vector6 reading() {
    const Eigen::Vector3d g = sensor_chain.tip(Eigen::VectorXd(q)).linear().transpose() * Eigen::Vector3d(0, 0, -9.81);
    const Eigen::Vector3d w = cal.load_mass_kg * g;
    rt::Vector6 F;
    F.head<3>() = cal.bias_force_N + w;
    F.tail<3>() = cal.bias_torque_Nm + cal.load_com_sensor_m.cross(w);
    const double sd[6] = {0.035, 0.035, 0.15, 0.002, 0.002, 0.001};  // HARDWARE.md
    for (int k = 0; k < 6; ++k) F[k] += sd[k] * nd(rng);
    if (push_pose >= 0 && static_cast<int>(seq->report().measurements.size()) == push_pose) F[1] += 3.0;
    return F;
  }

  // Runs until the sequencer is idle (or the time limit); returns the simulated seconds.
  double run(double limit_s = 400.0) {
    rt::Vector6 F = reading();
    const double I = 0.05;
    const std::uint64_t t0 = now_ns;
    while (seq->running() && static_cast<double>(now_ns - t0) * 1e-9 < limit_s) {
      if (!sensor_frozen && (now_ns / 1'000'000) % 2 == 0) {
        ++ft_seq;
        F = reading();
      }
      rt::JointVec cmd = tau;
      daemon::CalibrationDriver::Cycle c;
      {
        telemand::test::AllocGuard guard;  // the arm-thread side: realtime context
        c = driver.cycle(now_ns, q, dq, ft_seq, F, tau, cmd);
        cycle_allocations += guard.allocations();
      }
      if (c == daemon::CalibrationDriver::Cycle::kReleased) ++released;
      // Without calibration the arm's own controller would hold; here: at rest, zero torque.
      tau = c == daemon::CalibrationDriver::Cycle::kActive ? cmd : rt::JointVec::Zero(7);
      rt::JointVec a = tau / I;
      if (shake) a[6] += 40.0 * std::sin(2.0 * M_PI * 3.0 * static_cast<double>(now_ns) * 1e-9);
      if (c != daemon::CalibrationDriver::Cycle::kActive) {
        a.setZero();
        dq.setZero();
      }
      q += dq * 1e-3 + 0.5 * a * 1e-6;
      dq += a * 1e-3;
      now_ns += 1'000'000;
      if ((now_ns / 1'000'000) % 10 == 0) seq->poll(now_ns);
    }
    return static_cast<double>(now_ns - t0) * 1e-9;
  }
};

}  // namespace

TEST(FtCalibrationProcedure, CalibratesTheToyArmAndWritesTheConfig) {
  ConfigCopy c;
  const std::string before = read(c.file);
  Rig rig(daemon::CalibrationConfig{}, c.file.string());
  const rt::JointVec q_start = rig.q;
  ASSERT_TRUE(rig.seq->start(rig.now_ns));
  const double t = rig.run();
  std::printf("calibration took %.1f s simulated\n", t);
  const auto& rep = rig.seq->report();
  ASSERT_TRUE(rep.finished);
  ASSERT_TRUE(rep.success) << rep.reason;
  EXPECT_EQ(rig.released, 1);
  if (telemand::test::AllocGuard::kActive) {
    EXPECT_EQ(rig.cycle_allocations, 0u) << "CalibrationDriver::cycle allocated";
  }

  // Events: started, 20 poses, bias, done - all code 20, the last one starting "done".
  ASSERT_EQ(rig.events.size(), 23u);
  for (const Event& e : rig.events) EXPECT_EQ(e.code, shm::kEventCalibration) << e.text;
  EXPECT_EQ(rig.events.front().text.rfind("started: 20 poses x 100 samples", 0), 0u) << rig.events.front().text;
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(rig.events[static_cast<std::size_t>(1 + i)].text.rfind("pose " + std::to_string(i + 1) + "/20: ", 0), 0u);
  }
  EXPECT_EQ(rig.events.back().text.rfind("done: m 1.30", 0), 0u) << rig.events.back().text;
  EXPECT_NE(rig.events.back().text.find("written"), std::string::npos);

  // Every window: 100 new samples, the arm at rest, at the pose commanded.
  ASSERT_EQ(rep.windows.size(), 20u);
  for (std::size_t i = 0; i < 20; ++i) {
    const auto& w = rep.windows[i];
    EXPECT_EQ(w.samples, 100u);
    EXPECT_LT(w.max_speed_rad_s, 0.01);
    EXPECT_GE(static_cast<double>(w.t_end_ns - w.t_begin_ns) * 1e-9, 0.198);  // 100 samples at 500 Hz
    for (int j = 0; j < 7; ++j) EXPECT_NEAR(w.q_rad[static_cast<std::size_t>(j)], rep.pose_set.poses[i][j], 2e-3);
  }
  // Estimate vs truth (noise of 100 samples per pose: errors of a few mN, tenths of a gram).
  const rt::FtCalibration& e = rep.result.estimate;
  const rt::FtCalibration tr = truth();
  EXPECT_LT((e.bias_force_N - tr.bias_force_N).cwiseAbs().maxCoeff(), 0.02);
  EXPECT_LT((e.bias_torque_Nm - tr.bias_torque_Nm).cwiseAbs().maxCoeff(), 5e-4);
  EXPECT_NEAR(e.load_mass_kg, tr.load_mass_kg, 0.003);
  EXPECT_LT((e.load_com_sensor_m - tr.load_com_sensor_m).cwiseAbs().maxCoeff(), 5e-4);
  // Back where it started.
  EXPECT_LT((rig.q - q_start).cwiseAbs().maxCoeff(), 2e-3);

  // The file: the estimate reads back exactly; the previous file is the backup.
  EXPECT_TRUE(rep.config_written);
  EXPECT_EQ(read(c.file.string() + ".bak"), before);
  const daemon::DaemonConfig cfg = daemon::load_config(c.file.string());
  const rt::FtCalibration& w = cfg.arms[static_cast<std::size_t>(shm::ArmId::kAvatarRight)].ft;
  EXPECT_EQ(w.load_mass_kg, e.load_mass_kg);
  EXPECT_EQ(w.bias_force_N, e.bias_force_N);
  EXPECT_EQ(w.load_com_sensor_m, e.load_com_sensor_m);
  EXPECT_NE(read(c.file).find("# calibrated "), std::string::npos);
}

TEST(FtCalibrationProcedure, RefusesOperatorArmsAndASecondStart) {
  {
    Rig rig(daemon::CalibrationConfig{}, "", true);
    EXPECT_FALSE(rig.seq->start(0));
    ASSERT_EQ(rig.events.size(), 1u);
    EXPECT_EQ(rig.events[0].code, shm::kEventCalibrationFailed);
    EXPECT_NE(rig.events[0].text.find("operator arms carry the operator's hand"), std::string::npos);
    EXPECT_FALSE(rig.seq->running());
  }
  Rig rig(daemon::CalibrationConfig{}, "");
  EXPECT_TRUE(rig.seq->start(0));
  EXPECT_FALSE(rig.seq->start(0));
  EXPECT_EQ(rig.events.back().code, shm::kEventCalibrationFailed);
  EXPECT_NE(rig.events.back().text.find("already running"), std::string::npos);
}

TEST(FtCalibrationProcedure, ArmThatNeverComesToRestIsAbandoned) {
  daemon::CalibrationConfig cfg;
  cfg.move_timeout_s = 5.0;
  Rig rig(cfg, "");
  rig.shake = true;
  ASSERT_TRUE(rig.seq->start(0));
  rig.run();
  ASSERT_TRUE(rig.seq->report().finished);
  EXPECT_FALSE(rig.seq->report().success);
  EXPECT_EQ(rig.events.back().code, shm::kEventCalibrationFailed);
  EXPECT_NE(rig.events.back().text.find("pose 1/20: the arm did not come to rest"), std::string::npos)
      << rig.events.back().text;
  EXPECT_EQ(rig.released, 1);
  EXPECT_FALSE(rig.driver.active());
}

TEST(FtCalibrationProcedure, StaleSensorIsAbandoned) {
  Rig rig(daemon::CalibrationConfig{}, "");
  rig.sensor_frozen = true;
  ASSERT_TRUE(rig.seq->start(0));
  rig.run();
  EXPECT_FALSE(rig.seq->report().success);
  EXPECT_NE(rig.events.back().text.find("no new F/T samples"), std::string::npos) << rig.events.back().text;
  EXPECT_EQ(rig.released, 1);
}

TEST(FtCalibrationProcedure, InconsistentDataIsRefusedAndNothingWritten) {
  ConfigCopy c;
  const std::string before = read(c.file);
  Rig rig(daemon::CalibrationConfig{}, c.file.string());
  rig.push_pose = 6;  // something pushes the hand with 3 N during pose 7
  const rt::JointVec q_start = rig.q;
  ASSERT_TRUE(rig.seq->start(0));
  rig.run();
  const auto& rep = rig.seq->report();
  ASSERT_TRUE(rep.finished);
  EXPECT_FALSE(rep.success);
  EXPECT_EQ(rep.result.status, rt::FtSolveStatus::kResidualTooLarge);
  EXPECT_EQ(rep.result.worst_pose, 6);
  EXPECT_EQ(rig.events.back().code, shm::kEventCalibrationFailed);
  EXPECT_EQ(rig.events.back().text.rfind("refused: residual RMS", 0), 0u) << rig.events.back().text;
  EXPECT_FALSE(rep.config_written);
  EXPECT_EQ(read(c.file), before);
  EXPECT_FALSE(fs::exists(c.file.string() + ".bak"));
  // A refusal of the data still brings the arm back to where it started.
  EXPECT_LT((rig.q - q_start).cwiseAbs().maxCoeff(), 2e-3);
}

TEST(CalibrationConfig, DefaultsAndOverrides) {
  daemon::MapReader none("t.yaml", YAML::Load("{}"), "");
  const daemon::CalibrationConfig d = daemon::read_calibration_config(none);
  EXPECT_EQ(d.poses.n_poses, 20);
  EXPECT_EQ(d.samples_per_pose, 100);
  EXPECT_FALSE(d.allow_operator_arms);
  daemon::MapReader r(
      "t.yaml",
      YAML::Load("calibration: {ft: {poses: 12, samples_per_pose: 50, min_spread_deg: 15, max_rms_force_N: 0.1, "
                 "lift_m: 0.05, write_config: false}}"),
      "");
  const daemon::CalibrationConfig c = daemon::read_calibration_config(r);
  r.finish();
  EXPECT_EQ(c.poses.n_poses, 12);
  EXPECT_EQ(c.samples_per_pose, 50);
  EXPECT_NEAR(c.limits.min_direction_spread_rad, 15.0 * M_PI / 180.0, 1e-15);
  EXPECT_EQ(c.limits.max_rms_force_N, 0.1);
  EXPECT_EQ(c.poses.lift_m, 0.05);
  EXPECT_FALSE(c.write_config);
  daemon::MapReader bad("t.yaml", YAML::Load("calibration: {ft: {pose: 12}}"), "");
  EXPECT_THROW(daemon::read_calibration_config(bad), daemon::ConfigError);
}
