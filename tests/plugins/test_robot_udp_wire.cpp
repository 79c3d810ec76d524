// The robot UDP wire format against docs/robot_udp.md: golden datagrams written from the
// document's tables (literal bytes, or values put at the tables' offsets by a helper of this file,
// never by the encoder), round trips, and bad datagrams (counted by reason, never a crash).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "telemand/robot_udp/wire.hpp"

namespace {

using namespace telemand::robot_udp;
using Bytes = std::vector<std::uint8_t>;

// Little-endian puts at the document's offsets (datagram offsets: payload offset + 24).
void le(Bytes& b, std::size_t off, std::uint64_t v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) b.at(off + i) = static_cast<std::uint8_t>(v >> (8 * i));
}
void le_f64(Bytes& b, std::size_t off, double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, 8);
  le(b, off, bits, 8);
}
Bytes header(std::uint16_t type, std::uint32_t payload, std::uint32_t arm, std::uint64_t session) {
  Bytes b(24 + payload, 0);
  b[0] = 'T';
  b[1] = 'M';
  b[2] = 'R';
  b[3] = 'P';
  le(b, 4, 1, 2);
  le(b, 6, type, 2);
  le(b, 8, payload, 4);
  le(b, 12, arm, 4);
  le(b, 16, session, 8);
  return b;
}

TEST(RobotUdpWire, RecoverMatchesTheDocumentsExample) {
  // docs/robot_udp.md "Example: a RECOVER, byte by byte".
  const Bytes golden = {0x54, 0x4D, 0x52, 0x50, 0x01, 0x00, 0x05, 0x00, 0x08, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
                        0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, 0x2A, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  std::uint8_t out[64];
  const std::size_t n = encode_recover(Header{MsgType::kRecover, 2, 0x0102030405060708ull}, Recover{0x2A}, out, sizeof out);
  ASSERT_EQ(n, 32u);
  EXPECT_EQ(Bytes(out, out + n), golden);
  Header h;
  ASSERT_EQ(decode_header(golden.data(), golden.size(), h), DecodeError::kOk);
  EXPECT_EQ(h.type, MsgType::kRecover);
  EXPECT_EQ(h.arm, 2u);
  EXPECT_EQ(h.session, 0x0102030405060708ull);
  Recover r;
  ASSERT_EQ(decode_recover(golden.data(), golden.size(), r), DecodeError::kOk);
  EXPECT_EQ(r.request_id, 0x2Au);
}

TEST(RobotUdpWire, HelloAndRecoverReplyLiteralBytes) {
  // HELLO arm 1, session 7, nonce 0x1122334455667788: 24 + 8 bytes.
  const Bytes hello = {0x54, 0x4D, 0x52, 0x50, 0x01, 0x00, 0x01, 0x00, 0x08, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00,
                       0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11};
  std::uint8_t out[64];
  ASSERT_EQ(encode_hello(Header{MsgType::kHello, 1, 7}, Hello{0x1122334455667788ull}, out, sizeof out), 32u);
  EXPECT_EQ(Bytes(out, out + 32), hello);
  // RECOVER_REPLY arm 3, session 1, request 5, was_stopped 1: 24 + 16 bytes.
  const Bytes reply = {0x54, 0x4D, 0x52, 0x50, 0x01, 0x00, 0x06, 0x00, 0x10, 0x00, 0x00, 0x00, 0x03, 0x00,
                       0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00,
                       0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  ASSERT_EQ(encode_recover_reply(Header{MsgType::kRecoverReply, 3, 1}, RecoverReply{5, 1}, out, sizeof out), 40u);
  EXPECT_EQ(Bytes(out, out + 40), reply);
  RecoverReply rr;
  ASSERT_EQ(decode_recover_reply(reply.data(), reply.size(), rr), DecodeError::kOk);
  EXPECT_EQ(rr.request_id, 5u);
  EXPECT_EQ(rr.was_stopped, 1u);
}

TEST(RobotUdpWire, HelloReplyAtTheTablesOffsets) {
  Bytes g = header(2, 64, 0, 99);
  le(g, 24 + 0, 42, 8);          // nonce
  le(g, 24 + 8, 1000000, 8);     // period_ns
  le(g, 24 + 16, 20, 4);         // max_consecutive_misses
  le(g, 24 + 20, 0x1B, 4);       // presence: arm, ft, glove, tracker
  le(g, 24 + 24, 7, 4);          // n_joints
  std::memcpy(&g[24 + 32], "SN-1", 4);  // serial
  HelloReply m;
  m.nonce = 42;
  m.period_ns = 1000000;
  m.max_consecutive_misses = 20;
  m.presence = kHasArm | kHasFt | kHasGlove | kHasTracker;
  m.n_joints = 7;
  std::memcpy(m.serial, "SN-1", 5);
  std::uint8_t out[128];
  ASSERT_EQ(encode_hello_reply(Header{MsgType::kHelloReply, 0, 99}, m, out, sizeof out), 88u);
  EXPECT_EQ(Bytes(out, out + 88), g);
  HelloReply d;
  ASSERT_EQ(decode_hello_reply(g.data(), g.size(), d), DecodeError::kOk);
  EXPECT_EQ(d.period_ns, 1000000u);
  EXPECT_EQ(d.n_joints, 7u);
  EXPECT_STREQ(d.serial, "SN-1");
}

// A STATE whose every field has a distinct value, put at the offsets of the document's table.
struct GoldenState {
  Bytes bytes;
  State value;
};
GoldenState golden_state() {
  GoldenState g;
  Bytes& b = g.bytes;
  b = header(3, 1288, 2, 0xABCDEF);
  const std::size_t P = 24;
  State& s = g.value;
  s.seq = 1001;
  le(b, P + 0, 1001, 8);
  s.tick_ns = 5'000'000'123ull;
  le(b, P + 8, 5'000'000'123ull, 8);
  s.send_ns = 5'000'010'456ull;
  le(b, P + 16, 5'000'010'456ull, 8);
  s.counters.ticks = 1002;
  le(b, P + 24, 1002, 8);
  s.counters.taken = 990;
  le(b, P + 32, 990, 8);
  s.counters.missed = 10;
  le(b, P + 40, 10, 8);
  s.counters.longest_miss_run = 3;
  le(b, P + 48, 3, 8);
  s.counters.stops = 1;
  le(b, P + 56, 1, 8);
  s.counters.late = 4;
  le(b, P + 64, 4, 8);
  s.counters.success_rate = 0.99;
  le_f64(b, P + 72, 0.99);
  s.counters.recent_success_rate = 0.97;
  le_f64(b, P + 80, 0.97);
  s.stopped = 1;
  le(b, P + 88, 1, 4);
  s.presence = 0x3F;
  le(b, P + 92, 0x3F, 4);
  const std::uint8_t st[6] = {0, 1, 2, 0, 1, 0};
  for (std::size_t i = 0; i < 6; ++i) {
    s.status[i] = st[i];
    b[P + 96 + i] = st[i];
  }
  const char* reason = "communication_constraints_violation: 20 consecutive commands missed";
  std::strcpy(s.reason, reason);
  std::memcpy(&b[P + 104], reason, std::strlen(reason));
  s.arm.stamp_ns = 77;
  le(b, P + 200, 77, 8);
  s.arm.n_joints = 7;
  le(b, P + 208, 7, 4);
  for (std::size_t j = 0; j < 8; ++j) {
    s.arm.q_rad[j] = 0.1 * (j + 1);
    le_f64(b, P + 216 + 8 * j, 0.1 * (j + 1));
    s.arm.dq_rad_s[j] = -0.2 * j;
    le_f64(b, P + 280 + 8 * j, -0.2 * j);
    s.arm.tau_measured_Nm[j] = 1.5 + j;
    le_f64(b, P + 344 + 8 * j, 1.5 + j);
    s.arm.tau_ext_Nm[j] = -3.25 * j;
    le_f64(b, P + 408 + 8 * j, -3.25 * j);
  }
  for (std::size_t i = 0; i < 6; ++i) {
    s.arm.F_ext_root[i] = 10.0 + i;
    le_f64(b, P + 472 + 8 * i, 10.0 + i);
  }
  s.ft.stamp_ns = 88;
  le(b, P + 520, 88, 8);
  s.ft.seq = 500;
  le(b, P + 528, 500, 8);
  for (std::size_t i = 0; i < 6; ++i) {
    s.ft.F_sensor[i] = -1.0 - i;
    le_f64(b, P + 536 + 8 * i, -1.0 - i);
  }
  s.hand.stamp_ns = 99;
  le(b, P + 584, 99, 8);
  s.hand.n_channels = 9;
  le(b, P + 592, 9, 4);
  for (std::size_t i = 0; i < 12; ++i) {
    s.hand.q_rad[i] = 0.01 * i;
    le_f64(b, P + 600 + 8 * i, 0.01 * i);
    s.hand.current_mA[i] = 100.0 + i;
    le_f64(b, P + 696 + 8 * i, 100.0 + i);
  }
  s.glove.stamp_ns = 111;
  le(b, P + 792, 111, 8);
  for (std::size_t i = 0; i < 20; ++i) {
    s.glove.q_rad[i] = 0.05 * i;
    le_f64(b, P + 800 + 8 * i, 0.05 * i);
  }
  s.tracker.stamp_ns = 222;
  le(b, P + 960, 222, 8);
  for (std::size_t i = 0; i < 3; ++i) {
    s.tracker.p_common_hand[i] = 0.3 + i;
    le_f64(b, P + 968 + 8 * i, 0.3 + i);
  }
  for (std::size_t i = 0; i < 4; ++i) {
    s.tracker.quat_common_hand[i] = 0.5;
    le_f64(b, P + 992 + 8 * i, 0.5);
  }
  s.tracker.clutch = 1;
  le(b, P + 1024, 1, 4);
  s.tracker.button = 0;
  s.tracker.valid = 1;
  le(b, P + 1032, 1, 4);
  const std::size_t probe_off[6] = {1040, 1088, 1112, 1144, 1192, 1240};
  const std::size_t probe_n[6] = {6, 3, 4, 6, 6, 6};
  double* probe_f[6] = {s.probe.F_human_common,   s.probe.p_common_target,    s.probe.quat_common_target,
                        s.probe.F_contact_common, s.probe.F_sensor_true_hand, s.probe.F_sensor_true_ft};
  for (std::size_t k = 0; k < 6; ++k) {
    for (std::size_t i = 0; i < probe_n[k]; ++i) {
      probe_f[k][i] = 1000.0 * (k + 1) + i;
      le_f64(b, P + probe_off[k] + 8 * i, 1000.0 * (k + 1) + i);
    }
  }
  return g;
}

TEST(RobotUdpWire, StateEncodesToTheTablesBytes) {
  const GoldenState g = golden_state();
  ASSERT_EQ(g.bytes.size(), 1312u);
  std::vector<std::uint8_t> out(kMaxDatagram + 10);
  const std::size_t n = encode_state(Header{MsgType::kState, 2, 0xABCDEF}, g.value, out.data(), out.size());
  ASSERT_EQ(n, 1312u);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(out[i], g.bytes[i]) << "byte " << i;
}

TEST(RobotUdpWire, StateDecodesFromTheTablesBytes) {
  const GoldenState g = golden_state();
  State d;
  ASSERT_EQ(decode_state(g.bytes.data(), g.bytes.size(), d), DecodeError::kOk);
  EXPECT_EQ(d.seq, 1001u);
  EXPECT_EQ(d.tick_ns, 5'000'000'123ull);
  EXPECT_EQ(d.send_ns, 5'000'010'456ull);
  EXPECT_EQ(d.counters.ticks, 1002u);
  EXPECT_EQ(d.counters.taken, 990u);
  EXPECT_EQ(d.counters.missed, 10u);
  EXPECT_EQ(d.counters.longest_miss_run, 3u);
  EXPECT_EQ(d.counters.stops, 1u);
  EXPECT_EQ(d.counters.late, 4u);
  EXPECT_EQ(d.counters.success_rate, 0.99);
  EXPECT_EQ(d.counters.recent_success_rate, 0.97);
  EXPECT_EQ(d.stopped, 1u);
  EXPECT_EQ(d.presence, 0x3Fu);
  EXPECT_EQ(d.status[2], 2u);
  EXPECT_STREQ(d.reason, "communication_constraints_violation: 20 consecutive commands missed");
  EXPECT_EQ(d.arm.n_joints, 7u);
  EXPECT_EQ(d.arm.q_rad[6], 0.1 * 7);
  EXPECT_EQ(d.arm.tau_ext_Nm[3], -3.25 * 3);
  EXPECT_EQ(d.arm.F_ext_root[5], 15.0);
  EXPECT_EQ(d.ft.seq, 500u);
  EXPECT_EQ(d.ft.F_sensor[2], -3.0);
  EXPECT_EQ(d.hand.n_channels, 9u);
  EXPECT_EQ(d.hand.current_mA[11], 111.0);
  EXPECT_EQ(d.glove.q_rad[19], 0.05 * 19);
  EXPECT_EQ(d.tracker.clutch, 1u);
  EXPECT_EQ(d.tracker.valid, 1u);
  EXPECT_EQ(d.tracker.p_common_hand[2], 2.3);
  EXPECT_EQ(d.probe.F_sensor_true_ft[5], 6005.0);
  EXPECT_EQ(d.probe.quat_common_target[3], 3003.0);
}

TEST(RobotUdpWire, CommandAtTheTablesOffsetsAndRoundTrip) {
  Bytes g = header(4, 232, 1, 5);
  le(g, 24 + 0, 1234, 8);
  le(g, 24 + 8, 999, 8);
  le(g, 24 + 16, 0x0D, 4);  // torque, hand, glove
  le(g, 24 + 20, 7, 4);
  Command c;
  c.seq = 1234;
  c.send_ns = 999;
  c.presence = kHasArm | kHasHand | kHasGlove;
  c.n_joints = 7;
  for (std::size_t j = 0; j < 8; ++j) {
    c.tau_Nm[j] = j < 7 ? 0.5 * j - 1.0 : 0.0;
    le_f64(g, 24 + 24 + 8 * j, c.tau_Nm[j]);
  }
  c.hand_channels = 5;
  le(g, 24 + 88, 5, 4);
  for (std::size_t i = 0; i < 12; ++i) {
    c.hand_q_rad[i] = 0.125 * i;
    le_f64(g, 24 + 96 + 8 * i, 0.125 * i);
  }
  for (std::size_t i = 0; i < 5; ++i) {
    c.glove_brake[i] = 0.25 * i;
    le_f64(g, 24 + 192 + 8 * i, 0.25 * i);
  }
  std::uint8_t out[512];
  ASSERT_EQ(encode_command(Header{MsgType::kCommand, 1, 5}, c, out, sizeof out), 256u);
  EXPECT_EQ(Bytes(out, out + 256), g);
  Command d;
  ASSERT_EQ(decode_command(g.data(), g.size(), d), DecodeError::kOk);
  EXPECT_EQ(d.seq, 1234u);
  EXPECT_EQ(d.n_joints, 7u);
  EXPECT_EQ(d.tau_Nm[6], 2.0);
  EXPECT_EQ(d.hand_channels, 5u);
  EXPECT_EQ(d.hand_q_rad[11], 1.375);
  EXPECT_EQ(d.glove_brake[4], 1.0);
}

TEST(RobotUdpWire, StateRoundTripKeepsExtremeValues) {
  GoldenState g = golden_state();
  State s = g.value;
  s.seq = std::numeric_limits<std::uint64_t>::max();
  s.arm.q_rad[0] = -0.0;
  s.arm.q_rad[1] = std::numeric_limits<double>::denorm_min();
  s.arm.q_rad[2] = std::numeric_limits<double>::max();
  s.counters.success_rate = 0.0;
  std::vector<std::uint8_t> out(kMaxDatagram);
  const std::size_t n = encode_state(Header{MsgType::kState, 3, 1}, s, out.data(), out.size());
  ASSERT_EQ(n, 1312u);
  State d;
  ASSERT_EQ(decode_state(out.data(), n, d), DecodeError::kOk);
  EXPECT_EQ(d.seq, s.seq);
  EXPECT_TRUE(std::signbit(d.arm.q_rad[0]));
  EXPECT_EQ(d.arm.q_rad[1], s.arm.q_rad[1]);
  EXPECT_EQ(d.arm.q_rad[2], s.arm.q_rad[2]);
  EXPECT_EQ(std::memcmp(d.probe.F_contact_common, s.probe.F_contact_common, sizeof s.probe.F_contact_common), 0);
}

TEST(RobotUdpWire, EncoderRefusesASmallBuffer) {
  std::uint8_t out[1311];
  EXPECT_EQ(encode_state(Header{}, State{}, out, sizeof out), 0u);
  EXPECT_EQ(encode_recover(Header{}, Recover{}, out, 31), 0u);
}

TEST(RobotUdpWire, BadDatagramsAreRefusedWithTheirReason) {
  const GoldenState g = golden_state();
  State d;
  RejectCounts counts;
  const auto check = [&](const Bytes& b, DecodeError want) {
    const DecodeError e = decode_state(b.data(), b.size(), d);
    EXPECT_EQ(e, want) << describe(e);
    counts.add(e);
  };
  check(Bytes(g.bytes.begin(), g.bytes.begin() + 23), DecodeError::kTooShort);  // truncated header
  check(Bytes(g.bytes.begin(), g.bytes.end() - 1), DecodeError::kSizeMismatch);  // truncated payload
  Bytes big = g.bytes;
  big.push_back(0);
  check(big, DecodeError::kSizeMismatch);  // oversized
  Bytes b = g.bytes;
  b[0] = 'X';
  check(b, DecodeError::kBadMagic);
  b = g.bytes;
  b[4] = 2;
  check(b, DecodeError::kBadVersion);
  b = g.bytes;
  b[6] = 9;
  check(b, DecodeError::kBadType);
  b = g.bytes;
  b[6] = 4;  // COMMAND's type: a valid type whose size (232) is not the payload_size field (1288)
  check(b, DecodeError::kSizeMismatch);
  b = g.bytes;
  le(b, 8, 232, 4);  // payload_size field disagrees with the length
  check(b, DecodeError::kSizeMismatch);
  b = g.bytes;
  le_f64(b, 24 + 216, std::nan(""));  // arm.q_rad[0]
  check(b, DecodeError::kNotFinite);
  b = g.bytes;
  le_f64(b, 24 + 1240 + 40, -std::numeric_limits<double>::infinity());  // probe.F_sensor_true_ft[5]
  check(b, DecodeError::kNotFinite);
  b = g.bytes;
  le(b, 24 + 208, 9, 4);  // n_joints 9
  check(b, DecodeError::kBadValue);
  b = g.bytes;
  le(b, 24 + 92, 0x40, 4);  // undefined presence bit
  check(b, DecodeError::kBadValue);
  b = g.bytes;
  b[24 + 199] = 'x';  // reason without its final NUL
  check(b, DecodeError::kBadValue);
  b = g.bytes;
  le_f64(b, 24 + 72, 1.5);  // success rate > 1
  check(b, DecodeError::kBadValue);
  EXPECT_EQ(counts.total(), 14u);
  EXPECT_EQ(counts.by_error[static_cast<std::size_t>(DecodeError::kSizeMismatch)], 4u);
  EXPECT_EQ(counts.by_error[static_cast<std::size_t>(DecodeError::kBadValue)], 4u);
  EXPECT_EQ(counts.by_error[static_cast<std::size_t>(DecodeError::kNotFinite)], 2u);
  // A STATE handed to the COMMAND decoder: wrong type.
  Command c;
  EXPECT_EQ(decode_command(g.bytes.data(), g.bytes.size(), c), DecodeError::kBadType);
}

TEST(RobotUdpWire, GarbageNeverCrashesAndIsAlmostAlwaysRefused) {
  std::mt19937_64 rng(12345);
  std::vector<std::uint8_t> buf(2000);
  State s;
  Command c;
  HelloReply hr;
  RejectCounts counts;
  std::uint64_t accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    const std::size_t len = rng() % buf.size();
    for (std::size_t k = 0; k < len; ++k) buf[k] = static_cast<std::uint8_t>(rng());
    if (i % 2 == 0 && len >= 24) {  // half with a valid magic and version: the later checks run
      std::memcpy(buf.data(), "TMRP\x01\x00", 6);
    }
    const DecodeError e1 = decode_state(buf.data(), len, s);
    const DecodeError e2 = decode_command(buf.data(), len, c);
    const DecodeError e3 = decode_hello_reply(buf.data(), len, hr);
    counts.add(e1);
    accepted += (e1 == DecodeError::kOk) + (e2 == DecodeError::kOk) + (e3 == DecodeError::kOk);
  }
  EXPECT_EQ(accepted, 0u);  // random bytes never have the exact payload_size field and length
  EXPECT_EQ(counts.total(), 20000u);
}

}  // namespace
