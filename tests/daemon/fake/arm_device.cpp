#include "arm_device.hpp"

#include <time.h>

#include <array>
#include <cstdint>
#include <cstring>
#include <string>

namespace telemand::test {

void note_read();

namespace {

std::array<FakeArmDevice, 8> g_devices;
std::vector<std::string> g_lifecycle;
bool g_read_seen = false;

}  // namespace

std::vector<std::string>& fake_lifecycle() {
  return g_lifecycle;
}

void note_read() {
  if (!g_read_seen) g_lifecycle.emplace_back("read");
  g_read_seen = true;
}

FakeArmDevice& fake_arm_device(std::uint32_t arm) {
  return g_devices.at(arm);
}

void reset_fake_arm_devices() {
  for (auto& d : g_devices) d = FakeArmDevice{};
  g_lifecycle.clear();
  g_read_seen = false;
}

}  // namespace telemand::test

using telemand::test::FakeArmDevice;

struct tm_backend {
  int unused;
};

namespace {

tm_backend g_backend{0};

tm_backend* fake_create(const tm_backend_config* c, char*, size_t) {
  const bool v2 = c->struct_size >= TM_BACKEND_CONFIG_SIZE_2_0;
  telemand::test::fake_lifecycle().push_back(std::string("create ") +
                                             (v2 && c->instance_name ? c->instance_name : "?"));
  for (uint32_t i = 0; i < c->arm_count && i < 8; ++i) {
    FakeArmDevice& d = telemand::test::fake_arm_device(i);
    d.name = c->arms[i].name ? c->arms[i].name : "";
    if (!v2) continue;
    d.slots = c->arms[i].slots;
    d.required_slots = c->arms[i].required_slots;
    d.load = c->arms[i].load;
  }
  return &g_backend;
}
void fake_destroy(tm_backend*) {
  telemand::test::fake_lifecycle().emplace_back("destroy");
}
int fake_activate(tm_backend*, char*, size_t) {
  telemand::test::fake_lifecycle().emplace_back("activate");
  return 0;
}
void fake_deactivate(tm_backend*) {
  telemand::test::fake_lifecycle().emplace_back("deactivate");
}
tm_status fake_set_load(tm_backend*, uint32_t arm, const tm_load* load) {
  if (arm >= 8) return TM_FAULT;
  telemand::test::fake_arm_device(arm).loads.push_back(*load);
  return TM_OK;
}
int fake_has_device(tm_backend*, uint32_t arm, tm_slot_kind kind) {
  FakeArmDevice* d = arm < 8 ? &telemand::test::fake_arm_device(arm) : nullptr;
  if (d == nullptr) return 0;
  return kind == TM_SLOT_ARM || (kind == TM_SLOT_TRACKER && d->has_tracker) || (kind == TM_SLOT_FT_SENSOR && d->has_ft)
             ? 1
             : 0;
}
tm_status fake_read_ft(tm_backend*, uint32_t arm, tm_ft_sample* out) {
  if (arm >= 8 || !telemand::test::fake_arm_device(arm).has_ft) return TM_FAULT;
  telemand::test::note_read();
  FakeArmDevice& d = telemand::test::fake_arm_device(arm);
  ++d.ft_reads;
  std::memset(out, 0, sizeof *out);
  out->seq = d.ft_reads;
  out->stamp_ns = d.ft_reads * 1'000'000;
  return TM_OK;
}
tm_status fake_read_arm(tm_backend*, uint32_t arm, tm_arm_state* out) {
  if (arm >= 8) return TM_FAULT;
  telemand::test::note_read();
  FakeArmDevice& d = telemand::test::fake_arm_device(arm);
  ++d.arm_reads;
  if (d.read_stall_ns > 0) {
    const auto mono = [] {
      timespec ts{};
      clock_gettime(CLOCK_MONOTONIC, &ts);
      return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
    };
    const std::uint64_t until = mono() + d.read_stall_ns;
    while (mono() < until) {
    }
  }
  d.state.stamp_ns += 1'000'000;
  *out = d.state;
  return d.arm_status;
}
tm_status fake_write_arm(tm_backend*, uint32_t arm, const tm_arm_command* command) {
  if (arm >= 8) return TM_FAULT;
  telemand::test::fake_arm_device(arm).commands.push_back(*command);
  return TM_OK;
}
tm_status fake_read_tracker(tm_backend*, uint32_t arm, tm_tracker_state* out) {
  if (arm >= 8 || !telemand::test::fake_arm_device(arm).has_tracker) return TM_FAULT;
  std::memset(out, 0, sizeof *out);
  out->quat_common_hand[0] = 1.0;  // valid = 0: not tracked
  return TM_OK;
}

const tm_backend_api kApi = {
    TM_BACKEND_ABI_VERSION,
    sizeof(tm_backend_api),
    "fake_arm_device",
    "1",
    fake_create,
    fake_destroy,
    fake_has_device,
    nullptr,  // not a simulation
    fake_read_arm,
    fake_write_arm,
    fake_read_ft,
    nullptr,  // read_hand
    nullptr,  // write_hand
    nullptr,  // read_glove
    nullptr,  // write_glove
    nullptr,  // read_probe
    fake_read_tracker,
    nullptr,  // check_options: no options
    fake_activate,
    fake_deactivate,
    nullptr,  // recover
    nullptr,  // device_info
    nullptr,  // fault_reason
    fake_set_load,
    nullptr,  // clocks_cycle: the host's timer clocks the cycle
    nullptr,  // wait_arm
    nullptr,  // clock_stats
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) {
  return &kApi;
}
