/* A complete minimal telemand backend in plain C99 (docs/backends.md walks through it).
 *
 * It simulates every arm the host describes as a chain of n_joints independent unit inertias
 * with viscous damping:   q'' = tau - d q'   (d = MINIMAL_DAMPING_1_S, no gravity, no contact),
 * integrated EXACTLY over each step for the torque held constant during it (zero-order hold):
 *   v_inf = tau / d,  e = exp(-d h)
 *   q'(t+h) = v_inf + (q'(t) - v_inf) e
 *   q(t+h)  = q(t) + v_inf h + (q'(t) - v_inf) (1 - e) / d
 * It serves the `arm` slot only (has_device answers 0 for ft_sensor, hand, glove, tracker), has
 * step() (so it is a simulation: it runs under `--clock lockstep`), and implements the ABI 2.0
 * lifecycle (check_options, create, activate, deactivate, recover, destroy), device_info,
 * fault_reason and set_load.
 *
 * Threads (backend_abi.h "Threading"): read_arm, write_arm, set_load and fault_reason come from
 * the arm's own thread, step() from the lockstep clock or the host's simulation thread, recover()
 * from the host's control thread; all of them may run at the same time. The state and the
 * command therefore cross threads through a seqlock each (no lock, no allocation, no system
 * call), and the fault flag is an atomic. Nothing in a realtime call allocates, locks, blocks,
 * prints or formats: fault reasons are constant strings chosen when the fault is noticed.
 *
 * Build: CMakeLists.txt (find_package(telemand)) or Makefile (pkg-config telemand-backend).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <telemand/plugins/backend_abi.h>

#define MINIMAL_DAMPING_1_S 50.0 /* d: joint damping per unit inertia, 1/s */
#define MINIMAL_VERSION "1.0"

/* Only the entry point is exported (built with -fvisibility=hidden). */
#define MINIMAL_EXPORT __attribute__((visibility("default")))

/* ---- a seqlock: one writer, any number of readers, neither waits ---------------------------
 * GCC/Clang __atomic builtins (C99 has no <stdatomic.h>). The writer makes the sequence odd,
 * copies, makes it even again; a reader retries while it saw an odd or changed sequence. */
typedef struct seqlock {
  uint32_t seq;
} seqlock;

static void seq_write(seqlock* l, void* dst, const void* src, size_t n) {
  const uint32_t s = __atomic_load_n(&l->seq, __ATOMIC_RELAXED);
  __atomic_store_n(&l->seq, s + 1u, __ATOMIC_RELAXED);
  __atomic_thread_fence(__ATOMIC_RELEASE);
  memcpy(dst, src, n);
  __atomic_store_n(&l->seq, s + 2u, __ATOMIC_RELEASE);
}

/* 1: *dst holds a consistent copy. 0: the writer kept it busy (the caller answers TM_DEGRADED). */
static int seq_read(seqlock* l, void* dst, const void* src, size_t n) {
  int attempt;
  for (attempt = 0; attempt < 64; ++attempt) {
    const uint32_t s0 = __atomic_load_n(&l->seq, __ATOMIC_ACQUIRE);
    if ((s0 & 1u) != 0u) continue;
    memcpy(dst, src, n);
    __atomic_thread_fence(__ATOMIC_ACQUIRE);
    if (__atomic_load_n(&l->seq, __ATOMIC_RELAXED) == s0) return 1;
  }
  return 0;
}

/* ---- the backend's data: everything allocated in create() -------------------------------- */
typedef struct minimal_arm {
  uint32_t n;                  /* joints, from tm_arm_desc.n_joints (the host's URDF chain) */
  uint32_t has_arm;            /* the configuration assigns this instance the arm slot */
  tm_arm_state state;          /* written by step(), read by read_arm() */
  seqlock state_lock;          /*   its seqlock */
  double tau[TM_MAX_JOINTS];   /* written by write_arm(), read by step() */
  seqlock tau_lock;            /*   its seqlock */
  tm_arm_state sim;            /* step()'s own working copy (only step() touches it) */
  tm_load load;                /* set_load(); the arm's thread only (no gravity to compensate) */
  uint32_t faulted;            /* atomic: 1 after a bad command, until recover() */
  const char* volatile reason; /* why, a constant string (fault_reason copies it) */
  char name[TM_DEVICE_TEXT];   /* the arm's name, for device_info's serial */
} minimal_arm;

struct tm_backend {
  uint32_t arm_count;
  minimal_arm* arms;
  uint32_t active; /* between activate() and deactivate() */
  double decay;    /* exp(-d h) of the last step length h (h constant: computed once) */
  uint64_t decay_dt_ns;
};

static void set_err(char* err, size_t len, const char* text) {
  if (err != NULL && len > 0) {
    strncpy(err, text, len - 1);
    err[len - 1] = '\0';
  }
}

/* ---- lifecycle (setup thread, non-realtime: may allocate, format, fail with a message) ---- */

/* Options: this backend has none. Accepts no options node, an empty one or `{}`; anything else
 * is refused. check_options' message is what the user did wrong ("expected ..., found ..."): the
 * daemon puts the options node's file:line:col and key path in front. create() is also called
 * without a check first (by other hosts), so its message names the key path itself. */
static int options_empty(const char* yaml) {
  const char* p = yaml;
  if (p == NULL) return 1;
  while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') ++p;
  return *p == '\0' || strcmp(p, "{}") == 0 || strcmp(p, "{}\n") == 0 || strcmp(p, "~") == 0 || strcmp(p, "null") == 0;
}

static int options_error(const tm_backend_config* config, int with_key, char* err, size_t err_len) {
  char text[256];
  const char* key = "backend.options";
  int len;
  if (options_empty(config->backend_yaml)) return 0;
  if (config->struct_size >= TM_BACKEND_CONFIG_SIZE_2_0 && config->options_key_path != NULL)
    key = config->options_key_path;
  len = (int)strlen(config->backend_yaml);
  while (len > 0 && (config->backend_yaml[len - 1] == '\n' || config->backend_yaml[len - 1] == ' ')) --len;
  if (len > 80) len = 80;
  snprintf(text, sizeof text, "%s%sexpected no options (the minimal backend has none), found \"%.*s\"",
           with_key ? key : "", with_key ? ": " : "", len, config->backend_yaml);
  set_err(err, err_len, text);
  return 1;
}

static int minimal_check_options(const tm_backend_config* config, char* err, size_t err_len) {
  return options_error(config, 0, err, err_len);
}

static tm_backend* minimal_create(const tm_backend_config* config, char* err, size_t err_len) {
  tm_backend* b;
  uint32_t i, k;
  if (config->struct_size < TM_BACKEND_CONFIG_SIZE_2_0) {
    set_err(err, err_len, "minimal: expected a host of backend ABI 2.0 or later (tm_backend_config too small)");
    return NULL;
  }
  if (options_error(config, 1, err, err_len) != 0) return NULL;
  b = (tm_backend*)calloc(1, sizeof *b);
  if (b == NULL) {
    set_err(err, err_len, "minimal: out of memory");
    return NULL;
  }
  b->arm_count = config->arm_count;
  b->arms = (minimal_arm*)calloc(config->arm_count > 0 ? config->arm_count : 1, sizeof *b->arms);
  if (b->arms == NULL) {
    free(b);
    set_err(err, err_len, "minimal: out of memory");
    return NULL;
  }
  for (i = 0; i < config->arm_count; ++i) {
    const tm_arm_desc* d = &config->arms[i];
    minimal_arm* a = &b->arms[i];
    a->n = d->n_joints;
    /* Every instance sees every arm; serve those whose arm slot is ours. */
    a->has_arm = (d->slots & TM_SLOT_BIT(TM_SLOT_ARM)) != 0u;
    a->load = d->load;
    snprintf(a->name, sizeof a->name, "%s", d->name);
    /* Start at rest at the configured start pose, stamp 0 (the host's clock starts there). */
    a->sim.n_joints = a->n;
    for (k = 0; k < a->n && k < TM_MAX_JOINTS; ++k) a->sim.q_rad[k] = d->q_initial_rad[k];
    a->state = a->sim;
  }
  b->decay = 1.0;
  return b;
}

static int minimal_activate(tm_backend* b, char* err, size_t err_len) {
  (void)err;
  (void)err_len;
  __atomic_store_n(&b->active, 1u, __ATOMIC_RELEASE); /* a real device: start streams, enable */
  return 0;
}

static void minimal_deactivate(tm_backend* b) {
  uint32_t i;
  const double zero[TM_MAX_JOINTS] = {0};
  __atomic_store_n(&b->active, 0u, __ATOMIC_RELEASE); /* a real device: brakes on, streams off */
  for (i = 0; i < b->arm_count; ++i) seq_write(&b->arms[i].tau_lock, b->arms[i].tau, zero, sizeof zero);
}

static void minimal_destroy(tm_backend* b) {
  if (b == NULL) return;
  free(b->arms);
  free(b);
}

static int minimal_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
  if (arm >= b->arm_count) return 0;
  return kind == TM_SLOT_ARM && b->arms[arm].has_arm;
}

static int minimal_device_info(tm_backend* b, uint32_t arm, tm_slot_kind kind, tm_device_info* out) {
  if (arm >= b->arm_count || kind != TM_SLOT_ARM) return 1;
  snprintf(out->vendor, sizeof out->vendor, "telemand example");
  snprintf(out->model, sizeof out->model, "minimal damped arm");
  snprintf(out->serial, sizeof out->serial, "%s", b->arms[arm].name);
  snprintf(out->firmware, sizeof out->firmware, MINIMAL_VERSION);
  return 0;
}

/* Clears a latched command fault (a real arm: libfranka's automaticErrorRecovery). Control thread;
 * the arm's thread keeps calling read_arm/write_arm meanwhile, so the flag is atomic. */
static int minimal_recover(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* err, size_t err_len) {
  if (arm >= b->arm_count || kind != TM_SLOT_ARM) {
    set_err(err, err_len, "minimal: no such device");
    return 1;
  }
  __atomic_store_n(&b->arms[arm].faulted, 0u, __ATOMIC_RELEASE);
  return 0;
}

/* ---- simulation step (lockstep clock or the host's simulation thread) ---------------------- */
static tm_status minimal_step(tm_backend* b, uint64_t now_ns, uint64_t dt_ns) {
  const double d = MINIMAL_DAMPING_1_S;
  const double h = (double)dt_ns * 1e-9;
  uint32_t i, k;
  if (dt_ns != b->decay_dt_ns) { /* once: the host's period does not change */
    b->decay = exp(-d * h);
    b->decay_dt_ns = dt_ns;
  }
  for (i = 0; i < b->arm_count; ++i) {
    minimal_arm* a = &b->arms[i];
    double tau[TM_MAX_JOINTS];
    if (!a->has_arm) continue;
    if (!seq_read(&a->tau_lock, tau, a->tau, sizeof tau)) continue; /* keep last state this step */
    for (k = 0; k < a->n; ++k) {
      const double v_inf = tau[k] / d;
      const double dq0 = a->sim.dq_rad_s[k];
      a->sim.dq_rad_s[k] = v_inf + (dq0 - v_inf) * b->decay;
      a->sim.q_rad[k] += v_inf * h + (dq0 - v_inf) * (1.0 - b->decay) / d;
      a->sim.tau_measured_Nm[k] = tau[k]; /* an ideal link-side torque sensor */
      a->sim.tau_ext_Nm[k] = 0.0;         /* nothing touches this arm */
    }
    for (k = 0; k < 6; ++k) a->sim.F_ext_root[k] = 0.0;
    a->sim.stamp_ns = now_ns;
    seq_write(&a->state_lock, &a->state, &a->sim, sizeof a->sim);
  }
  return TM_OK;
}

/* ---- realtime calls (the arm's thread): no allocation, no lock, no system call ------------ */
static tm_status minimal_read_arm(tm_backend* b, uint32_t arm, tm_arm_state* out) {
  minimal_arm* a;
  if (arm >= b->arm_count || !b->arms[arm].has_arm) return TM_FAULT;
  a = &b->arms[arm];
  if (!seq_read(&a->state_lock, out, &a->state, sizeof *out)) return TM_DEGRADED; /* last copy stays */
  return __atomic_load_n(&a->faulted, __ATOMIC_ACQUIRE) ? TM_FAULT : TM_OK;
}

static tm_status minimal_write_arm(tm_backend* b, uint32_t arm, const tm_arm_command* command) {
  minimal_arm* a;
  double tau[TM_MAX_JOINTS] = {0};
  uint32_t k;
  if (arm >= b->arm_count || !b->arms[arm].has_arm) return TM_FAULT;
  a = &b->arms[arm];
  if (__atomic_load_n(&a->faulted, __ATOMIC_ACQUIRE)) return TM_FAULT;
  if (command->n_joints != a->n) {
    a->reason = "command n_joints differs from the arm's";
    __atomic_store_n(&a->faulted, 1u, __ATOMIC_RELEASE);
    return TM_FAULT;
  }
  for (k = 0; k < a->n; ++k) {
    if (!isfinite(command->tau_Nm[k])) {
      a->reason = "command torque not finite";
      __atomic_store_n(&a->faulted, 1u, __ATOMIC_RELEASE);
      return TM_FAULT;
    }
    tau[k] = command->tau_Nm[k];
  }
  if (!__atomic_load_n(&b->active, __ATOMIC_ACQUIRE)) return TM_OK; /* inactive: torque stays 0 */
  seq_write(&a->tau_lock, a->tau, tau, sizeof tau);
  return TM_OK;
}

static size_t minimal_fault_reason(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* buf, size_t cap) {
  const char* r;
  size_t n;
  if (cap == 0 || arm >= b->arm_count || kind != TM_SLOT_ARM) return 0;
  /* The flag first (acquire): the reason was stored before it was set. */
  if (!__atomic_load_n(&b->arms[arm].faulted, __ATOMIC_ACQUIRE) || (r = b->arms[arm].reason) == NULL) {
    buf[0] = '\0';
    return 0;
  }
  n = strlen(r);
  if (n >= cap) n = cap - 1;
  memcpy(buf, r, n);
  buf[n] = '\0';
  return n;
}

/* The end-effector load for the arm's gravity compensation. This arm has no gravity, so the load
 * is only kept (a real arm hands it to its controller: libfranka's setLoad, on a thread of its
 * own since that call blocks). A load that is not finite, or a negative mass, is refused. */
static tm_status minimal_set_load(tm_backend* b, uint32_t arm, const tm_load* load) {
  int k;
  if (arm >= b->arm_count || !b->arms[arm].has_arm) return TM_FAULT;
  if (!isfinite(load->mass_kg) || load->mass_kg < 0.0) return TM_FAULT;
  for (k = 0; k < 3; ++k)
    if (!isfinite(load->com_ft_m[k])) return TM_FAULT;
  for (k = 0; k < 9; ++k)
    if (!isfinite(load->inertia_kg_m2[k])) return TM_FAULT;
  b->arms[arm].load = *load;
  return TM_OK;
}

/* ---- the function table and the entry point ------------------------------------------------ */
static const tm_backend_api kMinimalApi = {
    TM_BACKEND_ABI_VERSION,
    (uint32_t)sizeof(tm_backend_api),
    "minimal",
    MINIMAL_VERSION,
    minimal_create,
    minimal_destroy,
    minimal_has_device,
    minimal_step,
    minimal_read_arm,
    minimal_write_arm,
    NULL, /* read_ft: no F/T sensor (has_device answers 0, the host never calls it) */
    NULL, /* read_hand */
    NULL, /* write_hand */
    NULL, /* read_glove */
    NULL, /* write_glove */
    NULL, /* read_probe: no ground truth beyond the state */
    NULL, /* read_tracker */
    minimal_check_options,
    minimal_activate,
    minimal_deactivate,
    minimal_recover,
    minimal_device_info,
    minimal_fault_reason,
    minimal_set_load,
    NULL, /* clocks_cycle (ABI 2.1): the host's timer clocks the cycle */
    NULL, /* wait_arm */
    NULL, /* clock_stats */
};

MINIMAL_EXPORT const tm_backend_api* telemand_backend_entry(void) {
  return &kMinimalApi;
}
