// The link's own figures: LinkStatus to the peer (clock ping/pong and our receive figures) and
// from it, the link state (peer liveliness and fresh samples), the force-feedback gain per side
// and the LinkQuality snapshot (quality(), the "link" ring).
#include <algorithm>
#include <mutex>
#include <string>

#include "link_impl.hpp"
#include "telemand/shm/clock.hpp"

namespace telemand::daemon {

// A peer's LinkStatus: its session (a new one resets the clock filter), the echo of our last
// status (a clock offset sample) and its receive figures.
void Link::Impl::receive_status(const StatusMsg& m, std::uint64_t now) {
  // Our own writer's samples come back to our reader (same participant): ignore them, and the
  // status of a participant of our own role (a second operator is not our peer).
  if (m.session == session || m.role == static_cast<std::uint32_t>(opt.role)) return;
  if (m.session != peer_status_session) {
    const std::string text = std::string("link: peer ") +
                             (m.role == static_cast<std::uint32_t>(shm::Role::kOperator) ? "operator" : "avatar") +
                             " session " + std::to_string(m.session);
    if (log) log("info", text);
    event(shm::kEventLinkPeer, shm::EventSeverity::kInfo, text);
    clock.reset();
  }
  peer_status_session = m.session;
  peer_status_send_ns = m.send_time_ns;
  peer_status_rx_ns = now;
  peer_status = m;
  have_peer_status = true;
  if (m.echo_session == session && m.echo_send_time_ns != 0) {
    clock.add(m.echo_send_time_ns, m.echo_receive_time_ns, m.send_time_ns, now);
  }
}

void Link::Impl::publish_status() {
  StatusMsg m{};
  m.session = session;
  m.seq = ++status_seq;
  m.role = static_cast<std::uint32_t>(opt.role);
  m.flags = state == LinkState::kUp ? 1u : 0u;
  if (have_peer_status) {
    m.echo_session = peer_status_session;
    m.echo_send_time_ns = peer_status_send_ns;
    m.echo_receive_time_ns = peer_status_rx_ns;
  }
  // Our receive direction, summed over the sides (the peer reports it as "peer_rx").
  double lat = 0.0, jit = 0.0, loss = 0.0;
  int n = 0;
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    const LinkRxFigures& f = rx[s].figures();
    lat += f.latency_mean_ms;
    jit += f.jitter_ms;
    loss = std::max(loss, f.loss_ratio);
    m.rx_received += f.received;
    m.rx_lost += f.lost;
    m.rx_out_of_order += f.out_of_order;
    m.rx_stale += f.stale;
    ++n;
  }
  m.rx_latency_ms = n ? lat / n : 0.0;
  m.rx_jitter_ms = n ? jit / n : 0.0;
  m.rx_loss_ratio = loss;
  m.send_time_ns = shm::monotonic_ns();
  dds_write(status_writer, &m);
}

void Link::Impl::update_state(std::uint64_t now) {
  std::uint32_t alive = 0;
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    dds_liveliness_changed_status_t lc{};
    if (dds_get_liveliness_changed_status(in_reader[s], &lc) == DDS_RETCODE_OK) alive += lc.alive_count;
    dds_requested_deadline_missed_status_t dm{};
    if (dds_get_requested_deadline_missed_status(in_reader[s], &dm) == DDS_RETCODE_OK) deadline_missed = dm.total_count;
  }
  if (peer_alive > 0 && alive == 0) ++liveliness_lost;
  peer_alive = alive;
  bool fresh = false;
  const auto down_ns = static_cast<std::uint64_t>(cfg.down_after_ms * 1e6);
  for (std::size_t s = 0; s < 2; ++s) {
    if (side_on(s) && rx[s].has_accepted() && rx[s].last_accept_ns() + down_ns > now)
      fresh = true;  // drain stamps may be after now
  }
  const LinkState next = alive > 0 && fresh ? LinkState::kUp : LinkState::kDown;
  if (next != state) {
    std::string text;
    if (next == LinkState::kUp) {
      text = "link up: peer alive, samples fresh";
    } else {
      ++link_downs;
      last_down_ns = now;
      text = alive == 0
                 ? "link down: peer liveliness lost (lease " + std::to_string(static_cast<int>(cfg.lease_ms)) + " ms)"
                 : "link down: no sample for " + std::to_string(static_cast<int>(cfg.down_after_ms)) + " ms";
    }
    if (log) log(next == LinkState::kUp ? "info" : "warning", text);
    event(next == LinkState::kUp ? shm::kEventLinkUp : shm::kEventLinkDown,
          next == LinkState::kUp ? shm::EventSeverity::kInfo : shm::EventSeverity::kWarning, text);
    state = next;
  }
}

void Link::Impl::update_gain(std::uint64_t now) {
  const double dt = last_gain_ns ? static_cast<double>(now - last_gain_ns) * 1e-9 : 0.0;
  last_gain_ns = now;
  if (!is_operator) return;
  for (std::size_t s = 0; s < 2; ++s) {
    double target = 0.0;
    if (side_on(s) && state == LinkState::kUp) {
      const double loss = std::max(rx[s].figures().loss_ratio, have_peer_status ? peer_status.rx_loss_ratio : 0.0);
      target = ff_gain_target(cfg.ff_gain, quality.round_trip_ms, loss);
    }
    gain[s] = ff_gain_step(cfg.ff_gain, gain[s], target, dt);
  }
}

void Link::Impl::snapshot(std::uint64_t now, bool window_closed) {
  for (std::size_t s = 0; s < 2; ++s) flush_invalid(s, now);
  LinkQuality q = quality;
  q.stamp_ns = now;
  q.role = static_cast<std::uint32_t>(opt.role);
  q.state = static_cast<std::uint32_t>(state);
  q.flags = (cfg.security.enabled ? kLinkFlagSecure : 0u) | (clock.valid() ? kLinkFlagOffsetValid : 0u) |
            (side_on(0) ? kLinkFlagSideLeft : 0u) | (side_on(1) ? kLinkFlagSideRight : 0u);
  q.peer_alive = peer_alive;
  q.session = session;
  q.peer_session = peer_status_session;
  q.clock_offset_ns = clock.offset_ns();
  q.status_rtt_ns = clock.delay_ns();
  if (window_closed) {
    if (!window_rtt_ms.empty()) {
      double sum = 0.0;
      for (double v : window_rtt_ms) sum += v;
      q.cmd_rtt_ms = sum / static_cast<double>(window_rtt_ms.size());
      window_rtt_ms.clear();
    }
    double one_way = 0.0;
    int n = 0;
    for (std::size_t s = 0; s < 2; ++s) {
      if (side_on(s) && rx[s].figures().window_samples > 0) {
        one_way += rx[s].figures().latency_mean_ms;
        ++n;
      }
    }
    // Round trip for the gain curve: the measured echo when there is one (no clock offset needed),
    // else our one-way latency plus the peer's.
    if (is_operator && q.cmd_rtt_ms > 0.0) {
      q.round_trip_ms = q.cmd_rtt_ms;
    } else if (n > 0 && clock.valid()) {
      q.round_trip_ms = one_way / n + (have_peer_status ? peer_status.rx_latency_ms : 0.0);
    }
  }
  q.ff_gain[0] = gain[0];
  q.ff_gain[1] = gain[1];
  if (have_peer_status) {
    q.peer_rx_latency_ms = peer_status.rx_latency_ms;
    q.peer_rx_jitter_ms = peer_status.rx_jitter_ms;
    q.peer_rx_loss_ratio = peer_status.rx_loss_ratio;
  }
  q.tx[0] = tx_seq[0];
  q.tx[1] = tx_seq[1];
  q.link_downs = link_downs;
  q.deadline_missed = deadline_missed;
  q.liveliness_lost = liveliness_lost;
  q.last_down_ns = last_down_ns;
  for (std::size_t s = 0; s < 2; ++s) q.rx[s] = rx[s].figures();
  for (std::size_t s = 0; s < 2; ++s)
    q.rx[s].age_ms =
        rx[s].has_accepted() ? static_cast<double>(now - std::min(now, rx[s].last_accept_ns())) * 1e-6 : -1.0;
  {
    std::lock_guard<std::mutex> lock(mutex);
    quality = q;
  }
  if (has_quality_ring) quality_w.publish(q);
}

}  // namespace telemand::daemon
