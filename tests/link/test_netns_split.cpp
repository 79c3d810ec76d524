// Split deployment end to end (docs/link.md): an operator daemon and an avatar daemon in two network
// namespaces, every DDS datagram between them through udp_impair in a third namespace:
//   ns op: 169.254.10.1 -- veth -- 169.254.10.2 (ns mid, udp_impair) 169.254.20.2 -- veth -- 169.254.20.1: ns av
// Each side advertises the proxy's address on the far side as its own (Cyclone
// ExternalNetworkAddress) with a fixed participant index, so the peers only ever send to the proxy.
// Cases (figures printed): no impairment and 30 ms each way + 5 % loss (the shipped demo.yaml up
// to the end of its table press: reach, sweep, back, press both hands onto the table; the sample
// loss the link measures is printed beside the proxy's own drop count); 5 % loss made by nftables
// in the middle namespace; a 2 s link cut; kill -9 of the avatar daemon and its restart; an
// unauthenticated participant publishing commands.
// Real-time clock by nature: only robust properties are asserted, with generous bounds.
// Processes are Proc objects (SIGTERM, then SIGKILL after 5 s, in their destructors) and the
// namespaces are removed in TearDownTestSuite, so a failing assertion leaves nothing behind.
// Needs root (ip netns); skips otherwise (GTEST_SKIP with the reason).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "telemand/link/link.hpp"
#include "telemand/shm/segment.hpp"

namespace fs = std::filesystem;
using namespace telemand;
using daemon::LinkQuality;

namespace {

constexpr std::uint32_t kDomain = 42;
constexpr int kPortMeta = 7400 + 250 * static_cast<int>(kDomain) + 10;  // participant index 0
constexpr int kPortData = kPortMeta + 1;

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int sh(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

struct Proc {
  pid_t pid = -1;
  void kill_wait(int sig = SIGTERM) {
    if (pid <= 0) return;
    ::kill(pid, sig);
    int st = 0;
    for (int i = 0; i < 500; ++i) {  // up to 5 s, then SIGKILL
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    pid = -1;
  }
  // Waits up to timeout_s for the process to end by itself, then kills it (SIGKILL): a daemon that
  // hangs must not hang the test. False when it had to be killed.
  bool wait_exit(double timeout_s) {
    if (pid <= 0) return true;
    int st = 0;
    const double t0 = now_s();
    while (now_s() - t0 < timeout_s) {
      if (waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    pid = -1;
    return false;
  }
  ~Proc() { kill_wait(SIGTERM); }  // SIGTERM: the daemon removes its segment (escalates after 5 s)
};

Proc spawn(const std::vector<std::string>& argv, const std::string& log, const std::string& env_uri = "") {
  Proc p;
  p.pid = fork();
  if (p.pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    if (!env_uri.empty()) setenv("CYCLONEDDS_URI", env_uri.c_str(), 1);
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execvp(a[0], a.data());
    _exit(127);
  }
  return p;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// First number after "key" at or after `from` in a JSON text (the reports are flat enough).
double json_number(const std::string& j, const std::string& key, std::size_t from = 0) {
  const auto p = j.find("\"" + key + "\"", from);
  if (p == std::string::npos) return -1;
  return std::atof(j.c_str() + j.find(':', p) + 1);
}

// Number after `word` at or after `from` in a text line ("udp_impair: in 123 out ...").
double number_after(const std::string& text, const std::string& word, std::size_t from) {
  const auto p = text.find(word, from);
  return p == std::string::npos ? -1 : std::atof(text.c_str() + p + word.size());
}

class NetnsSplit : public ::testing::Test {
 protected:
  static inline std::string skip_reason_;
  static inline std::string dir_, tag_;

  static void SetUpTestSuite() {
    if (geteuid() != 0) {
      skip_reason_ = "needs root for ip netns";
      return;
    }
    tag_ = std::to_string(getpid() % 100000);
    dir_ = (fs::temp_directory_path() / ("tm_netns_" + tag_)).string();
    fs::create_directories(dir_);
    const std::string op = ns("op"), mid = ns("mid"), av = ns("av");
    const std::string cmd = "set -e; ip netns add " + op + "; ip netns add " + mid + "; ip netns add " + av +
                            "; ip link add o" + tag_ + " netns " + op + " type veth peer name mo" + tag_ + " netns " +
                            mid + "; ip link add a" + tag_ + " netns " + av + " type veth peer name ma" + tag_ +
                            " netns " + mid + "; ip -n " + op + " addr add 169.254.10.1/24 dev o" + tag_ + "; ip -n " +
                            mid + " addr add 169.254.10.2/24 dev mo" + tag_ + "; ip -n " + av +
                            " addr add 169.254.20.1/24 dev a" + tag_ + "; ip -n " + mid +
                            " addr add 169.254.20.2/24 dev ma" + tag_ + "; for n in " + op + " " + mid + " " + av +
                            "; do ip -n $n link set lo up; done"
                            "; ip -n " +
                            op + " link set o" + tag_ + " up; ip -n " + mid + " link set mo" + tag_ + " up; ip -n " +
                            mid + " link set ma" + tag_ + " up; ip -n " + av + " link set a" + tag_ + " up";
    if (sh(cmd + " 2> " + dir_ + "/netns.err") != 0) {
      skip_reason_ = "network namespace set-up failed: " + slurp(dir_ + "/netns.err");
      return;
    }
    // Config: the default one with the link section appended (urdf/scenarios linked).
    const std::string src = TELEMAND_SOURCE_DIR;
    fs::create_directory_symlink(src + "/config/urdf", dir_ + "/urdf");
    fs::create_directory_symlink(src + "/config/scenarios", dir_ + "/scenarios");
    sh(src + "/tools/dds/make_identities.sh " + dir_ + "/ids > /dev/null");
    for (const bool secure : {false, true}) {
      std::ofstream f(dir_ + (secure ? "/secure.yaml" : "/plain.yaml"));
      f << slurp(src + "/config/telemand.yaml") << "\nlink:\n  domain_id: " << kDomain << "\n";
      if (!secure) f << "  allow_insecure: true\n";  // the impairment cases measure the plain link
      if (secure) {
        f << "  security:\n    enabled: true\n";
        for (const char* k : {"identity_ca", "permissions_ca"}) f << "    " << k << ": ids/" << k << ".pem\n";
        f << "    governance: ids/governance.p7s\n";
      }
    }
  }
  static void TearDownTestSuite() {
    if (tag_.empty()) return;
    sh("ip netns del " + ns("op") + " 2>/dev/null; ip netns del " + ns("mid") + " 2>/dev/null; ip netns del " +
       ns("av") + " 2>/dev/null");
    // A daemon that had to be SIGKILLed leaves its segments behind.
    for (const bool op : {true, false}) {
      fs::remove("/dev/shm/telemand." + instance(op));
      fs::remove("/dev/shm/telemand." + instance(op) + ".req");
    }
    if (!std::getenv("LINK_TEST_KEEP")) fs::remove_all(dir_);
  }
  void SetUp() override {
    if (!skip_reason_.empty()) GTEST_SKIP() << skip_reason_;
  }

  static std::string ns(const char* what) { return std::string("tm") + what + tag_; }
  // Cyclone configuration of one side: its own address, the proxy's near address as the peer, and
  // the proxy's far address advertised as its own.
  static std::string uri(bool op) {
    const std::string self = op ? "169.254.10.1" : "169.254.20.1";
    const std::string near_proxy = op ? "169.254.10.2" : "169.254.20.2";
    const std::string far_proxy = op ? "169.254.20.2" : "169.254.10.2";
    return "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"" + self +
           "\"/></Interfaces><ExternalNetworkAddress>" + far_proxy +
           "</ExternalNetworkAddress><AllowMulticast>false</AllowMulticast></General><Discovery>"
           "<ParticipantIndex>0</ParticipantIndex><Peers><Peer address=\"" +
           near_proxy + ":" + std::to_string(kPortMeta) + "\"/></Peers></Discovery></Domain></CycloneDDS>";
  }

  Proc proxy(const std::string& impair) {
    std::string maps;
    for (int p : {kPortMeta, kPortData}) {
      const std::string ps = std::to_string(p);
      maps += " --map 169.254.10.2:" + ps + "=169.254.20.1:" + ps + " --map 169.254.20.2:" + ps + "=169.254.10.1:" + ps;
    }
    std::vector<std::string> argv = {"ip", "netns", "exec", ns("mid"), TELEMAND_UDP_IMPAIR_EXE};
    std::istringstream in(maps + " " + impair);
    for (std::string w; in >> w;) argv.push_back(w);
    Proc p = spawn(argv, dir_ + "/proxy.log");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    return p;
  }

  Proc daemon_proc(bool op, double duration_s, bool secure = false, const std::string& report = "",
                   const std::string& scenario = "") {
    const std::string who = op ? "operator" : "avatar";
    // A daemon killed by an earlier case leaves its segment behind: never watch a dead one.
    fs::remove("/dev/shm/telemand." + instance(op));
    fs::remove("/dev/shm/telemand." + instance(op) + ".req");
    std::vector<std::string> argv = {"ip",
                                     "netns",
                                     "exec",
                                     ns(op ? "op" : "av"),
                                     TELEMAND_DAEMON_EXE,
                                     "--config",
                                     dir_ + (secure ? "/secure.yaml" : "/plain.yaml"),
                                     "--role",
                                     who,
                                     "--instance",
                                     instance(op),
                                     "--duration",
                                     std::to_string(duration_s)};
    if (!report.empty()) {
      argv.push_back("--report");
      argv.push_back(report);
    }
    if (!scenario.empty()) {
      argv.push_back("--scenario");
      argv.push_back(scenario);
    }
    return spawn(argv, dir_ + "/" + who + ".log", uri(op));
  }
  // Both daemons' logs, for failure messages.
  static std::string logs() {
    return "\noperator log:\n" + slurp(dir_ + "/operator.log") + "\navatar log:\n" + slurp(dir_ + "/avatar.log");
  }
  static std::string instance(bool op) { return std::string(op ? "lop" : "lav") + tag_; }

  // The daemon's "link" ring (segments live in /dev/shm, shared by the namespaces).
  struct Watch {
    std::unique_ptr<shm::Segment> seg;
    shm::RingReader<LinkQuality> link;
    shm::RingReader<shm::ArmSample> sample;
    shm::RingReader<shm::Event> events;
    bool open(const std::string& inst, shm::ArmId arm) {
      try {
        seg = std::make_unique<shm::Segment>(shm::Segment::attach(inst));
        if (!seg->owner_alive()) {
          seg.reset();
          return false;
        }
        link = shm::RingReader<LinkQuality>(seg->ring(daemon::kLinkRing, shm::record_fingerprint<shm::LinkQuality>()));
        sample = shm::RingReader<shm::ArmSample>(
            seg->ring(shm::sample_ring_name(arm), shm::record_fingerprint<shm::ArmSample>()));
        events = shm::RingReader<shm::Event>(seg->ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()), true);
        return true;
      } catch (const shm::ShmError&) {
        return false;
      }
    }
    bool wait_open(const std::string& inst, shm::ArmId arm, double timeout_s = 20) {
      const double t0 = now_s();
      while (now_s() - t0 < timeout_s) {
        if (open(inst, arm)) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      return false;
    }
    LinkQuality quality() {
      LinkQuality q{};
      link.read_latest(q);
      return q;
    }
    shm::ArmState state() {
      shm::ArmSample s{};
      return sample.read_latest(s) ? static_cast<shm::ArmState>(s.state) : shm::ArmState::kIdle;
    }
    // The daemon's events since the last call, one line each ("+12.345 s avatar_left: text"),
    // times from t0_s (steady clock, shared by the namespaces).
    std::string new_events(double t0_s) {
      std::string out;
      shm::Event e{};
      while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
        char line[192];
        const double t = static_cast<double>(e.stamp_ns) * 1e-9 - t0_s;
        std::snprintf(line, sizeof(line), "    %+8.3f s %s: %s\n", t,
                      e.arm < 4 ? shm::arm_name(static_cast<shm::ArmId>(e.arm)) : "daemon", e.text);
        out += line;
      }
      return out;
    }
  };

  static bool wait_for(const std::function<bool()>& f, double timeout_s) {
    const double t0 = now_s();
    while (now_s() - t0 < timeout_s) {
      if (f()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return f();
  }

  // Sample loss of one received topic over the whole run: not applied (gaps + stale) / expected.
  static double run_loss(const daemon::LinkRxFigures& f) {
    const double expected = static_cast<double>(f.received + f.lost + f.stale);
    return expected > 0 ? static_cast<double>(f.lost + f.stale) / expected : 0.0;
  }
  static void print_quality(const char* who, const LinkQuality& q) {
    std::printf(
        "  %-8s state %s offset %+.3f ms%s rtt(cmd) %.2f ms | rx latency mean %.2f p99 %.2f ms jitter %.2f ms "
        "loss %.3f (last window) %.3f (run) ooo %llu dup %llu stale %llu lost %llu of %llu | ff_gain %.2f downs "
        "%llu\n",
        who, q.state ? "up" : "DOWN", static_cast<double>(q.clock_offset_ns) * 1e-6,
        (q.flags & daemon::kLinkFlagOffsetValid) ? "" : " (no estimate yet)", q.cmd_rtt_ms, q.rx[0].latency_mean_ms,
        q.rx[0].latency_p99_ms, q.rx[0].jitter_ms, q.rx[0].loss_ratio, run_loss(q.rx[0]),
        static_cast<unsigned long long>(q.rx[0].out_of_order), static_cast<unsigned long long>(q.rx[0].duplicates),
        static_cast<unsigned long long>(q.rx[0].stale), static_cast<unsigned long long>(q.rx[0].lost),
        static_cast<unsigned long long>(q.rx[0].received + q.rx[0].lost + q.rx[0].stale), q.ff_gain[0],
        static_cast<unsigned long long>(q.link_downs));
  }

  struct RunFigures {
    double error_mean_mm = -1, error_p95_mm = -1, min_gain = -1;
    int stopped = 0;      // polls that saw avatar_left stopped
    int stop_events = 0;  // safety stop events of either avatar arm
    double loss_op = -1, loss_av = -1;  // sample loss the links measured over the run (left side)
  };
  // One timed run of both daemons through the proxy; returns the avatar report's figures.
  // duration 17 s: demo.yaml's press lasts from about 10 s to 15 s of scenario time.
  RunFigures steady_run(const std::string& impair, const char* label, double duration_s = 17) {
    Proc px = proxy(impair);
    const std::string rep_av = dir_ + "/report_av.json", rep_op = dir_ + "/report_op.json";
    fs::remove(rep_av);
    // Both daemons count their --duration from after this point: reading the figures until
    // t_spawn + duration - 1.5 s sees both still running however slowly they start.
    const double t_spawn = now_s();
    Proc av = daemon_proc(false, duration_s, false, rep_av, dir_ + "/scenarios/demo.yaml");
    Proc op = daemon_proc(true, duration_s, false, rep_op, dir_ + "/scenarios/demo.yaml");
    Watch wo, wa;
    const bool opened = wo.wait_open(instance(true), shm::ArmId::kOperatorLeft) &&
                        wa.wait_open(instance(false), shm::ArmId::kAvatarLeft);
    EXPECT_TRUE(opened) << label << ": a daemon did not come up" << logs();
    if (!opened) return RunFigures{};
    int stopped = 0;
    LinkQuality qo{}, qa{};
    const double t0 = now_s();
    std::string ev_av, ev_op;
    double min_gain = 1.0;
    while (now_s() - t_spawn < duration_s - 1.5) {
      if (wa.state() == shm::ArmState::kStopped) ++stopped;
      qo = wo.quality();
      qa = wa.quality();
      if (now_s() - t0 > 5.0) min_gain = std::min(min_gain, qo.ff_gain[0]);  // after the fade and gain rise
      ev_av += wa.new_events(t0);
      ev_op += wo.new_events(t0);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::printf("[%s]\n", label);
    print_quality("operator", qo);
    print_quality("avatar", qa);
    std::printf("  avatar events:\n%s  operator events:\n%s", ev_av.c_str(), ev_op.c_str());
    EXPECT_TRUE(av.wait_exit(15)) << label << ": the avatar daemon did not end after --duration";
    EXPECT_TRUE(op.wait_exit(15)) << label << ": the operator daemon did not end after --duration";
    px.kill_wait();
    // The proxy's own count (its last line in the log, both directions, every datagram).
    const std::string plog = slurp(dir_ + "/proxy.log");
    const auto pl = plog.rfind("udp_impair: in ");
    if (pl != std::string::npos) {
      const double in = number_after(plog, "in ", pl), lost = number_after(plog, "lost ", pl);
      std::printf("  proxy: %.0f datagrams in, %.0f dropped (%.1f %%)\n", in, lost, in > 0 ? 100.0 * lost / in : 0.0);
    }
    std::printf("  operator ff_gain[left] min %.2f (from 5 s on)\n", min_gain);
    RunFigures r;
    r.min_gain = min_gain;
    const std::string j = slurp(rep_av);
    const auto p = j.find("\"avatar_left\"");
    if (p != std::string::npos) {
      const auto e = j.find("translation_error_mm", p);
      r.error_mean_mm = json_number(j, "mean", e);
      r.error_p95_mm = json_number(j, "p95", e);
    }
    r.stopped = stopped;
    r.loss_op = run_loss(qo.rx[0]);
    r.loss_av = run_loss(qa.rx[0]);
    for (auto at = ev_av.find("safety stop"); at != std::string::npos; at = ev_av.find("safety stop", at + 1)) ++r.stop_events;
    std::printf(
        "  avatar_left tracking error (goal received vs hand): mean %.2f mm p95 %.2f mm; samples in safety stop: %d\n",
        r.error_mean_mm, r.error_p95_mm, stopped);
    EXPECT_EQ(qo.state, 1u) << label;
    EXPECT_EQ(qa.state, 1u) << label;
    EXPECT_TRUE(qo.flags & daemon::kLinkFlagOffsetValid) << label;
    // Same host: both namespaces share CLOCK_MONOTONIC, so the true offset is 0; the NTP estimate
    // errs by at most half the round trip of its best ping/pong.
    EXPECT_LE(std::abs(static_cast<double>(qo.clock_offset_ns)), static_cast<double>(qo.status_rtt_ns) / 2 + 2e6)
        << label;
    return r;
  }
};

TEST_F(NetnsSplit, NoImpairmentThenDelayAndLoss) {
  const RunFigures base = steady_run("", "no impairment");
  const RunFigures bad = steady_run("--delay-ms 30 --jitter-ms 2 --loss 0.05 --seed 7", "30 ms each way + 5 % loss");
  std::printf("  tracking error: %.2f mm with 30 ms + 5 %% vs %.2f mm without\n", bad.error_mean_mm,
              base.error_mean_mm);
  EXPECT_EQ(base.stopped, 0);
  EXPECT_EQ(bad.stopped, 0);  // no safety stop, through the table press too
  EXPECT_EQ(base.stop_events, 0);
  EXPECT_EQ(bad.stop_events, 0);
  ASSERT_GT(base.error_mean_mm, 0.0);
  ASSERT_GT(bad.error_mean_mm, 0.0);
  // Stable tracking: the error stays bounded (generous: within 3x + 10 mm of the undelayed run).
  EXPECT_LT(bad.error_mean_mm, 3.0 * base.error_mean_mm + 10.0);
}

// Loss made by the kernel instead of the proxy: an nftables rule in the middle namespace drops
// 5 % of the UDP datagrams arriving there (both directions pass through it), the proxy forwards
// the rest unimpaired. The links must measure about that loss (2-9 %, generous: 10 s of samples)
// and the arms stay out of any safety stop.
TEST_F(NetnsSplit, KernelLossFromNftables) {
  if (sh("command -v nft > /dev/null") != 0) GTEST_SKIP() << "nft (Debian package nftables) not installed";
  const std::string nft = "ip netns exec " + ns("mid") + " nft ";
  ASSERT_EQ(sh(nft + "add table inet telemand_loss"), 0);
  ASSERT_EQ(sh(nft + "'add chain inet telemand_loss in { type filter hook input priority 0; }'"), 0);
  ASSERT_EQ(sh(nft + "add rule inet telemand_loss in udp dport 1-65535 numgen random mod 100 '<' 5 counter drop"), 0);
  const RunFigures r = steady_run("", "5 % loss from nftables", 12);
  const std::string counters = dir_ + "/nft.txt";
  sh(nft + "list table inet telemand_loss > " + counters + " 2>&1");
  sh(nft + "delete table inet telemand_loss");
  const std::string text = slurp(counters);
  const auto at = text.find("packets ");
  const double dropped = at == std::string::npos ? -1 : std::atof(text.c_str() + at + 8);
  std::printf("  nftables dropped %.0f datagrams; link sample loss operator %.3f, avatar %.3f\n", dropped, r.loss_op,
              r.loss_av);
  EXPECT_GT(dropped, 0);
  for (const double loss : {r.loss_op, r.loss_av}) {
    EXPECT_GT(loss, 0.02);
    EXPECT_LT(loss, 0.09);
  }
  EXPECT_EQ(r.stopped, 0);
  EXPECT_EQ(r.stop_events, 0);
}

TEST_F(NetnsSplit, TwoSecondCutHoldsFadesAndReturns) {
  Proc px = proxy("");
  Proc av = daemon_proc(false, 22);
  Proc op = daemon_proc(true, 22);
  Watch wo, wa;
  ASSERT_TRUE(wo.wait_open(instance(true), shm::ArmId::kOperatorLeft)) << logs();
  ASSERT_TRUE(wa.wait_open(instance(false), shm::ArmId::kAvatarLeft)) << logs();
  // Up and tracking (the 3 s initialisation fade has passed), feedback gain restored.
  ASSERT_TRUE(wait_for([&] { return wa.state() == shm::ArmState::kTracking && wo.quality().state == 1; }, 15));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double gain_before = wo.quality().ff_gain[0];
  const double t_cut = now_s();
  ::kill(px.pid, SIGUSR1);  // cut
  const bool held = wait_for([&] { return wa.state() == shm::ArmState::kHolding; }, 1.0);
  const double hold_ms = (now_s() - t_cut) * 1e3;
  const bool op_down = wait_for([&] { return wo.quality().state == 0; }, 1.0);
  const double down_ms = (now_s() - t_cut) * 1e3;
  double min_gain = 1.0;
  while (now_s() - t_cut < 2.0) {
    min_gain = std::min(min_gain, wo.quality().ff_gain[0]);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(px.pid, SIGUSR2);  // restore
  const double t_back = now_s();
  bool saw_init = false, stopped = false;
  double max_gain_step = 0.0, last_gain = wo.quality().ff_gain[0];
  const bool tracking_again = wait_for(
      [&] {
        const shm::ArmState s = wa.state();
        saw_init = saw_init || s == shm::ArmState::kInitialising;
        stopped = stopped || s == shm::ArmState::kStopped;
        const double g = wo.quality().ff_gain[0];
        max_gain_step = std::max(max_gain_step, std::abs(g - last_gain));
        last_gain = g;
        return saw_init && s == shm::ArmState::kTracking;
      },
      8.0);
  std::printf(
      "[2 s link cut]\n  avatar holding %.0f ms after the cut; operator link down after %.0f ms; ff_gain %.2f -> min "
      "%.2f;"
      " after restore: initialisation seen %d, tracking again after %.1f s, largest gain step between reads %.3f\n",
      hold_ms, down_ms, gain_before, min_gain, saw_init, now_s() - t_back, max_gain_step);
  print_quality("operator", wo.quality());
  EXPECT_TRUE(held);
  EXPECT_LT(hold_ms, 600.0);  // 100 ms command timeout; generous for a loaded VM
  EXPECT_TRUE(op_down);
  EXPECT_LT(min_gain, 0.05);  // force feedback faded out
  EXPECT_TRUE(tracking_again) << logs();
  EXPECT_TRUE(saw_init);  // the return goes through the 3 s fade, no goal jump
  EXPECT_FALSE(stopped);
  // The gain only moves along its ramps (fall 0.5 s, rise 2 s): read every ~2 ms from a record
  // published every 100 ms, a step is at most 0.2 (one fall period) plus scheduling slack.
  EXPECT_LT(max_gain_step, 0.3);
}

TEST_F(NetnsSplit, KillAvatarDaemonAndRestart) {
  Proc px = proxy("");
  Proc av = daemon_proc(false, 30);
  Proc op = daemon_proc(true, 30);
  Watch wo;
  ASSERT_TRUE(wo.wait_open(instance(true), shm::ArmId::kOperatorLeft)) << logs();
  ASSERT_TRUE(wait_for([&] { return wo.quality().state == 1; }, 15));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const std::uint64_t lost_before = wo.quality().liveliness_lost;
  const double t_kill = now_s();
  ::kill(av.pid, SIGKILL);  // ip netns exec replaces itself with telemand: this is the daemon
  const bool down = wait_for([&] { return wo.quality().state == 0; }, 2.0);
  const double down_ms = (now_s() - t_kill) * 1e3;
  const bool not_alive = wait_for([&] { return wo.quality().peer_alive == 0; }, 3.0);
  const double lease_ms = (now_s() - t_kill) * 1e3;
  av.wait_exit(5);
  fs::remove("/dev/shm/telemand." +
             instance(false));  // killed: its segment stays behind (the restart replaces it anyway)
  const double t_restart = now_s();
  Proc av2 = daemon_proc(false, 20);
  const bool up_again = wait_for([&] { return wo.quality().state == 1 && wo.quality().peer_alive > 0; }, 15.0);
  std::printf(
      "[kill -9 avatar]\n  operator link down %.0f ms after the kill, peer liveliness lost after %.0f ms (lease 200 "
      "ms);"
      " restarted avatar: link up again after %.1f s\n",
      down_ms, lease_ms, now_s() - t_restart);
  print_quality("operator", wo.quality());
  EXPECT_TRUE(down);
  EXPECT_LT(down_ms, 1000.0);
  EXPECT_TRUE(not_alive);
  EXPECT_LT(lease_ms, 1500.0);  // lease 200 ms; generous bound
  EXPECT_GT(wo.quality().liveliness_lost, lost_before);
  EXPECT_TRUE(up_again);
  // The new session's first clock-offset estimate: same host, true offset 0, so within half the
  // round trip of its ping/pong (+2 ms slack) as in the steady runs; and that ping/pong is a real
  // one. Before the link dropped the samples waiting in its readers at thread start, the first
  // estimate came from a status that had sat in the restarted avatar's reader: measured +38.8 ms
  // (ping/pong 81.9 ms), +16.8 ms (34.0 ms), +0.5 ms (1.2 ms); now 0.35-0.77 ms. 20 ms: this
  // unimpaired same-host path's p99.9 round trip is 3-8 ms under load (docs/BENCHMARKS.md).
  constexpr double kMaxFirstPingPongNs = 20e6;
  const bool estimated = wait_for([&] { return (wo.quality().flags & daemon::kLinkFlagOffsetValid) != 0; }, 3.0);
  const LinkQuality q = wo.quality();
  std::printf("  first clock offset of the new session %+.3f ms (ping/pong round trip %.3f ms)\n",
              static_cast<double>(q.clock_offset_ns) * 1e-6, static_cast<double>(q.status_rtt_ns) * 1e-6);
  EXPECT_TRUE(estimated);
  EXPECT_LE(std::abs(static_cast<double>(q.clock_offset_ns)), static_cast<double>(q.status_rtt_ns) / 2 + 2e6);
  EXPECT_LT(static_cast<double>(q.status_rtt_ns), kMaxFirstPingPongNs);
}

TEST_F(NetnsSplit, UnauthenticatedParticipantIsIgnored) {
  // A secure avatar alone; an unauthenticated participant on the operator side publishes commands.
  if (!fs::exists(dir_ + "/ids/avatar.pem")) {
    GTEST_SKIP() << "no DDS Security identities: tools/dds/make_identities.sh failed (openssl missing?)";
  }
  Proc px = proxy("");
  {
    std::ofstream f(dir_ + "/secure.yaml", std::ios::app);
    f << "    identity_certificate: ids/avatar.pem\n    private_key: ids/avatar.key\n    permissions: "
         "ids/permissions_avatar.p7s\n";
  }
  Proc av = daemon_proc(false, 12, true);
  Watch wa;
  ASSERT_TRUE(wa.wait_open(instance(false), shm::ArmId::kAvatarLeft)) << logs();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const int rc = sh("CYCLONEDDS_URI='" + uri(true) + "' ip netns exec " + ns("op") + " " + TELEMAND_LINK_ROGUE_EXE +
                    " --domain " + std::to_string(kDomain) +
                    " --topic rt/telemand/left/teleop_command --duration 4 > " + dir_ + "/rogue.log 2>&1");
  const LinkQuality q = wa.quality();
  const shm::ArmState s = wa.state();
  av.kill_wait();
  const std::string log = slurp(dir_ + "/avatar.log");
  std::printf(
      "[unauthenticated participant]\n  rogue: %s  avatar link: received %llu commands, state %s; avatar arm %s;"
      " refusal logged: %s\n",
      slurp(dir_ + "/rogue.log").c_str(), static_cast<unsigned long long>(q.rx[0].received), q.state ? "up" : "down",
      shm::arm_state_name(s), log.find("dds security refused") != std::string::npos ? "yes" : "no");
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(q.rx[0].received, 0u);
  EXPECT_NE(s, shm::ArmState::kTracking);
  EXPECT_NE(s, shm::ArmState::kInitialising);
  EXPECT_NE(log.find("dds security refused"), std::string::npos) << log;
}

}  // namespace
