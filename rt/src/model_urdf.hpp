// Private to telemand_rt: the URDF parse result shared by urdf_to_kdl.cpp and arm_model.cpp.
#pragma once

#include <urdf_model/model.h>
#include <urdf_world/types.h>

#include <kdl/tree.hpp>
#include <string>

namespace telemand::rt {

struct ParsedUrdf {
  KDL::Tree tree;                       // one segment per link, named like the link
  urdf::ModelInterfaceSharedPtr model;  // for what KDL does not keep (joint limits)
};

/// Parses and converts; throws ModelError naming the file and the link/joint at fault.
ParsedUrdf parse_urdf_to_kdl(const std::string& urdf_path);

}  // namespace telemand::rt
