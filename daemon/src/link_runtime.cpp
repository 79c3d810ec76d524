#include "telemand/daemon/link_runtime.hpp"

#include "telemand/daemon/json.hpp"
#include "telemand/daemon/yaml_reader.hpp"

namespace telemand::daemon {

shm::RingSpec link_ring_spec() {
  return shm::RingSpec{kLinkRing, sizeof(LinkQuality), 16, shm::record_fingerprint<LinkQuality>(), false};
}

namespace {

std::string role_origin(const DaemonConfig& cfg) {
  return "role '" + std::string(role_name(cfg.role)) + "'" + (cfg.overrides.role ? " (--role)" : "");
}

}  // namespace

void check_link_config(const DaemonConfig& cfg) {
  if (cfg.role != Role::kBoth && cfg.clock == ClockMode::kLockstep) {
    throw ConfigError((cfg.overrides.clock ? std::string("--clock") : cfg.where("clock")) +
                      ": lockstep needs role both (role '" + role_name(cfg.role) +
                      "' talks to a peer daemon running on its own clock); use clock: realtime");
  }
  if (cfg.role != Role::kBoth && !cfg.link.security.enabled && !cfg.link.allow_insecure) {
    throw ConfigError(cfg.where("link.security.enabled") + ": " + role_origin(cfg) +
                      " links to its peer over DDS domain " + std::to_string(cfg.link.domain_id) +
                      ": expected link.security.enabled: true with its certificates (docs/link.md \"Security\", "
                      "tools/dds/make_identities.sh), or link.allow_insecure: true to accept an unauthenticated, "
                      "unencrypted link on a trusted network; found neither (anyone reaching the domain could "
                      "command the arms)");
  }
}

std::string insecure_link_warning(const DaemonConfig& cfg) {
  if (cfg.role == Role::kBoth || cfg.link.security.enabled) return {};
  return role_origin(cfg) +
         ": the link runs WITHOUT DDS Security (link.allow_insecure: true): no authentication, "
         "no encryption; anyone reaching DDS domain " +
         std::to_string(cfg.link.domain_id) + " can " +
         (cfg.role == Role::kAvatar ? "command this daemon's arms" : "feed this daemon's operator arms") +
         " (docs/link.md \"Security\")";
}

std::unique_ptr<Link> make_daemon_link(const DaemonConfig& cfg, const shm::Segment& segment,
                                       void (*log)(const char* level, const std::string& message)) {
  check_link_config(cfg);
  if (cfg.role == Role::kBoth) return nullptr;
  Link::Options o;
  o.role = cfg.role;
  const auto left =
      static_cast<std::size_t>(cfg.role == Role::kOperator ? shm::ArmId::kOperatorLeft : shm::ArmId::kAvatarLeft);
  const auto right =
      static_cast<std::size_t>(cfg.role == Role::kOperator ? shm::ArmId::kOperatorRight : shm::ArmId::kAvatarRight);
  o.side_mask = (cfg.arms[left].present ? 1u : 0u) | (cfg.arms[right].present ? 2u : 0u);
  return std::make_unique<Link>(cfg.link, o, segment, [log](const char* level, const std::string& m) {
    if (log != nullptr) log(level, m);
  });
}

void write_link_report(Json& j, const Link* link) {
  j.key("link").begin_object();
  j.key("enabled").value(link != nullptr);
  if (link == nullptr) {
    j.end_object();
    return;
  }
  const LinkQuality q = link->quality();
  j.key("state").value(q.state == static_cast<std::uint32_t>(LinkState::kUp) ? "up" : "down");
  j.key("secure").value((q.flags & kLinkFlagSecure) != 0);
  j.key("peer_alive").value(static_cast<std::uint64_t>(q.peer_alive));
  j.key("clock_offset_valid").value((q.flags & kLinkFlagOffsetValid) != 0);
  j.key("clock_offset_ms").value(static_cast<double>(q.clock_offset_ns) / 1e6);
  j.key("status_rtt_ms").value(static_cast<double>(q.status_rtt_ns) / 1e6);
  j.key("cmd_rtt_ms").value(q.cmd_rtt_ms);
  j.key("round_trip_ms").value(q.round_trip_ms);
  j.key("ff_gain").begin_array().value(q.ff_gain[0]).value(q.ff_gain[1]).end_array();
  j.key("link_downs").value(q.link_downs);
  j.key("deadline_missed").value(q.deadline_missed);
  j.key("liveliness_lost").value(q.liveliness_lost);
  j.key("security_rejections").value(link->security_rejections());
  j.key("sides").begin_object();
  for (std::size_t s = 0; s < 2; ++s) {
    if ((q.flags & (s == 0 ? kLinkFlagSideLeft : kLinkFlagSideRight)) == 0) continue;
    const LinkRxFigures& r = q.rx[s];
    j.key(s == 0 ? "left" : "right").begin_object();
    j.key("sent").value(q.tx[s]);
    j.key("received").value(r.received);
    j.key("lost").value(r.lost);
    j.key("out_of_order").value(r.out_of_order);
    j.key("duplicates").value(r.duplicates);
    j.key("stale").value(r.stale);
    j.key("foreign").value(r.foreign);
    j.key("invalid").value(r.invalid);
    j.key("latency_ms").begin_object();
    j.key("mean").value(r.latency_mean_ms);
    j.key("p50").value(r.latency_p50_ms);
    j.key("p99").value(r.latency_p99_ms);
    j.key("max").value(r.latency_max_ms);
    j.end_object();
    j.key("jitter_ms").value(r.jitter_ms);
    j.key("loss_ratio").value(r.loss_ratio);
    j.end_object();
  }
  j.end_object();
  j.end_object();
}

}  // namespace telemand::daemon
