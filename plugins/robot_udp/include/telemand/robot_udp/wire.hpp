// The robot process's UDP wire format, version 1 (docs/robot_udp.md: every field's offset, size,
// type and unit). Shared by telemand-robot (tools/robot) and the robot_udp backend
// (plugins/robot_udp). Little endian, fixed sizes, every field written and read byte by byte (no
// memcpy of a padded struct). Encoding and decoding allocate nothing and make no system call.
#pragma once

#include <cstddef>
#include <cstdint>

#include "telemand/plugins/backend_abi.h"
#include "telemand/shm/realtime.hpp"

namespace telemand::robot_udp {

inline constexpr std::uint32_t kMagic = 0x50524D54u;  // bytes "TMRP" as a little-endian u32
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::uint16_t kDefaultBasePort = 47100;  // arm i on base + i (shm::ArmId order)

enum class MsgType : std::uint16_t {
  kHello = 1,         // host -> robot: where the states go; answered by kHelloReply
  kHelloReply = 2,    // robot -> host
  kState = 3,         // robot -> host, one per arm per tick
  kCommand = 4,       // host -> robot, answers one state
  kRecover = 5,       // host -> robot: clear a stop
  kRecoverReply = 6,  // robot -> host
};

inline constexpr std::size_t kHeaderSize = 24;
inline constexpr std::size_t kHelloPayload = 8;
inline constexpr std::size_t kHelloReplyPayload = 64;
inline constexpr std::size_t kStatePayload = 1288;
inline constexpr std::size_t kCommandPayload = 232;
inline constexpr std::size_t kRecoverPayload = 8;
inline constexpr std::size_t kRecoverReplyPayload = 16;
inline constexpr std::size_t kMaxDatagram = kHeaderSize + kStatePayload;  // the largest message
inline constexpr std::size_t kReasonSize = 96;                            // == TM_FAULT_REASON_MAX
inline constexpr std::size_t kSerialSize = 32;                            // == TM_DEVICE_TEXT

// Presence bits of a STATE (which slots the robot serves for the arm) and of a COMMAND.
inline constexpr std::uint32_t kHasArm = 1u << 0;
inline constexpr std::uint32_t kHasFt = 1u << 1;
inline constexpr std::uint32_t kHasHand = 1u << 2;
inline constexpr std::uint32_t kHasGlove = 1u << 3;
inline constexpr std::uint32_t kHasTracker = 1u << 4;
inline constexpr std::uint32_t kHasProbe = 1u << 5;
inline constexpr std::uint32_t kStatePresenceMask = 0x3Fu;
inline constexpr std::uint32_t kCommandPresenceMask = kHasArm | kHasHand | kHasGlove;
// Index of each slot's status byte in State::status.
inline constexpr std::size_t kStatusArm = 0, kStatusFt = 1, kStatusHand = 2, kStatusGlove = 3, kStatusTracker = 4,
                             kStatusProbe = 5, kStatusCount = 6;

struct Header {
  MsgType type = MsgType::kState;
  std::uint32_t arm = 0;      // the arm's index (shm::ArmId order; also the port offset)
  std::uint64_t session = 0;  // the robot's run id (robot -> host); the host's id (host -> robot)
};

struct Hello {
  std::uint64_t nonce = 0;
};

struct HelloReply {
  std::uint64_t nonce = 0;  // the HELLO's
  std::uint64_t period_ns = 0;
  std::uint32_t max_consecutive_misses = 0;
  std::uint32_t presence = 0;  // kHas* of the slots served
  std::uint32_t n_joints = 0;
  std::uint32_t reserved0 = 0;
  char serial[kSerialSize] = {};
};

struct RobotCounters {
  std::uint64_t ticks = 0;  // states sent for this arm
  std::uint64_t taken = 0;
  std::uint64_t missed = 0;
  std::uint64_t longest_miss_run = 0;
  std::uint64_t stops = 0;
  std::uint64_t late = 0;  // commands that answered a state but came after the next tick
  double success_rate = 1.0;
  double recent_success_rate = 1.0;
};

struct State {
  std::uint64_t seq = 0;
  std::uint64_t tick_ns = 0;  // the robot's tick deadline, robot CLOCK_MONOTONIC
  std::uint64_t send_ns = 0;  // when the datagram was sent, robot CLOCK_MONOTONIC
  RobotCounters counters;
  std::uint32_t stopped = 0;
  std::uint32_t presence = 0;
  std::uint8_t status[kStatusCount] = {};  // tm_status of each slot's read, kStatus* order
  char reason[kReasonSize] = {};           // why stopped (NUL-terminated), else ""
  tm_arm_state arm{};
  tm_ft_sample ft{};
  tm_hand_state hand{};
  tm_glove_state glove{};
  tm_tracker_state tracker{};
  tm_sim_probe probe{};
};

struct Command {
  std::uint64_t seq = 0;       // the seq of the state this command answers
  std::uint64_t send_ns = 0;   // host CLOCK_MONOTONIC when sent (informational)
  std::uint32_t presence = 0;  // kHasArm | kHasHand | kHasGlove
  std::uint32_t n_joints = 0;
  double tau_Nm[TM_MAX_JOINTS] = {};
  std::uint32_t hand_channels = 0;
  double hand_q_rad[TM_MAX_HAND_CHANNELS] = {};
  double glove_brake[TM_FINGERS] = {};
};

struct Recover {
  std::uint64_t request_id = 0;
};

struct RecoverReply {
  std::uint64_t request_id = 0;
  std::uint32_t was_stopped = 0;  // 1: a stop was cleared; 0: the arm was not stopped
};

/// Why a datagram was refused (kOk: accepted).
enum class DecodeError : std::uint8_t {
  kOk = 0,
  kTooShort,  // shorter than the header
  kBadMagic,
  kBadVersion,
  kBadType,
  kSizeMismatch,  // payload size field != the type's size, or != the datagram's length
  kNotFinite,     // a NaN or infinite number
  kBadValue,      // a count or flag out of range (n_joints > 8, presence bit undefined, ...)
};

/// A clear, constant text for an error (no allocation).
const char* describe(DecodeError e) noexcept TELEMAND_NONBLOCKING;

/// Encoders: write the whole datagram (header + payload) into out (cap bytes); return its length,
/// 0 when cap is too small.
std::size_t encode_hello(const Header& h, const Hello& m, std::uint8_t* out,
                         std::size_t cap) noexcept TELEMAND_NONBLOCKING;
std::size_t encode_hello_reply(const Header& h, const HelloReply& m, std::uint8_t* out,
                               std::size_t cap) noexcept TELEMAND_NONBLOCKING;
std::size_t encode_state(const Header& h, const State& m, std::uint8_t* out,
                         std::size_t cap) noexcept TELEMAND_NONBLOCKING;
std::size_t encode_command(const Header& h, const Command& m, std::uint8_t* out,
                           std::size_t cap) noexcept TELEMAND_NONBLOCKING;
std::size_t encode_recover(const Header& h, const Recover& m, std::uint8_t* out,
                           std::size_t cap) noexcept TELEMAND_NONBLOCKING;
std::size_t encode_recover_reply(const Header& h, const RecoverReply& m, std::uint8_t* out,
                                 std::size_t cap) noexcept TELEMAND_NONBLOCKING;

/// Reads and checks the header against the datagram's length (magic, version, type, payload size
/// == the type's size == len - kHeaderSize).
DecodeError decode_header(const std::uint8_t* data, std::size_t len, Header& out) noexcept TELEMAND_NONBLOCKING;
/// Decoders of the payload: `data`/`len` is the whole datagram whose header decode_header
/// accepted with the matching type.
DecodeError decode_hello(const std::uint8_t* data, std::size_t len, Hello& out) noexcept TELEMAND_NONBLOCKING;
DecodeError decode_hello_reply(const std::uint8_t* data, std::size_t len,
                               HelloReply& out) noexcept TELEMAND_NONBLOCKING;
DecodeError decode_state(const std::uint8_t* data, std::size_t len, State& out) noexcept TELEMAND_NONBLOCKING;
DecodeError decode_command(const std::uint8_t* data, std::size_t len, Command& out) noexcept TELEMAND_NONBLOCKING;
DecodeError decode_recover(const std::uint8_t* data, std::size_t len, Recover& out) noexcept TELEMAND_NONBLOCKING;
DecodeError decode_recover_reply(const std::uint8_t* data, std::size_t len,
                                 RecoverReply& out) noexcept TELEMAND_NONBLOCKING;

/// Counts of refused datagrams by reason (one receiver's; plain counters, the owner's thread).
struct RejectCounts {
  std::uint64_t by_error[8] = {};
  std::uint64_t total() const noexcept {
    std::uint64_t n = 0;
    for (std::uint64_t v : by_error) n += v;
    return n;
  }
  void add(DecodeError e) noexcept { ++by_error[static_cast<std::size_t>(e) & 7u]; }
};

}  // namespace telemand::robot_udp
