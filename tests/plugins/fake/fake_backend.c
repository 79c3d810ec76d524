/* Minimal backends for the loader tests, one per failure mode (FAKE_VARIANT):
 *   1 ok: a working backend with one arm; 2 abi: ABI version 2; 3 table: function table too
 *   small; 4 create: create() fails with a message; 5 none: no entry symbol at all. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "telemand/plugins/backend_abi.h"

#if FAKE_VARIANT != 5
struct tm_backend {
  int steps;
};

static tm_backend* fake_create(const tm_backend_config* config, char* err, size_t err_len) {
#if FAKE_VARIANT == 4
  (void)config;
  snprintf(err, err_len, "simulated hardware not connected (bus /dev/fake0)");
  return NULL;
#else
  (void)config;
  (void)err;
  (void)err_len;
  return (tm_backend*)calloc(1, sizeof(tm_backend));
#endif
}
static void fake_destroy(tm_backend* b) { free(b); }
static int fake_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
  (void)b;
  return arm == 0 && kind == TM_SLOT_ARM;
}
static tm_status fake_step(tm_backend* b, uint64_t now_ns, uint64_t dt_ns) {
  (void)now_ns;
  (void)dt_ns;
  ++b->steps;
  return TM_OK;
}
static tm_status fake_read_arm(tm_backend* b, uint32_t arm, tm_arm_state* out) {
  if (arm != 0) return TM_FAULT;
  memset(out, 0, sizeof(*out));
  out->stamp_ns = (uint64_t)b->steps;
  out->n_joints = 7;
  return TM_OK;
}

static const tm_backend_api kApi = {
#if FAKE_VARIANT == 2
    2u,
#else
    TM_BACKEND_ABI_VERSION,
#endif
#if FAKE_VARIANT == 3
    16u,
#else
    sizeof(tm_backend_api),
#endif
    "fake", "9.9", fake_create, fake_destroy, fake_has_device, fake_step, fake_read_arm,
    NULL, NULL, NULL, NULL, NULL, NULL, NULL};

__attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) { return &kApi; }
#else
__attribute__((visibility("default"))) int some_other_function(void) { return 42; }
#endif
