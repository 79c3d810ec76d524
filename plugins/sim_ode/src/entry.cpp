// C entry points of the sim_ode backend (plugins/include/telemand/plugins/backend_abi.h). No
// exception crosses this boundary: create() turns them into its error message, the realtime
// calls cannot throw.
#include <cstdio>
#include <exception>

#include "sim_backend.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/sim_ode/options.hpp"

namespace {

using telemand::sim_ode::SimBackend;

SimBackend* self(tm_backend* b) noexcept {
  return reinterpret_cast<SimBackend*>(b);
}

tm_backend* sim_create(const tm_backend_config* config, char* err, std::size_t err_len) {
  const auto fail = [&](const char* msg) -> tm_backend* {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
    return nullptr;
  };
  if (config == nullptr) return fail("no configuration");
  try {
    return reinterpret_cast<tm_backend*>(new SimBackend(*config));
  } catch (const std::exception& e) {
    return fail(e.what());
  } catch (...) {
    return fail("unknown error");
  }
}

// The options alone (docs/sim_ode.md), as create() reads them; nothing is built.
int sim_check_options(const tm_backend_config* config, char* err, std::size_t err_len) {
  const auto fail = [&](const char* msg) {
    if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
    return 1;
  };
  if (config == nullptr) return fail("no configuration");
  if (config->struct_size < TM_BACKEND_CONFIG_SIZE_2_0) return fail("tm_backend_config too small");
  try {
    (void)telemand::sim_ode::parse_options(*config);
    return 0;
  } catch (const std::exception& e) {
    return fail(e.what());
  } catch (...) {
    return fail("unknown error");
  }
}

void sim_destroy(tm_backend* b) {
  delete self(b);
}

int sim_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
  return self(b)->has_device(arm, kind);
}

tm_status sim_step(tm_backend* b, uint64_t now_ns, uint64_t dt_ns) {
  return self(b)->step(now_ns, dt_ns);
}

tm_status sim_read_arm(tm_backend* b, uint32_t arm, tm_arm_state* out) {
  return out ? self(b)->read_arm(arm, *out) : TM_FAULT;
}
tm_status sim_write_arm(tm_backend* b, uint32_t arm, const tm_arm_command* c) {
  return c ? self(b)->write_arm(arm, *c) : TM_FAULT;
}
tm_status sim_read_ft(tm_backend* b, uint32_t arm, tm_ft_sample* out) {
  return out ? self(b)->read_ft(arm, *out) : TM_FAULT;
}
tm_status sim_read_hand(tm_backend* b, uint32_t arm, tm_hand_state* out) {
  return out ? self(b)->read_hand(arm, *out) : TM_FAULT;
}
tm_status sim_write_hand(tm_backend* b, uint32_t arm, const tm_hand_command* c) {
  return c ? self(b)->write_hand(arm, *c) : TM_FAULT;
}
tm_status sim_read_glove(tm_backend* b, uint32_t arm, tm_glove_state* out) {
  return out ? self(b)->read_glove(arm, *out) : TM_FAULT;
}
tm_status sim_write_glove(tm_backend* b, uint32_t arm, const tm_glove_command* c) {
  return c ? self(b)->write_glove(arm, *c) : TM_FAULT;
}
tm_status sim_read_probe(tm_backend* b, uint32_t arm, tm_sim_probe* out) {
  return out ? self(b)->read_probe(arm, *out) : TM_FAULT;
}
tm_status sim_read_tracker(tm_backend* b, uint32_t arm, tm_tracker_state* out) {
  return out ? self(b)->read_tracker(arm, *out) : TM_FAULT;
}

// ABI 2.0 lifecycle: the simulation is live from create() on and has nothing to stop.
int sim_activate(tm_backend* /*b*/, char* err, std::size_t err_len) {
  if (err != nullptr && err_len > 0) err[0] = '\0';
  return 0;
}
void sim_deactivate(tm_backend* /*b*/) {}
int sim_device_info(tm_backend* b, uint32_t arm, tm_slot_kind kind, tm_device_info* out) {
  return out ? self(b)->device_info(arm, kind, *out) : 1;
}
// The simulation's devices do not fault: no reason to give.
size_t sim_fault_reason(tm_backend* /*b*/, uint32_t /*arm*/, tm_slot_kind /*kind*/, char* buf, size_t cap) {
  if (buf != nullptr && cap > 0) buf[0] = '\0';
  return 0;
}
tm_status sim_set_load(tm_backend* b, uint32_t arm, const tm_load* load) {
  return load ? self(b)->set_load(arm, *load) : TM_FAULT;
}

const tm_backend_api kApi = {
    TM_BACKEND_ABI_VERSION,
    sizeof(tm_backend_api),
    "sim_ode",
    telemand::sim_ode::kSimOdeVersion,
    sim_create,
    sim_destroy,
    sim_has_device,
    sim_step,
    sim_read_arm,
    sim_write_arm,
    sim_read_ft,
    sim_read_hand,
    sim_write_hand,
    sim_read_glove,
    sim_write_glove,
    sim_read_probe,
    sim_read_tracker,
    sim_check_options,
    sim_activate,
    sim_deactivate,
    nullptr,  // recover: the simulation does not fault
    sim_device_info,
    sim_fault_reason,
    sim_set_load,
    nullptr,  // clocks_cycle: the host's timer clocks the cycle
    nullptr,  // wait_arm
    nullptr,  // clock_stats
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) {
  return &kApi;
}
