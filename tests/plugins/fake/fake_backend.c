/* Minimal backends for the loader tests, one per failure mode (FAKE_VARIANT):
 *   1 ok: a working backend with one arm, its table of ABI 1.0 size (an older minor version); 2 abi: ABI version 2; 3 table: function table too
 *   small; 4 create: create() fails with a message; 5 none: no entry symbol at all;
 *   6 daemon: a backend the whole daemon can run on (tests/daemon/test_service_*.cpp): every
 *     configured arm with its F/T sensor, standing still at q_initial, commands accepted and
 *     dropped. Fault injection through backend.options (YAML text, flow or block style):
 *       stall_arm: <index or name>  the arm whose read_arm() blocks ...
 *       stall_after_reads: <N>      ... from its N-th call on, forever (default 0: at once),
 *     the deterministic "arm thread stuck in a backend call" the systemd watchdog must catch. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "telemand/plugins/backend_abi.h"

#if FAKE_VARIANT != 5

#define FAKE_MAX_ARMS 8

struct tm_backend {
  int steps;
  uint64_t now_ns;
  uint32_t arm_count;
  uint32_t n_joints[FAKE_MAX_ARMS];
  double q_initial_rad[FAKE_MAX_ARMS][TM_MAX_JOINTS];
  int stall_arm; /* -1: none */
  unsigned long stall_after_reads;
  unsigned long reads[FAKE_MAX_ARMS];
  uint64_t ft_seq[FAKE_MAX_ARMS];
};

#if FAKE_VARIANT == 6
/* Value after "key:" in the options text, or NULL. Keys are distinct enough for strstr. */
static const char* option_value(const char* yaml, const char* key) {
  const char* p = yaml != NULL ? strstr(yaml, key) : NULL;
  if (p == NULL) return NULL;
  p += strlen(key);
  while (*p == ' ') ++p;
  if (*p != ':') return NULL;
  ++p;
  while (*p == ' ' || *p == '"' || *p == '\'') ++p;
  return p;
}

static int parse_stall_options(tm_backend* b, const tm_backend_config* config, char* err, size_t err_len) {
  const char* arm = option_value(config->backend_yaml, "stall_arm");
  const char* after = option_value(config->backend_yaml, "stall_after_reads");
  b->stall_arm = -1;
  if (arm != NULL) {
    char* end = NULL;
    const long index = strtol(arm, &end, 10);
    if (end != arm) {
      b->stall_arm = (int)index;
    } else {
      for (uint32_t i = 0; i < config->arm_count; ++i) {
        const size_t n = strlen(config->arms[i].name);
        if (strncmp(arm, config->arms[i].name, n) == 0) b->stall_arm = (int)i;
      }
    }
    if (b->stall_arm < 0 || (uint32_t)b->stall_arm >= config->arm_count) {
      snprintf(err, err_len, "fake: stall_arm: no configured arm '%.32s'", arm);
      return 0;
    }
  }
  if (after != NULL) b->stall_after_reads = strtoul(after, NULL, 10);
  return 1;
}
#endif

static tm_backend* fake_create(const tm_backend_config* config, char* err, size_t err_len) {
#if FAKE_VARIANT == 4
  (void)config;
  snprintf(err, err_len, "simulated hardware not connected (bus /dev/fake0)");
  return NULL;
#else
  (void)err;
  (void)err_len;
  tm_backend* b = (tm_backend*)calloc(1, sizeof(tm_backend));
  if (b == NULL) return NULL;
  b->stall_arm = -1;
#if FAKE_VARIANT == 6
  b->arm_count = config->arm_count < FAKE_MAX_ARMS ? config->arm_count : FAKE_MAX_ARMS;
  for (uint32_t i = 0; i < b->arm_count; ++i) {
    b->n_joints[i] = config->arms[i].n_joints;
    memcpy(b->q_initial_rad[i], config->arms[i].q_initial_rad, sizeof(b->q_initial_rad[i]));
  }
  if (!parse_stall_options(b, config, err, err_len)) {
    free(b);
    return NULL;
  }
#else
  (void)config;
#endif
  return b;
#endif
}
static void fake_destroy(tm_backend* b) { free(b); }
static int fake_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
#if FAKE_VARIANT == 6
  return arm < b->arm_count && (kind == TM_SLOT_ARM || kind == TM_SLOT_FT_SENSOR);
#else
  (void)b;
  return arm == 0 && kind == TM_SLOT_ARM;
#endif
}
static tm_status fake_step(tm_backend* b, uint64_t now_ns, uint64_t dt_ns) {
  (void)dt_ns;
  ++b->steps;
  b->now_ns = now_ns;
  return TM_OK;
}
static tm_status fake_read_arm(tm_backend* b, uint32_t arm, tm_arm_state* out) {
#if FAKE_VARIANT == 6
  if (arm >= b->arm_count) return TM_FAULT;
  if ((int)arm == b->stall_arm && b->reads[arm]++ >= b->stall_after_reads) {
    /* The injected fault: this call never returns. */
    for (;;) {
      const struct timespec ms = {0, 10 * 1000 * 1000};
      nanosleep(&ms, NULL);
    }
  }
  memset(out, 0, sizeof(*out));
  out->stamp_ns = b->now_ns;
  out->n_joints = b->n_joints[arm];
  memcpy(out->q_rad, b->q_initial_rad[arm], sizeof(out->q_rad));
  return TM_OK;
#else
  if (arm != 0) return TM_FAULT;
  memset(out, 0, sizeof(*out));
  out->stamp_ns = (uint64_t)b->steps;
  out->n_joints = 7;
  return TM_OK;
#endif
}

#if FAKE_VARIANT == 6
static tm_status fake_write_arm(tm_backend* b, uint32_t arm, const tm_arm_command* command) {
  (void)command;
  return arm < b->arm_count ? TM_OK : TM_FAULT;
}
static tm_status fake_read_ft(tm_backend* b, uint32_t arm, tm_ft_sample* out) {
  if (arm >= b->arm_count) return TM_FAULT;
  memset(out, 0, sizeof(*out));
  out->stamp_ns = b->now_ns;
  out->seq = ++b->ft_seq[arm];
  return TM_OK;
}
#define FAKE_WRITE_ARM fake_write_arm
#define FAKE_READ_FT fake_read_ft
#else
#define FAKE_WRITE_ARM NULL
#define FAKE_READ_FT NULL
#endif

static const tm_backend_api kApi = {
#if FAKE_VARIANT == 2
    1u, /* built against ABI 1 */
#else
    TM_BACKEND_ABI_VERSION,
#endif
#if FAKE_VARIANT == 3
    16u,
#else
    sizeof(tm_backend_api),
#endif
    "fake", "9.9", fake_create, fake_destroy, fake_has_device, fake_step, fake_read_arm,
    FAKE_WRITE_ARM, FAKE_READ_FT, NULL, NULL, NULL, NULL, NULL, NULL, NULL,
    NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};

__attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) { return &kApi; }
#else
__attribute__((visibility("default"))) int some_other_function(void) { return 42; }
#endif
