#include "telemand/daemon/link.hpp"

#include <dds/dds.h>
#include <dds/ddsrt/log.h>
#include <sys/prctl.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <mutex>
#include <numeric>
#include <random>
#include <thread>

#include "telemand/shm/clock.hpp"
#include "telemand/shm/segment.hpp"
#include "telemand_msgs.h"

namespace telemand::daemon {

using namespace shm::events;  // the kEvent* codes (shm/events.hpp)

std::string link_command_topic(const std::string& prefix, const char* side) {
  return prefix + "/" + side + "/teleop_command";
}
std::string link_feedback_topic(const std::string& prefix, const char* side) {
  return prefix + "/" + side + "/avatar_feedback";
}
std::string link_status_topic(const std::string& prefix) {
  return prefix + "/link_status";
}

namespace {

using CmdMsg = telemand_msgs_msg_dds__TeleopCommand_;
using FbMsg = telemand_msgs_msg_dds__AvatarFeedback_;
using StatusMsg = telemand_msgs_msg_dds__LinkStatus_;

constexpr std::array<const char*, 2> kSides = {"left", "right"};
constexpr std::size_t kTakeBatch = 16;
// Phase-aligned polling (Link::Impl::next_outgoing_poll): the lag from a record's stamp to its
// publication starts at 30 us (an arm cycle's compute, docs/BENCHMARKS.md) and adapts in steps,
// within [0, 400] us; a record not there when due is looked for again every 50 us; the alignment
// holds while the newest stamp is less than 10 ms old and one cycle is 0.2-10 ms.
constexpr std::int64_t kInitialLagNs = 30'000;
constexpr std::int64_t kMaxLagNs = 400'000;
constexpr std::int64_t kLagUpNs = 10'000, kLagDownNs = 2'000;
constexpr std::uint64_t kRetryNs = 50'000;
constexpr std::uint64_t kAlignedForNs = 10'000'000;
constexpr std::uint64_t kMinCycleNs = 200'000, kMaxCycleNs = 10'000'000;

dds_duration_t ms_to_dds(double ms) {
  return static_cast<dds_duration_t>(ms * 1e6);
}

std::string dds_error(dds_return_t rc) {
  return std::string(dds_strretcode(rc)) + " (" + std::to_string(rc) + ")";
}

// A received goal orientation whose norm is off by more than this is refused, not renormalised.
constexpr double kUnitQuatTolerance = 1e-3;

// Content checks of a received sample: "" when it can be applied, else what is wrong, naming the
// field, what was found and what was expected (the link's warning and event text).
std::string bad_reals(const char* field, const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) {
      char b[128];
      std::snprintf(b, sizeof(b), "%s[%zu] is %g (expected a finite number)", field, i, v[i]);
      return b;
    }
  }
  return "";
}

// The pose and twist are looked at only when the command carries a pose (flags bit 0): an operator
// arm in fault sends commands without one (flags bit 5, docs/safety.md).
std::string check_command(const CmdMsg& m) {
  if ((m.flags & shm::kCmdPoseValid) == 0) return (m.flags & shm::kCmdGloveValid) != 0 ? bad_reals("glove_q_rad", m.glove_q_rad, shm::kGloveJoints) : "";
  std::string why = bad_reals("p_common_hand", m.p_common_hand, 3);
  if (why.empty()) why = bad_reals("quat_common_hand", m.quat_common_hand, 4);
  if (why.empty()) {
    const double* qv = m.quat_common_hand;
    const double n = std::sqrt(std::inner_product(qv, qv + 4, qv, 0.0));
    if (!(std::abs(n - 1.0) <= kUnitQuatTolerance)) {
      char b[128];
      std::snprintf(b, sizeof(b), "quat_common_hand has norm %.6f (expected a unit quaternion, within %g)", n,
                    kUnitQuatTolerance);
      why = b;
    }
  }
  if (why.empty()) why = bad_reals("twist_common_hand", m.twist_common_hand, 6);
  if (why.empty()) why = bad_reals("glove_q_rad", m.glove_q_rad, shm::kGloveJoints);
  return why;
}

std::string check_feedback(const FbMsg& m) {
  char b[128];
  if (m.state > static_cast<std::uint32_t>(shm::ArmState::kFault)) {
    std::snprintf(b, sizeof(b), "state %u (expected an ArmState, 0 to %u)", m.state,
                  static_cast<unsigned>(shm::ArmState::kFault));
    return b;
  }
  if (m.n_joints > shm::kMaxJoints) {
    std::snprintf(b, sizeof(b), "n_joints %u (expected at most %u)", m.n_joints, shm::kMaxJoints);
    return b;
  }
  if (m.n_hand_channels > shm::kMaxHandChannels) {
    std::snprintf(b, sizeof(b), "n_hand_channels %u (expected at most %u)", m.n_hand_channels, shm::kMaxHandChannels);
    return b;
  }
  std::string why = bad_reals("wrench_hand", m.wrench_hand, 6);
  if (why.empty()) why = bad_reals("wrench_ext_hand", m.wrench_ext_hand, 6);
  if (why.empty()) why = bad_reals("q_avatar_rad", m.q_avatar_rad, m.n_joints);
  if (why.empty()) why = bad_reals("finger_current_ma", m.finger_current_ma, m.n_hand_channels);
  return why;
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

struct Link::Impl {
  LinkConfig cfg;
  Options opt;
  LogFn log;
  std::uint64_t session = 0;
  bool is_operator = true;

  dds_entity_t participant = 0;
  dds_entity_t waitset = 0;
  dds_entity_t stop_guard = 0;
  std::array<dds_entity_t, 2> cmd_topic{}, fb_topic{};
  dds_entity_t status_topic = 0;
  std::array<dds_entity_t, 2> out_writer{};  // operator: commands; avatar: feedback
  std::array<dds_entity_t, 2> in_reader{};   // operator: feedback; avatar: commands
  std::array<dds_entity_t, 2> in_cond{};
  dds_entity_t status_writer = 0, status_reader = 0, status_cond = 0;

  // shm
  std::array<shm::RingReader<shm::TeleopCommand>, 2> cmd_out_r;
  std::array<shm::RingWriter<shm::TeleopCommand>, 2> cmd_in_w;
  std::array<shm::RingReader<shm::AvatarFeedback>, 2> fb_out_r;
  std::array<shm::RingWriter<shm::AvatarFeedback>, 2> fb_in_w;
  shm::RingWriter<LinkQuality> quality_w;
  shm::RingWriter<shm::Event> event_w;
  bool has_quality_ring = false, has_event_ring = false;

  // state (link thread only, except what `mutex` guards)
  std::array<std::uint64_t, 2> last_out_source_seq{};
  // Phase-aligned polling of the outgoing rings (run_poll): the arm threads publish once per cycle
  // at a steady phase, so the poll thread sleeps until the next record is due instead of finding
  // it up to a whole poll period late. Per side: stamp and period of the records, and the learned
  // lag from a record's stamp (its cycle's start) to the moment it is in the ring.
  std::array<std::uint64_t, 2> out_stamp_ns{}, out_period_ns{};
  std::array<std::int64_t, 2> out_lag_ns{kInitialLagNs, kInitialLagNs};
  std::array<bool, 2> out_missed{};
  std::array<std::uint64_t, 2> tx_seq{};
  std::array<std::uint64_t, 2> ring_seq{};
  std::uint64_t status_seq = 0;
  std::array<RxTracker, 2> rx{RxTracker(0, 0), RxTracker(0, 0)};
  ClockOffsetEstimator clock;
  // Last peer status (for the echo in ours and the peer's figures).
  std::uint64_t peer_status_session = 0, peer_status_send_ns = 0, peer_status_rx_ns = 0;
  bool have_peer_status = false;
  StatusMsg peer_status{};
  // Avatar: newest accepted command per side (echo in the feedback).
  std::array<std::uint64_t, 2> echo_seq{}, echo_send_ns{}, echo_rx_ns{};
  std::array<shm::AvatarFeedback, 2> last_fb{};
  // Operator: command round trips over the window.
  std::vector<double> window_rtt_ms;
  std::vector<std::uint64_t> rtt_record, ring_rtt_record;
  std::array<double, 2> gain{0.0, 0.0};
  std::uint64_t last_gain_ns = 0;
  LinkState state = LinkState::kDown;
  std::uint32_t peer_alive = 0;
  std::uint64_t deadline_missed = 0, liveliness_lost = 0, link_downs = 0, last_down_ns = 0;
  LinkQuality quality{};
  mutable std::mutex mutex;  // quality snapshot, rtt_record
  std::thread thread, rx_thread;
  std::mutex state_mutex;  // everything the two link threads share (all link state above)
  std::atomic<bool> stop_flag{false};
  std::atomic<std::uint64_t> security_log_count{0};
  std::atomic<std::uint64_t> last_security_log_ns{0};

  CmdMsg cmd_msg{};
  FbMsg fb_msg{};
  std::array<CmdMsg, kTakeBatch> cmd_buf{};
  std::array<FbMsg, kTakeBatch> fb_buf{};
  std::array<StatusMsg, kTakeBatch> status_buf{};
  std::array<void*, kTakeBatch> ptrs{};
  std::array<dds_sample_info_t, kTakeBatch> infos{};

  bool side_on(std::size_t s) const { return (opt.side_mask >> s) & 1u; }
  void create_entities(const shm::Segment& segment);
  dds_qos_t* participant_qos() const;
  void run_receive();
  void run_poll();
  void drain(std::uint64_t now);
  void discard_pending();
  void drain_commands(std::size_t side);
  void drain_feedback(std::size_t side);
  void drain_status();
  /// Forwards the newest outgoing record of each side; bit s set when side s had a new one.
  std::uint32_t forward_outgoing(std::uint64_t now);
  void note_outgoing(std::size_t side, std::uint64_t seq, std::uint64_t stamp_ns);
  std::uint64_t next_outgoing_poll(std::uint64_t now, std::uint64_t regular_ns) const;
  std::uint64_t outgoing_due(std::size_t side) const;
  void adapt_outgoing_lag(std::uint32_t forwarded, std::uint64_t now, const std::array<std::uint64_t, 2>& due);
  void publish_feedback(std::size_t side, const shm::AvatarFeedback& f, std::uint64_t now);
  void publish_status(std::uint64_t now);
  void update_state(std::uint64_t now);
  void update_gain(std::uint64_t now);
  void snapshot(std::uint64_t now, bool window_closed);
  void event(std::uint32_t code, shm::EventSeverity sev, const std::string& text);
  void report_invalid(std::size_t s, const char* type, const std::string& why, std::uint64_t now);
  void flush_invalid(std::size_t s, std::uint64_t now);
  std::array<std::uint64_t, 2> invalid_unreported{}, invalid_log_ns{};
  std::array<std::string, 2> invalid_type, invalid_why;
  static void on_dds_log(void* self, const char* message, std::uint32_t priority);
};

void Link::Impl::on_dds_log(void* self, const char* message, std::uint32_t priority) {
  auto* m = static_cast<Impl*>(self);
  if (message == nullptr) return;
  std::string text(message);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const bool problem = (priority & (DDS_LC_FATAL | DDS_LC_ERROR | DDS_LC_WARNING)) != 0;
  // Refusals by DDS Security: failed authentication handshakes (warnings) and endpoints of
  // participants without a valid identity (discovery trace: "Non secure remote writer ... is not
  // allowed"). Logged and turned into events so an attempt leaves a trace; rate limited.
  const bool refusal = (text.find("andshake") != std::string::npos && text.find("fail") != std::string::npos) ||
                       text.find("Non secure remote") != std::string::npos ||
                       text.find("not allowed") != std::string::npos;
  if (!problem && !refusal) return;
  if (refusal) m->security_log_count.fetch_add(1, std::memory_order_relaxed);
  const std::uint64_t now = shm::monotonic_ns();
  const std::uint64_t last = m->last_security_log_ns.load(std::memory_order_relaxed);
  if (refusal && last != 0 && now - last < 1'000'000'000ull) return;  // at most one line a second
  if (refusal) m->last_security_log_ns.store(now, std::memory_order_relaxed);
  const auto p = text.find("dq.builtin: ");
  if (p != std::string::npos) text = text.substr(p + 12);
  const std::string what = refusal ? "dds security refused: " + text : "dds: " + text;
  if (m->log) m->log(refusal || (priority & DDS_LC_WARNING) ? "warning" : "error", what);
  if (refusal) m->event(kEventLinkSecurity, shm::EventSeverity::kWarning, what);
}

// An invalid sample (check_command / check_feedback): the first at once, then at most one warning
// and event a second per side, with the count since the previous one and the latest reason
// (flush_invalid, also called from snapshot(), so the last ones are reported too).
void Link::Impl::report_invalid(std::size_t s, const char* type, const std::string& why, std::uint64_t now) {
  ++invalid_unreported[s];
  invalid_type[s] = type;
  invalid_why[s] = why;
  flush_invalid(s, now);
}

void Link::Impl::flush_invalid(std::size_t s, std::uint64_t now) {
  if (invalid_unreported[s] == 0) return;
  if (invalid_log_ns[s] != 0 && now - invalid_log_ns[s] < 1'000'000'000ull) return;
  const std::uint64_t n = invalid_unreported[s];
  const std::string text = "link: dropped " + std::to_string(n) + " invalid " + invalid_type[s] + (n == 1 ? "" : "s") +
                           " (" + (s == 0 ? "left" : "right") + "): " + invalid_why[s];
  invalid_log_ns[s] = now;
  invalid_unreported[s] = 0;
  if (log) log("warning", text);
  event(kEventLinkInvalid, shm::EventSeverity::kWarning, text);
}

void Link::Impl::event(std::uint32_t code, shm::EventSeverity sev, const std::string& text) {
  if (!has_event_ring) return;
  shm::Event e{};
  e.stamp_ns = shm::monotonic_ns();
  e.arm = 0xFFFFFFFFu;
  e.severity = static_cast<std::uint32_t>(sev);
  e.code = code;
  std::snprintf(e.text, sizeof(e.text), "%s", text.c_str());
  event_w.publish(e);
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
  {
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
  for (const auto& e : segment.directory()) {
    if (std::string(e.name) == kLinkRing) has_quality_ring = true;
    if (std::string(e.name) == shm::kEventsRing) has_event_ring = true;
  }
  if (has_event_ring)
    event_w = shm::RingWriter<shm::Event>(segment.ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()));
  if (has_quality_ring) quality_w = shm::RingWriter<LinkQuality>(segment.ring(kLinkRing, shm::record_fingerprint<LinkQuality>()));
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    const std::string side = kSides[s];
    if (is_operator) {
      cmd_out_r[s] = shm::RingReader<shm::TeleopCommand>(
          segment.ring("cmd." + side, shm::record_fingerprint<shm::TeleopCommand>()));
      fb_in_w[s] = shm::RingWriter<shm::AvatarFeedback>(
          segment.ring("fb." + side, shm::record_fingerprint<shm::AvatarFeedback>()));
    } else {
      fb_out_r[s] = shm::RingReader<shm::AvatarFeedback>(
          segment.ring("fb." + side, shm::record_fingerprint<shm::AvatarFeedback>()));
      cmd_in_w[s] = shm::RingWriter<shm::TeleopCommand>(
          segment.ring("cmd." + side, shm::record_fingerprint<shm::TeleopCommand>()));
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
    const std::string ct = link_command_topic(cfg.topic_prefix, kSides[s]);
    const std::string ft = link_feedback_topic(cfg.topic_prefix, kSides[s]);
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

void Link::Impl::drain_commands(std::size_t s) {
  for (std::size_t i = 0; i < kTakeBatch; ++i) ptrs[i] = &cmd_buf[i];
  for (;;) {
    const dds_return_t n = dds_take(in_reader[s], ptrs.data(), infos.data(), kTakeBatch, kTakeBatch);
    if (n <= 0) return;
    const std::uint64_t now = shm::monotonic_ns();
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[static_cast<std::size_t>(i)].valid_data) continue;
      const CmdMsg& m = cmd_buf[static_cast<std::size_t>(i)];
      const RxTracker::Verdict v =
          rx[s].on_sample(m.session, m.seq, m.send_time_ns, now, clock.valid(), clock.offset_ns());
      if (v != RxTracker::Verdict::kAccept) continue;
      if (const std::string why = check_command(m); !why.empty()) {
        rx[s].on_invalid();
        report_invalid(s, "TeleopCommand", why, now);
        continue;
      }
      shm::TeleopCommand c{};
      c.stamp_ns = m.source_stamp_ns;
      c.seq = ++ring_seq[s];
      c.flags = m.flags;
      std::memcpy(c.p_common_hand, m.p_common_hand, sizeof(c.p_common_hand));
      std::memcpy(c.quat_common_hand, m.quat_common_hand, sizeof(c.quat_common_hand));
      std::memcpy(c.V_common_hand, m.twist_common_hand, sizeof(c.V_common_hand));
      std::memcpy(c.glove_q_rad, m.glove_q_rad, sizeof(c.glove_q_rad));
      cmd_in_w[s].publish(c);
      echo_seq[s] = m.seq;
      echo_send_ns[s] = m.send_time_ns;
      echo_rx_ns[s] = now;
      if (opt.echo) {
        // Benchmark echo: the feedback carries the command's shm stamp as its source stamp, so the
        // operator can also time the round trip from its command ring (its polling included).
        shm::AvatarFeedback f = last_fb[s];
        f.stamp_ns = m.source_stamp_ns;
        publish_feedback(s, f, shm::monotonic_ns());
      }
    }
    if (static_cast<std::size_t>(n) < kTakeBatch) return;
  }
}

void Link::Impl::drain_feedback(std::size_t s) {
  for (std::size_t i = 0; i < kTakeBatch; ++i) ptrs[i] = &fb_buf[i];
  for (;;) {
    const dds_return_t n = dds_take(in_reader[s], ptrs.data(), infos.data(), kTakeBatch, kTakeBatch);
    if (n <= 0) return;
    const std::uint64_t now = shm::monotonic_ns();
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[static_cast<std::size_t>(i)].valid_data) continue;
      const FbMsg& m = fb_buf[static_cast<std::size_t>(i)];
      const RxTracker::Verdict v =
          rx[s].on_sample(m.session, m.seq, m.send_time_ns, now, clock.valid(), clock.offset_ns());
      if (v != RxTracker::Verdict::kAccept) continue;
      // Network round trip of the command this feedback echoes: both stamps are ours, minus the
      // time the avatar held it (needs no clock offset).
      if (m.echo_seq != 0 && m.echo_send_time_ns != 0 && m.echo_send_time_ns <= now) {
        const std::uint64_t total = now - m.echo_send_time_ns;
        const std::uint64_t rtt = total > m.echo_hold_ns ? total - m.echo_hold_ns : 0;
        window_rtt_ms.push_back(static_cast<double>(rtt) * 1e-6);
        if (opt.record_rtt) {  // the whole round trip, avatar processing included (benchmark)
          std::lock_guard<std::mutex> lock(mutex);
          if (rtt_record.size() < 1'000'000) rtt_record.push_back(total);
          if (opt.echo_stamp && m.source_stamp_ns != 0 && m.source_stamp_ns <= now &&
              ring_rtt_record.size() < 1'000'000)
            ring_rtt_record.push_back(now - m.source_stamp_ns);
        }
      }
      if (const std::string why = check_feedback(m); !why.empty()) {
        rx[s].on_invalid();
        report_invalid(s, "AvatarFeedback", why, now);
        continue;
      }
      shm::AvatarFeedback f{};
      f.stamp_ns = m.source_stamp_ns;
      f.seq = ++ring_seq[s];
      f.state = m.state;
      f.n_joints = m.n_joints;
      std::memcpy(f.F_hand, m.wrench_hand, sizeof(f.F_hand));
      std::memcpy(f.F_ext_hand, m.wrench_ext_hand, sizeof(f.F_ext_hand));
      std::memcpy(f.q_avatar_rad, m.q_avatar_rad, sizeof(f.q_avatar_rad));
      std::memcpy(f.finger_current_mA, m.finger_current_ma, sizeof(f.finger_current_mA));
      f.n_hand_channels = m.n_hand_channels;
      fb_in_w[s].publish(f);
    }
    if (static_cast<std::size_t>(n) < kTakeBatch) return;
  }
}

void Link::Impl::drain_status() {
  for (std::size_t i = 0; i < kTakeBatch; ++i) ptrs[i] = &status_buf[i];
  for (;;) {
    const dds_return_t n = dds_take(status_reader, ptrs.data(), infos.data(), kTakeBatch, kTakeBatch);
    if (n <= 0) return;
    const std::uint64_t now = shm::monotonic_ns();
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[static_cast<std::size_t>(i)].valid_data) continue;
      const StatusMsg& m = status_buf[static_cast<std::size_t>(i)];
      // Our own writer's samples come back to our reader (same participant): ignore them, and the
      // status of a participant of our own role (a second operator is not our peer).
      if (m.session == session || m.role == static_cast<std::uint32_t>(opt.role)) continue;
      if (m.session != peer_status_session) {
        if (log)
          log("info", std::string("link: peer ") + (m.role == 1 ? "operator" : "avatar") + " session " +
                          std::to_string(m.session));
        event(kEventLinkPeer, shm::EventSeverity::kInfo,
              std::string("link: peer ") + (m.role == 1 ? "operator" : "avatar") + " session " +
                  std::to_string(m.session));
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
    if (static_cast<std::size_t>(n) < kTakeBatch) return;
  }
}

void Link::Impl::discard_pending() {
  auto discard = [this](dds_entity_t reader, void* buf, std::size_t size) {
    if (reader <= 0) return;
    for (std::size_t i = 0; i < kTakeBatch; ++i) ptrs[i] = static_cast<char*>(buf) + i * size;
    while (dds_take(reader, ptrs.data(), infos.data(), kTakeBatch, kTakeBatch) > 0) {
    }
  };
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      discard(in_reader[s], fb_buf.data(), sizeof(FbMsg));
    } else {
      discard(in_reader[s], cmd_buf.data(), sizeof(CmdMsg));
    }
  }
  discard(status_reader, status_buf.data(), sizeof(StatusMsg));
}

void Link::Impl::drain(std::uint64_t) {
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      drain_feedback(s);
    } else {
      drain_commands(s);
    }
  }
  drain_status();
}

void Link::Impl::publish_feedback(std::size_t s, const shm::AvatarFeedback& f, std::uint64_t now) {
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
  m.send_time_ns = shm::monotonic_ns();
  m.echo_hold_ns = echo_rx_ns[s] != 0 && m.send_time_ns > echo_rx_ns[s] ? m.send_time_ns - echo_rx_ns[s] : 0;
  (void)now;
  dds_write(out_writer[s], &m);
}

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

std::uint32_t Link::Impl::forward_outgoing(std::uint64_t now) {
  std::uint32_t forwarded = 0;
  for (std::size_t s = 0; s < 2; ++s) {
    if (!side_on(s)) continue;
    if (is_operator) {
      shm::TeleopCommand c{};
      if (!cmd_out_r[s].read_latest(c) || c.seq == last_out_source_seq[s]) continue;
      note_outgoing(s, c.seq, c.stamp_ns);
      forwarded |= 1u << s;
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
      m.send_time_ns = shm::monotonic_ns();
      dds_write(out_writer[s], &m);
    } else {
      shm::AvatarFeedback f{};
      if (!fb_out_r[s].read_latest(f) || f.seq == last_out_source_seq[s]) continue;
      note_outgoing(s, f.seq, f.stamp_ns);
      forwarded |= 1u << s;
      last_fb[s] = f;
      if (!opt.echo) publish_feedback(s, f, now);
    }
  }
  return forwarded;
}

void Link::Impl::publish_status(std::uint64_t now) {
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
  (void)now;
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
    event(next == LinkState::kUp ? kEventLinkUp : kEventLinkDown,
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

// Receive thread: blocks in the waitset and handles samples the moment they arrive (a thread that
// mostly sleeps is woken promptly by the scheduler; a polling one is not, on a loaded machine).
void Link::Impl::run_receive() {
  {
    // Samples that reached the readers between their creation and this thread's start have no
    // arrival time: a command could be older than it looks, and a peer status stamped now would
    // feed the clock filter a late t2 (offset error of half the wait; seen as +28 ms for 1 s
    // after a peer restart). Drop them; the next ones come within a cycle / a status period.
    std::lock_guard<std::mutex> lock(state_mutex);
    discard_pending();
  }
  while (!stop_flag.load(std::memory_order_relaxed)) {
    dds_waitset_wait(waitset, nullptr, 0, DDS_MSECS(100));
    if (stop_flag.load(std::memory_order_relaxed)) break;
    std::lock_guard<std::mutex> lock(state_mutex);
    drain(shm::monotonic_ns());
  }
}

// Poll thread: the outgoing shm rings (the arm threads cannot wake anyone: no system calls in the
// cycle), link state, gain, statistics windows, LinkStatus and the LinkQuality record. It wakes
// when the next outgoing record is due (phase-aligned, next_outgoing_poll), at the latest every
// link.poll_period_us.
void Link::Impl::run_poll() {
  // Timer slack (default 50 us for SCHED_OTHER) would make every aligned wake-up late.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  const auto poll_ns = static_cast<std::uint64_t>(cfg.poll_period_us) * 1000u;
  const auto status_ns = static_cast<std::uint64_t>(1e9 / cfg.status_rate_hz);
  const auto window_ns = static_cast<std::uint64_t>(cfg.window_s * 1e9);
  std::uint64_t now = shm::monotonic_ns();
  std::uint64_t next_poll = now, next_status = now, next_window = now + window_ns, next_snapshot = now;
  while (!stop_flag.load(std::memory_order_relaxed)) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(next_poll / 1'000'000'000ull);
    ts.tv_nsec = static_cast<long>(next_poll % 1'000'000'000ull);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    now = shm::monotonic_ns();
    std::lock_guard<std::mutex> lock(state_mutex);
    const std::array<std::uint64_t, 2> due = {outgoing_due(0), outgoing_due(1)};
    adapt_outgoing_lag(forward_outgoing(now), now, due);
    update_state(now);
    update_gain(now);
    next_poll = cfg.poll_aligned ? next_outgoing_poll(shm::monotonic_ns(), poll_ns) : now + poll_ns;
    bool window_closed = false;
    if (now >= next_window) {
      for (auto& r : rx) r.close_window(now);
      window_closed = true;
      next_window += window_ns;
      if (next_window <= now) next_window = now + window_ns;
    }
    if (now >= next_status) {
      publish_status(now);
      next_status += status_ns;
      if (next_status <= now) next_status = now + status_ns;
    }
    if (window_closed || now >= next_snapshot) {
      snapshot(now, window_closed);
      next_snapshot = now + status_ns;
    }
  }
}

Link::Link(const LinkConfig& config, const Options& options, const shm::Segment& segment, LogFn log)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.cfg = config;
  m.opt = options;
  m.log = std::move(log);
  m.is_operator = options.role == LinkRole::kOperator;
  std::random_device rd;
  m.session = (static_cast<std::uint64_t>(rd()) << 32 | rd()) | 1u;  // never 0 ("none")
  const auto stale_ns = static_cast<std::uint64_t>(config.stale_ms * 1e6);
  const auto session_ns = static_cast<std::uint64_t>(config.down_after_ms * 1e6);
  m.rx = {RxTracker(stale_ns, session_ns), RxTracker(stale_ns, session_ns)};
  m.window_rtt_ms.reserve(1 << 16);
  try {
    m.create_entities(segment);
  } catch (...) {
    if (m.participant > 0) dds_delete(m.participant);
    m.participant = 0;
    LogHub& hub = log_hub();
    std::lock_guard<std::mutex> lock(hub.mutex);
    std::erase_if(hub.clients, [&](const auto& c) { return c.first == &m; });
    throw;
  }
  m.snapshot(shm::monotonic_ns(), false);
}

Link::~Link() {
  stop();
  if (impl_->participant > 0) dds_delete(impl_->participant);
  LogHub& hub = log_hub();
  std::lock_guard<std::mutex> lock(hub.mutex);
  std::erase_if(hub.clients, [&](const auto& c) { return c.first == impl_.get(); });
}

void Link::start() {
  if (impl_->thread.joinable()) return;
  impl_->stop_flag.store(false);
  impl_->rx_thread = std::thread([m = impl_.get()] {
    pthread_setname_np(pthread_self(), "tm-link-rx");
    m->run_receive();
  });
  impl_->thread = std::thread([m = impl_.get()] {
    pthread_setname_np(pthread_self(), "tm-link");
    m->run_poll();
  });
}

void Link::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->stop_flag.store(true);
  dds_set_guardcondition(impl_->stop_guard, true);
  impl_->thread.join();
  impl_->rx_thread.join();
  dds_set_guardcondition(impl_->stop_guard, false);
}

LinkQuality Link::quality() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->quality;
}

std::vector<std::uint64_t> Link::take_rtt_samples() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<std::uint64_t> out;
  out.swap(impl_->rtt_record);
  return out;
}

std::vector<std::uint64_t> Link::take_ring_rtt_samples() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<std::uint64_t> out;
  out.swap(impl_->ring_rtt_record);
  return out;
}

std::uint64_t Link::security_rejections() const {
  return impl_->security_log_count.load();
}

}  // namespace telemand::daemon
