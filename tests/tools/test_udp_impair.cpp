// udp_impair's two-way relay over loopback (delivery and addressing only, no timing figures). The
// impairment model is telemand_rt's link model, tested on fake time in tests/rt/test_link_model;
// the command line against the daemon's configuration in tests/tools/test_udp_impair_options.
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

namespace {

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
