// udp_impair: a userspace UDP impairment proxy (this kernel has no netem). Two kinds of flow, any
// number of each; the impairment is the same for every flow (so "30 ms each way" is one
// --delay-ms 30), each flow with its own generator (rt::flow_seed(--seed, flow index)):
//   --map LISTEN=DEST    one way: datagrams to LISTEN are forwarded to DEST (the DDS link tests)
//   --relay LISTEN=DEST  both ways, for a client/server protocol (the robot process): datagrams
//                        from a client to LISTEN go to DEST from an ephemeral port of the proxy;
//                        DEST's answers to that port go back to the client (the last address that
//                        sent to LISTEN) from LISTEN. Two flows: forward, then back.
// Flows are numbered in command-line order (a --relay takes two numbers).
// Impairment: the link model (rt/include/telemand/rt/link_model.hpp, the one the daemon's
// `emulation` uses), its parameters under the names of the `emulation.<direction>` keys
// (options.hpp):
//   delay     --delay-ms D plus a uniform extra in [0, --jitter-ms J); order is kept (a queue)
//   outliers  with probability --outliers-probability P the delay grows by U[--outliers-min-ms,
//             --outliers-max-ms] (the flow stalls behind it)
//   reorder   with probability --reorder P a datagram is held back a further --reorder-ms R so the
//             next ones overtake it
//   loss      with probability --loss P a datagram is dropped; loss bursts: a Gilbert–Elliott
//             chain with mean burst --burst-mean-ms M and share of time --burst-fraction F at
//             --record-interval-ms T between datagrams, lost in a burst with --burst-loss P
//   duplicate with probability --duplicate P a datagram is sent twice (the copy 0.1 ms later)
//   cut       SIGUSR1 drops everything until SIGUSR2 (or --cut-at S --cut-for S, from start)
// Release times are kept to the nanosecond: ppoll() with a nanosecond timeout to the next release,
// timer slack 1 ns; --rt-priority N runs the proxy SCHED_FIFO (sub-millisecond delays on a busy
// machine). SIGTERM/SIGINT: prints the counts (all flows, then each flow, then how late the
// releases were) and exits 0. Used by tests/link and tests/bench/robot_impaired.sh.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <functional>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "telemand/rt/link_model.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/udp_impair/options.hpp"

namespace {

using telemand::rt::LinkDirection;
using telemand::rt::LinkParams;

volatile std::sig_atomic_t g_stop = 0;
volatile std::sig_atomic_t g_cut = 0;

void on_stop(int) {
  g_stop = 1;
}
void on_cut(int) {
  g_cut = 1;
}
void on_uncut(int) {
  g_cut = 0;
}

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "udp_impair: %s\n%s", why.c_str(), telemand::udp_impair::usage_text());
  std::exit(2);
}

// Datagrams waiting for their release time; equal release times leave in push order.
template <typename Payload>
class ReleaseQueue {
 public:
  void push(std::uint64_t release_ns, Payload payload) { heap_.push(Item{release_ns, order_++, std::move(payload)}); }
  bool empty() const noexcept { return heap_.empty(); }
  /// Release time of the next datagram (the queue must not be empty).
  std::uint64_t next_release_ns() const { return heap_.top().release_ns; }
  /// Calls fn(release_ns, payload) for every datagram due at now_ns, in release order.
  template <typename Fn>
  void pop_due(std::uint64_t now_ns, Fn&& fn) {
    while (!heap_.empty() && heap_.top().release_ns <= now_ns) {
      Item item =
          std::move(const_cast<Item&>(heap_.top()));  // NOLINT(cppcoreguidelines-pro-type-const-cast): popped next
      heap_.pop();
      fn(item.release_ns, item.payload);
    }
  }

 private:
  struct Item {
    std::uint64_t release_ns;
    std::uint64_t order;
    Payload payload;
    bool operator>(const Item& o) const {
      return release_ns != o.release_ns ? release_ns > o.release_ns : order > o.order;
    }
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap_;
  std::uint64_t order_ = 0;
};

sockaddr_in parse_addr(const std::string& s) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos) usage("expected IP:PORT, found \"" + s + "\"");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  if (inet_pton(AF_INET, s.substr(0, colon).c_str(), &a.sin_addr) != 1) usage("bad IPv4 address in \"" + s + "\"");
  const long port = std::strtol(s.substr(colon + 1).c_str(), nullptr, 10);
  if (port <= 0 || port > 65535) usage("bad port in \"" + s + "\"");
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  return a;
}

std::string addr_text(const sockaddr_in& a) {
  char ip[INET_ADDRSTRLEN];
  inet_ntop(AF_INET, &a.sin_addr, ip, sizeof(ip));
  return std::string(ip) + ":" + std::to_string(ntohs(a.sin_port));
}

bool same_addr(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

struct Spec {
  bool relay = false;
  sockaddr_in listen{}, dest{};
};

// One direction of traffic: what arrives on in_fd leaves on out_fd to dest (a --relay's way back:
// to the client last seen on the forward flow).
struct Flow {
  std::string name;
  int in_fd = -1;
  int out_fd = -1;
  sockaddr_in dest{};
  bool dest_known = true;
  int peer_of = -1;             // the way back of a relay: index of its forward flow (whose client is dest)
  bool from_dest_only = false;  // the way back accepts datagrams from the forward flow's DEST only
  sockaddr_in source{};         // that DEST
  LinkDirection dir;
  std::uint64_t n_in = 0, n_out = 0, n_lost = 0, n_cut = 0, n_dup = 0, n_reordered = 0, n_err = 0, n_no_peer = 0;
  std::uint64_t n_outliers = 0, n_burst_lost = 0;
  Flow(const LinkParams& p, std::uint64_t seed) : dir(p, seed) {}
};

struct Datagram {
  std::size_t flow;
  sockaddr_in dest;
  std::vector<unsigned char> data;
};

// How late the releases were (send time - release time): 1 µs buckets to 10 ms, then one bucket.
class Lateness {
 public:
  void record(std::uint64_t ns) {
    const std::uint64_t us = ns / 1000;
    ++counts_[std::min<std::uint64_t>(us, kBuckets - 1)];
    max_ns_ = std::max(max_ns_, ns);
    ++n_;
  }
  // Upper edge (µs) of the bucket holding the sample of rank ceil(q n).
  double quantile_us(double q) const {
    if (n_ == 0) return 0;
    const auto rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n_))));
    std::uint64_t cum = 0;
    for (std::size_t b = 0; b < kBuckets; ++b) {
      cum += counts_[b];
      if (cum >= rank) return b == kBuckets - 1 ? static_cast<double>(max_ns_) / 1e3 : static_cast<double>(b + 1);
    }
    return static_cast<double>(max_ns_) / 1e3;
  }
  double max_us() const { return static_cast<double>(max_ns_) / 1e3; }

 private:
  static constexpr std::size_t kBuckets = 10'001;
  std::vector<std::uint64_t> counts_ = std::vector<std::uint64_t>(kBuckets, 0);
  std::uint64_t max_ns_ = 0, n_ = 0;
};

int udp_socket(const sockaddr_in* bind_to) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    std::fprintf(stderr, "udp_impair: socket: %s\n", std::strerror(errno));
    std::exit(1);
  }
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  const int buf = 4 << 20;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof(buf));
  setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof(buf));
  if (bind_to != nullptr && bind(fd, reinterpret_cast<const sockaddr*>(bind_to), sizeof(*bind_to)) != 0) {
    std::fprintf(stderr, "udp_impair: bind %s: %s\n", addr_text(*bind_to).c_str(), std::strerror(errno));
    std::exit(1);
  }
  return fd;
}

}  // namespace

int main(int argc, char** argv) {
  telemand::udp_impair::Options opt;
  try {
    opt = telemand::udp_impair::parse_options(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const telemand::udp_impair::UsageError& e) {
    usage(e.what());
  }
  std::vector<Spec> specs;
  specs.reserve(opt.flows.size());
  for (const auto& f : opt.flows) specs.push_back(Spec{f.relay, parse_addr(f.listen), parse_addr(f.dest)});
  const LinkParams& params = opt.params;
  const double cut_at_s = opt.cut_at_s, cut_for_s = opt.cut_for_s;
  const std::uint64_t seed = opt.seed;
  const int rt_priority = opt.rt_priority;
  const bool quiet = opt.quiet;

  // Release times to the nanosecond: no timer slack on the ppoll() timeouts.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (rt_priority > 0) {
    mlockall(MCL_CURRENT | MCL_FUTURE);
    sched_param sp{};
    sp.sched_priority = rt_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "udp_impair: SCHED_FIFO %d refused (%s): running SCHED_OTHER\n", rt_priority,
                   std::strerror(errno));
    }
  }

  std::vector<Flow> flows;
  for (const Spec& s : specs) {
    if (!s.relay) {
      Flow f(params, telemand::rt::flow_seed(seed, flows.size()));
      f.name = addr_text(s.listen) + "->" + addr_text(s.dest);
      f.in_fd = udp_socket(&s.listen);
      f.out_fd = udp_socket(nullptr);  // unbound: the kernel picks the source address of the route to dest
      f.dest = s.dest;
      flows.push_back(std::move(f));
      continue;
    }
    const int listen_fd = udp_socket(&s.listen);
    sockaddr_in any{};  // an ephemeral port of its own, so DEST's answers can be told from the rest
    any.sin_family = AF_INET;
    const int upstream_fd = udp_socket(&any);
    Flow fwd(params, telemand::rt::flow_seed(seed, flows.size()));
    fwd.name = "relay " + addr_text(s.listen) + "->" + addr_text(s.dest);
    fwd.in_fd = listen_fd;
    fwd.out_fd = upstream_fd;
    fwd.dest = s.dest;
    flows.push_back(std::move(fwd));
    Flow back(params, telemand::rt::flow_seed(seed, flows.size()));
    back.name = "relay " + addr_text(s.dest) + "->client of " + addr_text(s.listen);
    back.in_fd = upstream_fd;
    back.out_fd = listen_fd;
    back.dest_known = false;
    back.peer_of = static_cast<int>(flows.size()) - 1;
    back.from_dest_only = true;
    back.source = s.dest;
    flows.push_back(std::move(back));
  }
  struct sigaction sa{};
  sa.sa_handler = on_stop;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sa.sa_handler = on_cut;
  sigaction(SIGUSR1, &sa, nullptr);
  sa.sa_handler = on_uncut;
  sigaction(SIGUSR2, &sa, nullptr);

  ReleaseQueue<Datagram> queue;
  Lateness lateness;
  const std::uint64_t start = telemand::shm::monotonic_ns();
  std::vector<pollfd> pfds(flows.size());
  for (std::size_t i = 0; i < flows.size(); ++i) pfds[i] = {flows[i].in_fd, POLLIN, 0};
  std::vector<unsigned char> buf(65536);
  constexpr std::uint64_t kIdleNs = 100'000'000;

  while (g_stop == 0) {
    std::uint64_t now = telemand::shm::monotonic_ns();
    std::uint64_t wait_ns = kIdleNs;
    if (!queue.empty()) {
      const std::uint64_t due = queue.next_release_ns();
      wait_ns = due <= now ? 0 : std::min(due - now, kIdleNs);
    }
    timespec timeout{};
    timeout.tv_sec = static_cast<time_t>(wait_ns / 1'000'000'000);
    timeout.tv_nsec = static_cast<long>(wait_ns % 1'000'000'000);
    const int r = ppoll(pfds.data(), pfds.size(), &timeout, nullptr);
    now = telemand::shm::monotonic_ns();
    const double t_s = static_cast<double>(now - start) * 1e-9;
    const bool cut = g_cut != 0 || (cut_at_s >= 0 && t_s >= cut_at_s && t_s < cut_at_s + cut_for_s);
    if (r > 0) {
      for (std::size_t i = 0; i < flows.size(); ++i) {
        if ((pfds[i].revents & POLLIN) == 0) continue;
        Flow& f = flows[i];
        for (;;) {
          sockaddr_in from{};
          socklen_t from_len = sizeof(from);
          const ssize_t n = recvfrom(f.in_fd, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &from_len);
          if (n < 0) break;
          if (f.from_dest_only && !same_addr(from, f.source)) continue;  // not from the relay's DEST
          ++f.n_in;
          // A relay's forward flow: the sender is the client the answers go back to.
          for (Flow& b : flows) {
            if (b.peer_of == static_cast<int>(i)) {
              b.dest = from;
              b.dest_known = true;
            }
          }
          const telemand::rt::LinkVerdict v = f.dir.admit(now);  // always: fates depend on k only
          if (cut) {
            ++f.n_cut;
            continue;
          }
          if (!f.dest_known) {
            ++f.n_no_peer;
            continue;
          }
          if (v.lost) {
            ++f.n_lost;
            if (v.in_burst) ++f.n_burst_lost;
            continue;
          }
          if (v.outlier) ++f.n_outliers;
          if (v.reordered) ++f.n_reordered;
          if (v.copies == 2) ++f.n_dup;
          for (int c = 0; c < v.copies; ++c) {
            queue.push(v.release_ns[c], Datagram{i, f.dest, std::vector<unsigned char>(buf.begin(), buf.begin() + n)});
          }
        }
      }
    }
    now = telemand::shm::monotonic_ns();
    queue.pop_due(now, [&](std::uint64_t release_ns, const Datagram& d) {
      Flow& f = flows[d.flow];
      if (sendto(f.out_fd, d.data.data(), d.data.size(), 0, reinterpret_cast<const sockaddr*>(&d.dest),
                 sizeof(d.dest)) < 0) {
        ++f.n_err;
      } else {
        ++f.n_out;
      }
      lateness.record(telemand::shm::monotonic_ns() - release_ns);
    });
  }
  if (!quiet) {
    Flow total(params, 0);
    for (const Flow& f : flows) {
      total.n_in += f.n_in;
      total.n_out += f.n_out;
      total.n_lost += f.n_lost;
      total.n_cut += f.n_cut;
      total.n_dup += f.n_dup;
      total.n_reordered += f.n_reordered;
      total.n_err += f.n_err;
      total.n_no_peer += f.n_no_peer;
      total.n_outliers += f.n_outliers;
      total.n_burst_lost += f.n_burst_lost;
    }
    auto line = [](const char* head, const Flow& f) {
      std::fprintf(stderr,
                   "%s in %llu out %llu lost %llu cut %llu duplicated %llu reordered %llu send_errors %llu no_peer "
                   "%llu outliers %llu burst_lost %llu\n",
                   head, static_cast<unsigned long long>(f.n_in), static_cast<unsigned long long>(f.n_out),
                   static_cast<unsigned long long>(f.n_lost), static_cast<unsigned long long>(f.n_cut),
                   static_cast<unsigned long long>(f.n_dup), static_cast<unsigned long long>(f.n_reordered),
                   static_cast<unsigned long long>(f.n_err), static_cast<unsigned long long>(f.n_no_peer),
                   static_cast<unsigned long long>(f.n_outliers), static_cast<unsigned long long>(f.n_burst_lost));
    };
    for (std::size_t i = 0; i < flows.size(); ++i) {
      const std::string head = "udp_impair: flow " + std::to_string(i) + " " + flows[i].name + ":";
      line(head.c_str(), flows[i]);
    }
    std::fprintf(stderr, "udp_impair: release late by p50 %.0f us, p99 %.0f us, p99.9 %.0f us, max %.0f us\n",
                 lateness.quantile_us(0.5), lateness.quantile_us(0.99), lateness.quantile_us(0.999), lateness.max_us());
    line("udp_impair:", total);  // last: tests/link read the last "udp_impair: in " line
  }
  std::vector<int> fds;
  for (const Flow& f : flows) {
    fds.push_back(f.in_fd);
    fds.push_back(f.out_fd);
  }
  std::sort(fds.begin(), fds.end());
  fds.erase(std::unique(fds.begin(), fds.end()), fds.end());
  for (const int fd : fds) close(fd);
  return 0;
}
