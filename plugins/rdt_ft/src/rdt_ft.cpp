// rdt_ft: the wrist F/T sensor over ATI's RDT UDP protocol (Net F/T; OnRobot HEX through its
// compute box). Serves the ft_sensor slot of the arms named under its options (docs/rdt.md):
//
//   sensors:
//     avatar_left: {address: 192.168.1.1, port: 49152, counts_per_force: 1000000, ...}
//
// One receive thread per sensor (non-realtime) reads the datagrams, checks and parses them,
// tracks the sequence, decides the sensor's health and hands the newest sample and the health
// (with its reason text) to read_ft/fault_reason through triple buffers: the arm thread's calls
// take no lock and make no system call but the clock.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "telemand/config/yaml_reader.hpp"
#include "telemand/plugins/backend_abi.h"
#include "telemand/rdt_ft/rdt_ft_counters.h"
#include "telemand/rdt_ft/rdt_protocol.hpp"
#include "telemand/rt/triple_buffer.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/shm/realtime.hpp"

namespace {

using telemand::config::MapReader;
using telemand::rdt_ft::Record;
using telemand::rt::TripleBuffer;
using telemand::shm::monotonic_ns;
namespace rdt = telemand::rdt_ft;

constexpr std::size_t kMaxRecordsPerDatagram = 64;  // buffered mode; more is a wrong-size datagram
constexpr std::uint64_t kMs = 1'000'000;

struct SensorOptions {
  std::string arm;
  std::uint32_t arm_index = 0;
  std::string address = "127.0.0.1";
  std::uint16_t port = rdt::kDefaultPort;
  std::uint16_t local_port = 0;
  double counts_per_force = rdt::kDefaultCountsPerForce;
  double counts_per_torque = rdt::kDefaultCountsPerTorque;
  bool bias_on_activate = false;
  bool buffered = false;
  double timeout_ms = 20.0;
  double fault_after_ms = 100.0;
  std::uint32_t fault_status_mask = 0;
  double max_force_N = 10000.0;
  double max_torque_Nm = 1000.0;
  std::array<double, 9> R_ft_rdt{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  std::array<double, 3> p_ft_rdt{0, 0, 0};
  std::string model = "RDT F/T sensor";
  std::string serial;
};

/// URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll), row-major.
std::array<double, 9> rpy_matrix(double r, double p, double y) {
  const double cr = std::cos(r), sr = std::sin(r), cp = std::cos(p), sp = std::sin(p), cy = std::cos(y),
               sy = std::sin(y);
  return {cy * cp,
          cy * sp * sr - sy * cr,
          cy * sp * cr + sy * sr,
          sy * cp,
          sy * sp * sr + cy * cr,
          sy * sp * cr - cy * sr,
          -sp,
          cp * sr,
          cp * cr};
}

bool has_source(const tm_backend_config& config) {
  return config.struct_size >= TM_BACKEND_CONFIG_SIZE_2_0 && config.options_source_text != nullptr &&
         config.options_source_name != nullptr && config.options_key_path != nullptr;
}

/// The options, read with the host's strict reader (errors: "file:line:col: key: expected ...,
/// found ..."). With arm_count 0 (check_options without arms) arm names are not checked.
std::vector<SensorOptions> parse_options(const tm_backend_config& config) {
  const bool source = has_source(config);
  const telemand::config::OptionsNode on = telemand::config::read_options_node(
      source ? config.options_source_text : nullptr, source ? config.options_source_name : nullptr,
      source ? config.options_key_path : nullptr, config.backend_yaml, "rdt_ft options");
  MapReader opt(on.file, on.node, on.path);
  MapReader sensors = opt.map("sensors");
  opt.finish();
  std::vector<SensorOptions> out;
  for (const std::string& arm : sensors.keys()) {
    MapReader s = sensors.map(arm);
    SensorOptions o;
    o.arm = arm;
    if (config.arm_count > 0) {
      bool found = false;
      for (std::uint32_t a = 0; a < config.arm_count; ++a) {
        if (config.arms[a].name != nullptr && arm == config.arms[a].name) {
          o.arm_index = a;
          found = true;
        }
      }
      if (!found) sensors.fail(arm, "the name of an arm this process runs", "'" + arm + "'");
    }
    o.address = s.string("address");
    in_addr probe{};
    if (inet_pton(AF_INET, o.address.c_str(), &probe) != 1) {
      s.fail("address", "an IPv4 address (dotted decimal, e.g. 192.168.1.1)", s.found("address"));
    }
    o.port = static_cast<std::uint16_t>(s.integer("port", long{rdt::kDefaultPort}, 1, 65535));
    o.local_port = static_cast<std::uint16_t>(s.integer("local_port", 0L, 0, 65535));
    o.counts_per_force = s.number("counts_per_force", rdt::kDefaultCountsPerForce, 1e-6, 1e12);
    o.counts_per_torque = s.number("counts_per_torque", rdt::kDefaultCountsPerTorque, 1e-6, 1e12);
    o.bias_on_activate = s.boolean("bias_on_activate", false);
    o.buffered = s.choice("mode", {"realtime", "buffered"}, std::string("realtime")) == "buffered";
    o.timeout_ms = s.number("timeout_ms", 20.0, 1.0, 60000.0);
    o.fault_after_ms = s.number("fault_after_ms", 100.0, 1.0, 600000.0);
    if (o.fault_after_ms < o.timeout_ms) {
      s.fail("fault_after_ms", "a number >= timeout_ms (" + std::to_string(o.timeout_ms) + ")",
             s.found("fault_after_ms"));
    }
    // A bit mask: decimal or 0x hexadecimal.
    if (const YAML::Node m = s.raw("fault_status_mask"); m.IsDefined() && !m.IsNull()) {
      const std::string text = m.IsScalar() ? m.Scalar() : std::string();
      char* end = nullptr;
      errno = 0;
      const unsigned long long v = std::strtoull(text.c_str(), &end, 0);
      if (text.empty() || text[0] == '-' || *end != '\0' || errno != 0 || v > 0xFFFFFFFFULL) {
        s.fail("fault_status_mask", "a 32-bit mask (decimal or 0x hexadecimal, e.g. 0x80000000)",
               s.found("fault_status_mask"));
      }
      o.fault_status_mask = static_cast<std::uint32_t>(v);
    }
    o.max_force_N = s.number("max_force_N", 10000.0, 1e-3, 1e9);
    o.max_torque_Nm = s.number("max_torque_Nm", 1000.0, 1e-3, 1e9);
    const std::vector<double> rpy = s.numbers("rotation_rpy", 3, std::vector<double>{0, 0, 0}, -7.0, 7.0);
    o.R_ft_rdt = rpy_matrix(rpy[0], rpy[1], rpy[2]);
    const std::vector<double> p = s.numbers("translation", 3, std::vector<double>{0, 0, 0}, -10.0, 10.0);
    o.p_ft_rdt = {p[0], p[1], p[2]};
    o.model = s.string("model", std::string("RDT F/T sensor"));
    o.serial = s.string("serial", std::string());
    if (o.model.size() >= TM_DEVICE_TEXT) s.fail("model", "at most 31 characters", s.found("model"));
    if (o.serial.size() >= TM_DEVICE_TEXT) s.fail("serial", "at most 31 characters", s.found("serial"));
    s.finish();
    out.push_back(o);
  }
  sensors.finish();
  return out;
}

/// Appends the decimal digits of v at buf[n..cap-1); no allocation, no locale.
std::size_t put_uint(char* buf, std::size_t n, std::size_t cap, std::uint64_t v) noexcept TELEMAND_NONBLOCKING {
  char digits[24];
  std::size_t k = 0;
  do {
    digits[k++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v != 0 && k < sizeof digits);
  while (k > 0 && n + 1 < cap) buf[n++] = digits[--k];
  buf[n] = '\0';
  return n;
}
std::size_t put_text(char* buf, std::size_t n, std::size_t cap, const char* s) noexcept TELEMAND_NONBLOCKING {
  while (*s != '\0' && n + 1 < cap) buf[n++] = *s++;
  buf[n] = '\0';
  return n;
}
std::size_t put_hex32(char* buf, std::size_t n, std::size_t cap, std::uint32_t v) noexcept TELEMAND_NONBLOCKING {
  static constexpr char kHex[] = "0123456789abcdef";
  for (int i = 7; i >= 0 && n + 1 < cap; --i) buf[n++] = kHex[(v >> (4 * i)) & 0xF];
  buf[n] = '\0';
  return n;
}
/// "no datagram for 212 ms"
std::size_t stale_text(char* buf, std::size_t cap, std::uint64_t age_ns) noexcept TELEMAND_NONBLOCKING {
  std::size_t n = put_text(buf, 0, cap, "no datagram for ");
  n = put_uint(buf, n, cap, age_ns / kMs);
  return put_text(buf, n, cap, " ms");
}

/// The health the receive thread decides, with its reason.
struct Health {
  tm_status state = TM_DEGRADED;
  std::uint32_t reserved0 = 0;
  char text[TM_FAULT_REASON_MAX] = "no datagram yet";
};

struct Published {
  tm_ft_sample sample{};
  std::uint32_t status = 0;
  std::uint32_t any = 0;  // 1 once a record was accepted since the last (re)start
};

class Sensor {
 public:
  explicit Sensor(SensorOptions o) : o_(std::move(o)) {}
  Sensor(const Sensor&) = delete;
  Sensor& operator=(const Sensor&) = delete;
  ~Sensor() {
    stop_thread();
    if (fd_ >= 0) ::close(fd_);
  }

  const SensorOptions& options() const { return o_; }

  /// Setup: the socket, bound to local_port and connected to the sensor (the kernel then delivers
  /// only the sensor's datagrams).
  void open_socket() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error(o_.arm + ": socket: " + std::strerror(errno));
    sockaddr_in local{};
    local.sin_family = AF_INET;
    local.sin_addr.s_addr = htonl(INADDR_ANY);
    local.sin_port = htons(o_.local_port);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) {
      throw std::runtime_error(o_.arm + ": cannot bind UDP port " + std::to_string(o_.local_port) + ": " +
                               std::strerror(errno));
    }
    sockaddr_in remote{};
    remote.sin_family = AF_INET;
    remote.sin_port = htons(o_.port);
    inet_pton(AF_INET, o_.address.c_str(), &remote.sin_addr);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&remote), sizeof remote) != 0) {
      throw std::runtime_error(o_.arm + ": cannot address " + o_.address + ":" + std::to_string(o_.port) + ": " +
                               std::strerror(errno));
    }
    // The receive thread wakes at least this often to notice a stale stream.
    const double poll_ms = std::min(5.0, std::max(0.5, o_.timeout_ms / 4.0));
    timeval tv{};
    tv.tv_sec = 0;
    tv.tv_usec = static_cast<suseconds_t>(poll_ms * 1000.0);
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }

  bool send_command(std::uint16_t command, std::uint32_t count = 0) noexcept {
    std::uint8_t buf[rdt::kRequestSize];
    rdt::encode_request(rdt::Request{rdt::kCommandHeader, command, count}, buf);
    // A connected UDP socket reports an earlier ICMP "port unreachable" on the next call: retry once.
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (::send(fd_, buf, sizeof buf, 0) == static_cast<ssize_t>(sizeof buf)) return true;
      if (errno != ECONNREFUSED) return false;
    }
    return false;
  }
  std::uint16_t start_command() const { return o_.buffered ? rdt::kCmdStartBuffered : rdt::kCmdStartRealtime; }

  /// Non-realtime: starts streaming and the receive thread.
  void activate(char* err, std::size_t err_len) {
    restart_at_ns_.store(monotonic_ns(), std::memory_order_release);
    running_.store(true, std::memory_order_relaxed);
    thread_ = std::thread([this] { receive_loop(); });
    if (!send_command(start_command())) {
      std::snprintf(err, err_len, "%s: cannot send the start command to %s:%u: %s", o_.arm.c_str(), o_.address.c_str(),
                    static_cast<unsigned>(o_.port), std::strerror(errno));
      throw std::runtime_error(err);
    }
    if (o_.bias_on_activate) send_command(rdt::kCmdSetSoftwareBias);
    active_.store(true, std::memory_order_release);
  }

  void deactivate(const char* instance) {
    if (!active_.exchange(false)) return;
    send_command(rdt::kCmdStop);
    stop_thread();
    const rdt_ft_counter_values c = counters();
    std::fprintf(stderr,
                 "rdt_ft[%s] %s (%s:%u): datagrams %llu, received %llu, wrong size %llu, malformed %llu, lost %llu, "
                 "reordered %llu, status %llu, stale %llu, faults %llu, recovers %llu\n",
                 instance, o_.arm.c_str(), o_.address.c_str(), static_cast<unsigned>(o_.port),
                 static_cast<unsigned long long>(c.datagrams), static_cast<unsigned long long>(c.received),
                 static_cast<unsigned long long>(c.wrong_size), static_cast<unsigned long long>(c.malformed),
                 static_cast<unsigned long long>(c.lost), static_cast<unsigned long long>(c.reordered),
                 static_cast<unsigned long long>(c.status), static_cast<unsigned long long>(c.stale),
                 static_cast<unsigned long long>(c.faults), static_cast<unsigned long long>(c.recovers));
  }

  /// Non-realtime, the host's control thread: re-sends start and waits up to 1 s for a fresh
  /// datagram after it; the latched fault is cleared by the receive thread when it takes the restart.
  int recover(char* err, std::size_t err_len) {
    if (!active_.load(std::memory_order_acquire)) {
      std::snprintf(err, err_len, "%s: not active", o_.arm.c_str());
      return 1;
    }
    const std::uint64_t t0 = monotonic_ns();
    restart_at_ns_.store(t0, std::memory_order_release);
    if (!send_command(start_command())) {
      std::snprintf(err, err_len, "%s: cannot send the start command: %s", o_.arm.c_str(), std::strerror(errno));
      return 1;
    }
    const std::uint64_t until = t0 + 1000 * kMs;
    while (monotonic_ns() < until) {
      if (restarted_at_ns_.load(std::memory_order_acquire) == t0 &&
          last_recv_ns_.load(std::memory_order_acquire) > t0 && state_.load(std::memory_order_acquire) == TM_OK) {
        recovers_.fetch_add(1, std::memory_order_relaxed);
        return 0;
      }
      const timespec ts{0, 2'000'000};
      nanosleep(&ts, nullptr);
    }
    std::snprintf(err, err_len, "%s: no healthy datagram from %s:%u within 1 s of the start command", o_.arm.c_str(),
                  o_.address.c_str(), static_cast<unsigned>(o_.port));
    return 1;
  }

  /// Realtime context, the arm's thread.
  tm_status read_ft(tm_ft_sample& out) noexcept TELEMAND_NONBLOCKING {
    if (!active_.load(std::memory_order_acquire)) {
      put_text(reason_, 0, sizeof reason_, "sensor not active");
      return TM_FAULT;
    }
    published_.take();
    health_.take();
    const Published& p = published_.current();
    const Health& h = health_.current();
    out = p.sample;
    tm_status st = h.state;
    std::memcpy(reason_, h.text, sizeof reason_);
    // The receive thread may be late (preempted): the age by this thread's own clock decides as
    // well, with the same thresholds.
    const std::uint64_t base =
        std::max(p.any != 0 ? p.sample.stamp_ns : 0, restart_at_ns_.load(std::memory_order_acquire));
    const std::uint64_t now = monotonic_ns();
    const std::uint64_t age = now > base ? now - base : 0;
    tm_status local = TM_OK;
    if (static_cast<double>(age) > o_.fault_after_ms * 1e6) {
      local = TM_FAULT;
    } else if (static_cast<double>(age) > o_.timeout_ms * 1e6) {
      local = TM_DEGRADED;
    }
    if (local > st) {
      st = local;
      stale_text(reason_, sizeof reason_, age);
    }
    if (p.any == 0 && st == TM_OK) st = TM_DEGRADED;
    return st;
  }

  /// Realtime context, right after read_ft: the reason that call saw.
  std::size_t fault_reason(char* buf, std::size_t cap) const noexcept TELEMAND_NONBLOCKING {
    if (cap == 0) return 0;
    return put_text(buf, 0, cap, reason_);
  }

  rdt_ft_counter_values counters() const noexcept {
    rdt_ft_counter_values c{};
    c.datagrams = datagrams_.load(std::memory_order_relaxed);
    c.received = received_.load(std::memory_order_acquire);
    c.wrong_size = wrong_size_.load(std::memory_order_relaxed);
    c.malformed = malformed_.load(std::memory_order_relaxed);
    c.lost = lost_.load(std::memory_order_relaxed);
    c.reordered = reordered_.load(std::memory_order_relaxed);
    c.status = status_count_.load(std::memory_order_acquire);
    c.stale = stale_.load(std::memory_order_relaxed);
    c.faults = faults_.load(std::memory_order_relaxed);
    c.recovers = recovers_.load(std::memory_order_relaxed);
    c.last_status = last_status_.load(std::memory_order_relaxed);
    c.state = static_cast<std::uint32_t>(state_.load(std::memory_order_relaxed));
    return c;
  }

 private:
  void stop_thread() {
    running_.store(false, std::memory_order_relaxed);
    if (thread_.joinable()) thread_.join();
  }

  /// A record's counts in SI, in the ft_link frame: F = R F_rdt, M = R M_rdt + p x F.
  void to_si(const Record& r, double (&F)[6]) const noexcept {
    double f[3], m[3];
    for (std::size_t i = 0; i < 3; ++i) {
      f[i] = static_cast<double>(r.counts[i]) / o_.counts_per_force;
      m[i] = static_cast<double>(r.counts[i + 3]) / o_.counts_per_torque;
    }
    const auto& R = o_.R_ft_rdt;
    const auto& p = o_.p_ft_rdt;
    for (std::size_t i = 0; i < 3; ++i) {
      const std::size_t k = 3 * i;
      F[i] = R[k] * f[0] + R[k + 1] * f[1] + R[k + 2] * f[2];
      F[i + 3] = R[k] * m[0] + R[k + 1] * m[1] + R[k + 2] * m[2];
    }
    F[3] += p[1] * F[2] - p[2] * F[1];
    F[4] += p[2] * F[0] - p[0] * F[2];
    F[5] += p[0] * F[1] - p[1] * F[0];
  }

  bool plausible(const Record& r) const noexcept {
    for (std::size_t i = 0; i < 6; ++i) {
      if (r.counts[i] == INT32_MIN) return false;
      const double limit = i < 3 ? o_.max_force_N * o_.counts_per_force : o_.max_torque_Nm * o_.counts_per_torque;
      if (std::fabs(static_cast<double>(r.counts[i])) > limit) return false;
    }
    return true;
  }

  void receive_loop() {
    std::array<std::uint8_t, kMaxRecordsPerDatagram * rdt::kRecordSize> buf{};
    bool have_seq = false;
    std::uint32_t last_seq = 0;
    std::uint64_t last_recv = 0;
    std::uint64_t handled_restart = 0;
    bool latched = false;
    bool was_stale = false;
    Health h;
    std::uint32_t status = 0;
    Published pub{};
    std::uint64_t pending_received = 0, pending_status = 0;
    while (running_.load(std::memory_order_relaxed)) {
      // MSG_TRUNC: the datagram's real length, even when longer than the buffer (then dropped).
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), MSG_TRUNC);
      const std::uint64_t now = monotonic_ns();
      const std::uint64_t restart = restart_at_ns_.load(std::memory_order_acquire);
      if (restart != handled_restart) {
        // A (re)start: the sensor starts a new sequence; the latched fault is cleared.
        handled_restart = restart;
        have_seq = false;
        latched = false;
        was_stale = false;
        pub.any = 0;
        restarted_at_ns_.store(restart, std::memory_order_release);
      }
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        // ECONNREFUSED (nobody at the sensor's port) and the like come back at once: wait the
        // poll interval instead of spinning.
        const timespec ts{0, 2'000'000};
        nanosleep(&ts, nullptr);
      }
      if (n >= 0) {
        datagrams_.fetch_add(1, std::memory_order_relaxed);
        const std::size_t len = static_cast<std::size_t>(n);
        const std::size_t records = len <= buf.size() ? rdt::record_count(len) : 0;
        if (records == 0) {
          wrong_size_.fetch_add(1, std::memory_order_relaxed);
        } else {
          bool accepted = false;
          std::uint64_t n_received = 0, n_status = 0;
          for (std::size_t k = 0; k < records; ++k) {
            const Record r = rdt::decode_record(buf.data() + k * rdt::kRecordSize);
            if (!plausible(r)) {
              malformed_.fetch_add(1, std::memory_order_relaxed);
              continue;
            }
            if (have_seq) {
              const std::uint32_t diff = r.rdt_sequence - last_seq;  // modulo 2^32
              if (diff == 0 || diff >= 0x80000000u) {
                reordered_.fetch_add(1, std::memory_order_relaxed);
                continue;
              }
              lost_.fetch_add(diff - 1, std::memory_order_relaxed);
            }
            have_seq = true;
            last_seq = r.rdt_sequence;
            ++n_received;
            if (r.status != 0) ++n_status;
            status = r.status;
            last_status_.store(r.status, std::memory_order_relaxed);
            pub.sample.stamp_ns = now;
            pub.sample.seq = r.rdt_sequence;
            to_si(r, pub.sample.F_sensor);
            pub.status = r.status;
            pub.any = 1;
            accepted = true;
          }
          if (accepted) {
            last_recv = now;
            published_.store(pub);
            last_recv_ns_.store(now, std::memory_order_release);
          }
          pending_received += n_received;
          pending_status += n_status;
        }
      }
      // Health: a latched fault stays until a restart; then staleness, then the status word.
      const std::uint64_t base = std::max(pub.any != 0 ? last_recv : 0, handled_restart);
      const std::uint64_t age = now > base ? now - base : 0;
      Health next;
      if (latched) {
        next = h;
      } else if (static_cast<double>(age) > o_.fault_after_ms * 1e6) {
        latched = true;
        faults_.fetch_add(1, std::memory_order_relaxed);
        next.state = TM_FAULT;
        stale_text(next.text, sizeof next.text, age);
      } else if (static_cast<double>(age) > o_.timeout_ms * 1e6) {
        if (!was_stale) stale_.fetch_add(1, std::memory_order_relaxed);
        was_stale = true;
        next.state = TM_DEGRADED;
        stale_text(next.text, sizeof next.text, age);
      } else if (pub.any == 0) {
        next.state = TM_DEGRADED;
        put_text(next.text, 0, sizeof next.text, "no datagram yet");
      } else if (status != 0) {
        was_stale = false;
        std::size_t k = put_text(next.text, 0, sizeof next.text, "status 0x");
        k = put_hex32(next.text, k, sizeof next.text, status);
        if ((status & o_.fault_status_mask) != 0) {
          latched = true;
          faults_.fetch_add(1, std::memory_order_relaxed);
          put_text(next.text, k, sizeof next.text, " (a fault_status_mask bit)");
          next.state = TM_FAULT;
        } else {
          next.state = TM_DEGRADED;
        }
      } else {
        was_stale = false;
        next.state = TM_OK;
        next.text[0] = '\0';
      }
      if (next.state != h.state || std::strcmp(next.text, h.text) != 0) {
        h = next;
        health_.store(h);
      }
      state_.store(h.state, std::memory_order_release);
      // The counts of accepted records last: whoever sees them (release/acquire) also sees the
      // sample and the health they produced.
      if (pending_status != 0) status_count_.fetch_add(pending_status, std::memory_order_release);
      if (pending_received != 0) received_.fetch_add(pending_received, std::memory_order_release);
      pending_received = pending_status = 0;
    }
  }

  SensorOptions o_;
  int fd_ = -1;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> active_{false};
  std::atomic<std::uint64_t> restart_at_ns_{0};    // set by activate/recover
  std::atomic<std::uint64_t> restarted_at_ns_{0};  // the restart the receive thread has taken
  std::atomic<std::uint64_t> last_recv_ns_{0};
  std::atomic<tm_status> state_{TM_DEGRADED};
  TripleBuffer<Published> published_;
  TripleBuffer<Health> health_;
  char reason_[TM_FAULT_REASON_MAX] = "";  // the arm thread's copy
  std::atomic<std::uint64_t> datagrams_{0}, received_{0}, wrong_size_{0}, malformed_{0}, lost_{0}, reordered_{0},
      status_count_{0}, stale_{0}, faults_{0}, recovers_{0};
  std::atomic<std::uint32_t> last_status_{0};
};

class RdtFt {
 public:
  explicit RdtFt(const tm_backend_config& config)
      : instance_(config.struct_size >= TM_BACKEND_CONFIG_SIZE_2_0 && config.instance_name != nullptr
                      ? config.instance_name
                      : "rdt_ft") {
    by_arm_.resize(config.arm_count);
    for (SensorOptions& o : parse_options(config)) {
      auto s = std::make_unique<Sensor>(o);
      s->open_socket();
      by_arm_[o.arm_index] = s.get();
      sensors_.push_back(std::move(s));
    }
  }
  ~RdtFt() { deactivate(); }
  RdtFt(const RdtFt&) = delete;
  RdtFt& operator=(const RdtFt&) = delete;

  Sensor* sensor(std::uint32_t arm) const noexcept { return arm < by_arm_.size() ? by_arm_[arm] : nullptr; }

  int activate(char* err, std::size_t err_len) {
    try {
      for (auto& s : sensors_) s->activate(err, err_len);
    } catch (const std::exception& e) {
      if (err != nullptr && err_len > 0 && err[0] == '\0') std::snprintf(err, err_len, "%s", e.what());
      deactivate();
      return 1;
    }
    return 0;
  }
  void deactivate() {
    for (auto& s : sensors_) s->deactivate(instance_.c_str());
  }

 private:
  std::string instance_;
  std::vector<std::unique_ptr<Sensor>> sensors_;
  std::vector<Sensor*> by_arm_;
};

RdtFt* self(tm_backend* b) noexcept {
  return reinterpret_cast<RdtFt*>(b);
}

void write_err(char* err, std::size_t err_len, const char* msg) {
  if (err != nullptr && err_len > 0) std::snprintf(err, err_len, "%s", msg);
}

tm_backend* rdt_create(const tm_backend_config* config, char* err, std::size_t err_len) {
  if (config == nullptr) {
    write_err(err, err_len, "no configuration");
    return nullptr;
  }
  try {
    return reinterpret_cast<tm_backend*>(new RdtFt(*config));
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  } catch (...) {
    write_err(err, err_len, "unknown error");
  }
  return nullptr;
}
void rdt_destroy(tm_backend* b) {
  delete self(b);
}
int rdt_has_device(tm_backend* b, uint32_t arm, tm_slot_kind kind) {
  return kind == TM_SLOT_FT_SENSOR && self(b)->sensor(arm) != nullptr ? 1 : 0;
}
tm_status rdt_read_ft(tm_backend* b, uint32_t arm, tm_ft_sample* out) noexcept TELEMAND_NONBLOCKING {
  Sensor* s = self(b)->sensor(arm);
  return s != nullptr && out != nullptr ? s->read_ft(*out) : TM_FAULT;
}
int rdt_check_options(const tm_backend_config* config, char* err, std::size_t err_len) {
  if (config == nullptr) return 0;
  try {
    parse_options(*config);
    return 0;
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  }
  return 1;
}
int rdt_activate(tm_backend* b, char* err, std::size_t err_len) {
  if (err != nullptr && err_len > 0) err[0] = '\0';
  return self(b)->activate(err, err_len);
}
void rdt_deactivate(tm_backend* b) {
  self(b)->deactivate();
}
int rdt_recover(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* err, std::size_t err_len) {
  Sensor* s = self(b)->sensor(arm);
  if (s == nullptr || kind != TM_SLOT_FT_SENSOR) {
    write_err(err, err_len, "no such device");
    return 1;
  }
  try {
    return s->recover(err, err_len);
  } catch (const std::exception& e) {
    write_err(err, err_len, e.what());
  }
  return 1;
}
int rdt_device_info(tm_backend* b, uint32_t arm, tm_slot_kind kind, tm_device_info* out) {
  Sensor* s = self(b)->sensor(arm);
  if (s == nullptr || kind != TM_SLOT_FT_SENSOR || out == nullptr) return 1;
  *out = tm_device_info{};
  std::snprintf(out->vendor, sizeof out->vendor, "%s", "ATI / OnRobot (RDT)");
  std::snprintf(out->model, sizeof out->model, "%s", s->options().model.c_str());
  std::snprintf(out->serial, sizeof out->serial, "%s", s->options().serial.c_str());
  return 0;
}
size_t rdt_fault_reason(tm_backend* b, uint32_t arm, tm_slot_kind kind, char* buf,
                        size_t cap) noexcept TELEMAND_NONBLOCKING {
  const Sensor* s = self(b)->sensor(arm);
  if (s == nullptr || kind != TM_SLOT_FT_SENSOR || buf == nullptr || cap == 0) return 0;
  return s->fault_reason(buf, cap);
}

// A hardware backend: no step, only the F/T sensor functions and the lifecycle.
const tm_backend_api kApi = {
    TM_BACKEND_ABI_VERSION,
    sizeof(tm_backend_api),
    "rdt_ft",
    "0.1.0",
    rdt_create,
    rdt_destroy,
    rdt_has_device,
    nullptr,  // step
    nullptr,  // read_arm
    nullptr,  // write_arm
    rdt_read_ft,
    nullptr,  // read_hand
    nullptr,  // write_hand
    nullptr,  // read_glove
    nullptr,  // write_glove
    nullptr,  // read_probe
    nullptr,  // read_tracker
    rdt_check_options,
    rdt_activate,
    rdt_deactivate,
    rdt_recover,
    rdt_device_info,
    rdt_fault_reason,
    nullptr,  // set_load
    nullptr,  // clocks_cycle: the host's timer clocks the cycle
    nullptr,  // wait_arm
    nullptr,  // clock_stats
};

}  // namespace

extern "C" __attribute__((visibility("default"))) const tm_backend_api* telemand_backend_entry(void) {
  return &kApi;
}

extern "C" __attribute__((visibility("default"))) int rdt_ft_counters(tm_backend* backend, uint32_t arm,
                                                                      rdt_ft_counter_values* out) {
  if (backend == nullptr || out == nullptr) return 1;
  const Sensor* s = self(backend)->sensor(arm);
  if (s == nullptr) return 1;
  *out = s->counters();
  return 0;
}
