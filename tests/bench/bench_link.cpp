// Link round trip (docs/link.md): an operator link publishes TeleopCommand at 1 kHz, an avatar link in
// echo mode answers each with an AvatarFeedback at once; the round trip runs from the command's
// DDS write to the feedback's arrival (the receive thread's take). Measured over loopback and over
// a veth pair between two network namespaces (root only), each beside `ddsperf ping/pong` (best
// effort, 1 kHz, 320-byte payload, waitset on both sides, no DDS Security: the link here runs
// without security too) with the same Cyclone configuration, alternating link and ddsperf rounds
// in the same run so both see the same machine load.
//
// ddsperf's "ping" prints HALF the round trip (ddsperf.c process_pong: update_roundtrip(...,
// (tnow - source_timestamp) / 2, ...)); checked here by pinging back to back: the per-second
// count times the reported mean is 0.50 s, not 1 s. Its figures are doubled below to compare
// round trip with round trip.
//
// A second link figure, "from ring", starts at the command record's shm stamp: it adds the
// operator link thread's ring polling (link.poll_period_us) that an arm's command waits for
// before its DDS write.
//   bench_link [--seconds S] [--rounds N]            all cases, table on stdout
//   bench_link --child operator|avatar --domain D --uri XML --seconds S   (internal)
// Environment: BENCH_POLL_US (link poll period, default the daemon's 500), BENCH_ALIGN=0 (the poll
// thread not phase-aligned to the command records: every poll period), BENCH_LOOPBACK_ONLY.
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "telemand/link/link.hpp"
#include "telemand/shm/segment.hpp"

using namespace telemand;

namespace {

std::string g_self;

std::uint64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string run_capture(const std::string& cmd) {
  std::string out;
  FILE* f = popen(cmd.c_str(), "r");
  if (f == nullptr) return out;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), f) != nullptr) out += buf;
  pclose(f);
  return out;
}

// Both ends of the measured link: the avatar answers every command at once with a feedback whose
// source stamp is the command's shm stamp (no arm in the loop); the operator keeps every command
// -> feedback round trip, from the command's DDS write to the echoing feedback's arrival (avatar
// processing included), and from the command record's shm stamp (with the operator's ring
// polling).
class EchoTap : public daemon::LinkTap {
 public:
  bool forward_feedback(std::size_t, const shm::AvatarFeedback& f) override {
    last_fb_ = f;
    return false;
  }
  // The echo: the last feedback record with the command's shm stamp as its source stamp.
  bool on_command(std::size_t, const shm::TeleopCommand& c, std::uint64_t, shm::AvatarFeedback& reply) override {
    reply = last_fb_;
    reply.stamp_ns = c.stamp_ns;
    return true;
  }
  void on_echo(std::size_t, std::uint64_t echo_send_ns, std::uint64_t source_stamp_ns, std::uint64_t rx_ns) override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (rtt_.size() < kMaxSamples) rtt_.push_back(rx_ns - echo_send_ns);
    if (source_stamp_ns != 0 && source_stamp_ns <= rx_ns && ring_rtt_.size() < kMaxSamples)
      ring_rtt_.push_back(rx_ns - source_stamp_ns);
  }
  /// The round trips kept so far (from_ring: from the shm stamp), ns; clears them.
  std::vector<std::uint64_t> take(bool from_ring) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::uint64_t> out;
    out.swap(from_ring ? ring_rtt_ : rtt_);
    return out;
  }

 private:
  static constexpr std::size_t kMaxSamples = 1'000'000;
  shm::AvatarFeedback last_fb_{};  // link threads only (under the link's state lock)
  std::mutex mutex_;
  std::vector<std::uint64_t> rtt_, ring_rtt_;
};

int child(const std::string& role, std::uint32_t domain, const std::string& uri, double seconds) {
  auto rings = shm::daemon_ring_specs(false);
  rings.push_back(
      shm::RingSpec{daemon::kLinkRing, sizeof(daemon::LinkQuality), 16, shm::record_fingerprint<shm::LinkQuality>(), false});
  shm::Segment seg = shm::Segment::create("bench_link_" + role + "_" + std::to_string(getpid()), rings);
  daemon::LinkConfig cfg;  // the daemon's defaults (poll period 500 us, deadline, lease, no security)
  cfg.domain_id = domain;
  cfg.cyclonedds_uri = uri;
  if (const char* e = std::getenv("BENCH_POLL_US")) cfg.poll_period_us = static_cast<std::uint32_t>(std::atoi(e));
  if (const char* e = std::getenv("BENCH_ALIGN")) cfg.poll_aligned = std::atoi(e) != 0;
  const bool op = role == "operator";
  EchoTap tap;
  daemon::Link::Options o;
  o.role = op ? shm::Role::kOperator : shm::Role::kAvatar;
  o.side_mask = 1;
  o.tap = &tap;
  daemon::Link link(cfg, o, seg, [](const char*, const std::string&) {});
  link.start();
  const std::uint64_t t0 = mono_ns();
  std::uint64_t next = t0, k = 0;
  auto sleep_cycle = [&] {
    next += 1'000'000;
    timespec ts{static_cast<time_t>(next / 1'000'000'000ull), static_cast<long>(next % 1'000'000'000ull)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  };
  if (!op) {
    // As the avatar arm does in the daemon: a feedback record every 1 ms (the echo answers each
    // command at once; these records only give the poll thread the daemon's rhythm and are kept
    // back, EchoTap::forward_feedback).
    shm::RingWriter<shm::AvatarFeedback> fw(seg.ring("fb.left", shm::record_fingerprint<shm::AvatarFeedback>()));
    while (static_cast<double>(mono_ns() - t0) * 1e-9 < seconds + 3.0) {
      sleep_cycle();
      shm::AvatarFeedback f{};
      f.seq = ++k;
      f.stamp_ns = mono_ns();
      fw.publish(f);
    }
    return 0;
  }
  shm::RingWriter<shm::TeleopCommand> w(seg.ring("cmd.left", shm::record_fingerprint<shm::TeleopCommand>()));
  // A command record every 1 ms on an absolute clock, as an arm thread publishes them. Discovery
  // first (1.5 s), then the measured run.
  auto pump_until = [&](double t_s) {
    while (static_cast<double>(mono_ns() - t0) * 1e-9 < t_s) {
      sleep_cycle();
      shm::TeleopCommand c{};
      c.seq = ++k;
      c.flags = 1;
      c.quat_common_hand[0] = 1.0;
      c.stamp_ns = mono_ns();
      w.publish(c);
    }
  };
  pump_until(1.5);
  (void)tap.take(false);
  (void)tap.take(true);
  pump_until(1.5 + seconds);
  const std::vector<std::uint64_t> rtt = tap.take(false);
  const std::vector<std::uint64_t> ring = tap.take(true);
  link.stop();
  for (std::uint64_t v : rtt) std::printf("R %llu\n", static_cast<unsigned long long>(v));
  for (std::uint64_t v : ring) std::printf("G %llu\n", static_cast<unsigned long long>(v));
  return rtt.empty() ? 1 : 0;
}

struct Quantiles {
  std::size_t n = 0;
  double median_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
};

Quantiles quantiles(std::vector<double> v) {
  Quantiles q;
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
  };
  q.n = v.size();
  q.median_us = at(0.5);
  q.p99_us = at(0.99);
  q.p999_us = at(0.999);
  q.max_us = v.back();
  return q;
}

// Per-second medians and p99s summed with their sample counts: the summary ddsperf gives of itself
// (count-weighted means, the largest max; no p99.9).
struct WeightedSums {
  double w = 0, med = 0, p99 = 0, max = 0;
  void add(double median_us, double p99_us, double max_us, double n) {
    med += median_us * n;
    p99 += p99_us * n;
    max = std::max(max, max_us);
    w += n;
  }
  Quantiles result() const {
    Quantiles q;
    if (w <= 0) return q;
    q.n = static_cast<std::size_t>(w);
    q.median_us = med / w;
    q.p99_us = p99 / w;
    q.p999_us = -1;
    q.max_us = max;
    return q;
  }
};

// ddsperf prints one line per second: "... size S mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N",
// every figure half a round trip: each doubled (round trip).
void add_ddsperf(WeightedSums& sums, const std::string& out) {
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    const auto a = line.find(" 50% "), b = line.find(" 99% "), c = line.find(" cnt "), m = line.find(" max ");
    if (a == std::string::npos || b == std::string::npos || c == std::string::npos || m == std::string::npos) continue;
    sums.add(2.0 * std::atof(line.c_str() + a + 5), 2.0 * std::atof(line.c_str() + b + 5),
             2.0 * std::atof(line.c_str() + m + 5), std::atof(line.c_str() + c + 5));
  }
}

// The link's samples summarised the way ddsperf summarises its own: per second of samples (1000 at
// 1 kHz, in arrival order). Pooled quantiles (Quantiles) and this can differ by several percent
// when the VM's wake-up state drifts from one second to the next, so the like-for-like ratio uses
// this one.
void add_per_second(WeightedSums& sums, const std::vector<double>& samples_us) {
  for (std::size_t b = 0; b < samples_us.size(); b += 1000) {
    const std::vector<double> sec(
        samples_us.begin() + static_cast<std::ptrdiff_t>(b),
        samples_us.begin() + static_cast<std::ptrdiff_t>(std::min(b + 1000, samples_us.size())));
    if (sec.size() < 100) continue;  // a last partial second too short for a p99
    const Quantiles q = quantiles(sec);
    sums.add(q.median_us, q.p99_us, q.max_us, static_cast<double>(sec.size()));
  }
}

std::string uri_for(const std::string& iface_xml, const std::string& peer) {
  return "<CycloneDDS><Domain id=\"any\"><General><Interfaces>" + iface_xml +
         "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto"
         "</ParticipantIndex><Peers><Peer address=\"" +
         peer + "\"/></Peers></Discovery></Domain></CycloneDDS>";
}

struct Result {
  Quantiles link, ring, ddsperf, link_per_second;
  std::vector<double> round_link_median_us, round_ddsperf_median_us;
};

// ns_a/ns_b empty: both in the current namespace. `rounds` times: the link, then ddsperf.
Result measure(const std::string& ns_a, const std::string& uri_a, const std::string& ns_b, const std::string& uri_b,
               std::uint32_t domain, double seconds, int rounds) {
  auto in_ns = [](const std::string& ns) { return ns.empty() ? std::string() : "ip netns exec " + ns + " "; };
  auto env = [](const std::string& uri) { return "CYCLONEDDS_URI='" + uri + "' "; };
  const std::string d = std::to_string(domain);
  const std::string d2 = std::to_string(domain + 1);  // ddsperf on another domain: the two never mix
  const std::string secs = std::to_string(seconds);
  std::vector<double> link_us, ring_us;
  WeightedSums dp, ps;
  Result r;
  for (int round = 0; round < rounds; ++round) {
    // telemand link: avatar (echo) in the background, operator measures.
    std::system(
        (in_ns(ns_b) + g_self + " --child avatar --domain " + d + " --uri '" + uri_b + "' --seconds " + secs + " &")
            .c_str());
    const std::string out = run_capture(in_ns(ns_a) + g_self + " --child operator --domain " + d + " --uri '" + uri_a +
                                        "' --seconds " + secs);
    std::vector<double> this_round;
    std::istringstream in(out);
    std::string tag;
    double v = 0;
    while (in >> tag >> v) {
      if (tag == "R") {
        link_us.push_back(v * 1e-3);
        this_round.push_back(v * 1e-3);
      } else if (tag == "G") {
        ring_us.push_back(v * 1e-3);
      }
    }
    r.round_link_median_us.push_back(quantiles(this_round).median_us);
    add_per_second(ps, this_round);
    std::this_thread::sleep_for(std::chrono::seconds(2));  // the echo child ends on its own
    // timeout -k: a ddsperf pong was once seen ignoring SIGTERM (hung in its shutdown) for an hour.
    const std::string pong = env(uri_b) + in_ns(ns_b) + "timeout -k 2 " +
                             std::to_string(static_cast<int>(seconds) + 4) + " ddsperf -i " + d2 +
                             " -u pong waitset > /dev/null 2>&1 &";
    std::system(pong.c_str());
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    // The first second (discovery) has no round-trip line until pongs arrive.
    const std::string dout = run_capture(
        env(uri_a) + in_ns(ns_a) + "timeout -k 2 " + std::to_string(static_cast<int>(seconds) + 4) + " ddsperf -i " +
        d2 + " -u -D " + std::to_string(static_cast<int>(seconds) + 1) + " ping 1kHz size 320 waitset 2>&1");
    WeightedSums one;
    add_ddsperf(one, dout);
    add_ddsperf(dp, dout);
    r.round_ddsperf_median_us.push_back(one.result().median_us);
    std::this_thread::sleep_for(std::chrono::milliseconds(3500));  // pong's timeout
  }
  r.link = quantiles(link_us);
  r.ring = quantiles(ring_us);
  r.ddsperf = dp.result();
  r.link_per_second = ps.result();
  return r;
}

void print(const char* path, const Result& r, std::uint32_t poll_us) {
  auto row = [](const char* what, const Quantiles& q) {
    char p999[32];
    if (q.p999_us < 0)
      std::snprintf(p999, sizeof(p999), "%9s", "n/a");
    else
      std::snprintf(p999, sizeof(p999), "%9.1f", q.p999_us);
    std::printf("  %-44s n %6zu  median %7.1f  p99 %8.1f  p99.9 %s  max %8.1f us\n", what, q.n, q.median_us, q.p99_us,
                p999, q.max_us);
  };
  std::printf("%s\n", path);
  row("link, DDS write -> echo taken", r.link);
  char what[64];
  std::snprintf(what, sizeof(what), "link, from the command ring (poll %u us)", poll_us);
  row(what, r.ring);
  row("link, per-second quantiles averaged (as ddsperf)", r.link_per_second);
  row("ddsperf ping/pong waitset (2 x its figures)", r.ddsperf);
  std::printf("  per round, link median / ddsperf median:");
  for (std::size_t i = 0; i < r.round_link_median_us.size(); ++i)
    std::printf(" %.1f/%.1f", r.round_link_median_us[i], r.round_ddsperf_median_us[i]);
  const double ratio_pooled = r.ddsperf.median_us > 0 ? r.link.median_us / r.ddsperf.median_us : 0;
  const double ratio = r.ddsperf.median_us > 0 ? r.link_per_second.median_us / r.ddsperf.median_us : 0;
  const double ratio99 = r.ddsperf.p99_us > 0 ? r.link_per_second.p99_us / r.ddsperf.p99_us : 0;
  std::printf(
      " us\n  ratio link / ddsperf (both as per-second quantiles): median %.2f%s, p99 %.2f; pooled link median / "
      "ddsperf %.2f\n",
      ratio, ratio > 0 && ratio <= 1.2 ? " (within 1.2x)" : " (target 1.2x missed)", ratio99, ratio_pooled);
}

}  // namespace

int main(int argc, char** argv) {
  g_self = argv[0];
  double seconds = 4.0;
  int rounds = 3;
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
    else if (a == "--rounds")
      rounds = std::max(1, std::atoi(argv[i + 1]));
  }
  if (!role.empty()) return child(role, domain, uri, seconds);

  std::uint32_t poll_us = daemon::LinkConfig{}.poll_period_us;
  if (const char* e = std::getenv("BENCH_POLL_US")) poll_us = static_cast<std::uint32_t>(std::atoi(e));
  const auto base = static_cast<std::uint32_t>(150 + getpid() % 40 * 2);
  std::printf(
      "bench_link: round trip command -> echoed feedback, 1 kHz, %d rounds of %.0f s link + %.0f s ddsperf per path\n",
      rounds, seconds, seconds + 1);
  const std::string lo = uri_for("<NetworkInterface name=\"lo\"/>", "127.0.0.1");
  print("loopback", measure("", lo, "", lo, base, seconds, rounds), poll_us);

  if (geteuid() != 0 || std::getenv("BENCH_LOOPBACK_ONLY")) {
    std::printf("veth: skipped (%s)\n", geteuid() != 0 ? "needs root for network namespaces" : "BENCH_LOOPBACK_ONLY");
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
    print("veth pair",
          measure(a, uri_for("<NetworkInterface address=\"169.254.77.1\"/>", "169.254.77.2"), b,
                  uri_for("<NetworkInterface address=\"169.254.77.2\"/>", "169.254.77.1"), base, seconds, rounds),
          poll_us);
  }
  std::system(("ip netns del " + a + " 2>/dev/null; ip netns del " + b + " 2>/dev/null").c_str());
  return 0;
}
