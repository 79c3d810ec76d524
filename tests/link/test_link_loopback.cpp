// Two links (operator, avatar) in one process over Cyclone DDS: what the operator arm writes into
// cmd.<side> arrives unchanged in the avatar's cmd.<side>, feedback comes back into fb.<side>,
// the figures are plausible (same host: the clock offset is ~0), a silent peer makes the link go
// down, and a deleted peer is noticed through its liveliness lease.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "link/link_test_util.hpp"

using namespace telemand;
using daemon::Link;
using daemon::LinkConfig;
using daemon::LinkQuality;
using shm::Role;
using linktest::make_segment;
using linktest::mono_ns;

namespace {

LinkConfig test_config() {
  LinkConfig c;
  // A domain of its own so parallel test runs on this host do not see each other.
  c.domain_id = static_cast<std::uint32_t>(100 + getpid() % 100);
  c.lease_ms = 200;
  c.status_rate_hz = 20;
  c.window_s = 0.5;
  // Loopback only, no multicast: nothing leaves the host.
  c.cyclonedds_uri =
      "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
      "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
  return c;
}

void quiet_log(const char* level, const std::string& m) {
  if (std::getenv("LINK_TEST_VERBOSE")) std::fprintf(stderr, "%s: %s\n", level, m.c_str());
}

}  // namespace

TEST(LinkLoopback, CommandsAndFeedbackCrossWithFigures) {
  const std::string tag = std::to_string(getpid());
  shm::Segment op_seg = make_segment("lnk_op_" + tag);
  shm::Segment av_seg = make_segment("lnk_av_" + tag);
  const LinkConfig cfg = test_config();
  Link op(cfg, Link::Options{Role::kOperator, 3}, op_seg, quiet_log);
  auto av = std::make_unique<Link>(cfg, Link::Options{Role::kAvatar, 3}, av_seg, quiet_log);
  op.start();
  av->start();

  shm::RingWriter<shm::TeleopCommand> cmd_w(op_seg.ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));
  shm::RingReader<shm::TeleopCommand> cmd_r(av_seg.ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));
  shm::RingWriter<shm::AvatarFeedback> fb_w(av_seg.ring("fb.left", shm::record_fingerprint<shm::AvatarFeedback>()));
  shm::RingReader<shm::AvatarFeedback> fb_r(op_seg.ring("fb.left", shm::record_fingerprint<shm::AvatarFeedback>()));

  // 2 s of 1 kHz traffic; the pose encodes the sequence so the far side can check it.
  std::uint64_t got_cmd = 0, got_fb = 0, bad = 0, last_cmd_x = 0;
  const std::uint64_t t0 = mono_ns();
  for (std::uint64_t k = 1; mono_ns() - t0 < 2'000'000'000ull; ++k) {
    shm::TeleopCommand c{};
    c.stamp_ns = mono_ns();
    c.seq = k;
    c.flags = 1;
    c.p_common_hand[0] = static_cast<double>(k) * 1e-3;
    c.quat_common_hand[0] = 1.0;
    c.glove_q_rad[19] = 0.25;
    cmd_w.publish(c);
    shm::AvatarFeedback f{};
    f.stamp_ns = mono_ns();
    f.seq = k;
    f.n_joints = 7;
    f.F_hand[2] = -static_cast<double>(k);
    fb_w.publish(f);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    shm::TeleopCommand rc{};
    while (cmd_r.try_read(rc) == shm::RingReader<shm::TeleopCommand>::Result::kOk) {
      ++got_cmd;
      const auto x = static_cast<std::uint64_t>(std::llround(rc.p_common_hand[0] * 1e3));
      if (x <= last_cmd_x || rc.glove_q_rad[19] != 0.25 || rc.quat_common_hand[0] != 1.0) ++bad;  // never older
      last_cmd_x = x;
    }
    shm::AvatarFeedback rf{};
    while (fb_r.try_read(rf) == shm::RingReader<shm::AvatarFeedback>::Result::kOk) {
      ++got_fb;
      if (rf.n_joints != 7 || rf.F_hand[2] >= 0.0) ++bad;
    }
  }
  const LinkQuality qo = op.quality();
  const LinkQuality qa = av->quality();
  std::printf("operator: state %u peer_alive %u offset %.3f ms status_rtt %.3f ms cmd_rtt %.3f ms ff_gain %.2f\n",
              qo.state, qo.peer_alive, static_cast<double>(qo.clock_offset_ns) * 1e-6,
              static_cast<double>(qo.status_rtt_ns) * 1e-6, qo.cmd_rtt_ms, qo.ff_gain[0]);
  std::printf("feedback rx: received %llu lost %llu ooo %llu stale %llu latency mean %.3f p99 %.3f ms jitter %.3f ms\n",
              static_cast<unsigned long long>(qo.rx[0].received), static_cast<unsigned long long>(qo.rx[0].lost),
              static_cast<unsigned long long>(qo.rx[0].out_of_order), static_cast<unsigned long long>(qo.rx[0].stale),
              qo.rx[0].latency_mean_ms, qo.rx[0].latency_p99_ms, qo.rx[0].jitter_ms);
  std::printf("command rx: received %llu lost %llu latency mean %.3f ms; ring: %llu commands %llu feedback\n",
              static_cast<unsigned long long>(qa.rx[0].received), static_cast<unsigned long long>(qa.rx[0].lost),
              qa.rx[0].latency_mean_ms, static_cast<unsigned long long>(got_cmd),
              static_cast<unsigned long long>(got_fb));
  EXPECT_EQ(bad, 0u);
  EXPECT_GT(got_cmd, 1000u);  // most of ~2000 (the link forwards the newest per poll)
  EXPECT_GT(got_fb, 1000u);
  EXPECT_EQ(qo.state, static_cast<std::uint32_t>(daemon::LinkState::kUp));
  EXPECT_EQ(qa.state, static_cast<std::uint32_t>(daemon::LinkState::kUp));
  EXPECT_TRUE(qo.flags & daemon::kLinkFlagOffsetValid);
  // Same host, same CLOCK_MONOTONIC: the estimated offset is bounded by half the status round trip.
  EXPECT_LE(std::abs(static_cast<double>(qo.clock_offset_ns)), static_cast<double>(qo.status_rtt_ns) / 2 + 1e6);
  EXPECT_GT(qo.cmd_rtt_ms, 0.0);
  EXPECT_LT(qo.cmd_rtt_ms, 100.0);
  EXPECT_EQ(qo.rx[0].out_of_order, 0u);
  EXPECT_GT(qo.ff_gain[0], 0.5);  // rising toward 1 (2 s rise) on a perfect link

  // The operator stops commanding: the avatar's link reports down (no sample for 100 ms), the peer
  // is still alive (liveliness).
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  EXPECT_EQ(av->quality().state, static_cast<std::uint32_t>(daemon::LinkState::kDown));
  EXPECT_GT(av->quality().peer_alive, 0u);

  // The avatar goes away entirely (participant deleted: its writers' liveliness ends at once or
  // at the latest after the lease).
  const std::uint64_t t_kill = mono_ns();
  av.reset();
  while (op.quality().peer_alive > 0 && mono_ns() - t_kill < 5'000'000'000ull) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const double gone_ms = static_cast<double>(mono_ns() - t_kill) * 1e-6;
  std::printf("avatar participant deleted: operator peer_alive 0 after %.1f ms\n", gone_ms);
  EXPECT_EQ(op.quality().peer_alive, 0u);
  EXPECT_EQ(op.quality().state, static_cast<std::uint32_t>(daemon::LinkState::kDown));
  op.stop();
}
