// udp_impair's impairment model on fake time (tools/udp_impair/include/telemand/udp_impair/model.hpp),
// and the proxy's two-way relay over loopback (delivery and addressing only, no timing figures).
//
// Expectations, worked out from the rules in model.hpp:
//   - delay D, jitter J, arrivals spaced more than J apart: every datagram leaves in
//     [arrival + D, arrival + D + J) (the order rule never holds one back), mean delay D + J/2;
//     uniform jitter has standard deviation J / sqrt(12), so the mean of n = 100000 delays is
//     within J / sqrt(12 n) = 0.18 µs (J = 0.2 ms) of D + J/2 one sigma; bound used: 2 µs.
//   - arrivals closer than J: order kept (release times non-decreasing), never before arrival + D,
//     never after max(arrival + D + J, previous release).
//   - loss P over n datagrams: binomial, mean nP = 1000, sigma sqrt(nP(1-P)) = 31.5 for
//     n = 100000, P = 0.01; bound used [800, 1200] (over 6 sigma).
//   - every datagram takes four draws: the k-th datagram's fate is the same whatever the arrival
//     times, and a datagram lost at loss 0.01 is lost at 0.05 too (the same draw u < 0.01 < 0.05).
//   - reorder with probability 1 and R = 2.5 ms, arrivals 1 ms apart, no delay: datagram k leaves at
//     k + 2.5 ms (every one pushed alike: the order is kept); with probability 0.1: a pushed
//     datagram k leaves at k + 2.5 ms, after k + 1 and k + 2 (at k + 1 and k + 2 ms when not
//     pushed) and before k + 3 (at k + 3 ms or later).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "telemand/udp_impair/model.hpp"

namespace {

using telemand::udp_impair::Direction;
using telemand::udp_impair::flow_seed;
using telemand::udp_impair::Params;
using telemand::udp_impair::ReleaseQueue;
using telemand::udp_impair::Verdict;

constexpr std::uint64_t kMs = 1'000'000;

Params robot_link() {
  Params p;
  p.delay_ms = 0.3;
  p.jitter_ms = 0.2;
  p.loss = 0.01;
  return p;
}

TEST(UdpImpairModel, DelayWithinBaseAndBaseplusJitterWhenArrivalsAreSparse) {
  Params p = robot_link();
  p.loss = 0;
  Direction d(p, flow_seed(7, 0));
  const int n = 100000;
  double sum_ms = 0;
  std::uint64_t prev = 0;
  for (int k = 0; k < n; ++k) {
    const std::uint64_t t = 1'000'000'000ULL + static_cast<std::uint64_t>(k) * kMs;
    const Verdict v = d.admit(t);
    ASSERT_FALSE(v.lost);
    ASSERT_EQ(v.copies, 1);
    ASSERT_GE(v.release_ns[0], t + 300'000) << "datagram " << k << " left before the base delay";
    ASSERT_LT(v.release_ns[0], t + 500'000) << "datagram " << k << " later than delay + jitter";
    ASSERT_GE(v.release_ns[0], prev);
    prev = v.release_ns[0];
    sum_ms += static_cast<double>(v.release_ns[0] - t) / 1e6;
  }
  EXPECT_NEAR(sum_ms / n, 0.4, 0.002);
}

TEST(UdpImpairModel, BurstKeepsOrderAndTheBaseDelay) {
  Params p = robot_link();
  p.loss = 0;
  Direction d(p, flow_seed(7, 1));
  std::uint64_t prev = 0;
  int held = 0;
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t t = 5'000'000ULL + static_cast<std::uint64_t>(k) * 50'000;  // 0.05 ms apart
    const Verdict v = d.admit(t);
    const std::uint64_t r = v.release_ns[0];
    ASSERT_GE(r, prev) << "datagram " << k << " overtook its predecessor";
    ASSERT_GE(r, t + 300'000);
    ASSERT_LE(r, std::max(t + 500'000, prev));
    if (r == prev) ++held;  // held back to its predecessor's release by the order rule
    prev = r;
  }
  EXPECT_GT(held, 0) << "with arrivals 0.05 ms apart and 0.2 ms of jitter some must be held back";
}

TEST(UdpImpairModel, LossRateAndSeededFates) {
  const int n = 100000;
  auto lost_set = [&](double loss, std::uint64_t seed, std::uint64_t spacing_ns) {
    Params p = robot_link();
    p.loss = loss;
    Direction d(p, seed);
    std::set<int> lost;
    for (int k = 0; k < n; ++k) {
      if (d.admit(static_cast<std::uint64_t>(k) * spacing_ns).lost) lost.insert(k);
    }
    return lost;
  };
  const std::set<int> a = lost_set(0.01, flow_seed(3, 0), kMs);
  EXPECT_GE(a.size(), 800U);
  EXPECT_LE(a.size(), 1200U);
  // Same seed, other arrival times: the same datagrams lost.
  EXPECT_EQ(lost_set(0.01, flow_seed(3, 0), 37'000), a);
  // Higher loss, same seed: a superset.
  const std::set<int> b = lost_set(0.05, flow_seed(3, 0), kMs);
  EXPECT_TRUE(std::includes(b.begin(), b.end(), a.begin(), a.end()));
  EXPECT_GE(b.size(), 4500U);  // mean 5000, sigma 69
  EXPECT_LE(b.size(), 5500U);
  // Another flow of the same run: its own generator.
  EXPECT_NE(lost_set(0.01, flow_seed(3, 1), kMs), a);
  EXPECT_NE(flow_seed(3, 0), flow_seed(3, 1));
  EXPECT_NE(flow_seed(3, 0), flow_seed(4, 0));
  // No loss configured: none lost.
  EXPECT_TRUE(lost_set(0.0, flow_seed(3, 0), kMs).empty());
}

TEST(UdpImpairModel, NoImpairmentReleasesAtArrival) {
  Direction d(Params{}, 1);
  for (std::uint64_t t : {10ULL, 20ULL, 20ULL, 1'000'000ULL}) {
    const Verdict v = d.admit(t);
    EXPECT_FALSE(v.lost);
    EXPECT_EQ(v.copies, 1);
    EXPECT_EQ(v.release_ns[0], t);
  }
}

TEST(UdpImpairModel, ReorderEveryDatagramKeepsOrder) {
  Params p;
  p.reorder = 1.0;
  p.reorder_ms = 2.5;
  Direction d(p, 1);
  for (std::uint64_t k = 0; k < 100; ++k) {
    const Verdict v = d.admit(k * kMs);
    EXPECT_TRUE(v.reordered);
    EXPECT_EQ(v.release_ns[0], k * kMs + 2'500'000);
  }
}

TEST(UdpImpairModel, ReorderedDatagramIsOvertakenByTheNextTwo) {
  Params p;
  p.reorder = 0.1;
  p.reorder_ms = 2.5;
  Direction d(p, flow_seed(11, 0));
  const int n = 20000;
  std::vector<std::uint64_t> release(n);
  std::vector<bool> pushed(n);
  for (int k = 0; k < n; ++k) {
    const Verdict v = d.admit(static_cast<std::uint64_t>(k) * kMs);
    release[k] = v.release_ns[0];
    pushed[k] = v.reordered;
  }
  int reordered = 0;
  for (int k = 0; k + 3 < n; ++k) {
    if (!pushed[k]) {
      EXPECT_EQ(release[k], static_cast<std::uint64_t>(k) * kMs);
      continue;
    }
    ++reordered;
    EXPECT_EQ(release[k], static_cast<std::uint64_t>(k) * kMs + 2'500'000);
    if (!pushed[k + 1]) {
      EXPECT_GT(release[k], release[k + 1]);
    }
    if (!pushed[k + 2]) {
      EXPECT_GT(release[k], release[k + 2]);
    }
    EXPECT_LT(release[k], release[k + 3]);  // k + 3 leaves at k + 3 ms or later
  }
  EXPECT_GE(reordered, 1700);  // mean 2000, sigma 42
  EXPECT_LE(reordered, 2300);
}

TEST(UdpImpairModel, DuplicateLeavesATenthOfAMillisecondLater) {
  Params p;
  p.delay_ms = 0.3;
  p.duplicate = 1.0;
  Direction d(p, 1);
  const Verdict v = d.admit(7 * kMs);
  ASSERT_EQ(v.copies, 2);
  EXPECT_EQ(v.release_ns[0], 7 * kMs + 300'000);
  EXPECT_EQ(v.release_ns[1], 7 * kMs + 400'000);
}

TEST(UdpImpairModel, ReleaseQueueOrder) {
  ReleaseQueue<int> q;
  q.push(30, 1);
  q.push(10, 2);
  q.push(30, 3);  // same time as 1: after it
  q.push(20, 4);
  EXPECT_EQ(q.next_release_ns(), 10U);
  std::vector<int> out;
  EXPECT_EQ(q.pop_due(9, [&](std::uint64_t, int x) { out.push_back(x); }), 0U);
  EXPECT_EQ(q.pop_due(20, [&](std::uint64_t, int x) { out.push_back(x); }), 2U);
  EXPECT_EQ(out, (std::vector<int>{2, 4}));
  EXPECT_EQ(q.pop_due(1000,
                      [&](std::uint64_t t, int x) {
                        EXPECT_EQ(t, 30U);
                        out.push_back(x);
                      }),
            2U);
  EXPECT_EQ(out, (std::vector<int>{2, 4, 1, 3}));
  EXPECT_TRUE(q.empty());
}

// ---------------------------------------------------------------------------------------------
// The binary: a --relay between a client and an echo server on loopback, no impairment: every
// datagram comes back to the client, through the relay's listen port; with --loss 1 none does.
// The poll timeouts only bound a failing run: a passing one returns at each delivery.

int bound_socket(std::uint16_t port) {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

std::uint16_t port_of(int fd) {
  sockaddr_in a{};
  socklen_t len = sizeof(a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  return ntohs(a.sin_port);
}

struct RelayRun {
  int sent = 0, echoed_by_server = 0, back_at_client = 0;
  bool from_listen_port = true;
};

RelayRun run_relay(const std::string& extra, int datagrams, int server_wait_ms) {
  RelayRun r;
  const int server = bound_socket(0);
  const int client = bound_socket(0);
  // A free port for the relay: bind, read, close (the proxy binds it right after).
  const int probe = bound_socket(0);
  const std::uint16_t listen_port = port_of(probe);
  close(probe);
  const std::string relay =
      "127.0.0.1:" + std::to_string(listen_port) + "=127.0.0.1:" + std::to_string(port_of(server));
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<std::string> args = {TELEMAND_UDP_IMPAIR_EXE, "--relay", relay, "--quiet"};
    if (!extra.empty()) {
      args.push_back(extra.substr(0, extra.find(' ')));
      args.push_back(extra.substr(extra.find(' ') + 1));
    }
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the proxy binds its port
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(listen_port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  char buf[64];
  for (int k = 0; k < datagrams; ++k) {
    std::snprintf(buf, sizeof buf, "datagram %d", k);
    sendto(client, buf, std::strlen(buf), 0, reinterpret_cast<sockaddr*>(&to), sizeof(to));
    ++r.sent;
    // The server answers every datagram to its source (the relay's upstream port).
    pollfd ps{server, POLLIN, 0};
    if (poll(&ps, 1, server_wait_ms) > 0) {
      sockaddr_in from{};
      socklen_t len = sizeof(from);
      const ssize_t n = recvfrom(server, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n > 0) {
        ++r.echoed_by_server;
        sendto(server, buf, static_cast<std::size_t>(n), 0, reinterpret_cast<sockaddr*>(&from), len);
      }
    }
    pollfd pc{client, POLLIN, 0};
    if (poll(&pc, 1, r.echoed_by_server > 0 ? 5000 : 0) > 0) {
      sockaddr_in from{};
      socklen_t len = sizeof(from);
      char got[64];
      const ssize_t n = recvfrom(client, got, sizeof got, 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n > 0 && std::string(got, static_cast<std::size_t>(n)) == std::string(buf, static_cast<std::size_t>(n))) {
        ++r.back_at_client;
      }
      if (ntohs(from.sin_port) != listen_port) r.from_listen_port = false;
    }
  }
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  close(server);
  close(client);
  return r;
}

TEST(UdpImpairRelay, TwoWaysOverLoopback) {
  const RelayRun r = run_relay("", 50, 5000);  // waits end at delivery
  EXPECT_EQ(r.echoed_by_server, r.sent);
  EXPECT_EQ(r.back_at_client, r.sent);
  EXPECT_TRUE(r.from_listen_port) << "answers must come back from the relay's listen port";
}

TEST(UdpImpairRelay, LossOneDropsEverything) {
  const RelayRun r = run_relay("--loss 1", 5, 1000);
  EXPECT_EQ(r.echoed_by_server, 0);
  EXPECT_EQ(r.back_at_client, 0);
}

}  // namespace
