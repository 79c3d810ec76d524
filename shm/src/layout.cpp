// Field tables of every shm structure and the fingerprints derived from them.
// Keep each table in the declaration order of its struct (records.hpp, segment.hpp): the
// static_asserts below fail when a field is added, removed, resized or moved without updating
// the table, so a layout change always changes the fingerprint (and docs/shm.md, whose tables
// are compared with these by tests/shm/test_layout_doc.cpp).
#include "telemand/shm/layout.hpp"

#include <array>
#include <cstddef>

#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::shm {
namespace {

constexpr std::uint32_t elem_size_c(ElemType type) {
  switch (type) {
    case ElemType::kU8:
    case ElemType::kChar:
      return 1;
    case ElemType::kU32:
    case ElemType::kI32:
      return 4;
    case ElemType::kU64:
    case ElemType::kI64:
    case ElemType::kF64:
      return 8;
    case ElemType::kStruct:
      return 0;
  }
  return 0;
}

constexpr const char* elem_name_c(ElemType type) {
  switch (type) {
    case ElemType::kU8:
      return "u8";
    case ElemType::kChar:
      return "char";
    case ElemType::kU32:
      return "u32";
    case ElemType::kI32:
      return "i32";
    case ElemType::kU64:
      return "u64";
    case ElemType::kI64:
      return "i64";
    case ElemType::kF64:
      return "f64";
    case ElemType::kStruct:
      return "";
  }
  return "";
}

// True when `type` is the element type name followed by array dimensions whose product is `count`.
constexpr bool type_string_matches(const char* type, const char* base, std::uint32_t count) {
  std::size_t i = 0;
  for (; base[i] != '\0'; ++i) {
    if (type[i] != base[i]) return false;
  }
  std::uint64_t product = 1;
  while (type[i] == '[') {
    ++i;
    std::uint64_t dim = 0;
    if (type[i] < '0' || type[i] > '9') return false;
    while (type[i] >= '0' && type[i] <= '9') dim = dim * 10 + static_cast<std::uint64_t>(type[i++] - '0');
    if (type[i++] != ']') return false;
    product *= dim;
  }
  return type[i] == '\0' && product == count;
}

// The fields must tile [0, size) exactly: no gap (a forgotten field or undeclared padding),
// no overlap, sizes consistent with the type strings.
template <std::size_t N>
constexpr bool tiles(const std::array<FieldInfo, N>& fields, std::size_t size) {
  std::size_t at = 0;
  for (const FieldInfo& f : fields) {
    if (f.offset != at) return false;
    if (f.elem == ElemType::kStruct) {
      if (f.nested == nullptr || f.size != f.nested->size * f.count) return false;
      if (!type_string_matches(f.type, f.nested->name, f.count)) return false;
    } else {
      if (f.nested != nullptr || f.size != elem_size_c(f.elem) * f.count) return false;
      if (!type_string_matches(f.type, elem_name_c(f.elem), f.count)) return false;
    }
    at += f.size;
  }
  return at == size;
}

#define TELEMAND_FIELD(S, member, type_string, elem)                                                          \
  FieldInfo {                                                                                                 \
    #member, static_cast<std::uint32_t>(offsetof(S, member)), sizeof(S::member), type_string, ElemType::elem, \
        static_cast<std::uint32_t>(sizeof(S::member) / elem_size_c(ElemType::elem))                           \
  }
#define TELEMAND_STRUCT_FIELD(S, member, type_string, layout)                                                    \
  FieldInfo {                                                                                                    \
    #member, static_cast<std::uint32_t>(offsetof(S, member)), sizeof(S::member), type_string, ElemType::kStruct, \
        static_cast<std::uint32_t>(sizeof(S::member) / (layout).size), &(layout)                                 \
  }
#define TELEMAND_PAD(name, offset, bytes, type_string)     \
  FieldInfo {                                              \
    name, offset, bytes, type_string, ElemType::kU8, bytes \
  }

// ---- records.hpp --------------------------------------------------------------------------

constexpr std::array kTeleopCommandFields = {
    TELEMAND_FIELD(TeleopCommand, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(TeleopCommand, seq, "u64", kU64),
    TELEMAND_FIELD(TeleopCommand, flags, "u32", kU32),
    TELEMAND_FIELD(TeleopCommand, reserved0, "u32", kU32),
    TELEMAND_FIELD(TeleopCommand, p_common_hand, "f64[3]", kF64),
    TELEMAND_FIELD(TeleopCommand, quat_common_hand, "f64[4]", kF64),
    TELEMAND_FIELD(TeleopCommand, V_common_hand, "f64[6]", kF64),
    TELEMAND_FIELD(TeleopCommand, glove_q_rad, "f64[20]", kF64),
    TELEMAND_FIELD(TeleopCommand, energy_in_J, "f64[2]", kF64),
    TELEMAND_FIELD(TeleopCommand, energy_out_J, "f64[2]", kF64),
};
static_assert(tiles(kTeleopCommandFields, sizeof(TeleopCommand)), "TeleopCommand field table out of date");

constexpr std::array kAvatarFeedbackFields = {
    TELEMAND_FIELD(AvatarFeedback, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(AvatarFeedback, seq, "u64", kU64),
    TELEMAND_FIELD(AvatarFeedback, state, "u32", kU32),
    TELEMAND_FIELD(AvatarFeedback, n_joints, "u32", kU32),
    TELEMAND_FIELD(AvatarFeedback, F_hand, "f64[6]", kF64),
    TELEMAND_FIELD(AvatarFeedback, F_ext_hand, "f64[6]", kF64),
    TELEMAND_FIELD(AvatarFeedback, q_avatar_rad, "f64[8]", kF64),
    TELEMAND_FIELD(AvatarFeedback, finger_current_mA, "f64[12]", kF64),
    TELEMAND_FIELD(AvatarFeedback, n_hand_channels, "u32", kU32),
    TELEMAND_FIELD(AvatarFeedback, stop_reason, "u32", kU32),
    TELEMAND_FIELD(AvatarFeedback, energy_in_J, "f64[2]", kF64),
    TELEMAND_FIELD(AvatarFeedback, energy_out_J, "f64[2]", kF64),
};
static_assert(tiles(kAvatarFeedbackFields, sizeof(AvatarFeedback)), "AvatarFeedback field table out of date");

constexpr std::array kArmSampleFields = {
    TELEMAND_FIELD(ArmSample, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(ArmSample, cycle, "u64", kU64),
    TELEMAND_FIELD(ArmSample, arm, "u32", kU32),
    TELEMAND_FIELD(ArmSample, state, "u32", kU32),
    TELEMAND_FIELD(ArmSample, n_joints, "u32", kU32),
    TELEMAND_FIELD(ArmSample, flags, "u32", kU32),
    TELEMAND_FIELD(ArmSample, q_rad, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, dq_rad_s, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, tau_Nm, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, tau_terms_Nm, "f64[8][8]", kF64),
    TELEMAND_FIELD(ArmSample, alpha, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, beta, "f64", kF64),
    TELEMAND_FIELD(ArmSample, d_pos_rad, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, d_vel_rad_s, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, p_common_hand, "f64[3]", kF64),
    TELEMAND_FIELD(ArmSample, quat_common_hand, "f64[4]", kF64),
    TELEMAND_FIELD(ArmSample, p_common_goal, "f64[3]", kF64),
    TELEMAND_FIELD(ArmSample, quat_common_goal, "f64[4]", kF64),
    TELEMAND_FIELD(ArmSample, F_hand, "f64[6]", kF64),
    TELEMAND_FIELD(ArmSample, F_feedback_hand, "f64[6]", kF64),
    TELEMAND_FIELD(ArmSample, q_model_rad, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, dq_model_rad_s, "f64[8]", kF64),
    TELEMAND_FIELD(ArmSample, F_diff_hand, "f64[3]", kF64),
    TELEMAND_FIELD(ArmSample, observer_amplitude, "f64[3]", kF64),
    TELEMAND_FIELD(ArmSample, observer_v, "f64", kF64),
    TELEMAND_FIELD(ArmSample, ik_iterations, "u32", kU32),
    TELEMAND_FIELD(ArmSample, ik_status, "u32", kU32),
    TELEMAND_FIELD(ArmSample, stop_reason, "u32", kU32),
    TELEMAND_FIELD(ArmSample, reserved1, "u32", kU32),
    TELEMAND_FIELD(ArmSample, wake_latency_ns, "u64", kU64),
    TELEMAND_FIELD(ArmSample, compute_ns, "u64", kU64),
    TELEMAND_FIELD(ArmSample, overruns, "u64", kU64),
    TELEMAND_FIELD(ArmSample, reserved0, "u64", kU64),
    TELEMAND_FIELD(ArmSample, push_budget_scale, "f64", kF64),
    TELEMAND_FIELD(ArmSample, feedforward_gate, "f64", kF64),
    TELEMAND_FIELD(ArmSample, energy_in_J, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, energy_out_J, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, energy_remote_in_J, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, energy_remote_out_J, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, energy_observed_J, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, energy_dissipated_J, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, passivity_damping, "f64[2]", kF64),
    TELEMAND_FIELD(ArmSample, drift, "f64[2]", kF64),
};
static_assert(tiles(kArmSampleFields, sizeof(ArmSample)), "ArmSample field table out of date");

constexpr std::array kSimProbeFields = {
    TELEMAND_FIELD(SimProbe, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(SimProbe, arm, "u32", kU32),
    TELEMAND_FIELD(SimProbe, reserved0, "u32", kU32),
    TELEMAND_FIELD(SimProbe, F_human_common, "f64[6]", kF64),
    TELEMAND_FIELD(SimProbe, p_common_target, "f64[3]", kF64),
    TELEMAND_FIELD(SimProbe, quat_common_target, "f64[4]", kF64),
    TELEMAND_FIELD(SimProbe, F_contact_common, "f64[6]", kF64),
    TELEMAND_FIELD(SimProbe, F_sensor_true_hand, "f64[6]", kF64),
    TELEMAND_FIELD(SimProbe, F_sensor_true_ft, "f64[6]", kF64),
};
static_assert(tiles(kSimProbeFields, sizeof(SimProbe)), "SimProbe field table out of date");

constexpr std::array kArmThreadStatusFields = {
    TELEMAND_FIELD(ArmThreadStatus, state, "u32", kU32),
    TELEMAND_FIELD(ArmThreadStatus, sched_fifo, "u32", kU32),
    TELEMAND_FIELD(ArmThreadStatus, priority, "i32", kI32),
    TELEMAND_FIELD(ArmThreadStatus, cpu, "i32", kI32),
    TELEMAND_FIELD(ArmThreadStatus, cycles, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, overruns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, wake_p50_ns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, wake_p99_ns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, wake_max_ns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, compute_p50_ns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, compute_p99_ns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, compute_max_ns, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, deadline_misses, "u64", kU64),
    TELEMAND_FIELD(ArmThreadStatus, stage_p50_ns, "u64[5]", kU64),
    TELEMAND_FIELD(ArmThreadStatus, stage_p99_ns, "u64[5]", kU64),
    TELEMAND_FIELD(ArmThreadStatus, stage_max_ns, "u64[5]", kU64),
};
static_assert(tiles(kArmThreadStatusFields, sizeof(ArmThreadStatus)), "ArmThreadStatus field table out of date");
constexpr RecordLayout kArmThreadStatusLayout = {"ArmThreadStatus", sizeof(ArmThreadStatus), kArmThreadStatusFields};

constexpr std::array kDaemonStatusFields = {
    TELEMAND_FIELD(DaemonStatus, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(DaemonStatus, clock_mode, "u32", kU32),
    TELEMAND_FIELD(DaemonStatus, role, "u32", kU32),
    TELEMAND_FIELD(DaemonStatus, sim_time_ns, "u64", kU64),
    TELEMAND_FIELD(DaemonStatus, wall_time_ns, "u64", kU64),
    TELEMAND_FIELD(DaemonStatus, real_time_factor, "f64", kF64),
    TELEMAND_FIELD(DaemonStatus, arm_mask, "u32", kU32),
    TELEMAND_FIELD(DaemonStatus, reserved0, "u32", kU32),
    TELEMAND_STRUCT_FIELD(DaemonStatus, arms, "ArmThreadStatus[4]", kArmThreadStatusLayout),
    TELEMAND_FIELD(DaemonStatus, config_path, "char[128]", kChar),
    TELEMAND_FIELD(DaemonStatus, scenario, "char[64]", kChar),
};
static_assert(tiles(kDaemonStatusFields, sizeof(DaemonStatus)), "DaemonStatus field table out of date");

constexpr std::array kEventFields = {
    TELEMAND_FIELD(Event, stamp_ns, "u64", kU64),   TELEMAND_FIELD(Event, arm, "u32", kU32),
    TELEMAND_FIELD(Event, severity, "u32", kU32),   TELEMAND_FIELD(Event, code, "u32", kU32),
    TELEMAND_FIELD(Event, from_state, "u32", kU32), TELEMAND_FIELD(Event, to_state, "u32", kU32),
    TELEMAND_FIELD(Event, reserved0, "u32", kU32),  TELEMAND_FIELD(Event, text, "char[96]", kChar),
};
static_assert(tiles(kEventFields, sizeof(Event)), "Event field table out of date");

constexpr std::array kRequestFields = {
    TELEMAND_FIELD(Request, stamp_ns, "u64", kU64),   TELEMAND_FIELD(Request, id, "u64", kU64),
    TELEMAND_FIELD(Request, type, "u32", kU32),       TELEMAND_FIELD(Request, arm, "u32", kU32),
    TELEMAND_FIELD(Request, sender_pid, "u32", kU32), TELEMAND_FIELD(Request, reserved0, "u32", kU32),
    TELEMAND_FIELD(Request, arg, "char[96]", kChar),
};
static_assert(tiles(kRequestFields, sizeof(Request)), "Request field table out of date");

constexpr std::array kLinkRxFiguresFields = {
    TELEMAND_FIELD(LinkRxFigures, received, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, lost, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, out_of_order, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, duplicates, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, stale, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, foreign, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, invalid, "u64", kU64),
    TELEMAND_FIELD(LinkRxFigures, latency_mean_ms, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, latency_p50_ms, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, latency_p99_ms, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, latency_max_ms, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, jitter_ms, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, loss_ratio, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, age_ms, "f64", kF64),
    TELEMAND_FIELD(LinkRxFigures, window_samples, "u64", kU64),
};
static_assert(tiles(kLinkRxFiguresFields, sizeof(LinkRxFigures)), "LinkRxFigures field table out of date");
constexpr RecordLayout kLinkRxFiguresLayout = {"LinkRxFigures", sizeof(LinkRxFigures), kLinkRxFiguresFields};

constexpr std::array kLinkQualityFields = {
    TELEMAND_FIELD(LinkQuality, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, role, "u32", kU32),
    TELEMAND_FIELD(LinkQuality, state, "u32", kU32),
    TELEMAND_FIELD(LinkQuality, flags, "u32", kU32),
    TELEMAND_FIELD(LinkQuality, peer_alive, "u32", kU32),
    TELEMAND_FIELD(LinkQuality, session, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, peer_session, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, clock_offset_ns, "i64", kI64),
    TELEMAND_FIELD(LinkQuality, status_rtt_ns, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, cmd_rtt_ms, "f64", kF64),
    TELEMAND_FIELD(LinkQuality, round_trip_ms, "f64", kF64),
    TELEMAND_FIELD(LinkQuality, ff_gain, "f64[2]", kF64),
    TELEMAND_FIELD(LinkQuality, peer_rx_latency_ms, "f64", kF64),
    TELEMAND_FIELD(LinkQuality, peer_rx_jitter_ms, "f64", kF64),
    TELEMAND_FIELD(LinkQuality, peer_rx_loss_ratio, "f64", kF64),
    TELEMAND_FIELD(LinkQuality, tx, "u64[2]", kU64),
    TELEMAND_FIELD(LinkQuality, link_downs, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, deadline_missed, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, liveliness_lost, "u64", kU64),
    TELEMAND_FIELD(LinkQuality, last_down_ns, "u64", kU64),
    TELEMAND_STRUCT_FIELD(LinkQuality, rx, "LinkRxFigures[2]", kLinkRxFiguresLayout),
};
static_assert(tiles(kLinkQualityFields, sizeof(LinkQuality)), "LinkQuality field table out of date");

constexpr std::array kDeviceRecordFields = {
    TELEMAND_FIELD(DeviceRecord, arm, "u32", kU32),
    TELEMAND_FIELD(DeviceRecord, slot, "u32", kU32),
    TELEMAND_FIELD(DeviceRecord, present, "u32", kU32),
    TELEMAND_FIELD(DeviceRecord, condition, "u32", kU32),
    TELEMAND_FIELD(DeviceRecord, instance, "char[32]", kChar),
    TELEMAND_FIELD(DeviceRecord, plugin, "char[32]", kChar),
    TELEMAND_FIELD(DeviceRecord, vendor, "char[32]", kChar),
    TELEMAND_FIELD(DeviceRecord, model, "char[32]", kChar),
    TELEMAND_FIELD(DeviceRecord, serial, "char[32]", kChar),
    TELEMAND_FIELD(DeviceRecord, firmware, "char[32]", kChar),
    TELEMAND_FIELD(DeviceRecord, faults, "u64", kU64),
    TELEMAND_FIELD(DeviceRecord, degraded_cycles, "u64", kU64),
};
static_assert(tiles(kDeviceRecordFields, sizeof(DeviceRecord)), "DeviceRecord field table out of date");
constexpr RecordLayout kDeviceRecordLayout = {"DeviceRecord", sizeof(DeviceRecord), kDeviceRecordFields};

constexpr std::array kDeviceTableFields = {
    TELEMAND_FIELD(DeviceTable, stamp_ns, "u64", kU64),
    TELEMAND_FIELD(DeviceTable, count, "u32", kU32),
    TELEMAND_FIELD(DeviceTable, reserved0, "u32", kU32),
    TELEMAND_STRUCT_FIELD(DeviceTable, devices, "DeviceRecord[20]", kDeviceRecordLayout),
};
static_assert(tiles(kDeviceTableFields, sizeof(DeviceTable)), "DeviceTable field table out of date");

// ---- segment.hpp (control structures; atomics are plain u64/u32 in memory) ------------------

constexpr std::array kSegmentHeaderFields = {
    TELEMAND_FIELD(SegmentHeader, magic, "char[8]", kChar),
    TELEMAND_FIELD(SegmentHeader, layout_version, "u32", kU32),
    TELEMAND_FIELD(SegmentHeader, header_size, "u32", kU32),
    TELEMAND_FIELD(SegmentHeader, layout_fingerprint, "u64", kU64),
    TELEMAND_FIELD(SegmentHeader, total_size, "u64", kU64),
    TELEMAND_FIELD(SegmentHeader, owner_pid, "i32", kI32),
    TELEMAND_FIELD(SegmentHeader, ring_count, "u32", kU32),
    TELEMAND_FIELD(SegmentHeader, directory_offset, "u64", kU64),
    TELEMAND_FIELD(SegmentHeader, start_realtime_ns, "u64", kU64),
    TELEMAND_FIELD(SegmentHeader, instance, "char[64]", kChar),
    TELEMAND_PAD("_pad120", 120, 8, "u8[8]"),
    TELEMAND_FIELD(SegmentHeader, heartbeat_ns, "u64", kU64),
    TELEMAND_FIELD(SegmentHeader, state, "u32", kU32),
    TELEMAND_FIELD(SegmentHeader, reserved0, "u32", kU32),
    TELEMAND_PAD("_pad144", 144, 48, "u8[48]"),
};
static_assert(tiles(kSegmentHeaderFields, sizeof(SegmentHeader)), "SegmentHeader field table out of date");

constexpr std::array kRingDirectoryEntryFields = {
    TELEMAND_FIELD(RingDirectoryEntry, name, "char[32]", kChar),
    TELEMAND_FIELD(RingDirectoryEntry, offset, "u64", kU64),
    TELEMAND_FIELD(RingDirectoryEntry, type_fingerprint, "u64", kU64),
    TELEMAND_FIELD(RingDirectoryEntry, record_size, "u32", kU32),
    TELEMAND_FIELD(RingDirectoryEntry, capacity, "u32", kU32),
    TELEMAND_FIELD(RingDirectoryEntry, slot_stride, "u32", kU32),
    TELEMAND_FIELD(RingDirectoryEntry, flags, "u32", kU32),
};
static_assert(tiles(kRingDirectoryEntryFields, sizeof(RingDirectoryEntry)),
              "RingDirectoryEntry field table out of date");

constexpr std::array kRingHeaderFields = {
    TELEMAND_FIELD(RingHeader, record_size, "u32", kU32),      TELEMAND_FIELD(RingHeader, capacity, "u32", kU32),
    TELEMAND_FIELD(RingHeader, slot_stride, "u32", kU32),      TELEMAND_FIELD(RingHeader, flags, "u32", kU32),
    TELEMAND_FIELD(RingHeader, type_fingerprint, "u64", kU64), TELEMAND_PAD("_pad24", 24, 40, "u8[40]"),
    TELEMAND_FIELD(RingHeader, write_index, "u64", kU64),      TELEMAND_PAD("_pad72", 72, 56, "u8[56]"),
};
static_assert(tiles(kRingHeaderFields, sizeof(RingHeader)), "RingHeader field table out of date");

#undef TELEMAND_FIELD
#undef TELEMAND_STRUCT_FIELD
#undef TELEMAND_PAD

constexpr std::array<RecordLayout, 12> kRecordLayouts = {{
    {"TeleopCommand", sizeof(TeleopCommand), kTeleopCommandFields},
    {"AvatarFeedback", sizeof(AvatarFeedback), kAvatarFeedbackFields},
    {"ArmSample", sizeof(ArmSample), kArmSampleFields},
    {"SimProbe", sizeof(SimProbe), kSimProbeFields},
    kArmThreadStatusLayout,
    {"DaemonStatus", sizeof(DaemonStatus), kDaemonStatusFields},
    {"Event", sizeof(Event), kEventFields},
    {"Request", sizeof(Request), kRequestFields},
    kLinkRxFiguresLayout,
    {"LinkQuality", sizeof(LinkQuality), kLinkQualityFields},
    kDeviceRecordLayout,
    {"DeviceTable", sizeof(DeviceTable), kDeviceTableFields},
}};

constexpr std::array<RecordLayout, 3> kControlLayouts = {{
    {"SegmentHeader", sizeof(SegmentHeader), kSegmentHeaderFields},
    {"RingDirectoryEntry", sizeof(RingDirectoryEntry), kRingDirectoryEntryFields},
    {"RingHeader", sizeof(RingHeader), kRingHeaderFields},
}};

// Streaming FNV-1a; feeding the pieces of a text gives the hash of the concatenated text.
class Fnv1a {
 public:
  constexpr void add(char c) noexcept {
    state_ ^= static_cast<std::uint8_t>(c);
    state_ *= 0x100000001b3ULL;
  }
  constexpr void add(const char* s) noexcept {
    while (*s != '\0') add(*s++);
  }
  constexpr void add(std::uint64_t v) noexcept {  // decimal, no leading zeros
    char digits[20] = {};
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    while (n > 0) add(digits[--n]);
  }
  constexpr void add_layout(const RecordLayout& layout) noexcept {
    add(layout.name);
    add(' ');
    add(std::uint64_t{layout.size});
    add('\n');
    for (const FieldInfo& f : layout.fields) {
      add(std::uint64_t{f.offset});
      add(' ');
      add(std::uint64_t{f.size});
      add(' ');
      add(f.type);
      add(' ');
      add(f.name);
      add('\n');
    }
  }
  // The layout, then each nested record type once, depth first in order of first use.
  constexpr void add_layout_with_nested(const RecordLayout& layout) noexcept {
    const RecordLayout* seen[8] = {};
    int n_seen = 0;
    add_nested(layout, seen, n_seen);
  }
  constexpr std::uint64_t value() const noexcept { return state_; }

 private:
  constexpr void add_nested(const RecordLayout& layout, const RecordLayout* (&seen)[8], int& n_seen) noexcept {
    for (int i = 0; i < n_seen; ++i) {
      if (seen[i] == &layout) return;
    }
    if (n_seen < 8) seen[n_seen++] = &layout;
    add_layout(layout);
    for (const FieldInfo& f : layout.fields) {
      if (f.nested != nullptr) add_nested(*f.nested, seen, n_seen);
    }
  }
  std::uint64_t state_ = 0xcbf29ce484222325ULL;
};

constexpr std::uint64_t compute_layout_fingerprint() noexcept {
  Fnv1a h;
  h.add("telemand layout ");
  h.add(std::uint64_t{kLayoutVersion});
  h.add('\n');
  for (const RecordLayout& l : kControlLayouts) h.add_layout(l);
  for (const RecordLayout& l : kRecordLayouts) h.add_layout(l);
  return h.value();
}

constexpr std::uint64_t compute_record_fingerprint(std::size_t index) noexcept {
  Fnv1a h;
  h.add_layout_with_nested(kRecordLayouts[index]);
  return h.value();
}

constexpr std::uint64_t kLayoutFingerprintValue = compute_layout_fingerprint();

template <class T>
struct RecordIndex;
template <>
struct RecordIndex<TeleopCommand> : std::integral_constant<std::size_t, 0> {};
template <>
struct RecordIndex<AvatarFeedback> : std::integral_constant<std::size_t, 1> {};
template <>
struct RecordIndex<ArmSample> : std::integral_constant<std::size_t, 2> {};
template <>
struct RecordIndex<SimProbe> : std::integral_constant<std::size_t, 3> {};
template <>
struct RecordIndex<ArmThreadStatus> : std::integral_constant<std::size_t, 4> {};
template <>
struct RecordIndex<DaemonStatus> : std::integral_constant<std::size_t, 5> {};
template <>
struct RecordIndex<Event> : std::integral_constant<std::size_t, 6> {};
template <>
struct RecordIndex<Request> : std::integral_constant<std::size_t, 7> {};
template <>
struct RecordIndex<LinkRxFigures> : std::integral_constant<std::size_t, 8> {};
template <>
struct RecordIndex<LinkQuality> : std::integral_constant<std::size_t, 9> {};
template <>
struct RecordIndex<DeviceRecord> : std::integral_constant<std::size_t, 10> {};
template <>
struct RecordIndex<DeviceTable> : std::integral_constant<std::size_t, 11> {};

}  // namespace

std::span<const RecordLayout> record_layouts() noexcept {
  return kRecordLayouts;
}
std::span<const RecordLayout> control_layouts() noexcept {
  return kControlLayouts;
}

const RecordLayout* find_layout(std::string_view name) noexcept {
  for (const RecordLayout& l : kRecordLayouts) {
    if (name == l.name) return &l;
  }
  for (const RecordLayout& l : kControlLayouts) {
    if (name == l.name) return &l;
  }
  return nullptr;
}

std::string layout_description(const RecordLayout& layout) {
  std::string out = std::string(layout.name) + " " + std::to_string(layout.size) + "\n";
  for (const FieldInfo& f : layout.fields) {
    out += std::to_string(f.offset) + " " + std::to_string(f.size) + " " + f.type + " " + f.name + "\n";
  }
  return out;
}

std::uint64_t fnv1a64(std::string_view bytes) noexcept {
  Fnv1a h;
  for (char c : bytes) h.add(c);
  return h.value();
}

std::uint64_t fingerprint_of(const RecordLayout& layout) noexcept {
  Fnv1a h;
  h.add_layout_with_nested(layout);
  return h.value();
}

std::uint32_t elem_size(ElemType type) noexcept {
  return elem_size_c(type);
}

std::uint64_t layout_fingerprint() noexcept {
  return kLayoutFingerprintValue;
}

template <class T>
std::uint64_t record_fingerprint() noexcept {
  static_assert(kRecordLayouts[RecordIndex<T>::value].size == sizeof(T), "RecordIndex out of date");
  static constexpr std::uint64_t kValue = compute_record_fingerprint(RecordIndex<T>::value);
  return kValue;
}

template std::uint64_t record_fingerprint<TeleopCommand>() noexcept;
template std::uint64_t record_fingerprint<AvatarFeedback>() noexcept;
template std::uint64_t record_fingerprint<ArmSample>() noexcept;
template std::uint64_t record_fingerprint<SimProbe>() noexcept;
template std::uint64_t record_fingerprint<ArmThreadStatus>() noexcept;
template std::uint64_t record_fingerprint<DaemonStatus>() noexcept;
template std::uint64_t record_fingerprint<Event>() noexcept;
template std::uint64_t record_fingerprint<Request>() noexcept;
template std::uint64_t record_fingerprint<LinkRxFigures>() noexcept;
template std::uint64_t record_fingerprint<LinkQuality>() noexcept;
template std::uint64_t record_fingerprint<DeviceRecord>() noexcept;
template std::uint64_t record_fingerprint<DeviceTable>() noexcept;

}  // namespace telemand::shm
