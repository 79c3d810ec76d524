// DDS Security on the link with the identities of tools/dds/make_identities.sh: the operator and
// avatar links authenticate and exchange encrypted traffic; a participant without identity, one
// with the avatar's identity trying to publish commands, and one with an identity from another CA
// cannot put a single command into the avatar's cmd ring.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <memory>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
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

const std::string kUri =
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";

LinkConfig secure_config(const std::string& dir, const std::string& who, std::uint32_t domain) {
  LinkConfig c;
  c.domain_id = domain;
  c.cyclonedds_uri = kUri;
  c.status_rate_hz = 20;
  c.window_s = 0.5;
  c.security.enabled = true;
  c.security.plugin_dir = "/usr/lib/x86_64-linux-gnu/libddsc0debian";
  c.security.identity_ca = dir + "/identity_ca.pem";
  c.security.identity_certificate = dir + "/" + who + ".pem";
  c.security.private_key = dir + "/" + who + ".key";
  c.security.permissions_ca = dir + "/permissions_ca.pem";
  c.security.governance = dir + "/governance.p7s";
  c.security.permissions = dir + "/permissions_" + who + ".p7s";
  return c;
}

volatile std::sig_atomic_t g_child_stop = 0;
std::string g_log;
void capture_log(const char* level, const std::string& m) {
  g_log += std::string(level) + ": " + m + "\n";
  if (std::getenv("LINK_TEST_VERBOSE")) std::fprintf(stderr, "%s: %s\n", level, m.c_str());
}

int run_rogue(std::uint32_t domain, const std::string& args) {
  const std::string cmd = "CYCLONEDDS_URI='" + kUri + "' " + TELEMAND_LINK_ROGUE_EXE + " --domain " +
                          std::to_string(domain) + " --topic rt/telemand/left/teleop_command --duration 1.5 " + args;
  std::fflush(stdout);
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST(LinkSecurity, OnlyTheOperatorIdentityMovesTheAvatar) {
  const std::string tmp =
      (std::filesystem::temp_directory_path() / ("tm_link_sec_" + std::to_string(getpid()))).string();
  const std::string script = std::string(TELEMAND_SOURCE_DIR) + "/tools/dds/make_identities.sh";
  ASSERT_EQ(std::system((script + " " + tmp + "/ids > /dev/null").c_str()), 0);
  ASSERT_EQ(std::system((script + " " + tmp + "/other > /dev/null").c_str()), 0);  // a second, unrelated CA
  const std::uint32_t domain = static_cast<std::uint32_t>(100 + getpid() % 100);

  // Cyclone loads the security plugins once per domain and process: two identities need two
  // processes. The avatar link runs in a child (forked before any DDS call), feeding its fb ring.
  const std::string av_name = "lnk_sav_" + std::to_string(getpid());
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    int rc = 0;
    try {
      shm::Segment seg = make_segment(av_name);
      Link av(secure_config(tmp + "/ids", "avatar", domain), Link::Options{Role::kAvatar, 1}, seg,
              capture_log);
      av.start();
      shm::RingWriter<shm::AvatarFeedback> fb_w(seg.ring("fb.left", shm::record_fingerprint<shm::AvatarFeedback>()));
      std::signal(SIGTERM, [](int) { g_child_stop = 1; });  // end cleanly: the segment is removed
      for (std::uint64_t k = 1; k < 60'000 && getppid() != 1 && g_child_stop == 0; ++k) {
        shm::AvatarFeedback f{};
        f.seq = k;
        fb_w.publish(f);
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "avatar child: %s\n", e.what());
      rc = 1;
    }
    _exit(rc);
  }
  struct Reap {
    pid_t pid;
    ~Reap() {
      kill(pid, SIGTERM);
      int st = 0;
      waitpid(pid, &st, 0);
    }
  } reap{child};
  std::unique_ptr<shm::Segment> av_seg;
  for (int i = 0; i < 500 && !av_seg; ++i) {
    try {
      av_seg = std::make_unique<shm::Segment>(shm::Segment::attach(av_name));
    } catch (const shm::ShmError&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  ASSERT_TRUE(av_seg) << "avatar child did not create its segment";
  shm::RingReader<LinkQuality> av_quality_r(av_seg->ring(daemon::kLinkRing, shm::record_fingerprint<shm::LinkQuality>()));
  auto av_quality = [&] {
    LinkQuality q{};
    av_quality_r.read_latest(q);
    return q;
  };
  shm::Segment op_seg = make_segment("lnk_sop_" + std::to_string(getpid()));
  Link op(secure_config(tmp + "/ids", "operator", domain), Link::Options{Role::kOperator, 1}, op_seg,
          capture_log);
  op.start();
  shm::RingWriter<shm::TeleopCommand> cmd_w(op_seg.ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));
  shm::RingReader<shm::TeleopCommand> cmd_r(av_seg->ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));

  // 1. The authenticated pair: 2 s of commands and feedback (the handshake takes a moment).
  std::uint64_t got = 0;
  for (std::uint64_t k = 1; k <= 2000; ++k) {
    shm::TeleopCommand c{};
    c.seq = k;
    c.flags = 1;
    c.quat_common_hand[0] = 1.0;
    cmd_w.publish(c);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    shm::TeleopCommand rc{};
    while (cmd_r.try_read(rc) == shm::RingReader<shm::TeleopCommand>::Result::kOk) ++got;
  }
  const LinkQuality qa = av_quality();
  std::printf("secure link: %llu commands reached the avatar ring, avatar link state %u, secure flag %u\n",
              static_cast<unsigned long long>(got), qa.state, (qa.flags & daemon::kLinkFlagSecure) ? 1u : 0u);
  EXPECT_GT(got, 500u);
  EXPECT_EQ(qa.state, 1u);
  EXPECT_TRUE(qa.flags & daemon::kLinkFlagSecure);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (shm::TeleopCommand drained{}; cmd_r.try_read(drained) == shm::RingReader<shm::TeleopCommand>::Result::kOk;) {
  }

  // 2. The rogues, while the operator is idle: nothing may reach the avatar ring.
  const std::uint64_t received_before = av_quality().rx[0].received;
  struct Case {
    const char* what;
    std::string args;
    int expected_rc;  // -1: any
  };
  const Case cases[] = {
      {"unauthenticated participant", "", 0},
      {"avatar identity publishing commands", "--security-dir " + tmp + "/ids --identity avatar", 3},
      {"operator identity of another CA", "--security-dir " + tmp + "/other --identity operator", -1},
  };
  for (const Case& c : cases) {
    const std::uint64_t t0 = mono_ns();
    const int rc = run_rogue(domain, c.args);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::uint64_t leaked = 0;
    shm::TeleopCommand rc_cmd{};
    while (cmd_r.try_read(rc_cmd) == shm::RingReader<shm::TeleopCommand>::Result::kOk) ++leaked;
    std::printf("%-40s rogue exit %d, commands in the avatar ring: %llu (%.1f s)\n", c.what, rc,
                static_cast<unsigned long long>(leaked), static_cast<double>(mono_ns() - t0) * 1e-9);
    EXPECT_EQ(leaked, 0u) << c.what;
    if (c.expected_rc >= 0) {
      EXPECT_EQ(rc, c.expected_rc) << c.what;
    }
  }
  const LinkQuality q2 = av_quality();
  EXPECT_EQ(q2.rx[0].received, received_before);
  EXPECT_EQ(q2.rx[0].foreign, 0u);  // rejected by DDS Security before our session check
  // The refused unauthenticated participant is in the operator link's log (and events ring).
  EXPECT_NE(g_log.find("dds security refused: Non secure remote"), std::string::npos);
  std::printf("--- link log ---\n%s----------------\n", g_log.c_str());
  op.stop();
  std::filesystem::remove_all(tmp);
}
