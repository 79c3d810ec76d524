/* telemand hardware backend ABI 2.1 (C, so a backend can be built with any compiler).
 * How to write a backend: docs/backends.md. This header is installed (make install) as
 * <prefix>/include/telemand/plugins/backend_abi.h; find_package(telemand) gives the interface
 * target telemand::backend_abi, pkg-config the package telemand-backend.
 *
 * A backend is a shared object exporting
 *     const tm_backend_api* telemand_backend_entry(void);
 * The host dlopen()s it, calls the entry point and refuses the plugin unless
 * api->abi_version == TM_BACKEND_ABI_VERSION (the major version: an incompatible change; the
 * message names both versions) and api->struct_size >= TM_BACKEND_API_SIZE_2_0.
 *
 * Minor versions add functions at the end of tm_backend_api only; a backend built against an
 * older minor version has a smaller struct_size, and the host treats every function beyond it as
 * NULL (absent). tm_backend_config grows the same way (fields appended; a backend reads a field
 * only when config->struct_size covers it). History:
 *   1.0  arm, F/T sensor, hand, glove, probe.          1.1  tracker.
 *   1.2  check_options, the scenario as data, the options' source text.
 *   2.0  one backend INSTANCE per configuration entry (backends.<name>), serving the slots the
 *        configuration assigns it (tm_arm_desc.slots); the lifecycle (check_options = validate,
 *        create = configure, activate, deactivate, recover, destroy = cleanup); device_info;
 *        fault_reason (why a slot faulted, realtime-safe); set_load (the end-effector load for the
 *        arm's own gravity compensation, libfranka's setLoad); F_ext_root/tau_ext sign defined;
 *        device_fault scenario events. ABI 1.x plugins are refused.
 *   2.1  device-clocked cycles: clocks_cycle, wait_arm (the cycle's one permitted blocking call),
 *        clock_stats (the exchange's counters, the device's command success rate).
 *
 * Lifecycle of an instance (host calls, in order):
 *   check_options   (optional) validate options, nothing created   [setup thread]
 *   create          configure: parse options, open devices, allocate [setup thread]
 *   activate        (optional) start streams / enable the arms; after it the realtime calls
 *                   begin                                             [setup thread]
 *   ... realtime calls from the arm threads, step() from the simulation thread ...
 *   recover         (optional) clear a device fault, while that arm's thread keeps running its
 *                   fault cycle                                       [host control thread]
 *   deactivate      (optional) after the last realtime call: devices to their passive state
 *                                                                     [setup thread]
 *   destroy         cleanup: close and free                           [setup thread]
 *
 * Threading: step() is called either by the lockstep clock (between arm cycles, same thread) or
 * by the host's simulation thread at 1 kHz (realtime clock). The per-device read/write functions,
 * set_load and fault_reason are called by the arm thread that owns the device, concurrently with
 * step(), with other arms' calls and with recover() of another (or the same, faulted) arm; a
 * backend must make them lock-free, allocation-free and free of system calls other than the
 * clock ("realtime context" below). Errors from realtime calls are return codes, never exceptions
 * (a C++ backend must not let one escape). A crash inside a plugin ends the daemon process (an
 * in-process plugin cannot be isolated from it); systemd restarts the service.
 *
 * Frames: "root" is the arm's root_link (the side's common frame); "hand" the palm-centre frame
 * at tip_link + hand offset; "ft" the F/T sensor frame ft_link. Units: SI (m, rad, N, Nm, s, kg),
 * time in ns of the host clock passed in step()/create (lockstep time or CLOCK_MONOTONIC).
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

#define TM_BACKEND_ABI_VERSION 2u       /* major */
#define TM_BACKEND_ABI_VERSION_MINOR 1u /* functions up to clock_stats */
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
#define TM_SLOT_COUNT 5
/* Bit of a slot in tm_arm_desc.slots. */
#define TM_SLOT_BIT(kind) (1u << (unsigned)(kind))
#define TM_SLOT_ALL 0x1Fu

/* The end-effector load (ABI 2.0): everything the arm carries beyond its F/T sensor's measuring
 * point (ft_link; tip_link when the arm has no sensor): the sensor's tool side, the hand, a held
 * payload. The arm device compensates gravity for its own links up to ft_link with its model and
 * for the load with these values (libfranka's setLoad: m_load, F_x_Cload, load_inertia). */
typedef struct tm_load {
  double mass_kg;
  double com_ft_m[3];      /* centre of mass in the ft_link frame */
  double inertia_kg_m2[9]; /* about the centre of mass, ft_link axes, row-major */
} tm_load;

/* Per-device information (ABI 2.0), shown by `telemandctl status`. NUL-terminated strings, ""
 * when unknown. */
#define TM_DEVICE_TEXT 32
typedef struct tm_device_info {
  char vendor[TM_DEVICE_TEXT]; /* "Franka Robotics", "ATI / OnRobot", "telemand" */
  char model[TM_DEVICE_TEXT];  /* "Panda", "HEX-E (RDT)", "sim_ode" */
  char serial[TM_DEVICE_TEXT];
  char firmware[TM_DEVICE_TEXT];
} tm_device_info;

/* Longest text fault_reason() writes, NUL included. */
#define TM_FAULT_REASON_MAX 96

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
  /* ---- ABI 2.0 ---- */
  /* The slots of this arm the configuration assigns to THIS instance (TM_SLOT_BIT of each). 0: the
   * arm is listed for its description only (every instance sees every arm at the same index, so
   * `arm` indices mean the same in every instance). A slot assigned by default (the instance is
   * the arm's default backend) exists when has_device() says so; a slot the configuration names
   * explicitly (required_slots) must exist, or the host refuses to start. */
  uint32_t slots;
  uint32_t required_slots;
  uint32_t reserved0;
  /* The end-effector load the host knows at start (from the URDF below ft_link, or the
   * configuration's calibration); later changes arrive through set_load(). */
  tm_load load;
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

/* Fault kinds of a device_fault scenario event (ABI 2.0), played by the fault_inject backend. */
typedef enum tm_fault_kind {
  TM_FAULT_KIND_FAULT = 0,      /* the slot's calls return TM_FAULT */
  TM_FAULT_KIND_DEGRADED = 1,   /* ... TM_DEGRADED */
  TM_FAULT_KIND_NAN = 2,        /* a value is NaN */
  TM_FAULT_KIND_STALE = 3,      /* the reading stops changing (stamp, seq) */
  TM_FAULT_KIND_STALL = 4,      /* the call blocks (wall clock) for the event's duration */
  TM_FAULT_KIND_WRONG_SIZE = 5, /* n_joints / n_channels off by one */
  TM_FAULT_KIND_SLOW = 6,       /* every call takes `value` ms (wall clock) */
} tm_fault_kind;

typedef struct tm_scenario_event {
  uint32_t type;  /* 0: link_drop, 1: feedback_drop, 2: device_fault (ABI 2.0) */
  uint32_t sides; /* bit 0: left, bit 1: right (link events) */
  double start_s;
  double duration_s;
  /* ---- ABI 2.0, device_fault only (else arm NULL) ---- */
  const char* arm; /* the arm's name */
  uint32_t slot;   /* tm_slot_kind */
  uint32_t fault;  /* tm_fault_kind */
  double value;    /* TM_FAULT_KIND_SLOW: ms per call; else 0 */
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
  const char* options_key_path; /* "backends.<instance>.options" (or "backend.options") */
  /* ---- ABI 2.0 ---- */
  /* The instance's name in the configuration (backends.<name>; "backend" for the one-backend
   * form), for the backend's messages. */
  const char* instance_name;
} tm_backend_config;

/* Size of the ABI 2.0 configuration. */
#define TM_BACKEND_CONFIG_SIZE_2_0 (offsetof(tm_backend_config, instance_name) + sizeof(const char*))

typedef struct tm_arm_state {
  uint64_t stamp_ns;
  uint32_t n_joints;
  uint32_t reserved0;
  double q_rad[TM_MAX_JOINTS];
  double dq_rad_s[TM_MAX_JOINTS];
  double tau_measured_Nm[TM_MAX_JOINTS]; /* link-side joint torque sensors */
  /* External torque and wrench: what the ENVIRONMENT applies TO THE ARM (ABI 2.0 defines the
   * sign once). tau_ext_Nm = J^T F_ext_root, J the hand-frame Jacobian in the root frame.
   * F_ext_root = [force (N); moment (Nm) about the hand frame origin], root frame axes.
   *   A weight hanging from the hand:        F_ext_root[2] < 0 (gravity pulls the hand down).
   *   The hand pressed down onto a table:    F_ext_root[2] > 0 (the table pushes the hand up).
   * libfranka's tau_ext_hat_filtered and O_F_ext_hat_K are the opposite: what the robot applies
   * to its environment (pulling the gripper down gives a negative force along the pull,
   * frankarobotics/libfranka#26). A Franka backend NEGATES both, and moves O_F_ext_hat_K from the
   * stiffness frame K to the hand frame origin and from the base frame O to the root frame.
   * `telemand-backend-check sign` (docs/backends.md) checks a backend against this. */
  double tau_ext_Nm[TM_MAX_JOINTS];
  double F_ext_root[6];
} tm_arm_state;

/* Joint torque command, gravity excluded: the backend adds gravity compensation for the arm and
 * the end-effector load of the last set_load() (tm_arm_desc.load before it) itself, as Franka's
 * FCI does with setLoad's load. */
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
  /* ---- ABI 2.0 ---- */
  double F_sensor_true_ft[6]; /* the sensor's true raw reading: what a perfect sensor at ft_link
                                 reads (external wrench on the tool side plus the tool's weight and
                                 inertia; no bias, noise or filter), ft_link frame, moment about
                                 the ft_link origin. Feeds an F/T sensor emulator. */
} tm_sim_probe;

/* Counters of a device-clocked arm's exchange (ABI 2.1), as Franka's FCI counts them: the device
 * sends its state every period by its own clock and takes a command only when it arrives before
 * its next tick; a late or lost command is dropped and the last torque reused (a miss); after a
 * configured number of consecutive misses the device stops until recover(). "device_*" are the
 * device's own counts (reported back to the host), the others the host side's. All counts since
 * create(); 0 where unknown. */
typedef struct tm_clock_stats {
  uint64_t states;                  /* states received by the host */
  uint64_t states_lost;             /* gaps in the device's state sequence numbers */
  uint64_t commands;                /* commands sent by the host */
  uint64_t device_ticks;            /* the device's ticks (states sent) */
  uint64_t device_taken;            /* commands the device took in time */
  uint64_t device_missed;           /* ticks without a command in time (last torque reused) */
  uint64_t device_longest_miss_run; /* longest run of consecutive misses */
  uint64_t device_stops;            /* stops after too many consecutive misses */
  double success_rate;              /* device_taken / (device_taken + device_missed), 1 when none */
  double recent_success_rate;       /* the same over the device's last 100 ticks (libfranka's
                                       control_command_success_rate) */
  uint32_t stopped;                 /* 1 while the device is stopped (needs recover()) */
  uint32_t reserved0;
} tm_clock_stats;

typedef struct tm_backend tm_backend; /* opaque */

typedef struct tm_backend_api {
  uint32_t abi_version; /* TM_BACKEND_ABI_VERSION */
  uint32_t struct_size; /* sizeof(tm_backend_api) */
  const char* name;     /* "sim_ode" */
  const char* version;  /* backend's own version string */

  /* Setup (non-realtime): configure. One call per backend instance of the configuration (the
   * same library may be created several times, with different options). create() returns NULL
   * and writes a NUL-terminated message into err on failure. */
  tm_backend* (*create)(const tm_backend_config* config, char* err, size_t err_len);
  void (*destroy)(tm_backend* backend);

  /* Which devices exist for arm index `arm` (order of tm_backend_config.arms), asked by the host
   * only for the slots tm_arm_desc.slots assigns to this instance. Non-realtime. */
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
   * message in err ("FILE:LINE:COL: backends.NAME.options.KEY: expected ..., found ..." when the
   * options' source is given). Non-realtime. */
  int (*check_options)(const tm_backend_config* config, char* err, size_t err_len);
  /* ---- ABI 2.0 ---- */
  /* Optional (NULL: nothing to do): the devices go live (streams started, arms enabled); after
   * it returns 0 the realtime calls begin. Nonzero: the daemon does not start; message in err.
   * Non-realtime, setup thread. */
  int (*activate)(tm_backend* backend, char* err, size_t err_len);
  /* Optional: after the last realtime call (every arm thread has ended): devices to their passive
   * state (streams stopped, brakes engaged). Non-realtime, setup thread. */
  void (*deactivate)(tm_backend* backend);
  /* Optional (NULL: a fault of this backend's devices is cleared by the host's checks alone, when
   * the readings are valid again): clears the fault of the device in slot `kind` of arm `arm`
   * (libfranka's automaticErrorRecovery; a sensor's reconnect). Called by `telemandctl recover`
   * from the host's control thread while that arm's thread keeps running its fault cycle (it
   * keeps calling the slot's realtime functions; they answer TM_FAULT until the device is back,
   * so the backend hands the result over lock-free). May block, for at most the time it needs
   * (the host gives up waiting after devices.recover_timeout_s and reports it). Returns 0 when
   * the device is back; else nonzero with the reason in err. The arm re-engages only when its
   * readings pass the host's checks again (then through the start fade). Non-realtime. */
  int (*recover)(tm_backend* backend, uint32_t arm, tm_slot_kind kind, char* err, size_t err_len);
  /* Optional: vendor, model, serial and firmware of the device in slot `kind` of arm `arm`.
   * Returns 0 when it filled *out. Non-realtime, after create. */
  int (*device_info)(tm_backend* backend, uint32_t arm, tm_slot_kind kind, tm_device_info* out);
  /* Optional: why the slot's last call answered TM_FAULT or TM_DEGRADED, e.g. "status 0x00010000
   * (sensor saturated)" or "no datagram for 212 ms". Writes a NUL-terminated text of at most cap
   * bytes (cap <= TM_FAULT_REASON_MAX) into buf and returns its length (0: no reason known).
   * Realtime context, the arm's thread, right after that call: copy from a buffer the backend
   * filled when it noticed; no formatting that allocates. */
  size_t (*fault_reason)(tm_backend* backend, uint32_t arm, tm_slot_kind kind, char* buf, size_t cap);
  /* Optional (NULL: the backend keeps compensating tm_arm_desc.load): the end-effector load for
   * the arm's own gravity compensation from the next write_arm on (a F/T calibration's estimate).
   * Realtime context, the arm's thread, between its read and write calls; a backend whose
   * device needs a blocking call for it (libfranka's setLoad) hands it to a thread of its own.
   * Returns TM_OK when taken; TM_FAULT: refused (the host reports it and keeps the old load). */
  tm_status (*set_load)(tm_backend* backend, uint32_t arm, const tm_load* load);
  /* ---- ABI 2.1 ---- */
  /* Optional (NULL: the host's timer clocks every arm): nonzero when the arm device of arm `arm`
   * sets the beat of that arm's cycle: it delivers a new state every period by its own clock and
   * wants the reply before its next tick (Franka's FCI). The host then runs that arm's cycle on
   * wait_arm() instead of its timer; its timer becomes the watchdog (devices.clock_watchdog_ms).
   * Non-realtime, after create. */
  int (*clocks_cycle)(tm_backend* backend, uint32_t arm);
  /* Required when clocks_cycle() answers nonzero: waits until the arm device's next state has
   * arrived (read_arm then returns it) or the host clock (CLOCK_MONOTONIC) reaches deadline_ns.
   * TM_OK: a new state is there, *ready_ns = the host-clock time it became available (the
   * datagram's arrival as best known; the device's tick when the device shares the host's clock),
   * which is the reference of the cycle's deadline (reply by *ready_ns + period). TM_DEGRADED: the
   * deadline passed without a new state. TM_FAULT: the device is in a fault (stopped); the host
   * runs its fault cycle by its timer.
   * The arm thread calls it before each cycle, outside the cycle's realtime section: it is the
   * cycle's one permitted blocking call besides the clock (one bounded wait: poll/recv/futex with
   * the deadline as timeout). No allocation, no lock held by another thread, no other system call.
   * Returns early (TM_DEGRADED) when the deadline is already past. */
  tm_status (*wait_arm)(tm_backend* backend, uint32_t arm, uint64_t deadline_ns, uint64_t* ready_ns);
  /* Optional: the exchange's counters of a device-clocked arm; returns 0 when it filled *out.
   * Non-realtime (the host's control thread, concurrently with the arm thread: read what the arm
   * thread counts, lock-free). */
  int (*clock_stats)(tm_backend* backend, uint32_t arm, tm_clock_stats* out);
} tm_backend_api;

/* Size of the ABI 2.0 function table: the smallest table the host accepts (a 2.0 table's
 * functions of 2.1 are NULL). */
#define TM_BACKEND_API_SIZE_2_0 (offsetof(tm_backend_api, set_load) + sizeof(void*))
/* Size of the ABI 2.1 function table. */
#define TM_BACKEND_API_SIZE_2_1 (offsetof(tm_backend_api, clock_stats) + sizeof(void*))

typedef const tm_backend_api* (*tm_backend_entry_fn)(void);
#define TM_BACKEND_ENTRY_SYMBOL "telemand_backend_entry"
/* NOLINTEND(readability-identifier-naming) */

#ifdef __cplusplus
}
#endif

#endif /* TELEMAND_PLUGINS_BACKEND_ABI_H */
