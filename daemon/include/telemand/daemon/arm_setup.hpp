// Setup of the arm cycles from the configuration (not realtime), shared by the runtime and the
// tests that drive arm cycles directly.
#pragma once

#include <string>

#include "telemand/daemon/arm_cycle.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/ft_calibration.hpp"

namespace telemand::daemon {

struct ArmConfig;
struct DaemonConfig;

/// The backend's descriptor of one arm. The descriptor's strings point into `a`.
tm_arm_desc arm_desc(const ArmConfig& a, int n_joints);
/// Controller parameters of one arm from the configuration: the section's gains with the arm's
/// limits (model effort, configured rate), F/T calibration (a.ft as given) and null space.
rt::OperatorParams operator_params_for(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m);
rt::AvatarParams avatar_params_for(const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m);
/// Everything the configuration says about one arm's cycle: the control mode it starts in, its
/// role's controller parameters (limits, F/T calibration, null space), the F/T calibration's
/// motion, the device checks, this side's hand map and tracker hand poses; then reset to
/// q_initial. Throws std::invalid_argument for a start in tracker mode without a tracker.
void configure_arm_cycle(ArmCycle& arm, const DaemonConfig& cfg, const ArmConfig& a, const rt::ArmModel& m);

}  // namespace telemand::daemon
