// udp_impair: a userspace UDP impairment proxy (this kernel has no netem). Every --map listens on
// one address:port and forwards each datagram to another address:port after the configured
// impairment, the same in every mapping (so "30 ms each way" is one --delay-ms 30):
//   delay     --delay-ms D plus a uniform extra in [0, --jitter-ms J]; order is kept (a queue)
//   reorder   with probability --reorder P a datagram is held back a further --reorder-ms R so the
//             next ones overtake it
//   loss      with probability --loss P a datagram is dropped
//   duplicate with probability --duplicate P a datagram is sent twice (the copy 0.1 ms later)
//   cut       SIGUSR1 drops everything until SIGUSR2 (or --cut-at S --cut-for S, from start)
// Randomness from --seed. SIGTERM/SIGINT: prints the counts and exits 0. Used by tests/link.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <queue>
#include <random>
#include <string>
#include <vector>

#include "telemand/shm/clock.hpp"

namespace {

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
  std::fprintf(stderr,
               "udp_impair: %s\n"
               "usage: udp_impair --map LISTEN_IP:PORT=DEST_IP:PORT [--map ...] [--delay-ms D] [--jitter-ms J]\n"
               "                  [--loss P] [--reorder P] [--reorder-ms R] [--duplicate P] [--seed N]\n"
               "                  [--cut-at S --cut-for S] [--quiet]\n",
               why.c_str());
  std::exit(2);
}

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

struct Map {
  sockaddr_in listen{}, dest{};
  int fd = -1;       // bound to listen
  int send_fd = -1;  // unbound: the kernel picks the source address of the route to dest
  std::uint64_t last_release_ns = 0;
};

struct Packet {
  std::uint64_t release_ns;
  std::uint64_t order;  // tie-break: FIFO among equal release times
  std::size_t map;
  std::vector<unsigned char> data;
  bool operator>(const Packet& o) const {
    return release_ns != o.release_ns ? release_ns > o.release_ns : order > o.order;
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<Map> maps;
  double delay_ms = 0, jitter_ms = 0, loss = 0, reorder = 0, reorder_ms = 2.0, duplicate = 0;
  double cut_at_s = -1, cut_for_s = 0;
  std::uint64_t seed = 1;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + ": missing value");
      return argv[++i];
    };
    auto num = [&]() {
      const std::string v = next();
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || d < 0) usage(a + ": expected a non-negative number, found \"" + v + "\"");
      return d;
    };
    if (a == "--map") {
      const std::string v = next();
      const auto eq = v.find('=');
      if (eq == std::string::npos) usage("--map: expected LISTEN_IP:PORT=DEST_IP:PORT, found \"" + v + "\"");
      Map m;
      m.listen = parse_addr(v.substr(0, eq));
      m.dest = parse_addr(v.substr(eq + 1));
      maps.push_back(m);
    } else if (a == "--delay-ms") {
      delay_ms = num();
    } else if (a == "--jitter-ms") {
      jitter_ms = num();
    } else if (a == "--loss") {
      loss = num();
    } else if (a == "--reorder") {
      reorder = num();
    } else if (a == "--reorder-ms") {
      reorder_ms = num();
    } else if (a == "--duplicate") {
      duplicate = num();
    } else if (a == "--seed") {
      seed = static_cast<std::uint64_t>(num());
    } else if (a == "--cut-at") {
      cut_at_s = num();
    } else if (a == "--cut-for") {
      cut_for_s = num();
    } else if (a == "--quiet") {
      quiet = true;
    } else {
      usage("unknown argument \"" + a + "\"");
    }
  }
  if (maps.empty()) usage("no --map given");
  if (loss > 1 || reorder > 1 || duplicate > 1) usage("probabilities must be in [0, 1]");

  for (auto& m : maps) {
    m.fd = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
    const int one = 1;
    setsockopt(m.fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    const int buf = 4 << 20;
    setsockopt(m.fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof(buf));
    setsockopt(m.fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof(buf));
    m.send_fd = socket(AF_INET, SOCK_DGRAM, 0);
    setsockopt(m.send_fd, SOL_SOCKET, SO_SNDBUF, &buf, sizeof(buf));
    if (bind(m.fd, reinterpret_cast<sockaddr*>(&m.listen), sizeof(m.listen)) != 0) {
      char ip[INET_ADDRSTRLEN];
      inet_ntop(AF_INET, &m.listen.sin_addr, ip, sizeof(ip));
      std::fprintf(stderr, "udp_impair: bind %s:%d: %s\n", ip, ntohs(m.listen.sin_port), std::strerror(errno));
      return 1;
    }
  }
  struct sigaction sa{};
  sa.sa_handler = on_stop;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  sa.sa_handler = on_cut;
  sigaction(SIGUSR1, &sa, nullptr);
  sa.sa_handler = on_uncut;
  sigaction(SIGUSR2, &sa, nullptr);

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::priority_queue<Packet, std::vector<Packet>, std::greater<>> queue;
  std::uint64_t order = 0;
  std::uint64_t n_in = 0, n_out = 0, n_lost = 0, n_cut = 0, n_dup = 0, n_reordered = 0, n_err = 0;
  const std::uint64_t start = telemand::shm::monotonic_ns();
  std::vector<pollfd> pfds(maps.size());
  for (std::size_t i = 0; i < maps.size(); ++i) pfds[i] = {maps[i].fd, POLLIN, 0};
  std::vector<unsigned char> buf(65536);

  while (g_stop == 0) {
    std::uint64_t now = telemand::shm::monotonic_ns();
    int timeout_ms = 100;
    if (!queue.empty()) {
      const std::uint64_t due = queue.top().release_ns;
      timeout_ms = due <= now ? 0 : static_cast<int>(std::min<std::uint64_t>((due - now + 999'999) / 1'000'000, 100));
    }
    // poll() has ms resolution; the last millisecond is spun with a zero timeout.
    if (!queue.empty() && queue.top().release_ns - now < 1'000'000) timeout_ms = 0;
    const int r = poll(pfds.data(), pfds.size(), timeout_ms);
    now = telemand::shm::monotonic_ns();
    const double t_s = static_cast<double>(now - start) * 1e-9;
    const bool cut = g_cut != 0 || (cut_at_s >= 0 && t_s >= cut_at_s && t_s < cut_at_s + cut_for_s);
    if (r > 0) {
      for (std::size_t i = 0; i < maps.size(); ++i) {
        if ((pfds[i].revents & POLLIN) == 0) continue;
        for (;;) {
          const ssize_t n = recv(maps[i].fd, buf.data(), buf.size(), 0);
          if (n < 0) break;
          ++n_in;
          if (cut) {
            ++n_cut;
            continue;
          }
          if (loss > 0 && u01(rng) < loss) {
            ++n_lost;
            continue;
          }
          Map& m = maps[i];
          auto d_ns = static_cast<std::uint64_t>((delay_ms + jitter_ms * u01(rng)) * 1e6);
          std::uint64_t release = std::max(now + d_ns, m.last_release_ns);  // a queue keeps order
          m.last_release_ns = release;
          if (reorder > 0 && u01(rng) < reorder) {
            release += static_cast<std::uint64_t>(reorder_ms * 1e6);  // overtaken by the next ones
            ++n_reordered;
          }
          Packet p{release, order++, i, std::vector<unsigned char>(buf.begin(), buf.begin() + n)};
          if (duplicate > 0 && u01(rng) < duplicate) {
            Packet c = p;
            c.release_ns += 100'000;
            c.order = order++;
            queue.push(std::move(c));
            ++n_dup;
          }
          queue.push(std::move(p));
        }
      }
    }
    now = telemand::shm::monotonic_ns();
    while (!queue.empty() && queue.top().release_ns <= now) {
      const Packet& p = queue.top();
      const Map& m = maps[p.map];
      if (sendto(m.send_fd, p.data.data(), p.data.size(), 0, reinterpret_cast<const sockaddr*>(&m.dest),
                 sizeof(m.dest)) < 0) {
        ++n_err;
      } else {
        ++n_out;
      }
      queue.pop();
    }
  }
  if (!quiet) {
    std::fprintf(stderr,
                 "udp_impair: in %llu out %llu lost %llu cut %llu duplicated %llu reordered %llu send_errors %llu\n",
                 static_cast<unsigned long long>(n_in), static_cast<unsigned long long>(n_out),
                 static_cast<unsigned long long>(n_lost), static_cast<unsigned long long>(n_cut),
                 static_cast<unsigned long long>(n_dup), static_cast<unsigned long long>(n_reordered),
                 static_cast<unsigned long long>(n_err));
  }
  for (auto& m : maps) {
    close(m.fd);
    close(m.send_fd);
  }
  return 0;
}
