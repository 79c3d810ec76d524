// Link set-up: the DDS participant (liveliness lease, DDS Security), the topics with their QoS,
// readers, writers and the receive thread's waitset, and the rings the link reads and writes.
#include <dds/ddsrt/log.h>

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "link_impl.hpp"

namespace telemand::daemon {

namespace {

dds_duration_t ms_to_dds(double ms) {
  return static_cast<dds_duration_t>(ms * 1e6);
}

std::string dds_error(dds_return_t rc) {
  return std::string(dds_strretcode(rc)) + " (" + std::to_string(rc) + ")";
}

// Cyclone's log sink is process-wide: the first link installs it, every link counts what it sees.
struct LogHub {
  std::mutex mutex;
  std::vector<std::pair<void*, void (*)(void*, const char*, std::uint32_t)>> clients;
  bool installed = false;
};
LogHub& log_hub() {
  static LogHub hub;
  return hub;
}
void dds_log_callback(void*, const dds_log_data_t* d) {
  LogHub& hub = log_hub();
  std::lock_guard<std::mutex> lock(hub.mutex);
  for (auto& c : hub.clients) c.second(c.first, d->message, d->priority);
}
// The trace sink also receives errors and warnings (already seen by the log sink): only the
// discovery lines pass, where Cyclone reports endpoints of unauthenticated participants refused.
void dds_trace_callback(void* arg, const dds_log_data_t* d) {
  if ((d->priority & (DDS_LC_FATAL | DDS_LC_ERROR | DDS_LC_WARNING | DDS_LC_INFO)) == 0) dds_log_callback(arg, d);
}

// Appended to the Cyclone configuration of a secure link: discovery tracing into our trace sink
// (not a file), so refused unauthenticated participants are logged.
constexpr const char* kSecurityTraceXml =
    "<CycloneDDS><Domain id=\"any\"><Tracing><Category>discovery</Category><OutputFile>/dev/null</OutputFile>"
    "</Tracing></Domain></CycloneDDS>";

}  // namespace

void Link::Impl::attach_dds_log() {
  LogHub& hub = log_hub();
  std::lock_guard<std::mutex> lock(hub.mutex);
  hub.clients.emplace_back(this, &Impl::on_dds_log);
  if (!hub.installed) {
    hub.installed = true;
    dds_set_log_mask(DDS_LC_FATAL | DDS_LC_ERROR | DDS_LC_WARNING);
    dds_set_log_sink(&dds_log_callback, nullptr);
    dds_set_trace_sink(&dds_trace_callback, nullptr);
  }
}

void Link::Impl::detach_dds_log() {
  LogHub& hub = log_hub();
  std::lock_guard<std::mutex> lock(hub.mutex);
  std::erase_if(hub.clients, [&](const auto& c) { return c.first == this; });
}

dds_qos_t* Link::Impl::participant_qos() const {
  dds_qos_t* q = dds_create_qos();
  // Cyclone takes the participant's lease from its liveliness QoS: with a short lease a killed
  // peer's participant (and with it every automatic-liveliness writer) expires after lease_ms.
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, ms_to_dds(cfg.lease_ms));
  dds_qset_userdata(q, is_operator ? "telemand operator" : "telemand avatar", is_operator ? 17 : 15);
  if (cfg.security.enabled) {
    const LinkSecurityConfig& s = cfg.security;
    auto file = [](const std::string& p) { return "file:" + p; };
    const std::string dir = s.plugin_dir.empty() ? std::string() : s.plugin_dir + "/";
    dds_qset_prop(q, "dds.sec.auth.library.path", (dir + "libdds_security_auth.so").c_str());
    dds_qset_prop(q, "dds.sec.auth.library.init", "init_authentication");
    dds_qset_prop(q, "dds.sec.auth.library.finalize", "finalize_authentication");
    dds_qset_prop(q, "dds.sec.crypto.library.path", (dir + "libdds_security_crypto.so").c_str());
    dds_qset_prop(q, "dds.sec.crypto.library.init", "init_crypto");
    dds_qset_prop(q, "dds.sec.crypto.library.finalize", "finalize_crypto");
    dds_qset_prop(q, "dds.sec.access.library.path", (dir + "libdds_security_ac.so").c_str());
    dds_qset_prop(q, "dds.sec.access.library.init", "init_access_control");
    dds_qset_prop(q, "dds.sec.access.library.finalize", "finalize_access_control");
    dds_qset_prop(q, "dds.sec.auth.identity_ca", file(s.identity_ca).c_str());
    dds_qset_prop(q, "dds.sec.auth.identity_certificate", file(s.identity_certificate).c_str());
    dds_qset_prop(q, "dds.sec.auth.private_key", file(s.private_key).c_str());
    dds_qset_prop(q, "dds.sec.access.permissions_ca", file(s.permissions_ca).c_str());
    dds_qset_prop(q, "dds.sec.access.governance", file(s.governance).c_str());
    dds_qset_prop(q, "dds.sec.access.permissions", file(s.permissions).c_str());
  }
  return q;
}

void Link::Impl::create_entities(const shm::Segment& segment) {
  attach_dds_log();
  for (const auto& e : segment.directory()) {
    if (std::string(e.name) == kLinkRing) has_quality_ring = true;
    if (std::string(e.name) == shm::kEventsRing) has_event_ring = true;
  }
  if (has_event_ring)
    event_w = shm::RingWriter<shm::Event>(segment.ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()));
  if (has_quality_ring)
    quality_w = shm::RingWriter<LinkQuality>(segment.ring(kLinkRing, shm::record_fingerprint<LinkQuality>()));
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      cmd_out_r[s] = shm::RingReader<shm::TeleopCommand>(segment.ring(
          shm::command_ring_name(static_cast<std::uint32_t>(s)), shm::record_fingerprint<shm::TeleopCommand>()));
      fb_in_w[s] = shm::RingWriter<shm::AvatarFeedback>(segment.ring(
          shm::feedback_ring_name(static_cast<std::uint32_t>(s)), shm::record_fingerprint<shm::AvatarFeedback>()));
    } else {
      fb_out_r[s] = shm::RingReader<shm::AvatarFeedback>(segment.ring(
          shm::feedback_ring_name(static_cast<std::uint32_t>(s)), shm::record_fingerprint<shm::AvatarFeedback>()));
      cmd_in_w[s] = shm::RingWriter<shm::TeleopCommand>(segment.ring(
          shm::command_ring_name(static_cast<std::uint32_t>(s)), shm::record_fingerprint<shm::TeleopCommand>()));
    }
  }

  std::string uri = cfg.cyclonedds_uri;
  if (uri.empty() && std::getenv("CYCLONEDDS_URI") != nullptr) uri = std::getenv("CYCLONEDDS_URI");
  if (cfg.security.enabled) uri += (uri.empty() ? "" : ",") + std::string(kSecurityTraceXml);
  if (!uri.empty()) {
    const dds_entity_t dom = dds_create_domain(cfg.domain_id, uri.c_str());
    if (dom < 0 && dom != DDS_RETCODE_PRECONDITION_NOT_MET) {
      throw LinkError("link.cyclonedds_uri: Cyclone DDS refused the configuration: " + dds_error(dom));
    }
  }
  dds_qos_t* pq = participant_qos();
  participant = dds_create_participant(cfg.domain_id, pq, nullptr);
  dds_delete_qos(pq);
  if (participant < 0) {
    throw LinkError(std::string("link: creating the DDS participant failed: ") + dds_error(participant) +
                    (cfg.security.enabled ? " (check link.security.* files: certificate signed by identity_ca, "
                                            "governance/permissions signed by permissions_ca, subject in permissions)"
                                          : ""));
  }

  // 1 kHz control data: best effort + keep last 1 + volatile (a late sample is useless, never
  // retransmit it); deadline to count gaps; automatic liveliness with a short lease.
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_deadline(q, ms_to_dds(cfg.deadline_ms));
  dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, ms_to_dds(cfg.lease_ms));
  // Readers keep the last kTakeBatch samples, not 1: datagrams that arrive back to back (a
  // network queue releasing a burst, e.g. after jitter; measured with tools/udp_impair 30 ms +
  // 2 ms jitter: 6-12 % of the commands) would otherwise overwrite each other in the reader
  // before the receive thread takes them, and the overwritten ones would count as lost (gaps in
  // seq) although the network delivered them, lowering the gain curve's loss factor for nothing.
  // Writers keep last 1 (best effort never retransmits); history is not a matched (RxO) QoS.
  dds_qos_t* qr = dds_create_qos();
  dds_copy_qos(qr, q);
  dds_qset_history(qr, DDS_HISTORY_KEEP_LAST, static_cast<std::int32_t>(kTakeBatch));
  dds_qos_t* qs = dds_create_qos();
  dds_copy_qos(qs, q);
  dds_qset_deadline(qs, ms_to_dds(std::max(cfg.deadline_ms, 3000.0 / cfg.status_rate_hz)));
  auto check = [&](dds_entity_t e, const std::string& what) {
    if (e < 0) {
      dds_delete_qos(q);
      dds_delete_qos(qr);
      dds_delete_qos(qs);
      throw LinkError("link: creating " + what + " failed: " + dds_error(e) +
                      (cfg.security.enabled ? " (the permissions document may not allow it)" : ""));
    }
    return e;
  };
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    const std::string ct = link_command_topic(cfg.topic_prefix, kLinkSides[s]);
    const std::string ft = link_feedback_topic(cfg.topic_prefix, kLinkSides[s]);
    cmd_topic[s] =
        check(dds_create_topic(participant, &telemand_msgs_msg_dds__TeleopCommand__desc, ct.c_str(), q, nullptr),
              "topic " + ct);
    fb_topic[s] =
        check(dds_create_topic(participant, &telemand_msgs_msg_dds__AvatarFeedback__desc, ft.c_str(), q, nullptr),
              "topic " + ft);
    if (is_operator) {
      out_writer[s] = check(dds_create_writer(participant, cmd_topic[s], q, nullptr), "writer " + ct);
      in_reader[s] = check(dds_create_reader(participant, fb_topic[s], qr, nullptr), "reader " + ft);
    } else {
      out_writer[s] = check(dds_create_writer(participant, fb_topic[s], q, nullptr), "writer " + ft);
      in_reader[s] = check(dds_create_reader(participant, cmd_topic[s], qr, nullptr), "reader " + ct);
    }
  }
  const std::string st = link_status_topic(cfg.topic_prefix);
  status_topic = check(dds_create_topic(participant, &telemand_msgs_msg_dds__LinkStatus__desc, st.c_str(), qs, nullptr),
                       "topic " + st);
  status_writer = check(dds_create_writer(participant, status_topic, qs, nullptr), "writer " + st);
  status_reader = check(dds_create_reader(participant, status_topic, qs, nullptr), "reader " + st);
  dds_delete_qos(q);
  dds_delete_qos(qr);
  dds_delete_qos(qs);

  waitset = check(dds_create_waitset(participant), "waitset");
  stop_guard = check(dds_create_guardcondition(participant), "guard condition");
  dds_waitset_attach(waitset, stop_guard, 0);
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    in_cond[s] = check(dds_create_readcondition(in_reader[s], DDS_ANY_STATE), "read condition");
    dds_waitset_attach(waitset, in_cond[s], static_cast<dds_attach_t>(s + 1));
  }
  status_cond = check(dds_create_readcondition(status_reader, DDS_ANY_STATE), "read condition");
  dds_waitset_attach(waitset, status_cond, 3);
}

}  // namespace telemand::daemon
