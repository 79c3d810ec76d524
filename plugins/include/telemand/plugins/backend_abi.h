/* telemand hardware backend ABI (C, so a backend can be built with any compiler).
 *
 * A backend is a shared object exporting
 *     const tm_backend_api* telemand_backend_entry(void);
 * The host dlopen()s it, calls the entry point and refuses the plugin unless
 * api->abi_version == TM_BACKEND_ABI_VERSION (the major version: an incompatible change) and
 * api->struct_size >= TM_BACKEND_API_SIZE_1_0 (the table of ABI 1.0).
 *
 * Minor versions add functions at the end of tm_backend_api only; a backend built against an
 * older minor version has a smaller struct_size, and the host treats every function beyond it as
 * NULL (absent). History:
 *   1.0  arm, F/T sensor, hand, glove, probe.
 *   1.1  TM_SLOT_TRACKER and read_tracker (tracker mode's hand-pose input device, docs/modes.md).
 *   1.2  check_options; tm_backend_config gains `scenario` (the scenario the host read, as plain
 *        data) and the options' source (the configuration file's text, name and key path).
 *
 * tm_backend_config grows the same way: fields are appended, and a backend reads a field only
 * when config->struct_size covers it (TM_BACKEND_CONFIG_SIZE_1_1 is the 1.1 layout), so a host
 * built against an older minor version passes a smaller structure and the backend falls back
 * (reads scenario_path itself, reads backend_yaml).
 *
 * Threading: create/destroy/start/stop are called from the host's setup thread. step() is called
 * either by the lockstep clock (between arm cycles, same thread) or by the host's simulation
 * thread at 1 kHz (realtime clock). The per-device read/write functions are called by the arm
 * thread that owns the device, concurrently with step() and with other arms' calls in realtime
 * mode; a backend must make them lock-free, allocation-free and free of system calls other than
 * the clock ("realtime context" below). Errors from realtime calls are return codes, never
 * exceptions (a C++ backend must not let one escape).
 *
 * Frames: "root" is the arm's root_link (the side's common frame); "hand" the palm-centre frame
 * at tip_link + hand offset. Units: SI (m, rad, N, Nm, s), time in ns of the host clock passed
 * in step()/create (lockstep time or CLOCK_MONOTONIC).
 */
#ifndef TELEMAND_PLUGINS_BACKEND_ABI_H
#define TELEMAND_PLUGINS_BACKEND_ABI_H

#include <stddef.h>
#include <stdint.h>

/* A C interface: C names (tm_*, TM_*), not the C++ naming rules of the rest of the tree. */
/* NOLINTBEGIN(readability-identifier-naming) */

#ifdef __cplusplus
extern "C" {
#endif

#define TM_BACKEND_ABI_VERSION 1u       /* major */
#define TM_BACKEND_ABI_VERSION_MINOR 2u /* functions up to check_options */
#define TM_MAX_JOINTS 8
#define TM_GLOVE_JOINTS 20
#define TM_MAX_HAND_CHANNELS 12
#define TM_FINGERS 5

typedef enum tm_status {
  TM_OK = 0,
  TM_DEGRADED = 1, /* value usable but stale or partially valid; continue */
  TM_FAULT = 2,    /* device failed; the arm goes to its safe state */
} tm_status;

typedef enum tm_slot_kind {
  TM_SLOT_ARM = 0,
  TM_SLOT_FT_SENSOR = 1,
  TM_SLOT_HAND = 2,
  TM_SLOT_GLOVE = 3,
  TM_SLOT_TRACKER = 4, /* ABI 1.1: hand-pose input device of an operator arm's side */
} tm_slot_kind;

/* Description of one arm handed to the backend at create(). All strings stay valid until
 * destroy(). */
typedef struct tm_arm_desc {
  const char* name;      /* "operator_left", ... */
  const char* side;      /* "operator" or "avatar" */
  const char* urdf_path; /* absolute path */
  const char* root_link; /* common frame of the side */
  const char* base_link;
  const char* tip_link;
  const char* ft_link; /* F/T sensor frame link (== tip_link when the config names none) */
  double hand_xyz[3];  /* hand (palm-centre) frame relative to tip_link */
  double hand_rpy[3];
  double q_initial_rad[TM_MAX_JOINTS]; /* start configuration */
  uint32_t n_joints;                   /* as found by the host in the URDF chain */
  uint32_t reserved0;
} tm_arm_desc;

/* A scenario as the host read it (ABI 1.2; format of the file in docs/scenarios.md), plain data
 * valid during create() (a backend copies what it keeps). The host reads and validates the file
 * once, with the reader that reads its configuration; the backend plays it without parsing. */
typedef struct tm_scenario_keyframe {
  double t_s;
  double xyz_m[3];
  double rpy_rad[3];
  double quat[4];  /* (w, x, y, z) of rpy_rad, sign-aligned with the previous keyframe */
  double grip;     /* hands: 0 open .. 1 closed */
  uint32_t clutch; /* trackers: levels held from this keyframe on */
  uint32_t button;
} tm_scenario_keyframe;

typedef struct tm_scenario_track {
  uint32_t scripted;       /* 0: the side is absent from the file (holds its start pose) */
  uint32_t frame;          /* 0: offsets from the start pose ("start"), 1: absolute ("common") */
  uint32_t keyframe_count; /* >= 1 */
  uint32_t reserved0;
  const tm_scenario_keyframe* keyframes;
} tm_scenario_track;

typedef struct tm_scenario_event {
  uint32_t type;  /* 0: link_drop, 1: feedback_drop */
  uint32_t sides; /* bit 0: left, bit 1: right */
  double start_s;
  double duration_s;
} tm_scenario_event;

typedef struct tm_scenario {
  uint32_t struct_size; /* sizeof(tm_scenario) */
  uint32_t event_count;
  const char* name;
  const char* source; /* the file as named in messages */
  double duration_s;
  tm_scenario_track hands[2];    /* left, right */
  tm_scenario_track trackers[2]; /* tracker mode's scripted trackers, left, right */
  const tm_scenario_event* events;
} tm_scenario;

typedef struct tm_backend_config {
  uint32_t struct_size;
  uint32_t arm_count;
  const tm_arm_desc* arms;
  const char* backend_yaml;  /* the config file's `backend.options` node as YAML text ("" if none) */
  const char* config_dir;    /* directory of the config file, to resolve relative paths */
  const char* scenario_path; /* absolute path of the scenario YAML, or NULL */
  uint32_t loop_scenario;    /* restart the scenario when it ends */
  uint32_t reserved0;
  uint64_t seed; /* seeds every random source of a simulation */
  /* ---- ABI 1.2 ---- */
  /* The scenario read by the host from scenario_path, or NULL. When set, the backend plays it
   * and does not read scenario_path (which then only names the file). */
  const tm_scenario* scenario;
  /* Where the options come from, or NULL (then backend_yaml alone gives them): the whole
   * configuration file's text as the host read and validated it, the file's name as the host's
   * messages give it, and the dotted key path of the options node in it ("backend.options").
   * A backend reading its options from this text (the host's reader, telemand/config/
   * yaml_reader.hpp) reports "FILE:LINE:COL: backend.options.KEY: expected ..., found ..." at
   * the user's own line and column. The whole text rather than the node's re-emitted YAML: a
   * re-emitted node has lines of its own (not the user's) and an alias in it may name an anchor
   * set elsewhere in the file; the text rather than the file's path: no second read that could
   * see another version of the file than the one the host validated (an edit during a reload).
   * backend_yaml stays the same options as text for backends that do not read these. */
  const char* options_source_text;
  const char* options_source_name;
  const char* options_key_path;
} tm_backend_config;

/* Size of the ABI 1.1 configuration (everything before `scenario`). */
#define TM_BACKEND_CONFIG_SIZE_1_1 (offsetof(tm_backend_config, scenario))

typedef struct tm_arm_state {
  uint64_t stamp_ns;
  uint32_t n_joints;
  uint32_t reserved0;
  double q_rad[TM_MAX_JOINTS];
  double dq_rad_s[TM_MAX_JOINTS];
  double tau_measured_Nm[TM_MAX_JOINTS]; /* link-side joint torque sensors */
  double tau_ext_Nm[TM_MAX_JOINTS];      /* estimated external joint torque */
  double F_ext_root[6];                  /* estimated external wrench acting on the arm at the
                                            hand frame origin, root frame (Franka O_F_ext_hat_K) */
} tm_arm_state;

/* Joint torque command, gravity excluded: the backend adds gravity compensation for the arm and
 * its configured end-effector load itself (as Franka's FCI does). */
typedef struct tm_arm_command {
  uint64_t stamp_ns;
  uint32_t n_joints;
  uint32_t reserved0;
  double tau_Nm[TM_MAX_JOINTS];
} tm_arm_command;

typedef struct tm_ft_sample {
  uint64_t stamp_ns;  /* time of the sensor sample (sensor rate, e.g. 500 Hz) */
  uint64_t seq;       /* increments per new sensor sample */
  double F_sensor[6]; /* raw reading in the sensor frame (bias and load included) */
} tm_ft_sample;

typedef struct tm_hand_state {
  uint64_t stamp_ns;
  uint32_t n_channels;
  uint32_t reserved0;
  double q_rad[TM_MAX_HAND_CHANNELS];
  double current_mA[TM_MAX_HAND_CHANNELS];
} tm_hand_state;

typedef struct tm_hand_command {
  uint32_t n_channels;
  uint32_t reserved0;
  double q_rad[TM_MAX_HAND_CHANNELS];
} tm_hand_command;

typedef struct tm_glove_state {
  uint64_t stamp_ns;
  double q_rad[TM_GLOVE_JOINTS];
} tm_glove_state;

typedef struct tm_glove_command {
  double brake[TM_FINGERS]; /* 0..1, blocks flexion only */
} tm_glove_command;

/* Tracker mode's input device (ABI 1.1), one per operator arm (the operator's hand of that side):
 * the tracked hand (palm) pose in the operator side's common frame (the operator arm's
 * root_link), the clutch and the button as levels (1 while held), and whether the pose is usable
 * (0: tracking lost; the host then treats the clutch as released). */
typedef struct tm_tracker_state {
  uint64_t stamp_ns;
  double p_common_hand[3];    /* m */
  double quat_common_hand[4]; /* (w, x, y, z) */
  uint32_t clutch;            /* 1 while the clutch is held */
  uint32_t button;            /* 1 while the button is pressed */
  uint32_t valid;             /* 1: the pose is tracked */
  uint32_t reserved0;
} tm_tracker_state;

/* Ground truth a simulation can expose for tests and inspection (optional). */
typedef struct tm_sim_probe {
  double F_human_common[6];     /* operator arms: wrench the virtual human applies to the handle */
  double p_common_target[3];    /* operator arms: scripted human hand position */
  double quat_common_target[4]; /* (w, x, y, z) */
  double F_contact_common[6];   /* avatar arms: total true contact wrench on hand + arm links,
                                   about the hand frame origin, root frame */
  double F_sensor_true_hand[6]; /* true wrist wrench (no noise/bias/filter), hand frame */
} tm_sim_probe;

typedef struct tm_backend tm_backend; /* opaque */

typedef struct tm_backend_api {
  uint32_t abi_version; /* TM_BACKEND_ABI_VERSION */
  uint32_t struct_size; /* sizeof(tm_backend_api) */
  const char* name;     /* "sim_ode" */
  const char* version;  /* backend's own version string */

  /* Setup (non-realtime). create() returns NULL and writes a NUL-terminated message into err on
   * failure. */
  tm_backend* (*create)(const tm_backend_config* config, char* err, size_t err_len);
  void (*destroy)(tm_backend* backend);

  /* Which devices exist for arm index `arm` (order of tm_backend_config.arms). Non-realtime. */
  int (*has_device)(tm_backend* backend, uint32_t arm, tm_slot_kind kind);

  /* Simulation only (NULL for hardware): advance the world by dt_ns to time now_ns. */
  tm_status (*step)(tm_backend* backend, uint64_t now_ns, uint64_t dt_ns);

  /* Realtime context, called by the arm's own thread. */
  tm_status (*read_arm)(tm_backend* backend, uint32_t arm, tm_arm_state* out);
  tm_status (*write_arm)(tm_backend* backend, uint32_t arm, const tm_arm_command* command);
  tm_status (*read_ft)(tm_backend* backend, uint32_t arm, tm_ft_sample* out);
  tm_status (*read_hand)(tm_backend* backend, uint32_t arm, tm_hand_state* out);
  tm_status (*write_hand)(tm_backend* backend, uint32_t arm, const tm_hand_command* command);
  tm_status (*read_glove)(tm_backend* backend, uint32_t arm, tm_glove_state* out);
  tm_status (*write_glove)(tm_backend* backend, uint32_t arm, const tm_glove_command* command);
  /* Optional (NULL): simulation ground truth. Realtime context. */
  tm_status (*read_probe)(tm_backend* backend, uint32_t arm, tm_sim_probe* out);
  /* ---- ABI 1.1 ---- */
  /* Optional (NULL): the tracker of operator arm `arm` (TM_SLOT_TRACKER). Realtime context. */
  tm_status (*read_tracker)(tm_backend* backend, uint32_t arm, tm_tracker_state* out);
  /* ---- ABI 1.2 ---- */
  /* Optional (NULL: nothing to check): validates the options of `config` (its arms may be
   * absent: arm_count 0) without creating anything, for `telemand --check-config` and a hot
   * reload that changes them. Returns 0 when they are valid, else nonzero with a NUL-terminated
   * message in err ("FILE:LINE:COL: backend.options.KEY: expected ..., found ..." when the
   * options' source is given). Non-realtime. */
  int (*check_options)(const tm_backend_config* config, char* err, size_t err_len);
} tm_backend_api;

/* Size of the ABI 1.0 function table (everything before read_tracker): the smallest table the
 * host accepts. */
#define TM_BACKEND_API_SIZE_1_0 (offsetof(tm_backend_api, read_tracker))
/* Size of the ABI 1.1 function table (everything before check_options). */
#define TM_BACKEND_API_SIZE_1_1 (offsetof(tm_backend_api, check_options))

typedef const tm_backend_api* (*tm_backend_entry_fn)(void);
#define TM_BACKEND_ENTRY_SYMBOL "telemand_backend_entry"
/* NOLINTEND(readability-identifier-naming) */

#ifdef __cplusplus
}
#endif

#endif /* TELEMAND_PLUGINS_BACKEND_ABI_H */
