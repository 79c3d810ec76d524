// The robot UDP wire format, version 1 (docs/robot_udp.md). Every offset below is the document's.
#include "telemand/robot_udp/wire.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace telemand::robot_udp {
namespace {

// Little-endian writer and reader over a fixed buffer; the caller checked the size.
class Put {
 public:
  explicit Put(std::uint8_t* p) noexcept : p_(p) {}
  void u8(std::size_t off, std::uint8_t v) noexcept { p_[off] = v; }
  void u16(std::size_t off, std::uint16_t v) noexcept {
    p_[off] = static_cast<std::uint8_t>(v);
    p_[off + 1] = static_cast<std::uint8_t>(v >> 8);
  }
  void u32(std::size_t off, std::uint32_t v) noexcept {
    for (std::size_t i = 0; i < 4; ++i) p_[off + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void u64(std::size_t off, std::uint64_t v) noexcept {
    for (std::size_t i = 0; i < 8; ++i) p_[off + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  void f64(std::size_t off, double v) noexcept {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);  // IEEE 754 binary64 (static_assert below)
    u64(off, bits);
  }
  void f64s(std::size_t off, const double* v, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; ++i) f64(off + 8 * i, v[i]);
  }
  void text(std::size_t off, const char* s, std::size_t size) noexcept {
    std::size_t n = 0;
    while (n + 1 < size && s[n] != '\0') {
      p_[off + n] = static_cast<std::uint8_t>(s[n]);
      ++n;
    }
    for (; n < size; ++n) p_[off + n] = 0;
  }
  void zero(std::size_t off, std::size_t n) noexcept { std::memset(p_ + off, 0, n); }

 private:
  std::uint8_t* p_;
};

class Get {
 public:
  explicit Get(const std::uint8_t* p) noexcept : p_(p) {}
  std::uint8_t u8(std::size_t off) const noexcept { return p_[off]; }
  std::uint16_t u16(std::size_t off) const noexcept {
    return static_cast<std::uint16_t>(p_[off] | (static_cast<unsigned>(p_[off + 1]) << 8));
  }
  std::uint32_t u32(std::size_t off) const noexcept {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p_[off + i]) << (8 * i);
    return v;
  }
  std::uint64_t u64(std::size_t off) const noexcept {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p_[off + i]) << (8 * i);
    return v;
  }
  /// A binary64; clears ok when it is not finite.
  double f64(std::size_t off, bool& ok) const noexcept {
    const std::uint64_t bits = u64(off);
    double v = 0;
    std::memcpy(&v, &bits, sizeof v);
    if (!std::isfinite(v)) ok = false;
    return v;
  }
  void f64s(std::size_t off, double* v, std::size_t n, bool& ok) const noexcept {
    for (std::size_t i = 0; i < n; ++i) v[i] = f64(off + 8 * i, ok);
  }
  /// A NUL-padded text field; false when its last byte is not NUL.
  bool text(std::size_t off, char* out, std::size_t size) const noexcept {
    for (std::size_t i = 0; i < size; ++i) out[i] = static_cast<char>(p_[off + i]);
    const bool terminated = out[size - 1] == '\0';
    out[size - 1] = '\0';
    return terminated;
  }

 private:
  const std::uint8_t* p_;
};

static_assert(sizeof(double) == 8 && std::numeric_limits<double>::is_iec559, "IEEE 754 binary64 doubles");

std::size_t payload_size(MsgType t) noexcept {
  switch (t) {
    case MsgType::kHello:
      return kHelloPayload;
    case MsgType::kHelloReply:
      return kHelloReplyPayload;
    case MsgType::kState:
      return kStatePayload;
    case MsgType::kCommand:
      return kCommandPayload;
    case MsgType::kRecover:
      return kRecoverPayload;
    case MsgType::kRecoverReply:
      return kRecoverReplyPayload;
  }
  return 0;
}

/// Writes the header and zeroes the payload; returns the datagram length (0: cap too small).
std::size_t begin(const Header& h, MsgType type, std::uint8_t* out, std::size_t cap) noexcept {
  const std::size_t len = kHeaderSize + payload_size(type);
  if (out == nullptr || cap < len) return 0;
  Put w(out);
  w.u32(0, kMagic);
  w.u16(4, kVersion);
  w.u16(6, static_cast<std::uint16_t>(type));
  w.u32(8, static_cast<std::uint32_t>(payload_size(type)));
  w.u32(12, h.arm);
  w.u64(16, h.session);
  w.zero(kHeaderSize, len - kHeaderSize);
  return len;
}

/// The payload of an accepted header of `type`, or the error.
DecodeError payload(const std::uint8_t* data, std::size_t len, MsgType type) noexcept {
  Header h;
  const DecodeError e = decode_header(data, len, h);
  if (e != DecodeError::kOk) return e;
  return h.type == type ? DecodeError::kOk : DecodeError::kBadType;
}

// Payload offsets (docs/robot_udp.md "STATE").
constexpr std::size_t kArm = 200, kFt = 520, kHand = 584, kGlove = 792, kTracker = 960, kProbe = 1040;

}  // namespace

const char* describe(DecodeError e) noexcept TELEMAND_NONBLOCKING {
  switch (e) {
    case DecodeError::kOk:
      return "ok";
    case DecodeError::kTooShort:
      return "datagram shorter than the 24-byte header";
    case DecodeError::kBadMagic:
      return "bad magic (expected \"TMRP\")";
    case DecodeError::kBadVersion:
      return "unsupported protocol version (expected 1)";
    case DecodeError::kBadType:
      return "unknown or unexpected message type";
    case DecodeError::kSizeMismatch:
      return "payload size does not match the message type or the datagram length";
    case DecodeError::kNotFinite:
      return "a number is NaN or infinite";
    case DecodeError::kBadValue:
      return "a count or flag is out of range";
  }
  return "unknown error";
}

DecodeError decode_header(const std::uint8_t* data, std::size_t len, Header& out) noexcept TELEMAND_NONBLOCKING {
  if (data == nullptr || len < kHeaderSize) return DecodeError::kTooShort;
  const Get r(data);
  if (r.u32(0) != kMagic) return DecodeError::kBadMagic;
  if (r.u16(4) != kVersion) return DecodeError::kBadVersion;
  const std::uint16_t type = r.u16(6);
  if (type < static_cast<std::uint16_t>(MsgType::kHello) || type > static_cast<std::uint16_t>(MsgType::kRecoverReply))
    return DecodeError::kBadType;
  const auto t = static_cast<MsgType>(type);
  const std::uint32_t size = r.u32(8);
  if (size != payload_size(t) || len != kHeaderSize + size) return DecodeError::kSizeMismatch;
  out.type = t;
  out.arm = r.u32(12);
  out.session = r.u64(16);
  return DecodeError::kOk;
}

std::size_t encode_hello(const Header& h, const Hello& m, std::uint8_t* out,
                         std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  const std::size_t len = begin(h, MsgType::kHello, out, cap);
  if (len == 0) return 0;
  Put(out + kHeaderSize).u64(0, m.nonce);
  return len;
}

DecodeError decode_hello(const std::uint8_t* data, std::size_t len, Hello& out) noexcept TELEMAND_NONBLOCKING {
  const DecodeError e = payload(data, len, MsgType::kHello);
  if (e != DecodeError::kOk) return e;
  out.nonce = Get(data + kHeaderSize).u64(0);
  return DecodeError::kOk;
}

std::size_t encode_hello_reply(const Header& h, const HelloReply& m, std::uint8_t* out,
                               std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  const std::size_t len = begin(h, MsgType::kHelloReply, out, cap);
  if (len == 0) return 0;
  Put w(out + kHeaderSize);
  w.u64(0, m.nonce);
  w.u64(8, m.period_ns);
  w.u32(16, m.max_consecutive_misses);
  w.u32(20, m.presence);
  w.u32(24, m.n_joints);
  w.text(32, m.serial, kSerialSize);
  return len;
}

DecodeError decode_hello_reply(const std::uint8_t* data, std::size_t len,
                               HelloReply& out) noexcept TELEMAND_NONBLOCKING {
  const DecodeError e = payload(data, len, MsgType::kHelloReply);
  if (e != DecodeError::kOk) return e;
  const Get r(data + kHeaderSize);
  HelloReply m;
  m.nonce = r.u64(0);
  m.period_ns = r.u64(8);
  m.max_consecutive_misses = r.u32(16);
  m.presence = r.u32(20);
  m.n_joints = r.u32(24);
  const bool terminated = r.text(32, m.serial, kSerialSize);
  if (!terminated || (m.presence & ~kStatePresenceMask) != 0 || m.n_joints > TM_MAX_JOINTS || m.period_ns == 0)
    return DecodeError::kBadValue;
  out = m;
  return DecodeError::kOk;
}

std::size_t encode_state(const Header& h, const State& m, std::uint8_t* out,
                         std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  const std::size_t len = begin(h, MsgType::kState, out, cap);
  if (len == 0) return 0;
  Put w(out + kHeaderSize);
  w.u64(0, m.seq);
  w.u64(8, m.tick_ns);
  w.u64(16, m.send_ns);
  w.u64(24, m.counters.ticks);
  w.u64(32, m.counters.taken);
  w.u64(40, m.counters.missed);
  w.u64(48, m.counters.longest_miss_run);
  w.u64(56, m.counters.stops);
  w.u64(64, m.counters.late);
  w.f64(72, m.counters.success_rate);
  w.f64(80, m.counters.recent_success_rate);
  w.u32(88, m.stopped);
  w.u32(92, m.presence);
  for (std::size_t i = 0; i < kStatusCount; ++i) w.u8(96 + i, m.status[i]);
  w.text(104, m.reason, kReasonSize);
  const tm_arm_state& a = m.arm;
  w.u64(kArm, a.stamp_ns);
  w.u32(kArm + 8, a.n_joints);
  w.f64s(kArm + 16, a.q_rad, TM_MAX_JOINTS);
  w.f64s(kArm + 80, a.dq_rad_s, TM_MAX_JOINTS);
  w.f64s(kArm + 144, a.tau_measured_Nm, TM_MAX_JOINTS);
  w.f64s(kArm + 208, a.tau_ext_Nm, TM_MAX_JOINTS);
  w.f64s(kArm + 272, a.F_ext_root, 6);
  w.u64(kFt, m.ft.stamp_ns);
  w.u64(kFt + 8, m.ft.seq);
  w.f64s(kFt + 16, m.ft.F_sensor, 6);
  w.u64(kHand, m.hand.stamp_ns);
  w.u32(kHand + 8, m.hand.n_channels);
  w.f64s(kHand + 16, m.hand.q_rad, TM_MAX_HAND_CHANNELS);
  w.f64s(kHand + 112, m.hand.current_mA, TM_MAX_HAND_CHANNELS);
  w.u64(kGlove, m.glove.stamp_ns);
  w.f64s(kGlove + 8, m.glove.q_rad, TM_GLOVE_JOINTS);
  w.u64(kTracker, m.tracker.stamp_ns);
  w.f64s(kTracker + 8, m.tracker.p_common_hand, 3);
  w.f64s(kTracker + 32, m.tracker.quat_common_hand, 4);
  w.u32(kTracker + 64, m.tracker.clutch);
  w.u32(kTracker + 68, m.tracker.button);
  w.u32(kTracker + 72, m.tracker.valid);
  const tm_sim_probe& p = m.probe;
  w.f64s(kProbe, p.F_human_common, 6);
  w.f64s(kProbe + 48, p.p_common_target, 3);
  w.f64s(kProbe + 72, p.quat_common_target, 4);
  w.f64s(kProbe + 104, p.F_contact_common, 6);
  w.f64s(kProbe + 152, p.F_sensor_true_hand, 6);
  w.f64s(kProbe + 200, p.F_sensor_true_ft, 6);
  return len;
}

DecodeError decode_state(const std::uint8_t* data, std::size_t len, State& out) noexcept TELEMAND_NONBLOCKING {
  const DecodeError e = payload(data, len, MsgType::kState);
  if (e != DecodeError::kOk) return e;
  const Get r(data + kHeaderSize);
  bool finite = true;
  State& m = out;  // filled in place (1.3 kB: no copy on the arm thread); valid only on kOk
  m.seq = r.u64(0);
  m.tick_ns = r.u64(8);
  m.send_ns = r.u64(16);
  m.counters.ticks = r.u64(24);
  m.counters.taken = r.u64(32);
  m.counters.missed = r.u64(40);
  m.counters.longest_miss_run = r.u64(48);
  m.counters.stops = r.u64(56);
  m.counters.late = r.u64(64);
  m.counters.success_rate = r.f64(72, finite);
  m.counters.recent_success_rate = r.f64(80, finite);
  m.stopped = r.u32(88);
  m.presence = r.u32(92);
  bool values = m.stopped <= 1 && (m.presence & ~kStatePresenceMask) == 0;
  for (std::size_t i = 0; i < kStatusCount; ++i) {
    m.status[i] = r.u8(96 + i);
    if (m.status[i] > TM_FAULT) values = false;
  }
  if (!r.text(104, m.reason, kReasonSize)) values = false;
  tm_arm_state& a = m.arm;
  a = tm_arm_state{};
  a.stamp_ns = r.u64(kArm);
  a.n_joints = r.u32(kArm + 8);
  r.f64s(kArm + 16, a.q_rad, TM_MAX_JOINTS, finite);
  r.f64s(kArm + 80, a.dq_rad_s, TM_MAX_JOINTS, finite);
  r.f64s(kArm + 144, a.tau_measured_Nm, TM_MAX_JOINTS, finite);
  r.f64s(kArm + 208, a.tau_ext_Nm, TM_MAX_JOINTS, finite);
  r.f64s(kArm + 272, a.F_ext_root, 6, finite);
  m.ft.stamp_ns = r.u64(kFt);
  m.ft.seq = r.u64(kFt + 8);
  r.f64s(kFt + 16, m.ft.F_sensor, 6, finite);
  m.hand = tm_hand_state{};
  m.hand.stamp_ns = r.u64(kHand);
  m.hand.n_channels = r.u32(kHand + 8);
  r.f64s(kHand + 16, m.hand.q_rad, TM_MAX_HAND_CHANNELS, finite);
  r.f64s(kHand + 112, m.hand.current_mA, TM_MAX_HAND_CHANNELS, finite);
  m.glove.stamp_ns = r.u64(kGlove);
  r.f64s(kGlove + 8, m.glove.q_rad, TM_GLOVE_JOINTS, finite);
  m.tracker = tm_tracker_state{};
  m.tracker.stamp_ns = r.u64(kTracker);
  r.f64s(kTracker + 8, m.tracker.p_common_hand, 3, finite);
  r.f64s(kTracker + 32, m.tracker.quat_common_hand, 4, finite);
  m.tracker.clutch = r.u32(kTracker + 64);
  m.tracker.button = r.u32(kTracker + 68);
  m.tracker.valid = r.u32(kTracker + 72);
  tm_sim_probe& p = m.probe;
  r.f64s(kProbe, p.F_human_common, 6, finite);
  r.f64s(kProbe + 48, p.p_common_target, 3, finite);
  r.f64s(kProbe + 72, p.quat_common_target, 4, finite);
  r.f64s(kProbe + 104, p.F_contact_common, 6, finite);
  r.f64s(kProbe + 152, p.F_sensor_true_hand, 6, finite);
  r.f64s(kProbe + 200, p.F_sensor_true_ft, 6, finite);
  if (!finite) return DecodeError::kNotFinite;
  if (a.n_joints > TM_MAX_JOINTS || m.hand.n_channels > TM_MAX_HAND_CHANNELS || m.tracker.clutch > 1 ||
      m.tracker.button > 1 || m.tracker.valid > 1)
    values = false;
  if (m.counters.success_rate < 0.0 || m.counters.success_rate > 1.0 || m.counters.recent_success_rate < 0.0 ||
      m.counters.recent_success_rate > 1.0)
    values = false;
  return values ? DecodeError::kOk : DecodeError::kBadValue;
}

std::size_t encode_command(const Header& h, const Command& m, std::uint8_t* out,
                           std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  const std::size_t len = begin(h, MsgType::kCommand, out, cap);
  if (len == 0) return 0;
  Put w(out + kHeaderSize);
  w.u64(0, m.seq);
  w.u64(8, m.send_ns);
  w.u32(16, m.presence);
  w.u32(20, m.n_joints);
  w.f64s(24, m.tau_Nm, TM_MAX_JOINTS);
  w.u32(88, m.hand_channels);
  w.f64s(96, m.hand_q_rad, TM_MAX_HAND_CHANNELS);
  w.f64s(192, m.glove_brake, TM_FINGERS);
  return len;
}

DecodeError decode_command(const std::uint8_t* data, std::size_t len, Command& out) noexcept TELEMAND_NONBLOCKING {
  const DecodeError e = payload(data, len, MsgType::kCommand);
  if (e != DecodeError::kOk) return e;
  const Get r(data + kHeaderSize);
  bool finite = true;
  Command m;
  m.seq = r.u64(0);
  m.send_ns = r.u64(8);
  m.presence = r.u32(16);
  m.n_joints = r.u32(20);
  r.f64s(24, m.tau_Nm, TM_MAX_JOINTS, finite);
  m.hand_channels = r.u32(88);
  r.f64s(96, m.hand_q_rad, TM_MAX_HAND_CHANNELS, finite);
  r.f64s(192, m.glove_brake, TM_FINGERS, finite);
  if (!finite) return DecodeError::kNotFinite;
  if ((m.presence & ~kCommandPresenceMask) != 0 || m.n_joints > TM_MAX_JOINTS || m.hand_channels > TM_MAX_HAND_CHANNELS)
    return DecodeError::kBadValue;
  out = m;
  return DecodeError::kOk;
}

std::size_t encode_recover(const Header& h, const Recover& m, std::uint8_t* out,
                           std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  const std::size_t len = begin(h, MsgType::kRecover, out, cap);
  if (len == 0) return 0;
  Put(out + kHeaderSize).u64(0, m.request_id);
  return len;
}

DecodeError decode_recover(const std::uint8_t* data, std::size_t len, Recover& out) noexcept TELEMAND_NONBLOCKING {
  const DecodeError e = payload(data, len, MsgType::kRecover);
  if (e != DecodeError::kOk) return e;
  out.request_id = Get(data + kHeaderSize).u64(0);
  return DecodeError::kOk;
}

std::size_t encode_recover_reply(const Header& h, const RecoverReply& m, std::uint8_t* out,
                                 std::size_t cap) noexcept TELEMAND_NONBLOCKING {
  const std::size_t len = begin(h, MsgType::kRecoverReply, out, cap);
  if (len == 0) return 0;
  Put w(out + kHeaderSize);
  w.u64(0, m.request_id);
  w.u32(8, m.was_stopped);
  return len;
}

DecodeError decode_recover_reply(const std::uint8_t* data, std::size_t len,
                                 RecoverReply& out) noexcept TELEMAND_NONBLOCKING {
  const DecodeError e = payload(data, len, MsgType::kRecoverReply);
  if (e != DecodeError::kOk) return e;
  const Get r(data + kHeaderSize);
  RecoverReply m;
  m.request_id = r.u64(0);
  m.was_stopped = r.u32(8);
  if (m.was_stopped > 1) return DecodeError::kBadValue;
  out = m;
  return DecodeError::kOk;
}

}  // namespace telemand::robot_udp
