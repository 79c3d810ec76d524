// robot_udp: the daemon's backend for telemand-robot (tools/robot), a device-clocked arm over UDP
// (docs/robot_udp.md). One non-blocking socket per arm, connected to the robot's port
// base_port + arm index. wait_arm() (the arm thread's one permitted blocking call) sends the
// COMMAND queued by the previous cycle's write_* calls, then receives until a STATE newer than the
// last has arrived or the deadline passed; the read_* calls copy from the last decoded state (no
// system call). recover() and clock_stats() run on the host's control thread and meet the arm
// thread only through atomics.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "telemand/config/yaml_reader.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/robot_udp/wire.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/shm/realtime.hpp"

namespace {

using telemand::config::MapReader;
using telemand::shm::monotonic_ns;
namespace wire = telemand::robot_udp;

/// CLOCK_REALTIME in ns: the clock of SO_TIMESTAMPNS (vDSO, no system call).
std::int64_t realtime_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

constexpr std::uint64_t kMs = 1'000'000;
// The fixed arm order of the ports (docs/robot_udp.md "Transport").
constexpr const char* kArmNames[4] = {"operator_left", "operator_right", "avatar_left", "avatar_right"};

struct Options {
  std::string host = "127.0.0.1";
  std::uint16_t base_port = wire::kDefaultBasePort;
  std::vector<std::string> arms;  // empty: every arm whose arm slot this instance serves
  bool arms_given = false;
  double connect_timeout_ms = 2000.0;
  double recover_timeout_ms = 1000.0;
};

bool has_source(const tm_backend_config& config) {
  return config.struct_size >= TM_BACKEND_CONFIG_SIZE_2_0 && config.options_source_text != nullptr &&
         config.options_source_name != nullptr && config.options_key_path != nullptr;
}

int wire_index(const std::string& name) {
  for (int i = 0; i < 4; ++i) {
    if (name == kArmNames[i]) return i;
  }
  return -1;
}

/// The options, read with the host's strict reader ("file:line:col: key: expected ..., found ...").
Options parse_options(const tm_backend_config& config) {
  const bool source = has_source(config);
  const telemand::config::OptionsNode on = telemand::config::read_options_node(
      source ? config.options_source_text : nullptr, source ? config.options_source_name : nullptr,
      source ? config.options_key_path : nullptr, config.backend_yaml, "robot_udp options");
  MapReader opt(on.file, on.node, on.path);
  Options o;
  o.host = opt.string("host", std::string("127.0.0.1"));
  in_addr probe{};
  if (inet_pton(AF_INET, o.host.c_str(), &probe) != 1) {
    opt.fail("host", "an IPv4 address (dotted decimal, e.g. 127.0.0.1)", opt.found("host"));
  }
  o.base_port = static_cast<std::uint16_t>(opt.integer("base_port", long{wire::kDefaultBasePort}, 1, 65532));
  o.arms_given = opt.has("arms");
  o.arms = opt.strings("arms", std::vector<std::string>{});
  for (const std::string& a : o.arms) {
    if (wire_index(a) < 0) {
      opt.fail("arms", "arm names (operator_left, operator_right, avatar_left, avatar_right)", "'" + a + "'");
    }
    if (config.arm_count > 0) {
      bool found = false;
      for (std::uint32_t i = 0; i < config.arm_count; ++i) found = found || a == config.arms[i].name;
      if (!found) opt.fail("arms", "the names of arms this process runs", "'" + a + "'");
    }
  }
  o.connect_timeout_ms = opt.number("connect_timeout_ms", 2000.0, 1.0, 60000.0);
  o.recover_timeout_ms = opt.number("recover_timeout_ms", 1000.0, 1.0, 60000.0);
  opt.finish();
  return o;
}

void write_err(char* err, std::size_t err_len, const std::string& msg) {
  if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg.c_str());
}

std::size_t put_text(char* buf, std::size_t cap, const char* s) noexcept TELEMAND_NONBLOCKING {
  std::size_t n = 0;
  while (s[n] != '\0' && n + 1 < cap) {
    buf[n] = s[n];
    ++n;
  }
  if (cap > 0) buf[n] = '\0';
  return n;
}

void sleep_ms(long ms) {
  const timespec ts{ms / 1000, (ms % 1000) * 1'000'000};
  nanosleep(&ts, nullptr);
}

std::uint64_t to_bits(double v) noexcept {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}
double from_bits(std::uint64_t b) noexcept {
  double v = 0;
  std::memcpy(&v, &b, sizeof v);
  return v;
}

class ArmLink {
 public:
  ArmLink(std::string name, std::uint32_t desc_index, std::uint32_t wire_arm, std::uint32_t slots, const Options& o)
      : name_(std::move(name)), desc_index_(desc_index), wire_arm_(wire_arm), slots_(slots), o_(o) {
    port_ = static_cast<std::uint16_t>(o.base_port + wire_arm);
    where_ = o.host + ":" + std::to_string(port_) + " (" + name_ + ")";
    host_id_ = (static_cast<std::uint64_t>(::getpid()) << 32) ^ monotonic_ns();
  }
  ArmLink(const ArmLink&) = delete;
  ArmLink& operator=(const ArmLink&) = delete;
  ~ArmLink() {
    if (fd_ >= 0) ::close(fd_);
  }

  const std::string& name() const { return name_; }
  std::uint32_t desc_index() const { return desc_index_; }
  const wire::HelloReply& info() const { return info_; }
  std::uint32_t slots() const { return slots_; }

  /// Setup: the socket, connected to the robot's port, then HELLO until the HELLO_REPLY.
  void open_and_hello() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd_ < 0) throw std::runtime_error("robot_udp: " + name_ + ": socket: " + std::strerror(errno));
    // The kernel's receive time of each datagram: a STATE's ready time is when it reached this
    // host, so the cycle's wake-up latency counts the wait's wake-up (docs/robot_udp.md).
    const int on = 1;
    rx_stamps_ = ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) == 0;
    sockaddr_in remote{};
    remote.sin_family = AF_INET;
    remote.sin_port = htons(port_);
    inet_pton(AF_INET, o_.host.c_str(), &remote.sin_addr);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&remote), sizeof remote) != 0) {
      throw std::runtime_error("robot_udp: cannot address " + where_ + ": " + std::strerror(errno));
    }
    if (!wait_setup(true)) {
      throw std::runtime_error("robot_udp: no HELLO_REPLY from " + where_ + " within " +
                               std::to_string(static_cast<long>(o_.connect_timeout_ms)) +
                               " ms (connect_timeout_ms): is telemand-robot running?");
    }
    // The host configures a hand from its reading before activate (the channel count of its map):
    // for a robot serving a hand, a first state must be in before create returns.
    if ((info_.presence & wire::kHasHand) != 0 && !have_state_ && !wait_setup(false)) {
      throw std::runtime_error("robot_udp: no STATE from " + where_ + " within " +
                               std::to_string(static_cast<long>(o_.connect_timeout_ms)) +
                               " ms (connect_timeout_ms) after its HELLO_REPLY");
    }
  }

  /// Setup thread, before the arm thread runs: HELLO again and the first STATE.
  void activate() {
    if (!wait_setup(false)) {
      throw std::runtime_error("robot_udp: no STATE from " + where_ + " within " +
                               std::to_string(static_cast<long>(o_.connect_timeout_ms)) +
                               " ms (connect_timeout_ms) after HELLO");
    }
  }

  // ------------------------------------------------------------------ realtime (arm thread) ----

  // The cycle's one permitted blocking call (backend_abi.h wait_arm): send, recv, ppoll; not marked
  // TELEMAND_NONBLOCKING (RTSan would flag the socket calls it is there to make).
  tm_status wait_arm(std::uint64_t deadline_ns, std::uint64_t* ready_ns) noexcept {
    if (queued_.presence != 0) {
      queued_.send_ns = monotonic_ns();
      const std::size_t n = wire::encode_command(header(wire::MsgType::kCommand), queued_, tx_, sizeof tx_);
      if (n != 0 && ::send(fd_, tx_, n, MSG_DONTWAIT) == static_cast<ssize_t>(n)) {
        commands_.fetch_add(1, std::memory_order_relaxed);
      } else {
        send_errors_.fetch_add(1, std::memory_order_relaxed);
      }
      queued_.presence = 0;
    }
    for (;;) {
      const bool fresh = drain();
      const std::uint64_t now = monotonic_ns();
      if (fresh) {
        if (ready_ns != nullptr) *ready_ns = ready_ns_ <= now ? ready_ns_ : now;
        return state().stopped != 0 ? TM_FAULT : TM_OK;
      }
      if (now >= deadline_ns) return have_state_ && state().stopped != 0 ? TM_FAULT : TM_DEGRADED;
      const std::uint64_t left = deadline_ns - now;
      const timespec ts{static_cast<time_t>(left / 1'000'000'000ull), static_cast<long>(left % 1'000'000'000ull)};
      pollfd p{fd_, POLLIN, 0};
      ::ppoll(&p, 1, &ts, nullptr);
    }
  }

  tm_status read_arm(tm_arm_state& out) noexcept TELEMAND_NONBLOCKING {
    return slot_read(wire::kStatusArm, wire::kHasArm, [&](const wire::State& s) noexcept { out = s.arm; });
  }
  tm_status read_ft(tm_ft_sample& out) noexcept TELEMAND_NONBLOCKING {
    return slot_read(wire::kStatusFt, wire::kHasFt, [&](const wire::State& s) noexcept { out = s.ft; });
  }
  tm_status read_hand(tm_hand_state& out) noexcept TELEMAND_NONBLOCKING {
    return slot_read(wire::kStatusHand, wire::kHasHand, [&](const wire::State& s) noexcept { out = s.hand; });
  }
  tm_status read_glove(tm_glove_state& out) noexcept TELEMAND_NONBLOCKING {
    return slot_read(wire::kStatusGlove, wire::kHasGlove, [&](const wire::State& s) noexcept { out = s.glove; });
  }
  tm_status read_tracker(tm_tracker_state& out) noexcept TELEMAND_NONBLOCKING {
    return slot_read(wire::kStatusTracker, wire::kHasTracker, [&](const wire::State& s) noexcept { out = s.tracker; });
  }
  tm_status read_probe(tm_sim_probe& out) noexcept TELEMAND_NONBLOCKING {
    return slot_read(wire::kStatusProbe, wire::kHasProbe, [&](const wire::State& s) noexcept { out = s.probe; });
  }

  tm_status write_arm(const tm_arm_command& c) noexcept TELEMAND_NONBLOCKING {
    if (c.n_joints > TM_MAX_JOINTS) return TM_FAULT;
    queued_.seq = have_state_ ? state().seq : 0;
    queued_.presence |= wire::kHasArm;
    queued_.n_joints = c.n_joints;
    for (std::size_t j = 0; j < TM_MAX_JOINTS; ++j) queued_.tau_Nm[j] = j < c.n_joints ? c.tau_Nm[j] : 0.0;
    return have_state_ && state().stopped != 0 ? TM_FAULT : TM_OK;
  }
  tm_status write_hand(const tm_hand_command& c) noexcept TELEMAND_NONBLOCKING {
    if (c.n_channels > TM_MAX_HAND_CHANNELS) return TM_FAULT;
    queued_.seq = have_state_ ? state().seq : 0;
    queued_.presence |= wire::kHasHand;
    queued_.hand_channels = c.n_channels;
    for (std::size_t j = 0; j < TM_MAX_HAND_CHANNELS; ++j) queued_.hand_q_rad[j] = c.q_rad[j];
    return TM_OK;
  }
  tm_status write_glove(const tm_glove_command& c) noexcept TELEMAND_NONBLOCKING {
    queued_.seq = have_state_ ? state().seq : 0;
    queued_.presence |= wire::kHasGlove;
    for (std::size_t j = 0; j < TM_FINGERS; ++j) queued_.glove_brake[j] = c.brake[j];
    return TM_OK;
  }
  std::size_t fault_reason(char* buf, std::size_t cap) const noexcept TELEMAND_NONBLOCKING {
    return put_text(buf, cap, reason_);
  }

  // ------------------------------------------------------------------ control thread ----------

  /// HELLO (the robot may have restarted and lost its peer) and RECOVER, repeated every 100 ms,
  /// until the arm thread has seen the RECOVER_REPLY and a state with stopped 0.
  int recover(char* err, std::size_t err_len) {
    const std::uint64_t id = ++recover_id_;
    const std::uint64_t t0 = monotonic_ns();
    const auto until = t0 + static_cast<std::uint64_t>(o_.recover_timeout_ms * 1e6);
    std::uint64_t next_send = 0;
    while (monotonic_ns() < until) {
      const std::uint64_t now = monotonic_ns();
      if (now >= next_send) {
        std::uint8_t buf[64];
        std::size_t n = wire::encode_hello(header(wire::MsgType::kHello), wire::Hello{host_id_}, buf, sizeof buf);
        static_cast<void>(::send(fd_, buf, n, MSG_DONTWAIT));
        n = wire::encode_recover(header(wire::MsgType::kRecover), wire::Recover{id}, buf, sizeof buf);
        static_cast<void>(::send(fd_, buf, n, MSG_DONTWAIT));
        next_send = now + 100 * kMs;
      }
      if (recover_reply_.load(std::memory_order_acquire) == id &&
          unstopped_seq_after_reply_.load(std::memory_order_acquire) == id) {
        return 0;
      }
      sleep_ms(2);
    }
    write_err(
        err, err_len,
        "robot_udp: " + std::string(recover_reply_.load() == id ? "no state with stopped 0" : "no RECOVER_REPLY") +
            " from " + where_ + " within " + std::to_string(static_cast<long>(o_.recover_timeout_ms)) +
            " ms (recover_timeout_ms)");
    return 1;
  }

  void clock_stats(tm_clock_stats& out) const noexcept {
    out = tm_clock_stats{};
    out.states = states_.load(std::memory_order_relaxed);
    out.states_lost = states_lost_.load(std::memory_order_relaxed);
    out.commands = commands_.load(std::memory_order_relaxed);
    out.device_ticks = dev_ticks_.load(std::memory_order_relaxed);
    out.device_taken = dev_taken_.load(std::memory_order_relaxed);
    out.device_missed = dev_missed_.load(std::memory_order_relaxed);
    out.device_longest_miss_run = dev_longest_.load(std::memory_order_relaxed);
    out.device_stops = dev_stops_.load(std::memory_order_relaxed);
    out.success_rate = from_bits(dev_rate_.load(std::memory_order_relaxed));
    out.recent_success_rate = from_bits(dev_recent_.load(std::memory_order_relaxed));
    out.stopped = dev_stopped_.load(std::memory_order_relaxed);
  }

  void print_counters(const char* instance) const {
    tm_clock_stats c{};
    clock_stats(c);
    std::fprintf(stderr,
                 "robot_udp[%s] %s (%s): states %llu, lost %llu, commands %llu, send errors %llu, rejected %llu; "
                 "robot: ticks %llu, taken %llu, missed %llu, longest miss run %llu, stops %llu, success rate %.6f\n",
                 instance, name_.c_str(), where_.c_str(), static_cast<unsigned long long>(c.states),
                 static_cast<unsigned long long>(c.states_lost), static_cast<unsigned long long>(c.commands),
                 static_cast<unsigned long long>(send_errors_.load()),
                 static_cast<unsigned long long>(rejects_.total()), static_cast<unsigned long long>(c.device_ticks),
                 static_cast<unsigned long long>(c.device_taken), static_cast<unsigned long long>(c.device_missed),
                 static_cast<unsigned long long>(c.device_longest_miss_run),
                 static_cast<unsigned long long>(c.device_stops), c.success_rate);
  }

 private:
  wire::Header header(wire::MsgType t) const noexcept { return wire::Header{t, wire_arm_, host_id_}; }
  const wire::State& state() const noexcept { return buf_[cur_]; }

  template <class Copy>
  tm_status slot_read(std::size_t status_index, std::uint32_t bit, Copy copy) noexcept TELEMAND_NONBLOCKING {
    if (!have_state_) {
      put_text(reason_, sizeof reason_, "no state from the robot yet");
      return TM_FAULT;
    }
    const wire::State& s = state();
    if ((s.presence & bit) == 0) {
      put_text(reason_, sizeof reason_, "the robot does not serve this slot");
      return TM_FAULT;
    }
    copy(s);
    if (s.stopped != 0) {
      put_text(reason_, sizeof reason_, s.reason);
      return TM_FAULT;
    }
    const auto st = static_cast<tm_status>(s.status[status_index]);
    if (st != TM_OK) put_text(reason_, sizeof reason_, "the robot's device reported it");
    return st;
  }

  /// Receives every queued datagram; true when a STATE newer than the last one was decoded
  /// (ready_ns_ then holds its kernel receive time on CLOCK_MONOTONIC).
  bool drain() noexcept {
    bool fresh = false;
    std::uint64_t mono_now = 0;
    std::int64_t realtime_minus_mono = 0;
    for (;;) {
      iovec iov{rx_, sizeof rx_};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = ctrl_;
      m.msg_controllen = sizeof ctrl_;
      const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT | MSG_TRUNC);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) break;
        continue;  // ECONNREFUSED (the robot's port closed: an earlier ICMP), EINTR: go on
      }
      const auto len = static_cast<std::size_t>(n);
      if (len > sizeof rx_) {
        rejects_.add(wire::DecodeError::kSizeMismatch);
        continue;
      }
      wire::Header h;
      const wire::DecodeError e = wire::decode_header(rx_, len, h);
      if (e != wire::DecodeError::kOk) {
        rejects_.add(e);
        continue;
      }
      if (h.type == wire::MsgType::kState) {
        if (take_state(h, len)) {
          if (!fresh) {
            mono_now = monotonic_ns();
            realtime_minus_mono = realtime_ns() - static_cast<std::int64_t>(mono_now);
          }
          fresh = true;
          ready_ns_ = kernel_arrival(m, mono_now, realtime_minus_mono);
        }
      } else if (h.type == wire::MsgType::kRecoverReply) {
        wire::RecoverReply r;
        if (wire::decode_recover_reply(rx_, len, r) == wire::DecodeError::kOk) {
          recover_reply_.store(r.request_id, std::memory_order_release);
        }
      } else if (h.type == wire::MsgType::kHelloReply) {
        wire::HelloReply r;
        const wire::DecodeError he = wire::decode_hello_reply(rx_, len, r);
        if (he == wire::DecodeError::kOk) {
          hello_nonce_.store(r.nonce, std::memory_order_release);
        } else {
          rejects_.add(he);
        }
      } else {
        rejects_.add(wire::DecodeError::kBadType);
      }
    }
    return fresh;
  }

  /// The SO_TIMESTAMPNS receive time (CLOCK_REALTIME) of the datagram in m on CLOCK_MONOTONIC;
  /// mono_now when there is none or it is not within the last second (a clock step).
  std::uint64_t kernel_arrival(msghdr& m, std::uint64_t mono_now, std::int64_t realtime_minus_mono) const noexcept {
    if (!rx_stamps_) return mono_now;
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
      if (c->cmsg_level != SOL_SOCKET || c->cmsg_type != SCM_TIMESTAMPNS || c->cmsg_len < CMSG_LEN(sizeof(timespec)))
        continue;
      timespec ts{};
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      const std::int64_t rt = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      const std::int64_t mono = rt - realtime_minus_mono;
      const auto now = static_cast<std::int64_t>(mono_now);
      if (mono <= now && now - mono < 1'000'000'000) return static_cast<std::uint64_t>(mono);
    }
    return mono_now;
  }

  bool take_state(const wire::Header& h, std::size_t len) noexcept TELEMAND_NONBLOCKING {
    wire::State& next = buf_[cur_ ^ 1u];
    const wire::DecodeError e = wire::decode_state(rx_, len, next);
    if (e != wire::DecodeError::kOk) {
      rejects_.add(e);
      return false;
    }
    if (have_state_ && h.session == session_) {
      if (next.seq <= state().seq) {
        stale_states_.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
      if (next.seq > state().seq + 1) states_lost_.fetch_add(next.seq - state().seq - 1, std::memory_order_relaxed);
    }
    session_ = h.session;
    have_state_ = true;
    cur_ ^= 1u;
    states_.fetch_add(1, std::memory_order_relaxed);
    const wire::RobotCounters& c = next.counters;
    dev_ticks_.store(c.ticks, std::memory_order_relaxed);
    dev_taken_.store(c.taken, std::memory_order_relaxed);
    dev_missed_.store(c.missed, std::memory_order_relaxed);
    dev_longest_.store(c.longest_miss_run, std::memory_order_relaxed);
    dev_stops_.store(c.stops, std::memory_order_relaxed);
    dev_rate_.store(to_bits(c.success_rate), std::memory_order_relaxed);
    dev_recent_.store(to_bits(c.recent_success_rate), std::memory_order_relaxed);
    dev_stopped_.store(next.stopped, std::memory_order_relaxed);
    // A state with stopped 0 after the RECOVER_REPLY completes a recover().
    const std::uint64_t reply = recover_reply_.load(std::memory_order_acquire);
    if (next.stopped == 0 && reply != 0) unstopped_seq_after_reply_.store(reply, std::memory_order_release);
    return true;
  }

  /// Setup: HELLO every 100 ms until the HELLO_REPLY (hello) or a STATE (!hello) is in.
  bool wait_setup(bool hello) {
    const std::uint64_t nonce = ++hello_count_ ^ host_id_;
    const std::uint64_t states0 = states_.load();
    const std::uint64_t until = monotonic_ns() + static_cast<std::uint64_t>(o_.connect_timeout_ms * 1e6);
    std::uint64_t next_send = 0;
    while (monotonic_ns() < until) {
      const std::uint64_t now = monotonic_ns();
      if (now >= next_send) {
        std::uint8_t buf[64];
        const std::size_t n = wire::encode_hello(header(wire::MsgType::kHello), wire::Hello{nonce}, buf, sizeof buf);
        static_cast<void>(::send(fd_, buf, n, MSG_DONTWAIT));
        next_send = now + 100 * kMs;
      }
      // HELLO_REPLY: decoded here (the setup thread owns the socket before activate returns).
      for (;;) {
        const ssize_t n = ::recv(fd_, rx_, sizeof rx_, MSG_DONTWAIT | MSG_TRUNC);
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
        if (n < 0) continue;
        const auto len = static_cast<std::size_t>(n);
        wire::Header h;
        if (len > sizeof rx_ || wire::decode_header(rx_, len, h) != wire::DecodeError::kOk) continue;
        if (h.type == wire::MsgType::kHelloReply) {
          wire::HelloReply r;
          if (wire::decode_hello_reply(rx_, len, r) == wire::DecodeError::kOk && r.nonce == nonce) {
            info_ = r;
            hello_nonce_.store(r.nonce);
          }
        } else if (h.type == wire::MsgType::kState) {
          take_state(h, len);
        }
      }
      if (hello && hello_nonce_.load() == nonce) return true;
      if (!hello && states_.load() > states0) return true;
      sleep_ms(1);
    }
    return false;
  }

  std::string name_;
  std::uint32_t desc_index_;
  std::uint32_t wire_arm_;
  std::uint32_t slots_;
  Options o_;
  std::uint16_t port_ = 0;
  std::string where_;
  std::uint64_t host_id_ = 0;
  int fd_ = -1;
  wire::HelloReply info_{};
  std::uint64_t hello_count_ = 0;

  // The arm thread's (and, before activate returns, the setup thread's).
  wire::State buf_[2]{};
  unsigned cur_ = 0;
  bool have_state_ = false;
  std::uint64_t session_ = 0;
  wire::Command queued_{};
  std::uint8_t rx_[wire::kMaxDatagram + 1] = {};
  alignas(cmsghdr) char ctrl_[CMSG_SPACE(sizeof(timespec)) * 2] = {};
  bool rx_stamps_ = false;
  std::uint64_t ready_ns_ = 0;  // kernel receive time of the newest fresh STATE (CLOCK_MONOTONIC)
  std::uint8_t tx_[wire::kHeaderSize + wire::kCommandPayload] = {};
  char reason_[TM_FAULT_REASON_MAX] = "";
  wire::RejectCounts rejects_;

  // Read by the control thread.
  std::atomic<std::uint64_t> states_{0}, states_lost_{0}, stale_states_{0}, commands_{0}, send_errors_{0};
  std::atomic<std::uint64_t> dev_ticks_{0}, dev_taken_{0}, dev_missed_{0}, dev_longest_{0}, dev_stops_{0};
  std::atomic<std::uint64_t> dev_rate_{to_bits(1.0)}, dev_recent_{to_bits(1.0)};
  std::atomic<std::uint32_t> dev_stopped_{0};
  std::atomic<std::uint64_t> hello_nonce_{0};
  std::atomic<std::uint64_t> recover_id_{0}, recover_reply_{0}, unstopped_seq_after_reply_{0};
};

class RobotUdp {
 public:
  explicit RobotUdp(const tm_backend_config& config)
      : instance_(config.struct_size >= TM_BACKEND_CONFIG_SIZE_2_0 && config.instance_name != nullptr
                      ? config.instance_name
                      : "robot_udp") {
    const Options o = parse_options(config);
    by_arm_.resize(config.arm_count, nullptr);
    for (std::uint32_t i = 0; i < config.arm_count; ++i) {
      const tm_arm_desc& d = config.arms[i];
      const std::string name = d.name != nullptr ? d.name : "";
      const bool listed = std::find(o.arms.begin(), o.arms.end(), name) != o.arms.end();
      const bool serve = o.arms_given ? listed : (d.slots & TM_SLOT_BIT(TM_SLOT_ARM)) != 0;
      const int w = wire_index(name);
      if (!serve || w < 0) continue;
      auto link = std::make_unique<ArmLink>(name, i, static_cast<std::uint32_t>(w), d.slots, o);
      link->open_and_hello();
      if (link->info().n_joints != d.n_joints) {
        throw std::runtime_error("robot_udp: " + name + ": the robot's arm has " +
                                 std::to_string(link->info().n_joints) + " joints, the configuration's model " +
                                 std::to_string(d.n_joints));
      }
      by_arm_[i] = link.get();
      links_.push_back(std::move(link));
    }
  }
  ~RobotUdp() { deactivate(); }
  RobotUdp(const RobotUdp&) = delete;
  RobotUdp& operator=(const RobotUdp&) = delete;

  ArmLink* link(std::uint32_t arm) const noexcept { return arm < by_arm_.size() ? by_arm_[arm] : nullptr; }

  int activate(char* err, std::size_t err_len) {
    try {
      for (auto& l : links_) l->activate();
    } catch (const std::exception& e) {
      write_err(err, err_len, e.what());
      return 1;
    }
    active_ = true;
    return 0;
  }
  void deactivate() {
    if (!active_) return;
    active_ = false;
    for (auto& l : links_) l->print_counters(instance_.c_str());
  }

 private:
  std::string instance_;
  std::vector<std::unique_ptr<ArmLink>> links_;
  std::vector<ArmLink*> by_arm_;
  bool active_ = false;
};

RobotUdp* self(tm_backend* b) noexcept {
  return reinterpret_cast<RobotUdp*>(b);
}

std::uint32_t slot_bit(tm_slot_kind kind) {
  switch (kind) {
    case TM_SLOT_ARM:
      return wire::kHasArm;
    case TM_SLOT_FT_SENSOR:
      return wire::kHasFt;
    case TM_SLOT_HAND:
      return wire::kHasHand;
    case TM_SLOT_GLOVE:
      return wire::kHasGlove;
    case TM_SLOT_TRACKER:
      return wire::kHasTracker;
  }
  return 0;
}

tm_backend* ru_create(const tm_backend_config* config, char* err, std::size_t err_len) {
  if (config == nullptr) {
    write_err(err, err_len, "no configuration");
    return nullptr;
  }
  try {
    return reinterpret_cast<tm_backend*>(new RobotUdp(*config));
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  } catch (...) {
    write_err(err, err_len, "unknown error");
  }
  return nullptr;
}
void ru_destroy(tm_backend* b) {
  delete self(b);
}
int ru_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
  const ArmLink* l = self(b)->link(arm);
  if (l == nullptr) return 0;
  return (l->slots() & TM_SLOT_BIT(kind)) != 0 && (l->info().presence & slot_bit(kind)) != 0 ? 1 : 0;
}
tm_status ru_read_arm(tm_backend* b, uint32_t arm, tm_arm_state* out) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && out != nullptr ? l->read_arm(*out) : TM_FAULT;
}
tm_status ru_write_arm(tm_backend* b, uint32_t arm, const tm_arm_command* c) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && c != nullptr ? l->write_arm(*c) : TM_FAULT;
}
tm_status ru_read_ft(tm_backend* b, uint32_t arm, tm_ft_sample* out) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && out != nullptr ? l->read_ft(*out) : TM_FAULT;
}
tm_status ru_read_hand(tm_backend* b, uint32_t arm, tm_hand_state* out) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && out != nullptr ? l->read_hand(*out) : TM_FAULT;
}
tm_status ru_write_hand(tm_backend* b, uint32_t arm, const tm_hand_command* c) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && c != nullptr ? l->write_hand(*c) : TM_FAULT;
}
tm_status ru_read_glove(tm_backend* b, uint32_t arm, tm_glove_state* out) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && out != nullptr ? l->read_glove(*out) : TM_FAULT;
}
tm_status ru_write_glove(tm_backend* b, uint32_t arm, const tm_glove_command* c) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && c != nullptr ? l->write_glove(*c) : TM_FAULT;
}
tm_status ru_read_probe(tm_backend* b, uint32_t arm, tm_sim_probe* out) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && out != nullptr ? l->read_probe(*out) : TM_FAULT;
}
tm_status ru_read_tracker(tm_backend* b, uint32_t arm, tm_tracker_state* out) noexcept TELEMAND_NONBLOCKING {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr && out != nullptr ? l->read_tracker(*out) : TM_FAULT;
}
int ru_check_options(const tm_backend_config* config, char* err, std::size_t err_len) {
  if (config == nullptr) return 0;
  try {
    parse_options(*config);
    return 0;
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  }
  return 1;
}
int ru_activate(tm_backend* b, char* err, std::size_t err_len) {
  return self(b)->activate(err, err_len);
}
void ru_deactivate(tm_backend* b) {
  self(b)->deactivate();
}
int ru_recover(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* err, std::size_t err_len) {
  ArmLink* l = self(b)->link(arm);
  if (l == nullptr || (l->slots() & TM_SLOT_BIT(kind)) == 0) {
    write_err(err, err_len, "robot_udp: no such device");
    return 1;
  }
  try {
    return l->recover(err, err_len);
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  }
  return 1;
}
int ru_device_info(tm_backend* b, uint32_t arm, tm_slot_kind kind, tm_device_info* out) {
  const ArmLink* l = self(b)->link(arm);
  if (l == nullptr || out == nullptr || ru_has_device(b, arm, kind) == 0) return 1;
  static constexpr const char* kSlot[TM_SLOT_COUNT] = {"arm", "ft_sensor", "hand", "glove", "tracker"};
  *out = tm_device_info{};
  std::snprintf(out->vendor, sizeof out->vendor, "%s", "telemand");
  std::snprintf(out->model, sizeof out->model, "robot_udp %s", kSlot[kind]);
  std::snprintf(out->serial, sizeof out->serial, "%s", l->info().serial);
  std::snprintf(out->firmware, sizeof out->firmware, "wire v%u", static_cast<unsigned>(wire::kVersion));
  return 0;
}
size_t ru_fault_reason(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* buf,
                       size_t cap) noexcept TELEMAND_NONBLOCKING {
  static_cast<void>(kind);
  const ArmLink* l = self(b)->link(arm);
  if (l == nullptr || buf == nullptr || cap == 0) return 0;
  return l->fault_reason(buf, cap);
}
int ru_clocks_cycle(tm_backend* b, uint32_t arm) {
  return self(b)->link(arm) != nullptr ? 1 : 0;
}
tm_status ru_wait_arm(tm_backend* b, uint32_t arm, uint64_t deadline_ns, uint64_t* ready_ns) noexcept {
  ArmLink* l = self(b)->link(arm);
  return l != nullptr ? l->wait_arm(deadline_ns, ready_ns) : TM_FAULT;
}
int ru_clock_stats(tm_backend* b, uint32_t arm, tm_clock_stats* out) {
  const ArmLink* l = self(b)->link(arm);
  if (l == nullptr || out == nullptr) return 1;
  l->clock_stats(*out);
  return 0;
}

const tm_backend_api kApi = {
    TM_BACKEND_ABI_VERSION,
    sizeof(tm_backend_api),
    "robot_udp",
    "0.1.0",
    ru_create,
    ru_destroy,
    ru_has_device,
    nullptr,  // step: the robot process steps its own simulation
    ru_read_arm,
    ru_write_arm,
    ru_read_ft,
    ru_read_hand,
    ru_write_hand,
    ru_read_glove,
    ru_write_glove,
    ru_read_probe,
    ru_read_tracker,
    ru_check_options,
    ru_activate,
    ru_deactivate,
    ru_recover,
    ru_device_info,
    ru_fault_reason,
    nullptr,  // set_load: the robot keeps compensating tm_arm_desc.load
    ru_clocks_cycle,
    ru_wait_arm,
    ru_clock_stats,
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) {
  return &kApi;
}
