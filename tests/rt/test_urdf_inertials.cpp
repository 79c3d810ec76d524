// The physical-inertial rules of rt::inertial_problem (docs/config.md "URDF inertials") on tensors
// whose principal moments are known by hand, and rt::parse_urdf_file on values urdfdom only logs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/urdf_parse.hpp"

using namespace telemand::rt;

namespace {

urdf::Inertial inertial(double m, double ixx, double iyy, double izz, double ixy = 0, double ixz = 0, double iyz = 0) {
  urdf::Inertial in;
  in.mass = m;
  in.ixx = ixx;
  in.iyy = iyy;
  in.izz = izz;
  in.ixy = ixy;
  in.ixz = ixz;
  in.iyz = iyz;
  return in;
}

}  // namespace

TEST(UrdfInertials, PhysicalBodiesPass) {
  // Solid box 1 kg, 0.1 x 0.2 x 0.3 m: I = m/12 (b^2 + c^2, a^2 + c^2, a^2 + b^2).
  EXPECT_EQ(inertial_problem(inertial(1.0, 0.13 / 12, 0.10 / 12, 0.05 / 12), true), "");
  // A rotated tensor: diag(1, 2, 2.5) turned 45 deg about z is [[1.5, 0.5, 0], [0.5, 1.5, 0], [0, 0, 2.5]].
  EXPECT_EQ(inertial_problem(inertial(2.0, 1.5, 1.5, 2.5, 0.5), true), "");
}

TEST(UrdfInertials, MasslessFrameAllowedOnlyWhereNoJointMovesIt) {
  EXPECT_EQ(inertial_problem(inertial(0.0, 0, 0, 0), false), "");
  EXPECT_EQ(inertial_problem(inertial(0.0, 0, 0, 0), true), "expected a finite mass > 0, found 0");
}

TEST(UrdfInertials, ThinRodIsSemidefiniteButCannotBeMoved) {
  // Rod along x: principal moments 0, I, I (triangle equality 0 + I = I holds).
  EXPECT_EQ(inertial_problem(inertial(1.0, 0.0, 0.01, 0.01), false), "");
  EXPECT_NE(inertial_problem(inertial(1.0, 0.0, 0.01, 0.01), true)
                .find("principal moments > 0, found principal moments 0, 0.01, 0.01"),
            std::string::npos);
}

TEST(UrdfInertials, NonFiniteAndNegativeValuesAreNamed) {
  EXPECT_EQ(inertial_problem(inertial(std::numeric_limits<double>::quiet_NaN(), 1, 1, 1), false),
            "expected a finite mass >= 0, found nan");
  EXPECT_EQ(inertial_problem(inertial(-1.0, 1, 1, 1), false), "expected a finite mass >= 0, found -1");
  EXPECT_EQ(inertial_problem(inertial(1.0, 1, std::numeric_limits<double>::infinity(), 1), false),
            "expected a finite inertia iyy, found inf");
  // Off-diagonals too large for the diagonal: [[1, 2, 0], [2, 1, 0], [0, 0, 1]] has eigenvalues -1, 1, 3.
  EXPECT_EQ(inertial_problem(inertial(1.0, 1, 1, 1, 2), false),
            "expected an inertia tensor with principal moments >= 0, found principal moments -1, 1, 3 kg m^2");
}

TEST(UrdfInertials, TriangleInequality) {
  // diag(1, 1, 2.5): 1 + 1 < 2.5, no rigid body; diag(1, 1, 2) is the flat-disc limit (holds).
  EXPECT_EQ(inertial_problem(inertial(1.0, 1, 1, 2.5), false),
            "expected principal moments of inertia satisfying the triangle inequality (I1 + I2 >= I3), found 1 + 1 < "
            "2.5 kg m^2");
  EXPECT_EQ(inertial_problem(inertial(1.0, 1, 1, 2), false), "");
}

TEST(UrdfInertials, ValueUrdfdomCannotReadIsAnError) {
  // urdfdom logs "mass [inf] is not a float" and returns a model with mass 0.
  const std::string path = "/tmp/telemand_test_urdf_inertials_" + std::to_string(getpid()) + ".urdf";
  std::ofstream(path) << R"(<robot name="r"><link name="a"/>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
<link name="b"><inertial><mass value="inf"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>)";
  try {
    (void)parse_urdf_file(path);
    FAIL() << "accepted";
  } catch (const UrdfValueError& e) {
    EXPECT_NE(std::string(e.what()).find("urdfdom could not read it: Inertial: mass [inf] is not a float"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}
