// Inputs that must never abort the simulation: the plugin refuses a URDF with unphysical
// inertials and a scenario target beyond the workspace bound with an error message (the host's
// PluginError) instead of running into ODE's assertions; a target on the bound runs with finite
// state. The URDFs are tests/plugins/data/test_arm.urdf with one value changed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "sim_test_util.hpp"

using namespace telemand;
using namespace telemand::test;

namespace {

std::string temp_dir() {
  const std::string d = "/tmp/telemand_test_sim_input_" + std::to_string(getpid());
  std::filesystem::create_directories(d);
  return d;
}

// test_arm.urdf with `from` (which must occur once) replaced by `to`, written to the temp dir.
std::string urdf_variant(const std::string& name, const std::string& from, const std::string& to) {
  std::ifstream in(source_path("tests/plugins/data/test_arm.urdf"));
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << from;
  text.replace(at, from.size(), to);
  const std::string path = temp_dir() + "/" + name + ".urdf";
  std::ofstream(path) << text;
  return path;
}

std::string load_error(const SimConfig& cfg) {
  try {
    cfg.load();
  } catch (const plugins::PluginError& e) {
    return e.what();
  }
  return "";
}

const std::vector<double> kQ{0, 0, 0, 0, 0, 0};

// The test arm, read from `urdf` (an absolute path).
ArmSpec arm_from(const std::string& urdf) {
  ArmSpec a = test_arm("one", "avatar", kQ);
  a.urdf = urdf;
  return a;
}

}  // namespace

TEST(SimOdeInput, UrdfMassNanIsRefused) {
  // urdfdom cannot read "nan", logs an error and reads 0; the plugin simulated that link with 1 g.
  const std::string urdf = urdf_variant("mass_nan", R"(<mass value="1.0"/>)", R"(<mass value="nan"/>)");
  const std::string e = load_error(SimConfig({arm_from(urdf)}, kNoTable));
  EXPECT_NE(e.find("arm 'one'"), std::string::npos) << e;
  EXPECT_NE(e.find("urdfdom could not read it: Inertial: mass [nan] is not a float"), std::string::npos) << e;
}

TEST(SimOdeInput, UrdfMassZeroOnAMovingLinkIsRefused) {
  const std::string urdf = urdf_variant("mass_zero", R"(<mass value="1.0"/>)", R"(<mass value="0"/>)");
  const std::string e = load_error(SimConfig({arm_from(urdf)}, kNoTable));
  EXPECT_NE(e.find("link 'l3' (moved by joint 'j3' of the arm chain): expected a finite mass > 0, found 0"),
            std::string::npos)
      << e;
}

TEST(SimOdeInput, UrdfNegativeInertiaIsRefused) {
  // l2: diag(-0.013, 0.013, 0.002) with ixy 0.001: the xy block has eigenvalues
  // +-sqrt(0.013^2 + 0.001^2) = +-0.0130384, izz 0.002.
  const std::string urdf =
      urdf_variant("inertia_negative", R"(ixx="0.013" ixy="0.001")", R"(ixx="-0.013" ixy="0.001")");
  const std::string e = load_error(SimConfig({arm_from(urdf)}, kNoTable));
  EXPECT_NE(e.find("link 'l2': expected an inertia tensor with principal moments >= 0, found principal moments "
                   "-0.0130384, 0.002, 0.0130384 kg m^2"),
            std::string::npos)
      << e;
}

TEST(SimOdeInput, UrdfFixedLinkWithNegativeMassIsRefused) {
  // A link outside the chain still enters the simulation (the station's static geometry).
  const std::string urdf = urdf_variant("base_negative", R"(<mass value="3.0"/>)", R"(<mass value="-3.0"/>)");
  const std::string e = load_error(SimConfig({arm_from(urdf)}, kNoTable));
  EXPECT_NE(e.find("link 'base': expected a finite mass >= 0, found -3"), std::string::npos) << e;
}

TEST(SimOdeInput, ScenarioTargetBeyondTheWorkspaceIsRefused) {
  // 1e308 m: the virtual human's spring force overflowed to inf, its norm limit made it NaN and
  // ODE aborted (dxNormalize4) on the first step.
  const std::string scenario = temp_dir() + "/far.yaml";
  std::ofstream(scenario) << "name: far\nhands:\n  right:\n    keyframes:\n      - {t_s: 0.0}\n"
                             "      - {t_s: 0.5, xyz_m: [1e308, 0, 0]}\n";
  const std::string e = load_error(SimConfig({test_arm("operator_right", "operator", kQ)}, "", scenario));
  EXPECT_NE(e.find("far.yaml:6:28: hands.right.keyframes[1].xyz_m[0]: expected a finite number in [-2, 2] (the "
                   "scenario workspace), found \"1e308\""),
            std::string::npos)
      << e;
}

TEST(SimOdeInput, TargetOnTheWorkspaceBoundRunsWithFiniteState) {
  // 2 m forward of the start within 0.5 s: far out of reach; the human's force is limited
  // (100 N) and the arm ends at its limits with every reading finite.
  const std::string scenario = temp_dir() + "/bound.yaml";
  std::ofstream(scenario) << "name: bound\nhands:\n  right:\n    keyframes:\n      - {t_s: 0.0}\n"
                             "      - {t_s: 0.5, xyz_m: [2, -2, 2]}\n";
  SimConfig cfg({test_arm("operator_right", "operator", kQ)}, "", scenario);
  auto b = cfg.load();
  Lockstep clock(*b);
  for (int k = 0; k < 3000; ++k) {
    ASSERT_EQ(clock.step(), TM_OK) << "step " << k;
    tm_arm_state s{};
    ASSERT_EQ(b->read_arm(0, s), TM_OK);
    for (int i = 0; i < 6; ++i) ASSERT_TRUE(std::isfinite(s.q_rad[i]) && std::isfinite(s.dq_rad_s[i])) << k;
  }
}
