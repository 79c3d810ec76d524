// An in-test arm device for tests/daemon/test_arm_roles.cpp: a backend (plugins/backend_abi.h)
// whose arms report the joint state the test sets and record the commands they get, no
// simulation. Built as a shared library the test links and the plugin loader opens by path, so both
// see the same device state.
#pragma once

#include <cstdint>
#include <vector>

#include "telemand/plugins/backend_abi.h"

namespace telemand::test {

struct FakeArmDevice {
  // Devices of the arm besides the arm itself (has_device()).
  bool has_tracker = false;
  // What the arm reports: read_arm() answers arm_status with this state, its stamp 1 ms later each read.
  tm_status arm_status = TM_OK;
  tm_arm_state state{};
  // What it was sent: every write_arm() command, in order.
  std::vector<tm_arm_command> commands;
};

/// The device of arm index `arm` (0..7); reset_fake_arm_devices() clears all of them.
FakeArmDevice& fake_arm_device(std::uint32_t arm);
void reset_fake_arm_devices();

}  // namespace telemand::test
