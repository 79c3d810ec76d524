// telemand-robot: the ODE simulation as a robot process serving its arms over UDP by its own
// 1 kHz clock, with the FCI's timing rules (docs/robot_udp.md). The simulation is the sim_ode
// plugin, created from the daemon's configuration file exactly as the daemon creates its
// instances (daemon/src/backend_set.cpp); the exchange rules are telemand::robot_udp::Exchange.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "backend_set.hpp"
#include "telemand/config/scenario_file.hpp"
#include "telemand/daemon/config.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/robot_udp/exchange.hpp"
#include "telemand/robot_udp/wire.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/periodic.hpp"
#include "telemand/shm/json_writer.hpp"
#include "telemand/shm/records.hpp"

namespace {

namespace wire = telemand::robot_udp;
namespace tmd = telemand::daemon;
namespace shm = telemand::shm;
namespace rt = telemand::rt;

constexpr const char* kUsage =
    "usage: telemand-robot --config FILE --backend NAME [--scenario FILE] [--seed N] [--arms a,b]\n"
    "                      [--bind ADDR] [--port BASE] [--peer ADDR[:BASE]] [--max-misses N]\n"
    "                      [--duration S] [--priority P] [--report FILE]\n"
    "Serves the arms of the configuration's simulation instance NAME over UDP (docs/robot_udp.md):\n"
    "arm i on port BASE + i (operator_left 0, operator_right 1, avatar_left 2, avatar_right 3).\n";

std::atomic<bool> g_stop{false};
std::atomic<bool> g_print{false};
void on_stop(int) {
  g_stop.store(true);
}
void on_usr1(int) {
  g_print.store(true);
}

[[noreturn]] void usage_error(const std::string& m) {
  std::fprintf(stderr, "telemand-robot: %s\n%s", m.c_str(), kUsage);
  std::exit(2);
}

struct Args {
  std::string config, backend, scenario, arms, report;
  std::string bind = "127.0.0.1";
  std::string peer;
  std::optional<std::uint64_t> seed;
  long port = wire::kDefaultBasePort;
  long max_misses = wire::kDefaultMaxConsecutiveMisses;
  double duration_s = 0.0;
  long priority = -1;  // -1: the configuration's lowest arm priority - 5 (run.cpp)
};

long to_long(const std::string& key, const std::string& s, long lo, long hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    usage_error(key + ": expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], found \"" +
                s + "\"");
  }
  return v;
}

sockaddr_in ipv4(const std::string& key, const std::string& addr, std::uint16_t port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  if (inet_pton(AF_INET, addr.c_str(), &a.sin_addr) != 1) {
    usage_error(key + ": expected an IPv4 address (e.g. 127.0.0.1), found \"" + addr + "\"");
  }
  return a;
}

/// One served arm: its socket, exchange and the buffers of its datagrams.
struct RobotArm {
  std::uint32_t id = 0;    // shm::ArmId index == port offset
  std::uint32_t desc = 0;  // index in the simulation's arm list
  std::string name;
  int fd = -1;
  std::uint32_t presence = 0;
  std::uint32_t n_joints = 0;
  wire::Exchange exchange;
  bool fixed_peer = false;
  bool have_peer = false;
  sockaddr_in peer{};
  wire::State state{};
  wire::RejectCounts rejects;
  std::uint64_t hellos = 0, recovers = 0;
  std::uint8_t rx[wire::kMaxDatagram + 1] = {};
  std::uint8_t tx[wire::kMaxDatagram] = {};
  explicit RobotArm(std::uint32_t max_misses) : exchange(max_misses) {}
};

using telemand::plugins::Backend;

void print_counters(const std::vector<std::unique_ptr<RobotArm>>& arms) {
  for (const auto& a : arms) {
    const wire::ExchangeCounters& c = a->exchange.counters();
    std::fprintf(stderr,
                 "telemand-robot: %s: ticks %llu, taken %llu, missed %llu, late %llu, stale %llu, longest miss run "
                 "%llu, stops %llu, stopped ticks %llu, success rate %.6f, recent %.3f, rejected %llu%s\n",
                 a->name.c_str(), static_cast<unsigned long long>(c.ticks), static_cast<unsigned long long>(c.taken),
                 static_cast<unsigned long long>(c.missed), static_cast<unsigned long long>(c.late),
                 static_cast<unsigned long long>(c.stale), static_cast<unsigned long long>(c.longest_miss_run),
                 static_cast<unsigned long long>(c.stops), static_cast<unsigned long long>(c.stopped_ticks),
                 a->exchange.success_rate(), a->exchange.recent_success_rate(),
                 static_cast<unsigned long long>(a->rejects.total()), a->exchange.stopped() ? " (STOPPED)" : "");
  }
  std::fflush(stderr);
}

/// The robot's tick (its own thread): receive, settle the exchange, apply, step, read, send.
class Robot {
 public:
  Robot(Backend& sim, std::vector<std::unique_ptr<RobotArm>>& arms, std::uint64_t period_ns, std::uint64_t session)
      : sim_(sim), arms_(arms), period_ns_(period_ns), session_(session) {}

  void tick(const rt::CycleInfo& ci) {
    // The gap between two tick starts: a stall of the robot's own thread (its states are late or
    // missing for the host's watchdog however the host behaves).
    if (last_tick_start_ns_ != 0 && ci.now_ns > last_tick_start_ns_)
      longest_gap_ns_ = std::max(longest_gap_ns_, ci.now_ns - last_tick_start_ns_);
    last_tick_start_ns_ = ci.now_ns;
    for (auto& a : arms_) receive(*a);
    const std::uint64_t t = rt::monotonic_ns();  // the tick: what arrived until now is in time
    // As the FCI: the state of tick k (the simulation at t_k) leaves at the start of the tick, so
    // the host has the whole period for its round trip and control; the command taken for state
    // k-1 is applied over [t_k, t_k+1] by the step that follows.
    for (auto& a : arms_) {
      const wire::TickResult r = a->exchange.tick(t);
      send_state(*a, ci.deadline_ns);
      apply(*a, r);
    }
    sim_.step(ci.deadline_ns, period_ns_);
    // SIGUSR1: the counters, printed by the thread that owns them.
    if (g_print.exchange(false)) print_counters(arms_);
  }

  /// The longest time between two tick starts (ns); read after the thread is joined.
  std::uint64_t longest_gap_ns() const { return longest_gap_ns_; }

 private:
  void reply(RobotArm& a, const sockaddr_in& to, std::size_t n) {
    if (n != 0) ::sendto(a.fd, a.tx, n, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to), sizeof to);
  }
  wire::Header header(const RobotArm& a, wire::MsgType t) const { return wire::Header{t, a.id, session_}; }

  void receive(RobotArm& a) {
    for (;;) {
      sockaddr_in from{};
      socklen_t flen = sizeof from;
      const ssize_t n =
          ::recvfrom(a.fd, a.rx, sizeof a.rx, MSG_DONTWAIT | MSG_TRUNC, reinterpret_cast<sockaddr*>(&from), &flen);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return;
        continue;
      }
      const std::uint64_t arrival = rt::monotonic_ns();
      const auto len = static_cast<std::size_t>(n);
      wire::Header h;
      wire::DecodeError e = len > sizeof a.rx ? wire::DecodeError::kSizeMismatch : wire::decode_header(a.rx, len, h);
      if (e == wire::DecodeError::kOk && h.arm != a.id) e = wire::DecodeError::kBadValue;
      if (e != wire::DecodeError::kOk) {
        a.rejects.add(e);
        continue;
      }
      switch (h.type) {
        case wire::MsgType::kHello: {
          wire::Hello m;
          e = wire::decode_hello(a.rx, len, m);
          if (e != wire::DecodeError::kOk) break;
          ++a.hellos;
          set_peer(a, from);
          wire::HelloReply r;
          r.nonce = m.nonce;
          r.period_ns = period_ns_;
          r.max_consecutive_misses = a.exchange.max_consecutive_misses();
          r.presence = a.presence;
          r.n_joints = a.n_joints;
          std::snprintf(r.serial, sizeof r.serial, "telemand-robot %s", a.name.c_str());
          reply(a, from, wire::encode_hello_reply(header(a, wire::MsgType::kHelloReply), r, a.tx, sizeof a.tx));
          break;
        }
        case wire::MsgType::kCommand: {
          wire::Command c;
          e = wire::decode_command(a.rx, len, c);
          if (e != wire::DecodeError::kOk) break;
          set_peer(a, from);
          a.exchange.on_command(c, arrival);
          break;
        }
        case wire::MsgType::kRecover: {
          wire::Recover m;
          e = wire::decode_recover(a.rx, len, m);
          if (e != wire::DecodeError::kOk) break;
          ++a.recovers;
          wire::RecoverReply r;
          r.request_id = m.request_id;
          r.was_stopped = a.exchange.recover() ? 1 : 0;
          if (r.was_stopped != 0) std::fprintf(stderr, "telemand-robot: %s: stop cleared by RECOVER\n", a.name.c_str());
          reply(a, from, wire::encode_recover_reply(header(a, wire::MsgType::kRecoverReply), r, a.tx, sizeof a.tx));
          break;
        }
        default:
          e = wire::DecodeError::kBadType;  // the robot's own message types are not for it
          break;
      }
      if (e != wire::DecodeError::kOk) a.rejects.add(e);
    }
  }

  static void set_peer(RobotArm& a, const sockaddr_in& from) {
    if (a.fixed_peer) return;
    a.peer = from;
    a.have_peer = true;
  }

  void apply(RobotArm& a, const wire::TickResult& r) {
    if (r.stopped_now) {
      std::fprintf(stderr, "telemand-robot: %s: STOPPED at tick %llu: %s\n", a.name.c_str(),
                   static_cast<unsigned long long>(r.seq), a.exchange.reason());
    }
    const wire::Command& c = *r.apply;
    tm_arm_command ac{};
    ac.stamp_ns = rt::monotonic_ns();
    ac.n_joints = a.n_joints;
    if ((c.presence & wire::kHasArm) != 0 && !a.exchange.stopped()) {
      for (std::uint32_t j = 0; j < a.n_joints && j < TM_MAX_JOINTS; ++j) ac.tau_Nm[j] = c.tau_Nm[j];
    }
    sim_.write_arm(a.desc, ac);  // zero torque: the simulation's gravity compensation holds the arm
    if ((c.presence & wire::kHasHand) != 0 && (a.presence & wire::kHasHand) != 0) {
      tm_hand_command hc{};
      hc.n_channels = c.hand_channels;
      for (std::size_t j = 0; j < TM_MAX_HAND_CHANNELS; ++j) hc.q_rad[j] = c.hand_q_rad[j];
      sim_.write_hand(a.desc, hc);
    }
    if ((c.presence & wire::kHasGlove) != 0 && (a.presence & wire::kHasGlove) != 0) {
      tm_glove_command gc{};
      for (std::size_t j = 0; j < TM_FINGERS; ++j) gc.brake[j] = c.glove_brake[j];
      sim_.write_glove(a.desc, gc);
    }
  }

  void send_state(RobotArm& a, std::uint64_t tick_ns) {
    wire::State& s = a.state;
    const wire::Exchange& ex = a.exchange;
    s.seq = ex.counters().ticks - 1;
    s.tick_ns = tick_ns;
    s.counters = ex.wire_counters();
    s.stopped = ex.stopped() ? 1 : 0;
    s.presence = a.presence;
    std::snprintf(s.reason, sizeof s.reason, "%s", ex.reason());
    const auto st = [](tm_status v) { return static_cast<std::uint8_t>(v); };
    s.status[wire::kStatusArm] = st(sim_.read_arm(a.desc, s.arm));
    if ((a.presence & wire::kHasFt) != 0) s.status[wire::kStatusFt] = st(sim_.read_ft(a.desc, s.ft));
    if ((a.presence & wire::kHasHand) != 0) s.status[wire::kStatusHand] = st(sim_.read_hand(a.desc, s.hand));
    if ((a.presence & wire::kHasGlove) != 0) s.status[wire::kStatusGlove] = st(sim_.read_glove(a.desc, s.glove));
    if ((a.presence & wire::kHasTracker) != 0)
      s.status[wire::kStatusTracker] = st(sim_.read_tracker(a.desc, s.tracker));
    if ((a.presence & wire::kHasProbe) != 0) s.status[wire::kStatusProbe] = st(sim_.read_probe(a.desc, s.probe));
    if (!a.have_peer) return;  // nobody to send to yet
    s.send_ns = rt::monotonic_ns();
    const std::size_t n = wire::encode_state(header(a, wire::MsgType::kState), s, a.tx, sizeof a.tx);
    if (n != 0) {
      ::sendto(a.fd, a.tx, n, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&a.peer), sizeof a.peer);
    }
  }

  Backend& sim_;
  std::vector<std::unique_ptr<RobotArm>>& arms_;
  std::uint64_t period_ns_;
  std::uint64_t session_;
  std::uint64_t last_tick_start_ns_ = 0, longest_gap_ns_ = 0;
};

/// The robot's own tick thread: what a host cannot see but a stall of its states comes from.
struct TickFigures {
  std::uint64_t ticks = 0, overruns = 0, longest_gap_ns = 0;
  std::uint64_t wake_p50_ns = 0, wake_p99_ns = 0, wake_max_ns = 0;
  std::uint64_t compute_p50_ns = 0, compute_p99_ns = 0, compute_max_ns = 0;
};

TickFigures tick_figures(const rt::CycleStats& s, const Robot& robot) {
  TickFigures f;
  f.ticks = s.cycles.load();
  f.overruns = s.overruns.load();
  f.longest_gap_ns = robot.longest_gap_ns();
  f.wake_p50_ns = s.wake_latency.quantile_ns(0.5);
  f.wake_p99_ns = s.wake_latency.quantile_ns(0.99);
  f.wake_max_ns = s.wake_latency.max_ns();
  f.compute_p50_ns = s.compute.quantile_ns(0.5);
  f.compute_p99_ns = s.compute.quantile_ns(0.99);
  f.compute_max_ns = s.compute.max_ns();
  return f;
}

void print_tick(const TickFigures& f) {
  std::fprintf(stderr,
               "telemand-robot: tick thread: %llu ticks, %llu overruns, longest gap %.3f ms; wake-up p50 %.1f "
               "p99 %.1f max %.1f us; compute p50 %.1f p99 %.1f max %.1f us\n",
               static_cast<unsigned long long>(f.ticks), static_cast<unsigned long long>(f.overruns),
               static_cast<double>(f.longest_gap_ns) * 1e-6, static_cast<double>(f.wake_p50_ns) * 1e-3,
               static_cast<double>(f.wake_p99_ns) * 1e-3, static_cast<double>(f.wake_max_ns) * 1e-3,
               static_cast<double>(f.compute_p50_ns) * 1e-3, static_cast<double>(f.compute_p99_ns) * 1e-3,
               static_cast<double>(f.compute_max_ns) * 1e-3);
}

void write_report(const std::string& path, const std::vector<std::unique_ptr<RobotArm>>& arms, const TickFigures& tf) {
  shm::JsonWriter j(shm::JsonStyle::kReport);
  j.begin_object().key("arms").begin_object();
  for (const auto& a : arms) {
    const wire::ExchangeCounters& c = a->exchange.counters();
    j.key(a->name).begin_object();
    j.field("ticks", c.ticks).field("taken", c.taken).field("missed", c.missed).field("late", c.late);
    j.field("stale", c.stale).field("longest_miss_run", c.longest_miss_run).field("stops", c.stops);
    j.field("stopped_ticks", c.stopped_ticks).field("recovers", c.recovers);
    j.field("first_command_tick", c.first_command_tick).field("idle_ticks_after_recover", c.idle_ticks_after_recover);
    j.field("success_rate", a->exchange.success_rate()).field("recent_success_rate", a->exchange.recent_success_rate());
    j.field("stopped", a->exchange.stopped()).field("rejected", a->rejects.total());
    j.end_object();
  }
  j.end_object();
  j.key("tick").begin_object();
  j.field("ticks", tf.ticks)
      .field("overruns", tf.overruns)
      .field("longest_gap_ms", static_cast<double>(tf.longest_gap_ns) * 1e-6);
  j.field("wake_p50_us", static_cast<double>(tf.wake_p50_ns) * 1e-3)
      .field("wake_p99_us", static_cast<double>(tf.wake_p99_ns) * 1e-3);
  j.field("wake_max_us", static_cast<double>(tf.wake_max_ns) * 1e-3);
  j.field("compute_p50_us", static_cast<double>(tf.compute_p50_ns) * 1e-3)
      .field("compute_p99_us", static_cast<double>(tf.compute_p99_ns) * 1e-3);
  j.field("compute_max_us", static_cast<double>(tf.compute_max_ns) * 1e-3);
  j.end_object();
  j.end_object();
  std::ofstream out(path);
  out << j.str() << "\n";
  if (!out) throw std::runtime_error("--report: cannot write " + path);
}

int run(const Args& args) {
  tmd::Overrides ov;
  if (!args.scenario.empty()) ov.scenario_path = args.scenario;
  ov.clock = tmd::ClockMode::kRealtime;
  tmd::DaemonConfig cfg = tmd::load_config(args.config, ov);
  if (args.seed) cfg.seed = *args.seed;
  // The served arms: the configuration's (or those listed).
  std::vector<std::string> listed;
  if (!args.arms.empty()) {
    std::stringstream ss(args.arms);
    for (std::string n; std::getline(ss, n, ',');) listed.push_back(n);
  }
  std::array<std::unique_ptr<rt::ArmModel>, shm::kNumArms> models;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    tmd::ArmConfig& a = cfg.arms[i];
    if (!a.present) continue;
    if (!listed.empty() && std::find(listed.begin(), listed.end(), a.name) == listed.end()) continue;
    models[i] = tmd::load_arm_model(cfg, a);
    tmd::check_arm_against_model(cfg, a, *models[i]);
    if (a.ft_from_urdf)
      rt::tool_load_from_urdf(a.model.urdf_path, a.model.ft_link.empty() ? a.model.tip_link : a.model.ft_link, a.ft);
  }
  for (const std::string& n : listed) {
    bool ok = false;
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) ok = ok || (models[i] && cfg.arms[i].name == n);
    if (!ok) usage_error("--arms: expected arms of the configuration, found \"" + n + "\"");
  }
  std::unique_ptr<rt::Scenario> scenario;
  if (!cfg.scenario_path.empty())
    scenario = std::make_unique<rt::Scenario>(telemand::config::load_scenario(cfg.scenario_path));
  tmd::BackendSet set;
  tmd::BackendSetOptions bso;
  bso.only = args.backend;
  bso.log = [](const char* level, const std::string& m) {
    std::fprintf(stderr, "telemand-robot: %s: %s\n", level, m.c_str());
  };
  tmd::create_backends(cfg, models, scenario.get(), bso, set);
  Backend& sim = *set.list.at(0);
  if (!sim.is_simulation()) {
    throw std::runtime_error("--backend " + args.backend +
                             ": expected a simulation instance (a plugin with step), found plugin " + sim.name());
  }
  std::vector<std::unique_ptr<RobotArm>> arms;
  // --peer ADDR[:BASE]: arm i's states go to ADDR:(BASE + i), BASE defaulting to --port.
  std::optional<sockaddr_in> peer;
  long peer_base = args.port;
  if (!args.peer.empty()) {
    std::string addr = args.peer;
    if (const std::size_t colon = addr.find(':'); colon != std::string::npos) {
      peer_base = to_long("--peer", addr.substr(colon + 1), 1, 65532);
      addr = addr.substr(0, colon);
    }
    peer = ipv4("--peer", addr, 0);
  }
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (!models[i]) continue;
    auto a = std::make_unique<RobotArm>(static_cast<std::uint32_t>(args.max_misses));
    a->id = i;
    a->desc = set.index[i];
    a->name = cfg.arms[i].name;
    a->n_joints = static_cast<std::uint32_t>(models[i]->n_joints());
    a->presence = wire::kHasArm | (sim.has_device(a->desc, TM_SLOT_FT_SENSOR) ? wire::kHasFt : 0u) |
                  (sim.has_device(a->desc, TM_SLOT_HAND) ? wire::kHasHand : 0u) |
                  (sim.has_device(a->desc, TM_SLOT_GLOVE) ? wire::kHasGlove : 0u) |
                  (sim.has_device(a->desc, TM_SLOT_TRACKER) ? wire::kHasTracker : 0u) |
                  (sim.has_probe() ? wire::kHasProbe : 0u);
    const auto port = static_cast<std::uint16_t>(args.port + static_cast<long>(i));
    a->fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (a->fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
    const sockaddr_in local = ipv4("--bind", args.bind, port);
    if (::bind(a->fd, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0) {
      throw std::runtime_error("cannot bind UDP " + args.bind + ":" + std::to_string(port) + " (" + a->name +
                               "): " + std::strerror(errno));
    }
    if (peer) {
      a->fixed_peer = a->have_peer = true;
      a->peer = *peer;
      a->peer.sin_port = htons(static_cast<std::uint16_t>(peer_base + static_cast<long>(i)));
    }
    std::fprintf(stderr, "telemand-robot: %s on %s:%u (%u joints, slots 0x%x)\n", a->name.c_str(), args.bind.c_str(),
                 static_cast<unsigned>(port), a->n_joints, a->presence);
    arms.push_back(std::move(a));
  }
  sim.activate();
  const std::uint64_t session = ((static_cast<std::uint64_t>(::getpid()) << 32) ^ rt::monotonic_ns()) | 1u;
  Robot robot(sim, arms, cfg.period_ns, session);
  rt::RtConfig rc = cfg.sim_rt;
  // Below every arm thread of a daemon on the same machine: the states are out at the start of
  // the tick, so the daemon's cycles that they wake preempt the simulation step (docs/robot_udp.md).
  int lowest_arm = 99;
  for (const tmd::ArmConfig& a : cfg.arms)
    if (a.present) lowest_arm = std::min(lowest_arm, a.rt.priority);
  rc.priority = args.priority > 0 ? static_cast<int>(args.priority) : std::max(1, lowest_arm - 5);
  rc.period_ns = cfg.period_ns;
  rc.lock_memory = cfg.lock_memory;
  rc.require_rt = cfg.require_rt;
  if (rc.lock_memory) {
    const rt::MemoryLockStatus lock = rt::lock_process_memory();
    if (!lock.locked) std::fprintf(stderr, "telemand-robot: warning: %s\n", lock.message.c_str());
  }
  rt::PeriodicThread thread;
  const std::uint64_t epoch = rt::monotonic_ns() + 20'000'000ull;
  const rt::RtSetupStatus st =
      thread.start("tm-robot", rc, epoch, [&robot](const rt::CycleInfo& ci) { robot.tick(ci); });
  if (!st.fifo) std::fprintf(stderr, "telemand-robot: warning: %s\n", st.message.c_str());
  std::fprintf(stderr, "telemand-robot: serving %zu arm(s) at %.0f Hz (instance %s, plugin %s, tick priority %d)\n",
               arms.size(), 1e9 / static_cast<double>(cfg.period_ns), args.backend.c_str(), sim.name().c_str(),
               rc.priority);
  std::fflush(stderr);
  const std::uint64_t end =
      args.duration_s > 0.0 ? epoch + static_cast<std::uint64_t>(args.duration_s * 1e9) : ~std::uint64_t{0};
  while (!g_stop.load() && rt::monotonic_ns() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  thread.request_stop();
  thread.join();
  print_counters(arms);
  const TickFigures tf = tick_figures(thread.stats(), robot);
  print_tick(tf);
  if (!args.report.empty()) write_report(args.report, arms, tf);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&](const char* what) -> std::string {
      if (i + 1 >= argc) usage_error(a + ": expected " + what);
      return argv[++i];
    };
    if (a == "--config") {
      args.config = next("a file");
    } else if (a == "--backend") {
      args.backend = next("an instance name");
    } else if (a == "--scenario") {
      args.scenario = next("a file");
    } else if (a == "--seed") {
      args.seed = static_cast<std::uint64_t>(to_long("--seed", next("an integer"), 0, 1L << 62));
    } else if (a == "--arms") {
      args.arms = next("arm names, comma separated");
    } else if (a == "--bind") {
      args.bind = next("an IPv4 address");
    } else if (a == "--port") {
      args.port = to_long("--port", next("a port"), 1, 65532);
    } else if (a == "--peer") {
      args.peer = next("an IPv4 address");
    } else if (a == "--max-misses") {
      args.max_misses = to_long("--max-misses", next("a count"), 1, 1000000);
    } else if (a == "--duration") {
      const std::string d = next("seconds");
      char* end = nullptr;
      args.duration_s = std::strtod(d.c_str(), &end);
      if (d.empty() || *end != '\0' || !(args.duration_s >= 0.0) || args.duration_s > 1e7)
        usage_error("--duration: expected seconds >= 0, found \"" + d + "\"");
    } else if (a == "--priority") {
      args.priority = to_long("--priority", next("a SCHED_FIFO priority"), 1, 99);
    } else if (a == "--report") {
      args.report = next("a file");
    } else if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else {
      usage_error("unknown argument \"" + a + "\"");
    }
  }
  if (args.config.empty()) usage_error("--config FILE is required");
  if (args.backend.empty()) usage_error("--backend NAME is required (the configuration's simulation instance)");
  std::signal(SIGINT, on_stop);
  std::signal(SIGTERM, on_stop);
  std::signal(SIGUSR1, on_usr1);
  try {
    return run(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemand-robot: %s\n", e.what());
    return 1;
  }
}
