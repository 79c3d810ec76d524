// The receive thread's drain: one routine takes every sample a reader holds (in batches of
// kTakeBatch); commands and feedback then go through one acceptance path (receive_sample) whose
// per-type parts are the small functions below; the peer's LinkStatus goes to receive_status
// (status.cpp).
#include <cstring>
#include <mutex>
#include <string>

#include "link_impl.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/shm/record_checks.hpp"

namespace telemand::daemon {

namespace {

shm::TeleopCommand to_record(const CmdMsg& m) {
  shm::TeleopCommand c{};
  c.stamp_ns = m.source_stamp_ns;
  c.flags = m.flags;
  std::memcpy(c.p_common_hand, m.p_common_hand, sizeof(c.p_common_hand));
  std::memcpy(c.quat_common_hand, m.quat_common_hand, sizeof(c.quat_common_hand));
  std::memcpy(c.V_common_hand, m.twist_common_hand, sizeof(c.V_common_hand));
  std::memcpy(c.glove_q_rad, m.glove_q_rad, sizeof(c.glove_q_rad));
  std::memcpy(c.energy_in_J, m.energy_in_j, sizeof(c.energy_in_J));
  std::memcpy(c.energy_out_J, m.energy_out_j, sizeof(c.energy_out_J));
  return c;
}

shm::AvatarFeedback to_record(const FbMsg& m) {
  shm::AvatarFeedback f{};
  f.stamp_ns = m.source_stamp_ns;
  f.state = m.state;
  f.n_joints = m.n_joints;
  std::memcpy(f.F_hand, m.wrench_hand, sizeof(f.F_hand));
  std::memcpy(f.F_ext_hand, m.wrench_ext_hand, sizeof(f.F_ext_hand));
  std::memcpy(f.q_avatar_rad, m.q_avatar_rad, sizeof(f.q_avatar_rad));
  std::memcpy(f.finger_current_mA, m.finger_current_ma, sizeof(f.finger_current_mA));
  f.n_hand_channels = m.n_hand_channels;
  std::memcpy(f.energy_in_J, m.energy_in_j, sizeof(f.energy_in_J));
  std::memcpy(f.energy_out_J, m.energy_out_j, sizeof(f.energy_out_J));
  return f;
}

shm::RecordCheck check_content(const shm::TeleopCommand& c) {
  return shm::check_command(c);
}
shm::RecordCheck check_content(const shm::AvatarFeedback& f) {
  return shm::check_feedback(f);
}

const char* type_name(const CmdMsg&) {
  return "TeleopCommand";
}
const char* type_name(const FbMsg&) {
  return "AvatarFeedback";
}

}  // namespace

template <class Msg, class Handle>
void Link::Impl::drain_reader(dds_entity_t reader, std::array<Msg, kTakeBatch>& buf, Handle&& handle) {
  for (std::size_t i = 0; i < kTakeBatch; ++i) ptrs[i] = &buf[i];
  for (;;) {
    const dds_return_t n = dds_take(reader, ptrs.data(), infos.data(), kTakeBatch, kTakeBatch);
    if (n <= 0) return;
    const std::uint64_t now = shm::monotonic_ns();
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[static_cast<std::size_t>(i)].valid_data) continue;
      handle(buf[static_cast<std::size_t>(i)], now);
    }
    if (static_cast<std::size_t>(n) < kTakeBatch) return;
  }
}

template <class Msg>
void Link::Impl::receive_sample(std::size_t s, const Msg& m, std::uint64_t now) {
  const RxTracker::Verdict v = rx[s].on_sample(m.session, m.seq, m.send_time_ns, now, clock.valid(), clock.offset_ns());
  if (v != RxTracker::Verdict::kAccept) return;
  on_arrival(s, m, now);
  auto record = to_record(m);
  if (const shm::RecordCheck r = check_content(record); !r.ok()) {
    char why[128];
    shm::describe(r, shm::RecordWording::kWire, why, sizeof(why));
    rx[s].on_invalid();
    report_invalid(s, type_name(m), why, now);
    return;
  }
  record.seq = ++ring_seq[s];
  apply(s, m, record, now);
}

// Avatar: a command is applied as it comes.
void Link::Impl::on_arrival(std::size_t, const CmdMsg&, std::uint64_t) {}

// Operator: the network round trip of the command this feedback echoes: both stamps are ours,
// minus the time the avatar held it (needs no clock offset).
void Link::Impl::on_arrival(std::size_t s, const FbMsg& m, std::uint64_t now) {
  if (m.echo_seq == 0 || m.echo_send_time_ns == 0 || m.echo_send_time_ns > now) return;
  const std::uint64_t total = now - m.echo_send_time_ns;
  const std::uint64_t rtt = total > m.echo_hold_ns ? total - m.echo_hold_ns : 0;
  window_rtt_ms.push_back(static_cast<double>(rtt) * 1e-6);
  if (opt.tap != nullptr) opt.tap->on_echo(s, m.echo_send_time_ns, m.source_stamp_ns, now);
}

void Link::Impl::apply(std::size_t s, const CmdMsg& m, shm::TeleopCommand& c, std::uint64_t now) {
  cmd_in_w[s].publish(c);
  echo_seq[s] = m.seq;
  echo_send_ns[s] = m.send_time_ns;
  echo_rx_ns[s] = now;
  shm::AvatarFeedback reply{};
  if (opt.tap != nullptr && opt.tap->on_command(s, c, now, reply)) publish_feedback(s, reply);
}

void Link::Impl::apply(std::size_t s, const FbMsg&, shm::AvatarFeedback& f, std::uint64_t) {
  fb_in_w[s].publish(f);
}

void Link::Impl::drain() {
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      drain_reader(in_reader[s], fb_buf, [&](const FbMsg& m, std::uint64_t now) { receive_sample(s, m, now); });
    } else {
      drain_reader(in_reader[s], cmd_buf, [&](const CmdMsg& m, std::uint64_t now) { receive_sample(s, m, now); });
    }
  }
  drain_reader(status_reader, status_buf, [&](const StatusMsg& m, std::uint64_t now) { receive_status(m, now); });
}

void Link::Impl::discard_pending() {
  auto discard = [this](dds_entity_t reader, auto& buf) {
    if (reader <= 0) return;
    drain_reader(reader, buf, [](const auto&, std::uint64_t) {});
  };
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      discard(in_reader[s], fb_buf);
    } else {
      discard(in_reader[s], cmd_buf);
    }
  }
  discard(status_reader, status_buf);
}

}  // namespace telemand::daemon
