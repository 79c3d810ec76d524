// The outgoing direction: the poll thread reads the newest record of each side's outgoing ring
// (operator: commands, avatar: feedback), publishes it on the side's topic, and learns when the
// next one is due so it wakes just then (phase-aligned polling, link.poll_period_us the longest
// sleep).
#include <algorithm>
#include <cstring>

#include "link_impl.hpp"
#include "telemand/shm/clock.hpp"

namespace telemand::daemon {

void Link::Impl::note_outgoing(std::size_t s, std::uint64_t seq, std::uint64_t stamp_ns) {
  // One cycle = stamp difference / sequence difference (a slow poll may have skipped records: the
  // ring's seq counts every cycle), so the alignment also starts from a long regular period.
  if (out_stamp_ns[s] != 0 && seq > last_out_source_seq[s] && stamp_ns > out_stamp_ns[s] &&
      seq - last_out_source_seq[s] <= 1000) {
    const std::uint64_t d = (stamp_ns - out_stamp_ns[s]) / (seq - last_out_source_seq[s]);
    if (d >= kMinCycleNs && d <= kMaxCycleNs) out_period_ns[s] = d;
  }
  out_stamp_ns[s] = stamp_ns;
  last_out_source_seq[s] = seq;
}

// When the poll thread wakes next: at the latest after the regular period, earlier when a side's
// next record is due (stamp + period + lag), and every kRetryNs while a due record is missing
// (up to the regular period past its due time). Records stamped by another clock than
// CLOCK_MONOTONIC, or an arm that stopped publishing, fall back to the regular period.
std::uint64_t Link::Impl::next_outgoing_poll(std::uint64_t now, std::uint64_t regular_ns) const {
  std::uint64_t next = now + regular_ns;
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s) || out_period_ns[s] == 0 || out_stamp_ns[s] > now + kAlignedForNs ||
        out_stamp_ns[s] + kAlignedForNs < now)
      continue;
    const std::uint64_t due = outgoing_due(s);
    std::uint64_t at = due;
    if (due <= now) {
      if (now > due + regular_ns) continue;  // overdue: the arm is late or stopped
      at = now + kRetryNs;
    }
    next = std::min(next, at);
  }
  return next;
}

std::uint64_t Link::Impl::outgoing_due(std::size_t s) const {
  return out_period_ns[s] == 0 ? 0 : out_stamp_ns[s] + out_period_ns[s] + static_cast<std::uint64_t>(out_lag_ns[s]);
}

// After a poll at `now` (due[s]: side s's due time before it): a record that was already there at
// its first due poll, or before, means we could have looked earlier (lag down a little); a due
// record not yet there means too early (lag up). Converges where about kLagDownNs / (kLagUpNs +
// kLagDownNs) = 1/6 of the due polls come too early.
void Link::Impl::adapt_outgoing_lag(std::uint32_t forwarded, std::uint64_t now,
                                    const std::array<std::uint64_t, 2>& due) {
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s) || due[s] == 0) continue;
    if ((forwarded >> s) & 1u) {
      if (!out_missed[s]) out_lag_ns[s] = std::max<std::int64_t>(0, out_lag_ns[s] - kLagDownNs);
      out_missed[s] = false;
    } else if (now >= due[s] && now < due[s] + kMaxCycleNs && !out_missed[s]) {
      out_lag_ns[s] = std::min(kMaxLagNs, out_lag_ns[s] + kLagUpNs);
      out_missed[s] = true;
    }
  }
}

std::uint32_t Link::Impl::forward_outgoing() {
  std::uint32_t forwarded = 0;
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      shm::TeleopCommand c{};
      if (!cmd_out_r[s].read_latest(c) || c.seq == last_out_source_seq[s]) continue;
      note_outgoing(s, c.seq, c.stamp_ns);
      forwarded |= 1u << s;
      publish_command(s, c);
    } else {
      shm::AvatarFeedback f{};
      if (!fb_out_r[s].read_latest(f) || f.seq == last_out_source_seq[s]) continue;
      note_outgoing(s, f.seq, f.stamp_ns);
      forwarded |= 1u << s;
      if (opt.tap == nullptr || opt.tap->forward_feedback(s, f)) publish_feedback(s, f);
    }
  }
  return forwarded;
}

void Link::Impl::publish_command(std::size_t s, const shm::TeleopCommand& c) {
  CmdMsg& m = cmd_msg;
  m.session = session;
  m.seq = ++tx_seq[s];
  m.source_stamp_ns = c.stamp_ns;
  m.source_seq = c.seq;
  m.flags = c.flags;
  std::memcpy(m.p_common_hand, c.p_common_hand, sizeof(m.p_common_hand));
  std::memcpy(m.quat_common_hand, c.quat_common_hand, sizeof(m.quat_common_hand));
  std::memcpy(m.twist_common_hand, c.V_common_hand, sizeof(m.twist_common_hand));
  std::memcpy(m.glove_q_rad, c.glove_q_rad, sizeof(m.glove_q_rad));
  std::memcpy(m.energy_in_j, c.energy_in_J, sizeof(m.energy_in_j));
  std::memcpy(m.energy_out_j, c.energy_out_J, sizeof(m.energy_out_j));
  m.send_time_ns = shm::monotonic_ns();
  dds_write(out_writer[s], &m);
}

// The feedback echoes the newest accepted command of its side (echo_seq, echo_send_time_ns and
// how long the avatar held it), so the operator measures the round trip without a clock offset.
void Link::Impl::publish_feedback(std::size_t s, const shm::AvatarFeedback& f) {
  FbMsg& m = fb_msg;
  m.session = session;
  m.seq = ++tx_seq[s];
  m.source_stamp_ns = f.stamp_ns;
  m.source_seq = f.seq;
  m.echo_seq = echo_seq[s];
  m.echo_send_time_ns = echo_send_ns[s];
  m.state = f.state;
  m.n_joints = f.n_joints;
  std::memcpy(m.wrench_hand, f.F_hand, sizeof(m.wrench_hand));
  std::memcpy(m.wrench_ext_hand, f.F_ext_hand, sizeof(m.wrench_ext_hand));
  std::memcpy(m.q_avatar_rad, f.q_avatar_rad, sizeof(m.q_avatar_rad));
  std::memcpy(m.finger_current_ma, f.finger_current_mA, sizeof(m.finger_current_ma));
  m.n_hand_channels = f.n_hand_channels;
  std::memcpy(m.energy_in_j, f.energy_in_J, sizeof(m.energy_in_j));
  std::memcpy(m.energy_out_j, f.energy_out_J, sizeof(m.energy_out_j));
  m.send_time_ns = shm::monotonic_ns();
  m.echo_hold_ns = echo_rx_ns[s] != 0 && m.send_time_ns > echo_rx_ns[s] ? m.send_time_ns - echo_rx_ns[s] : 0;
  dds_write(out_writer[s], &m);
}

}  // namespace telemand::daemon
