// An in-test arm device for tests/daemon/test_arm_roles.cpp: a backend (plugins/backend_abi.h)
// whose arms report the joint state the test sets and record the commands they get, no
// simulation. Built as a shared library the test links and the plugin loader opens by path, so both
// see the same device state.
#pragma once

#include <cstdint>
#include <string>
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
  // read_arm() takes at least this long: it spins on CLOCK_MONOTONIC (a stall in the read stage).
  std::uint64_t read_stall_ns = 0;
  // ABI 2.0: an F/T sensor (read_ft answers a zero wrench, seq + 1 each read), counted reads.
  bool has_ft = false;
  std::uint64_t ft_reads = 0, arm_reads = 0;
  // What create() was told about this arm (tm_arm_desc.slots, .required_slots, .load, .name) and
  // every set_load() since.
  std::uint32_t slots = 0, required_slots = 0;
  tm_load load{};
  std::string name;
  std::vector<tm_load> loads;
};

/// The lifecycle calls of the fake backend, in order: "create <instance>", "activate",
/// "deactivate", "destroy"; "read" once, at the first realtime call after activate.
std::vector<std::string>& fake_lifecycle();

/// The device of arm index `arm` (0..7); reset_fake_arm_devices() clears all of them.
FakeArmDevice& fake_arm_device(std::uint32_t arm);
void reset_fake_arm_devices();  // also clears fake_lifecycle()

}  // namespace telemand::test
