// Strict URDF reading shared by the arm model (rt/src/urdf_to_kdl.cpp) and the simulation backend:
// what urdfdom only logs is an error here, and every link inertial must be physical. Setup code:
// allocates, throws ModelError (UrdfValueError for values) naming the file and the link.
#pragma once

#include <urdf_model/model.h>
#include <urdf_world/types.h>

#include <string>

#include "telemand/rt/arm_model.hpp"

namespace telemand::rt {

/// Parses a URDF file with urdfdom (ModelError when it cannot). Refuses (UrdfValueError) what
/// urdfdom reports through console_bridge as an error but still returns a model for (a value it
/// cannot read, e.g. a mass "nan" or "1e400", which it replaces by 0), and every link whose
/// <inertial> fails inertial_problem().
urdf::ModelInterfaceSharedPtr parse_urdf_file(const std::string& urdf_path);

/// Why a link's <inertial> is not physical, or "" when it is (docs/config.md "URDF inertials"):
/// mass finite and >= 0; the six inertia entries finite; the inertia tensor about the centre of
/// mass positive semi-definite with principal moments satisfying the triangle inequality
/// (I1 + I2 >= I3), both to a tolerance of 1e-9 of its trace. `moving`: the link is moved by a
/// joint of an arm chain; then the mass must be > 0 and every principal moment > 0 (a body the
/// dynamics and the simulation can accelerate).
std::string inertial_problem(const urdf::Inertial& inertial, bool moving);

}  // namespace telemand::rt
