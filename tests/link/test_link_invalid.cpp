// Received samples with bad content (docs/link.md "Content checks"): a raw DDS participant in this
// process publishes on the telemand topics, every fourth sample broken in one of several ways, the
// rest sound. Expected: only sound samples reach the shm ring (each checked here), the broken ones
// are counted in rx[].invalid (not in received), reported as a warning and event 44 naming the
// field, what was found and what was expected, and nothing else is dropped.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "link/link_test_util.hpp"
#include "telemand/shm/events.hpp"
#include "telemand_msgs.h"

using namespace telemand;
using daemon::Link;
using daemon::LinkConfig;
using daemon::LinkQuality;
using shm::Role;
using linktest::make_segment;
using linktest::mono_ns;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kSamples = 400;

LinkConfig test_config() {
  LinkConfig c;
  c.domain_id = static_cast<std::uint32_t>(20 + getpid() % 70);  // its own domain (parallel runs)
  c.lease_ms = 200;
  c.cyclonedds_uri =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
      "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
  return c;
}

struct Logs {
  std::mutex m;
  std::vector<std::string> warnings;
  Link::LogFn fn() {
    return [this](const char* level, const std::string& text) {
      std::lock_guard<std::mutex> lock(m);
      if (std::string(level) == "warning") warnings.push_back(text);
    };
  }
  bool contains(const std::string& what) {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& w : warnings)
      if (w.find(what) != std::string::npos) return true;
    return false;
  }
};

// A writer of a telemand topic on its own participant, matched to the link's reader.
struct RawWriter {
  dds_entity_t pp = 0, w = 0;
  RawWriter(const LinkConfig& cfg, const dds_topic_descriptor_t* desc, const std::string& topic) {
    pp = dds_create_participant(cfg.domain_id, nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    // What the link's readers request (docs/link.md "Topics and QoS"), else they do not match.
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_deadline(q, static_cast<dds_duration_t>(cfg.deadline_ms * 1e6));
    dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, static_cast<dds_duration_t>(cfg.lease_ms * 1e6));
    const dds_entity_t tp = dds_create_topic(pp, desc, topic.c_str(), nullptr, nullptr);
    w = dds_create_writer(pp, tp, q, nullptr);
    dds_delete_qos(q);
  }
  ~RawWriter() { dds_delete(pp); }
  bool wait_matched() const {
    for (int i = 0; i < 500; ++i) {
      dds_publication_matched_status_t st{};
      dds_get_publication_matched_status(w, &st);
      if (st.current_count > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
};

std::vector<shm::Event> events_with_code(shm::RingReader<shm::Event>& r, std::uint32_t code) {
  std::vector<shm::Event> out;
  shm::Event e{};
  while (r.try_read(e) == shm::RingReader<shm::Event>::Result::kOk)
    if (e.code == code) out.push_back(e);
  return out;
}

}  // namespace

TEST(LinkInvalid, BrokenCommandsAreDroppedCountedAndReported) {
  const LinkConfig cfg = test_config();
  shm::Segment seg = make_segment("lnk_inv_av_" + std::to_string(getpid()));
  shm::RingReader<shm::TeleopCommand> cmd_r(seg.ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));
  shm::RingReader<shm::Event> ev_r(seg.ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()), true);
  Logs logs;
  Link av(cfg, Link::Options{Role::kAvatar, 1}, seg, logs.fn());
  av.start();
  RawWriter raw(cfg, &telemand_msgs_msg_dds__TeleopCommand__desc,
                daemon::link_command_topic(cfg.topic_prefix, "left"));
  ASSERT_TRUE(raw.wait_matched());

  // Every fourth sample broken, four ways in turn.
  const char* kinds[4] = {"p_common_hand[1] is nan", "quat_common_hand has norm 0.000000", "twist_common_hand[4] is inf",
                          "glove_q_rad[19] is nan"};
  int sent_bad = 0;
  std::uint64_t got = 0, got_bad = 0;
  auto drain = [&] {  // the avatar's command ring: every record must be sound
    shm::TeleopCommand c{};
    while (cmd_r.try_read(c) == shm::RingReader<shm::TeleopCommand>::Result::kOk) {
      ++got;
      double qn = 0;
      for (double v : c.quat_common_hand) qn += v * v;
      bool ok = std::abs(qn - 1.0) < 1e-9;
      for (double v : c.p_common_hand) ok = ok && std::isfinite(v);
      for (double v : c.V_common_hand) ok = ok && std::isfinite(v);
      for (double v : c.glove_q_rad) ok = ok && std::isfinite(v);
      if (!ok) ++got_bad;
    }
  };
  for (int k = 1; k <= kSamples; ++k) {
    telemand_msgs_msg_dds__TeleopCommand_ m{};
    m.session = 0x5E55;
    m.seq = static_cast<std::uint64_t>(k);
    m.send_time_ns = mono_ns();
    m.source_stamp_ns = m.send_time_ns;
    m.flags = 1;
    m.p_common_hand[0] = 0.4;
    m.quat_common_hand[0] = 1.0;
    if (k % 4 == 0) {
      switch ((k / 4) % 4) {
        case 0: m.p_common_hand[1] = kNaN; break;
        case 1: m.quat_common_hand[0] = 0.0; break;
        case 2: m.twist_common_hand[4] = std::numeric_limits<double>::infinity(); break;
        default: m.glove_q_rad[19] = kNaN; break;
      }
      ++sent_bad;
    }
    dds_write(raw.w, &m);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    drain();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a snapshot (10 Hz) flushes the reports
  drain();
  const LinkQuality q = av.quality();
  const auto ev = events_with_code(ev_r, shm::kEventLinkInvalid);
  std::printf("sent %d (%d broken); ring got %llu, broken among them %llu; rx received %llu invalid %llu lost %llu; "
              "%zu warnings, %zu events 44\n",
              kSamples, sent_bad, static_cast<unsigned long long>(got), static_cast<unsigned long long>(got_bad),
              static_cast<unsigned long long>(q.rx[0].received), static_cast<unsigned long long>(q.rx[0].invalid),
              static_cast<unsigned long long>(q.rx[0].lost), logs.warnings.size(), ev.size());
  for (const auto& e : ev) std::printf("  event: %s\n", e.text);
  EXPECT_EQ(got_bad, 0u);
  // In-process loopback rarely drops a datagram; what arrived is either applied or invalid.
  EXPECT_GE(q.rx[0].invalid, static_cast<std::uint64_t>(sent_bad) * 9 / 10);
  EXPECT_LE(q.rx[0].invalid, static_cast<std::uint64_t>(sent_bad));
  EXPECT_GE(q.rx[0].received, static_cast<std::uint64_t>(kSamples - sent_bad) * 9 / 10);
  EXPECT_LE(q.rx[0].received, static_cast<std::uint64_t>(kSamples - sent_bad));
  // Every sample counted as received reached the ring, and nothing the link saw went uncounted
  // (DDS itself may drop one before the session starts or after the last accepted one).
  EXPECT_EQ(got, q.rx[0].received);
  EXPECT_LE(q.rx[0].received + q.rx[0].invalid + q.rx[0].lost, static_cast<std::uint64_t>(kSamples));
  EXPECT_GE(q.rx[0].received + q.rx[0].invalid + q.rx[0].lost, static_cast<std::uint64_t>(kSamples) * 95 / 100);
  // Reported: the first at once, then at most once a second (the run lasts about 0.5 s: 1-2 reports).
  ASSERT_FALSE(ev.empty());
  EXPECT_LE(ev.size(), 3u);
  EXPECT_TRUE(logs.contains("link: dropped 1 invalid TeleopCommand (left): ")) << "first report";
  bool some_reason = false;
  for (const char* k : kinds) some_reason = some_reason || logs.contains(k);
  EXPECT_TRUE(some_reason);
  EXPECT_NE(std::string(ev.front().text).find("(expected"), std::string::npos) << ev.front().text;
  av.stop();
}

TEST(LinkInvalid, BrokenFeedbackIsDroppedCountedAndReported) {
  const LinkConfig cfg = test_config();
  shm::Segment seg = make_segment("lnk_inv_op_" + std::to_string(getpid()));
  shm::RingReader<shm::AvatarFeedback> fb_r(seg.ring("fb.left", shm::record_fingerprint<shm::AvatarFeedback>()));
  shm::RingReader<shm::Event> ev_r(seg.ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()), true);
  Logs logs;
  Link op(cfg, Link::Options{Role::kOperator, 1}, seg, logs.fn());
  op.start();
  RawWriter raw(cfg, &telemand_msgs_msg_dds__AvatarFeedback__desc,
                daemon::link_feedback_topic(cfg.topic_prefix, "left"));
  ASSERT_TRUE(raw.wait_matched());
  int sent_bad = 0;
  std::uint64_t got = 0, got_bad = 0;
  auto drain = [&] {  // the operator's feedback ring: every record must be sound
    shm::AvatarFeedback f{};
    while (fb_r.try_read(f) == shm::RingReader<shm::AvatarFeedback>::Result::kOk) {
      ++got;
      bool ok = f.state == 2 && f.n_joints == 7 && f.n_hand_channels == 5;
      for (std::uint32_t j = 0; j < 7; ++j) ok = ok && std::isfinite(f.q_avatar_rad[j]);
      for (double v : f.F_ext_hand) ok = ok && std::isfinite(v);
      if (!ok) ++got_bad;
    }
  };
  for (int k = 1; k <= kSamples; ++k) {
    telemand_msgs_msg_dds__AvatarFeedback_ m{};
    m.session = 0xFEED;
    m.seq = static_cast<std::uint64_t>(k);
    m.send_time_ns = mono_ns();
    m.source_stamp_ns = m.send_time_ns;
    m.state = 2;
    m.n_joints = 7;
    m.n_hand_channels = 5;
    m.wrench_hand[2] = -5.0;
    if (k % 4 == 0) {
      switch ((k / 4) % 4) {
        case 0: m.state = 9; break;                 // no such ArmState
        case 1: m.n_joints = 12; break;             // more than the 8 the record holds
        case 2: m.q_avatar_rad[6] = kNaN; break;    // within n_joints
        default: m.wrench_ext_hand[0] = kNaN; break;
      }
      ++sent_bad;
    }
    m.q_avatar_rad[7] = kNaN;  // beyond n_joints (7): not looked at
    dds_write(raw.w, &m);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    drain();
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  drain();
  const LinkQuality q = op.quality();
  const auto ev = events_with_code(ev_r, shm::kEventLinkInvalid);
  std::printf("sent %d (%d broken); ring got %llu, broken among them %llu; rx received %llu invalid %llu\n", kSamples,
              sent_bad, static_cast<unsigned long long>(got), static_cast<unsigned long long>(got_bad),
              static_cast<unsigned long long>(q.rx[0].received), static_cast<unsigned long long>(q.rx[0].invalid));
  for (const auto& e : ev) std::printf("  event: %s\n", e.text);
  EXPECT_EQ(got_bad, 0u);
  EXPECT_GE(q.rx[0].invalid, static_cast<std::uint64_t>(sent_bad) * 9 / 10);
  EXPECT_LE(q.rx[0].invalid, static_cast<std::uint64_t>(sent_bad));
  EXPECT_GE(q.rx[0].received, static_cast<std::uint64_t>(kSamples - sent_bad) * 9 / 10);
  EXPECT_EQ(got, q.rx[0].received);
  ASSERT_FALSE(ev.empty());
  EXPECT_TRUE(logs.contains("link: dropped 1 invalid AvatarFeedback (left): ")) << "first report";
  const bool reason = logs.contains("state 9 (expected an ArmState, 0 to 5)") ||
                      logs.contains("n_joints 12 (expected at most 8)") ||
                      logs.contains("q_avatar_rad[6] is nan (expected a finite number)") ||
                      logs.contains("wrench_ext_hand[0] is nan (expected a finite number)");
  EXPECT_TRUE(reason);
  op.stop();
}
