// Link round trip (issue 6): an operator link publishes TeleopCommand at 1 kHz, an avatar link in
// echo mode answers each with an AvatarFeedback at once; the round trip runs from the command's
// DDS write to the feedback's arrival. Measured over loopback and over a veth pair between two
// network namespaces (root only), each beside `ddsperf ping/pong` (best effort, 1 kHz, similar
// payload, waitset) measured in the same run with the same Cyclone configuration.
//   bench_link [--seconds S]                         all cases, table on stdout
//   bench_link --child operator|avatar --domain D --uri XML --seconds S   (internal)
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "telemand/daemon/link.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

std::string g_self;

struct Stats {
  double median_us = 0, p99_us = 0;
  std::size_t n = 0;
};

std::string run_capture(const std::string& cmd) {
  std::string out;
  FILE* f = popen(cmd.c_str(), "r");
  if (f == nullptr) return out;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), f) != nullptr) out += buf;
  pclose(f);
  return out;
}

int child(const std::string& role, std::uint32_t domain, const std::string& uri, double seconds) {
  auto rings = shm::daemon_ring_specs(false);
  rings.push_back(
      shm::RingSpec{daemon::kLinkRing, sizeof(daemon::LinkQuality), 16, daemon::link_quality_fingerprint(), false});
  shm::Segment seg = shm::Segment::create("bench_link_" + role + "_" + std::to_string(getpid()), rings);
  daemon::LinkConfig cfg;
  cfg.domain_id = domain;
  cfg.cyclonedds_uri = uri;
  cfg.poll_period_us = 200;
  if (const char* e = std::getenv("BENCH_POLL_US")) cfg.poll_period_us = static_cast<std::uint32_t>(std::atoi(e));
  if (const char* e = std::getenv("BENCH_DEADLINE_MS")) cfg.deadline_ms = std::atof(e);
  if (const char* e = std::getenv("BENCH_LEASE_MS")) cfg.lease_ms = std::atof(e);
  const bool op = role == "operator";
  daemon::Link::Options o{op ? daemon::LinkRole::kOperator : daemon::LinkRole::kAvatar, 1, !op, op};
  daemon::Link link(cfg, o, seg, [](const char*, const std::string&) {});
  link.start();
  if (!op) {
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds + 3.0));
    return 0;
  }
  shm::RingWriter<shm::TeleopCommand> w(seg.ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));
  // Discovery first (up to 3 s), then the measured run.
  const auto t0 = std::chrono::steady_clock::now();
  std::uint64_t k = 0;
  auto pump_until = [&](double t_s) {
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < t_s) {
      shm::TeleopCommand c{};
      c.seq = ++k;
      c.flags = 1;
      c.quat_common_hand[0] = 1.0;
      w.publish(c);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  };
  pump_until(1.5);
  (void)link.take_rtt_samples();
  pump_until(1.5 + seconds);
  std::vector<std::uint64_t> rtt = link.take_rtt_samples();
  const daemon::LinkQuality q = link.quality();
  if (std::getenv("BENCH_VERBOSE"))
    std::fprintf(stderr, "cmd_rtt (avatar hold removed) %.1f us, fb one-way %.1f us\n", q.cmd_rtt_ms * 1e3,
                 q.rx[0].latency_mean_ms * 1e3);
  link.stop();
  std::sort(rtt.begin(), rtt.end());
  if (rtt.empty()) {
    std::printf("RTT 0 0 0\n");
    return 1;
  }
  std::printf("RTT %zu %.3f %.3f\n", rtt.size(), static_cast<double>(rtt[rtt.size() / 2]) * 1e-3,
              static_cast<double>(rtt[std::min(rtt.size() - 1, rtt.size() * 99 / 100)]) * 1e-3);
  return 0;
}

// ddsperf prints one line per second: "... size S mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N".
// Summary: the count-weighted mean of the per-second medians and of the per-second p99s.
Stats parse_ddsperf(const std::string& out) {
  Stats s;
  double w = 0, med = 0, p99 = 0;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find(" 50% "), b = line.find(" 99% "), c = line.find(" cnt ");
    if (a == std::string::npos || b == std::string::npos || c == std::string::npos) continue;
    const double m = std::atof(line.c_str() + a + 5), p = std::atof(line.c_str() + b + 5);
    const double n = std::atof(line.c_str() + c + 5);
    med += m * n;
    p99 += p * n;
    w += n;
  }
  if (w > 0) {
    s.median_us = med / w;
    s.p99_us = p99 / w;
    s.n = static_cast<std::size_t>(w);
  }
  return s;
}

Stats parse_link(const std::string& out) {
  Stats s;
  const auto p = out.find("RTT ");
  if (p != std::string::npos) {
    std::istringstream in(out.substr(p + 4));
    in >> s.n >> s.median_us >> s.p99_us;
  }
  return s;
}

std::string uri_for(const std::string& iface_xml, const std::string& peer) {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces>" + iface_xml +
         "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto"
         "</ParticipantIndex><Peers><Peer address=\"" +
         peer + "\"/></Peers></Discovery></Domain></CycloneDDS>";
}

struct Pair {
  Stats link, ddsperf;
};

// ns_a/ns_b empty: both in the current namespace.
Pair measure(const std::string& ns_a, const std::string& uri_a, const std::string& ns_b, const std::string& uri_b,
             std::uint32_t domain, double seconds) {
  auto in_ns = [](const std::string& ns) { return ns.empty() ? std::string() : "ip netns exec " + ns + " "; };
  auto env = [](const std::string& uri) { return "CYCLONEDDS_URI='" + uri + "' "; };
  Pair r;
  const std::string d = std::to_string(domain);
  const std::string secs = std::to_string(seconds);
  // telemand link: avatar (echo) in the background, operator measures.
  const std::string av =
      in_ns(ns_b) + g_self + " --child avatar --domain " + d + " --uri '" + uri_b + "' --seconds " + secs + " &";
  std::system(av.c_str());
  r.link = parse_link(run_capture(in_ns(ns_a) + g_self + " --child operator --domain " + d + " --uri '" + uri_a +
                                  "' --seconds " + secs));
  std::this_thread::sleep_for(std::chrono::seconds(4));  // the echo child ends on its own
  // ddsperf on the same path, another domain so the two never mix.
  const std::string d2 = std::to_string(domain + 1);
  const std::string pong = env(uri_b) + in_ns(ns_b) + "timeout " + std::to_string(static_cast<int>(seconds) + 6) +
                           " ddsperf -i " + d2 + " -u pong waitset > /dev/null 2>&1 &";
  std::system(pong.c_str());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // The first second (discovery) is dropped by parse: it has no rtt line until pongs arrive.
  r.ddsperf =
      parse_ddsperf(run_capture(env(uri_a) + in_ns(ns_a) + "ddsperf -i " + d2 + " -u -D " +
                                std::to_string(static_cast<int>(seconds) + 1) + " ping 1kHz size 320 waitset 2>&1"));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  return r;
}

void print(const char* path, const Pair& p) {
  const double ratio = p.ddsperf.median_us > 0 ? p.link.median_us / p.ddsperf.median_us : 0;
  std::printf(
      "%-10s link: n %6zu median %8.1f us p99 %8.1f us | ddsperf: n %6zu median %8.1f us p99 %8.1f us | median ratio "
      "%.2f%s\n",
      path, p.link.n, p.link.median_us, p.link.p99_us, p.ddsperf.n, p.ddsperf.median_us, p.ddsperf.p99_us, ratio,
      ratio > 0 && ratio <= 1.2 ? " (within 1.2x)" : "");
}

}  // namespace

int main(int argc, char** argv) {
  g_self = argv[0];
  double seconds = 5.0;
  std::string role, uri;
  std::uint32_t domain = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--child")
      role = argv[i + 1];
    else if (a == "--domain")
      domain = static_cast<std::uint32_t>(std::atoi(argv[i + 1]));
    else if (a == "--uri")
      uri = argv[i + 1];
    else if (a == "--seconds")
      seconds = std::atof(argv[i + 1]);
  }
  if (!role.empty()) return child(role, domain, uri, seconds);

  const auto base = static_cast<std::uint32_t>(150 + getpid() % 40 * 2);
  std::printf("bench_link: round trip command -> echoed feedback, 1 kHz, %.0f s per case\n", seconds);
  const std::string lo = uri_for("<NetworkInterface name=\"lo\"/>", "127.0.0.1");
  print("loopback", measure("", lo, "", lo, base, seconds));

  if (geteuid() != 0 || std::getenv("BENCH_LOOPBACK_ONLY")) {
    std::printf("veth: skipped (needs root for network namespaces)\n");
    return 0;
  }
  const std::string tag = std::to_string(getpid());
  const std::string a = "tmb_a" + tag, b = "tmb_b" + tag;
  const std::string setup = "ip netns add " + a + " && ip netns add " + b + " && ip link add va" + tag + " netns " + a +
                            " type veth peer name vb" + tag + " netns " + b + " && ip -n " + a +
                            " addr add 169.254.77.1/24 dev va" + tag + " && ip -n " + b +
                            " addr add 169.254.77.2/24 dev vb" + tag + " && ip -n " + a + " link set va" + tag +
                            " up && ip -n " + b + " link set vb" + tag + " up && ip -n " + a +
                            " link set lo up && ip -n " + b + " link set lo up";
  if (std::system(setup.c_str()) != 0) {
    std::printf("veth: network namespace set-up failed: %s\n", setup.c_str());
  } else {
    print("veth", measure(a, uri_for("<NetworkInterface address=\"169.254.77.1\"/>", "169.254.77.2"), b,
                          uri_for("<NetworkInterface address=\"169.254.77.2\"/>", "169.254.77.1"), base, seconds));
  }
  std::system(("ip netns del " + a + " 2>/dev/null; ip netns del " + b + " 2>/dev/null").c_str());
  return 0;
}
