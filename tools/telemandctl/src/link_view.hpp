// The split-deployment link's figures for `status` and `top`: the newest LinkQuality of the ring
// "link" (roles operator and avatar only; docs/link.md "Link quality", docs/shm.md "LinkQuality").
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "format.hpp"
#include "telemand/shm/json_writer.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/ring_names.hpp"
#include "telemand/shm/role.hpp"

namespace telemandctl {

using telemand::shm::LinkQuality;

/// Reader of the segment's "link" ring; none when the segment has no such ring of LinkQuality
/// records (role both, or a daemon without the link).
inline std::optional<telemand::shm::RingReader<LinkQuality>> open_link_ring(const Attached& a) {
  const auto dir = a.segment.directory();
  const auto* e = find_entry(dir, telemand::shm::kLinkRing);
  if (e == nullptr || !carries<LinkQuality>(*e)) return std::nullopt;
  return telemand::shm::RingReader<LinkQuality>(a.segment.ring(telemand::shm::kLinkRing));
}

namespace link_view {

inline bool is_operator(const LinkQuality& q) {
  return q.role == static_cast<std::uint32_t>(telemand::shm::Role::kOperator);
}
inline bool side_bridged(const LinkQuality& q, int side) {
  return (q.flags & (side == 0 ? telemand::shm::kLinkFlagSideLeft : telemand::shm::kLinkFlagSideRight)) != 0;
}
/// The direction this side receives (its rx figures) and the one the peer receives.
inline const char* rx_direction(const LinkQuality& q) {
  return is_operator(q) ? "avatar->operator" : "operator->avatar";
}
inline const char* peer_direction(const LinkQuality& q) {
  return is_operator(q) ? "operator->avatar" : "avatar->operator";
}
inline bool has_peer_status(const LinkQuality& q) {
  return q.peer_session != 0;
}
inline double record_age_ms(const LinkQuality& q) {
  const std::uint64_t now = monotonic_ns();
  return now > q.stamp_ns ? static_cast<double>(now - q.stamp_ns) / 1e6 : 0.0;
}

}  // namespace link_view

/// The summary line (state, security, liveliness, clock offset, round trip, totals) without a label.
/// A link without DDS Security (link.allow_insecure) says so in capitals.
inline std::string link_summary_text(const LinkQuality& q) {
  using namespace link_view;
  std::string s =
      strf("%s, %s%s, peer writers alive %u", role_label(q.role), q.state == 1 ? "up" : "DOWN",
           (q.flags & telemand::shm::kLinkFlagSecure) != 0 ? ", secure" : ", INSECURE (no DDS Security)", q.peer_alive);
  if ((q.flags & telemand::shm::kLinkFlagOffsetValid) != 0) {
    s += strf(", clock offset %+.3f ms (ping %.2f ms)", static_cast<double>(q.clock_offset_ns) / 1e6,
              static_cast<double>(q.status_rtt_ns) / 1e6);
  } else {
    s += ", clock offset not estimated yet";
  }
  s += strf(", round trip %.2f ms, downs %llu, deadline missed %llu, figures %.0f ms old", q.round_trip_ms,
            static_cast<unsigned long long>(q.link_downs), static_cast<unsigned long long>(q.deadline_missed),
            record_age_ms(q));
  return s;
}

/// One line per direction: the received direction per bridged side (with ff_gain on the
/// operator), then the peer's direction as the peer reports it. Each line starts with `indent`.
inline std::vector<std::string> link_direction_lines(const LinkQuality& q, const char* indent) {
  using namespace link_view;
  std::vector<std::string> lines;
  for (int s = 0; s < 2; ++s) {
    if (!side_bridged(q, s)) continue;
    const auto& r = q.rx[s];
    std::string l =
        strf("%s%-5s %-16s latency %.2f ms (p99 %.2f)  jitter %.2f ms  loss %.1f %%", indent, s == 0 ? "left" : "right",
             rx_direction(q), r.latency_mean_ms, r.latency_p99_ms, r.jitter_ms, r.loss_ratio * 100.0);
    if (is_operator(q)) l += strf("  ff_gain %.2f", q.ff_gain[s]);
    l += strf("  (received %llu, lost %llu, reordered %llu, stale %llu", static_cast<unsigned long long>(r.received),
              static_cast<unsigned long long>(r.lost), static_cast<unsigned long long>(r.out_of_order),
              static_cast<unsigned long long>(r.stale));
    l += r.invalid > 0 ? strf(", invalid %llu)", static_cast<unsigned long long>(r.invalid)) : std::string(")");
    lines.push_back(l);
  }
  if (has_peer_status(q)) {
    lines.push_back(strf("%s%-5s %-16s latency %.2f ms  jitter %.2f ms  loss %.1f %%  (as the peer reports it)", indent,
                         "peer", peer_direction(q), q.peer_rx_latency_ms, q.peer_rx_jitter_ms,
                         q.peer_rx_loss_ratio * 100.0));
  } else {
    lines.push_back(strf("%s%-5s %-16s no status from the peer yet", indent, "peer", peer_direction(q)));
  }
  return lines;
}

/// The "link" member: null without a link ring, {"record": false} before the first record.
inline void link_json(JsonWriter& w, bool ring_present, const std::optional<LinkQuality>& latest) {
  using namespace link_view;
  w.key("link");
  if (!ring_present) {
    w.null();
    return;
  }
  w.begin_object();
  w.field("record", latest.has_value());
  if (latest) {
    const LinkQuality& q = *latest;
    w.field("role", role_label(q.role));
    w.field("state", q.state == 1 ? "up" : "down");
    w.field("secure", (q.flags & telemand::shm::kLinkFlagSecure) != 0);
    w.field("peer_alive", q.peer_alive);
    w.field("record_age_ms", record_age_ms(q));
    w.field("clock_offset_valid", (q.flags & telemand::shm::kLinkFlagOffsetValid) != 0);
    w.field("clock_offset_ms", static_cast<double>(q.clock_offset_ns) / 1e6);
    w.field("status_rtt_ms", static_cast<double>(q.status_rtt_ns) / 1e6);
    w.field("cmd_rtt_ms", q.cmd_rtt_ms);
    w.field("round_trip_ms", q.round_trip_ms);
    w.field("link_downs", q.link_downs);
    w.field("deadline_missed", q.deadline_missed);
    w.field("liveliness_lost", q.liveliness_lost);
    if (is_operator(q)) {
      w.array_field("ff_gain", q.ff_gain, 2);
    } else {
      w.null_field("ff_gain");
    }
    w.field("rx_direction", rx_direction(q));
    w.key("rx");
    w.begin_object();
    for (int s = 0; s < 2; ++s) {
      if (!side_bridged(q, s)) continue;
      const auto& r = q.rx[s];
      w.key(s == 0 ? "left" : "right");
      w.begin_object();
      w.field("latency_mean_ms", r.latency_mean_ms);
      w.field("latency_p50_ms", r.latency_p50_ms);
      w.field("latency_p99_ms", r.latency_p99_ms);
      w.field("latency_max_ms", r.latency_max_ms);
      w.field("jitter_ms", r.jitter_ms);
      w.field("loss_ratio", r.loss_ratio);
      w.field("age_ms", r.age_ms);
      w.field("received", r.received);
      w.field("lost", r.lost);
      w.field("out_of_order", r.out_of_order);
      w.field("duplicates", r.duplicates);
      w.field("stale", r.stale);
      w.field("foreign", r.foreign);
      w.field("invalid", r.invalid);
      w.end_object();
    }
    w.end_object();
    w.field("peer_direction", peer_direction(q));
    w.key("peer_rx");
    if (has_peer_status(q)) {
      w.begin_object();
      w.field("latency_ms", q.peer_rx_latency_ms);
      w.field("jitter_ms", q.peer_rx_jitter_ms);
      w.field("loss_ratio", q.peer_rx_loss_ratio);
      w.end_object();
    } else {
      w.null();
    }
  }
  w.end_object();
}

}  // namespace telemandctl
