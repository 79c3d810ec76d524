// Realtime-context code under clang's RealtimeSanitizer. Built only by tests/rtsan/project
// (clang++-22, -fsanitize=realtime); see tests/rtsan/CMakeLists.txt.
//
// Every "cycle case" sets up its component like the daemon does (may allocate, may throw), then
// runs the realtime-context calls many times inside a lambda marked TELEMAND_NONBLOCKING
// ([[clang::nonblocking]] in this build). RTSan aborts the process, with a stack trace, on any
// malloc/free, lock, blocking system call or throw reached from inside such a lambda.
//
//   rtsan_cycles                 run every case (ctest: rtsan_cycles)
//   rtsan_cycles --case NAME     run one case
//   rtsan_cycles --list          list the cases
//   rtsan_cycles --violate WHAT  break the rules on purpose (malloc, lock, sleep) to prove the
//                                sanitizer is live (ctest: rtsan_detects_malloc, ...)
//
// To add a component: write `double case_xxx(int iterations)` below and list it in kCases.
#include <arpa/inet.h>
#include <dlfcn.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>

#include "common/controller_workout.hpp"
#include "common/fault_workout.hpp"
#include "rtsan/rtsan_arms.hpp"
#include "telemand/rdt_ft/rdt_ft_counters.h"
#include "telemand/rdt_ft/rdt_protocol.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/controllers.hpp"
#include "telemand/rt/ik.hpp"
#include "telemand/rt/limit_avoidance.hpp"
#include "telemand/rt/observer.hpp"
#include "telemand/rt/passivity.hpp"
#include "telemand/rt/periodic.hpp"
#include "telemand/shm/realtime.hpp"

#if !defined(TELEMAND_HAS_RTSAN)
#error "rtsan_cycles must be compiled with clang -fsanitize=realtime (tests/rtsan/project)"
#endif

namespace {

using namespace telemand::rt;

constexpr int kIterations = 10'000;
const std::string kSourceDir = TELEMAND_SOURCE_DIR;

// Keeps the optimiser from dropping work whose result is unused.
template <typename T>
void escape(T* p) noexcept {
  asm volatile("" : : "g"(p) : "memory");
}

// Calls body(i) for i in [0, n). The realtime context is the body: mark it TELEMAND_NONBLOCKING.
template <typename Body>
void repeat(int n, Body& body) {
  for (int i = 0; i < n; ++i) {
    body(i);
  }
}

// A joint configuration that moves every joint over the iterations, inside the limits.
void wiggle(const JointLimits& limits, int n, int i, JointVec& q) noexcept {
  for (int j = 0; j < n; ++j) {
    const double mid = 0.5 * (limits.q_min_rad[j] + limits.q_max_rad[j]);
    const double half = 0.45 * (limits.q_max_rad[j] - limits.q_min_rad[j]);
    q[j] = mid + half * std::sin(0.001 * i * (j + 1));
  }
}

// ---- cycle cases ---------------------------------------------------------------------------

double case_latency_histogram(int iterations) {
  LatencyHistogram h;
  std::uint64_t q99 = 0;
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING {
    h.record(static_cast<std::uint64_t>(i) * 7919 % 3'000'000);
    q99 = h.quantile_ns(0.99);
  };
  repeat(iterations, body);
  return static_cast<double>(q99 + h.count());
}

double case_lockstep_step(int iterations) {
  LockstepClock clock(1'000'000);
  std::uint64_t sum = 0;
  clock.add("first", [&sum](const CycleInfo& info) noexcept TELEMAND_NONBLOCKING { sum += info.cycle; });
  clock.add("second", [&sum](const CycleInfo& info) noexcept TELEMAND_NONBLOCKING { sum ^= info.now_ns; });
  // step() itself (dispatch, per-step compute statistics, clock_gettime) is the checked path.
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING { clock.step(); };
  repeat(iterations, body);
  return static_cast<double>(sum + clock.cycle());
}

double case_periodic_thread_callback(int) {
  // The loop sleeps by design (clock_nanosleep); its callback is the realtime context.
  std::atomic<int> n{0};
  std::uint64_t sum = 0;
  PeriodicThread thread;
  RtConfig config;
  config.priority = 10;
  config.lock_memory = false;
  thread.start("rtsan_cb", config, monotonic_ns(), [&](const CycleInfo& info) noexcept TELEMAND_NONBLOCKING {
    sum += info.wake_latency_ns;
    n.fetch_add(1, std::memory_order_release);
  });
  while (n.load(std::memory_order_acquire) < 20) {
    const timespec ms{0, 1'000'000};
    nanosleep(&ms, nullptr);
  }
  thread.request_stop();
  thread.join();
  return static_cast<double>(sum + thread.stats().cycles.load());
}

double arm_model_queries(const ArmModelSpec& spec, int iterations) {
  const std::unique_ptr<ArmModel> model = ArmModel::load(spec);
  const int n = model->n_joints();
  JointVec q(n), dq(n), tau_g(n), tau_c(n);
  dq.setConstant(0.3);
  Jacobian J_root(6, n), J_hand(6, n);
  JointMat M(n, n);
  Eigen::Isometry3d T_root_hand, T_root_tip;
  double checksum = 0.0;
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING {
    wiggle(model->limits(), n, i, q);
    model->fk(q, T_root_hand);
    model->fk_tip(q, T_root_tip);
    model->jacobian_root(q, J_root);
    model->jacobian_hand(q, J_hand);
    model->gravity(q, tau_g);
    model->coriolis(q, dq, tau_c);
    model->mass(q, M);
    checksum += T_root_hand.translation().x() + T_root_tip.translation().y() + J_root(0, 0) + J_hand(5, n - 1) +
                tau_g[1] + tau_c[0] + M(0, 0);
  };
  repeat(iterations, body);
  escape(&checksum);
  return checksum;
}

double case_arm_model_panda(int iterations) {
  ArmModelSpec spec;
  spec.urdf_path = kSourceDir + "/config/urdf/panda_arm.urdf";
  spec.root_link = "panda_link0";
  spec.base_link = "panda_link0";
  spec.tip_link = "palm";
  spec.ft_link = "ft_sensor";
  spec.load_mass_kg = 0.9;
  spec.load_com_tip = Eigen::Vector3d(0.0, 0.0, 0.05);
  return arm_model_queries(spec, iterations);
}

double case_arm_model_avatar_left(int iterations) {
  ArmModelSpec spec;
  spec.urdf_path = kSourceDir + "/config/urdf/avatar.urdf";
  spec.root_link = "avatar_torso";
  spec.base_link = "left_panda_link0";
  spec.tip_link = "left_palm";
  spec.ft_link = "left_ft_sensor";
  return arm_model_queries(spec, iterations);
}

// The whole arm cycle of the daemon: the four ArmCycle::cycle() calls of the default configuration
// (backend reads and writes into the gcc-built sim_ode plugin, wrench correction, operator and avatar
// controllers, TeleopCommand/AvatarFeedback/ArmSample/SimProbe rings). RTSan's interceptors see
// every malloc, lock or blocking call, also those made inside the plugin. The simulation step (the
// plant) runs outside the nonblocking region.
double case_arm_tasks_sim_ode(int iterations) {
  telemand::test::RtsanArms f(kSourceDir, TELEMAND_PLUGIN_DIR, "rtsan_cycles");
  const std::uint64_t period = 1'000'000;
  double checksum = 0.0;
  std::uint64_t k = 0;
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    const CycleInfo ci{k, k * period, k * period, 0, period};
    for (auto& t : f.tasks) t->cycle(ci);
    checksum += static_cast<double>(f.tasks[2]->state());
  };
  for (int i = 0; i < iterations; ++i) {
    body(i);
    if (f.backend->step((k + 1) * period, period) == TM_FAULT) return std::nan("");
    ++k;
  }
  // The cycles did real work: both avatar arms reached tracking through the 3 s initialisation.
  if (f.tasks[2]->state() != telemand::shm::ArmState::kTracking ||
      f.tasks[3]->state() != telemand::shm::ArmState::kTracking) {
    std::fprintf(stderr, "rtsan_cycles: avatar arms did not reach tracking\n");
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// The four arm cycles on fault_inject over sim_ode through every fault path of the cycle
// (tests/common/fault_workout.hpp): failing boundary checks, latched faults and their torque ramp,
// partner records and reports, slot-level reports, acknowledgement and re-engagement. iterations is
// ignored: the script has its own length.
double case_arm_tasks_faults(int /*iterations*/) {
  const auto iterations = static_cast<int>(telemand::test::kFaultWorkoutCycles);
  telemand::test::RtsanArms f(kSourceDir, TELEMAND_PLUGIN_DIR, "rtsan_faults", telemand::test::kFaultWorkout);
  f.board.policy = telemand::daemon::FaultPolicy::kSide;  // the policy hold's paths too
  const std::uint64_t period = 1'000'000;
  double checksum = 0.0;
  std::uint64_t k = 0, fault_cycles = 0;
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    const CycleInfo ci{k, k * period, k * period, 0, period};
    if (k == telemand::test::kFaultWorkoutAckCycle) {
      for (auto& t : f.tasks) t->acknowledge();
    }
    for (auto& t : f.tasks) t->cycle(ci);
    for (auto& t : f.tasks) fault_cycles += t->state() == telemand::shm::ArmState::kFault ? 1 : 0;
    checksum += static_cast<double>(f.tasks[2]->state());
  };
  for (int i = 0; i < iterations; ++i) {
    body(i);
    if (f.backend->step((k + 1) * period, period) == TM_FAULT) return std::nan("");
    ++k;
  }
  if (fault_cycles != 2001u + 1801u + 301u || f.tasks[2]->state() != telemand::shm::ArmState::kTracking) {
    std::fprintf(stderr,
                 "rtsan_cycles: fault workout: %llu fault cycles (expected 4103 = 2001 + 1801 + 301), avatar_left %s\n",
                 static_cast<unsigned long long>(fault_cycles), telemand::shm::arm_state_name(f.tasks[2]->state()));
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// A device call over devices.call_budget_ms (a budget of 1 ns, which no call meets): avatar_left's
// arm read latches its fault, its wrist read the F/T hold, in the first cycle; the texts (with the
// backend's fault_reason) are formatted inside the region.
double case_arm_tasks_slow_calls(int iterations) {
  telemand::test::RtsanArms f(kSourceDir, TELEMAND_PLUGIN_DIR, "rtsan_slow");
  telemand::daemon::DeviceLimits lim;
  lim.call_budget_ms = 1e-6;
  f.tasks[2]->configure_devices(lim, 0.2);
  const std::uint64_t period = 1'000'000;
  double checksum = 0.0;
  std::uint64_t k = 0;
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    const CycleInfo ci{k, k * period, k * period, 0, period};
    for (auto& t : f.tasks) t->cycle(ci);
    checksum += static_cast<double>(f.tasks[2]->state());
  };
  for (int i = 0; i < iterations; ++i) {
    body(i);
    if (f.backend->step((k + 1) * period, period) == TM_FAULT) return std::nan("");
    ++k;
  }
  if (!f.tasks[2]->fault_latched() || !f.tasks[2]->ft_hold()) {
    std::fprintf(stderr, "rtsan_cycles: slow calls: avatar_left did not latch its fault and F/T hold\n");
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// Deadline misses (docs/ARCHITECTURE.md "The cycle's stages"): the four arm cycles with the check
// on, each starting 2 ms after its deadline (period 1 ms), so every cycle is a miss; the stage
// stamps, the count and the rate-limited deadline_miss event (its text formatted in the region, once
// per 1000 cycles of run clock) run inside the nonblocking region.
double case_arm_tasks_deadline_miss(int iterations) {
  telemand::test::RtsanArms f(kSourceDir, TELEMAND_PLUGIN_DIR, "rtsan_miss");
  for (auto& t : f.tasks) t->set_deadline_check(true);
  const std::uint64_t period = 1'000'000, late = 2'000'000, base = 10'000'000;
  double checksum = 0.0;
  std::uint64_t k = 0;
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    const std::uint64_t now = base + k * period;
    CycleInfo ci{k, now - late, now, late, period};
    ci.wait_ns = 500'000;
    for (auto& t : f.tasks) t->cycle(ci);
    checksum += static_cast<double>(f.tasks[2]->stages().deadline_misses());
  };
  for (int i = 0; i < iterations; ++i) {
    body(i);
    if (f.backend->step((k + 1) * period, period) == TM_FAULT) return std::nan("");
    ++k;
  }
  if (f.tasks[2]->stages().deadline_misses() != static_cast<std::uint64_t>(iterations)) {
    std::fprintf(stderr, "rtsan_cycles: deadline miss: not every cycle counted as a miss\n");
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// The same four arm cycles switched to tracker mode (docs/modes.md) at 4 s and back to exo-ff at 7 s:
// the operator's hold blend (inertia matrix, torque limits), the avatar FK and TrackerClutch, the
// tracker reads, the avatar's re-initialisation and tracker hand poses, all inside the region.
double case_arm_tasks_tracker_mode(int iterations) {
  telemand::test::RtsanArms f(kSourceDir, TELEMAND_PLUGIN_DIR, "rtsan_tracker");
  const std::uint64_t period = 1'000'000;
  double checksum = 0.0;
  std::uint64_t k = 0;
  bool reinitialised = false;
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    const CycleInfo ci{k, k * period, k * period, 0, period};
    for (auto& t : f.tasks) t->cycle(ci);
    reinitialised = reinitialised || (k > 4000 && f.tasks[3]->state() == telemand::shm::ArmState::kInitialising);
    checksum += static_cast<double>(f.tasks[3]->state());
  };
  for (int i = 0; i < iterations; ++i) {
    if (k == 4000 || k == 7000) {
      for (auto& t : f.tasks)
        t->request_mode(k == 4000 ? telemand::rt::ControlMode::kTracker : telemand::rt::ControlMode::kExoFf);
    }
    body(i);
    if (f.backend->step((k + 1) * period, period) == TM_FAULT) return std::nan("");
    ++k;
  }
  if (!reinitialised) {
    std::fprintf(stderr, "rtsan_cycles: the avatar did not re-initialise on the tracker mode switch\n");
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// The paper's oscillation observer (three Hann-windowed sliding DFTs, beta rate limit) fed a
// force whose x axis oscillates at the observed bin, so beta is actually driven down; the run
// crosses many rebase points (every 512 samples).
double case_oscillation_observer(int iterations) {
  OscillationObserver observer;
  observer.configure(ObserverParams{});
  const double w_rad = 2.0 * M_PI * observer.bin_frequency_hz() * observer.params().sample_period_s;
  double checksum = 0.0;
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING {
    const Eigen::Vector3d f_N(20.0 * std::sin(w_rad * i), 1.0 + 0.1 * std::cos(0.01 * i), -3.0);
    checksum += observer.update(f_N) + observer.v() + observer.amplitude().z();
  };
  repeat(iterations, body);
  if (observer.beta() != 0.0) {
    std::fprintf(stderr, "rtsan_cycles: observer beta %g, expected 0 under oscillation\n", observer.beta());
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// The passivity layer (docs/control.md "Passivity") on both ports: an operator pressing a felt
// spring and an avatar pushing one with the partner's totals 30 cycles late, so both controllers
// act (bounded, ramped gains), the avatar's goal drifts and is corrected, and the goal offset and
// the received totals are used every cycle.
double case_passivity_layer(int iterations) {
  PassivityParams p;
  p.enabled = true;
  PassivityLayer op, av;
  op.configure(p, 1e-3);
  av.configure(p, 1e-3);
  constexpr int kDelay = 30;
  double op_hist[kDelay] = {}, av_hist[kDelay] = {};
  double x_op = 0.0, x_av = 0.0, checksum = 0.0, gains = 0.0;
  Eigen::Isometry3d T_goal = Eigen::Isometry3d::Identity();
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING {
    const double v = 0.05 * std::sin(0.003 * i);  // back and forth: contact made and released
    Vector6 V = Vector6::Zero(), F = Vector6::Zero();
    V[0] = v;
    V[5] = 0.5 * v;
    const double zero[2] = {0.0, 0.0};
    const double op_in[2] = {op_hist[i % kDelay], 0.0}, av_in[2] = {av_hist[i % kDelay], 0.0};
    op.receive(av_in, zero);
    av.receive(op_in, zero);
    // Operator: the felt spring pushes back on the hand.
    x_op += v * 1e-3;
    F[0] = -2000.0 * std::max(0.0, x_op) + op.operator_damping()[0];
    op.operator_update(F, F, V, 1.0);
    // Avatar: the goal twist with the PC, the goal with its offset, the spring's wrench.
    const Vector6 V_used = av.avatar_goal_twist(V);
    x_av += V_used[0] * 1e-3;
    const Eigen::Isometry3d T = av.offset_goal(T_goal);
    Vector6 Fa = Vector6::Zero();
    Fa[0] = -2000.0 * std::max(0.0, x_av);
    Fa[5] = -5.0 * T.linear()(1, 0);
    av.avatar_update(Fa, V);
    op_hist[i % kDelay] = op.part(0).in_J;
    av_hist[i % kDelay] = av.part(0).in_J;
    gains += op.part(0).gain + av.part(0).gain;
    checksum += op.part(0).observed_J() + av.part(0).observed_J() + av.drift(0).norm() + av.drift(1).norm();
  };
  repeat(iterations, body);
  if (!(gains > 0.0)) {
    std::fprintf(stderr, "rtsan_cycles: the passivity controllers never acted\n");
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// Operator limit avoidance (tau_lo, alpha) over the whole joint range, also at and beyond the
// limits (wiggle at 1.2x the half-range) and near the velocity limits.
double case_limit_avoidance(int iterations) {
  ArmModelSpec spec;
  spec.urdf_path = kSourceDir + "/config/urdf/operator_station.urdf";
  spec.root_link = "operator_station";
  spec.base_link = "left_panda_link0";
  spec.tip_link = "left_palm";
  spec.ft_link = "left_ft_sensor";
  const std::unique_ptr<ArmModel> model = ArmModel::load(spec);
  const JointLimits& limits = model->limits();
  const int n = model->n_joints();
  const LimitAvoidanceParams params;
  JointVec q(n), dq(n);
  LimitAvoidanceOutput out;
  double checksum = 0.0;
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING {
    for (int j = 0; j < n; ++j) {
      const double mid = 0.5 * (limits.q_min_rad[j] + limits.q_max_rad[j]);
      const double half = 0.6 * (limits.q_max_rad[j] - limits.q_min_rad[j]);
      q[j] = mid + half * std::sin(0.001 * i * (j + 1));
      dq[j] = 1.1 * limits.dq_max_rad_s[j] * std::cos(0.0013 * i * (j + 1));
    }
    limit_avoidance(limits, q, dq, params, out);
    checksum += out.tau_Nm.sum() + out.alpha.sum() + out.d_p_rad[0] + out.d_v_rad_s[n - 1];
  };
  repeat(iterations, body);
  escape(&checksum);
  return checksum;
}

// Predictive avatar model: DLS IK of the avatar arm for a moving goal (FK of a wiggling
// configuration), seeded like the daemon does with the "received" avatar joints (the same motion
// a few cycles earlier: wiggle() moves ~10x faster than an arm, so 5 cycles ~ 50 ms latency), then
// the avatar->operator torque mapping with both hand Jacobians.
double case_dls_ik(int iterations) {
  ArmModelSpec a_spec;
  a_spec.urdf_path = kSourceDir + "/config/urdf/avatar.urdf";
  a_spec.root_link = "avatar_torso";
  a_spec.base_link = "left_panda_link0";
  a_spec.tip_link = "left_palm";
  a_spec.ft_link = "left_ft_sensor";
  ArmModelSpec o_spec = a_spec;
  o_spec.urdf_path = kSourceDir + "/config/urdf/operator_station.urdf";
  o_spec.root_link = "operator_station";
  const std::unique_ptr<ArmModel> avatar = ArmModel::load(a_spec);
  const std::unique_ptr<ArmModel> op = ArmModel::load(o_spec);
  const int n = avatar->n_joints();
  const DlsIkParams params;
  JointVec q_goal(n), q(n), q_seed(n), tau_A(n), tau_O(n);
  Jacobian J_A(6, n), J_O(6, n);
  Eigen::Isometry3d T_goal;
  double checksum = 0.0;
  int converged = 0;
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING {
    wiggle(avatar->limits(), n, i, q_goal);
    wiggle(avatar->limits(), n, i - 5, q_seed);
    avatar->fk(q_goal, T_goal);
    const IkResult r = solve_dls_ik(*avatar, T_goal, q_seed, params, q);
    converged += r.status == IkStatus::kConverged ? 1 : 0;
    avatar->jacobian_hand(q, J_A);
    op->jacobian_hand(q, J_O);
    tau_A.setConstant(0.5);
    map_avatar_torque_to_operator(J_O, J_A, tau_A, 0.01, tau_O);
    checksum += q.sum() + tau_O.sum() + r.err_pos_m;
  };
  repeat(iterations, body);
  if (converged < iterations) {
    std::fprintf(stderr, "rtsan_cycles: dls_ik converged only %d of %d times\n", converged, iterations);
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

// Both full controllers of one side through the scripted workout of
// tests/common/controller_workout.hpp (every term, the observer driven down, stale feedback, a
// safety stop with acknowledgement, the initialisation fade, the command-timeout hold, a
// hot-reload ramp); the coverage counters prove the branches ran. iterations is ignored: the
// workout is its own 10,000 cycles.
double case_controllers_workout(int) {
  telemand::test::ControllerWorkout w(kSourceDir);
  auto body = [&](int i) noexcept TELEMAND_NONBLOCKING { w.step(i); };
  repeat(telemand::test::ControllerWorkout::kCycles, body);
  const auto& c = w.coverage();
  if (c.avatar_stopped == 0 || c.avatar_holding == 0 || c.avatar_initialising == 0 || c.avatar_tracking == 0 ||
      c.operator_beta_below_half == 0 || c.operator_ik_run == 0 || c.operator_model_torque == 0 ||
      c.operator_limit_torque == 0 || c.operator_diff_torque == 0 || c.operator_stale == 0) {
    std::fprintf(stderr, "rtsan_cycles: the controller workout missed a branch it should exercise\n");
    return std::nan("");
  }
  return w.checksum();
}

// The rdt_ft backend's realtime calls (read_ft, fault_reason; docs/rdt.md "Threads and the realtime
// contract") while its receive thread takes datagrams from a sensor played here over loopback UDP:
// the healthy path and, after the sensor stops sending, the stale and fault paths (age check by
// the caller's clock, reason text formatted in place). The sends run outside the nonblocking region.
double case_rdt_ft_read(int iterations) {
  void* lib = dlopen((std::string(TELEMAND_PLUGIN_DIR) + "/libtelemand_rdt_ft.so").c_str(), RTLD_NOW | RTLD_LOCAL);
  if (lib == nullptr) {
    std::fprintf(stderr, "rtsan_cycles: %s\n", dlerror());
    return std::nan("");
  }
  const auto* api = reinterpret_cast<tm_backend_entry_fn>(dlsym(lib, TM_BACKEND_ENTRY_SYMBOL))();
  const auto counters = reinterpret_cast<rdt_ft_counters_fn>(dlsym(lib, RDT_FT_COUNTERS_SYMBOL));
  const int sensor = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(sensor, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(sensor, reinterpret_cast<sockaddr*>(&a), &len);
  const std::string yaml = "sensors:\n  avatar_left: {address: 127.0.0.1, port: " + std::to_string(ntohs(a.sin_port)) +
                           ", timeout_ms: 5, fault_after_ms: 20}\n";
  tm_arm_desc arm{};
  arm.name = "avatar_left";
  arm.side = "avatar";
  tm_backend_config c{};
  c.struct_size = sizeof c;
  c.arm_count = 1;
  c.arms = &arm;
  c.backend_yaml = yaml.c_str();
  c.instance_name = "wrist";
  char err[256] = "";
  tm_backend* b = api->create(&c, err, sizeof err);
  if (b == nullptr || api->activate(b, err, sizeof err) != 0) {
    std::fprintf(stderr, "rtsan_cycles: rdt_ft: %s\n", err);
    return std::nan("");
  }
  std::uint8_t req[64];
  sockaddr_in client{};
  socklen_t clen = sizeof client;
  ::recvfrom(sensor, req, sizeof req, 0, reinterpret_cast<sockaddr*>(&client), &clen);  // start
  double checksum = 0.0;
  tm_ft_sample s{};
  char reason[TM_FAULT_REASON_MAX];
  int states[3] = {0, 0, 0};
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    const tm_status st = api->read_ft(b, 0, &s);
    api->fault_reason(b, 0, TM_SLOT_FT_SENSOR, reason, sizeof reason);
    ++states[st];
    checksum += s.F_sensor[2] + static_cast<double>(reason[0]);
  };
  telemand::rdt_ft::Record r;
  std::uint8_t dgram[telemand::rdt_ft::kRecordSize];
  for (int i = 0; i < iterations; ++i) {
    if (i < iterations / 2) {  // streaming, then silence: stale, then fault
      r.rdt_sequence = static_cast<std::uint32_t>(i + 1);
      r.counts[2] = 1000 * i;
      telemand::rdt_ft::encode_record(r, dgram);
      ::sendto(sensor, dgram, sizeof dgram, 0, reinterpret_cast<sockaddr*>(&client), sizeof client);
    }
    const timespec ts{0, 200'000};
    nanosleep(&ts, nullptr);
    body(i);
  }
  rdt_ft_counter_values v{};
  counters(b, 0, &v);
  api->deactivate(b);
  api->destroy(b);
  ::close(sensor);
  if (states[TM_OK] == 0 || states[TM_FAULT] == 0 || v.received == 0) {
    std::fprintf(stderr, "rtsan_cycles: rdt_ft paths not all taken (ok %d, degraded %d, fault %d, received %llu)\n",
                 states[0], states[1], states[2], static_cast<unsigned long long>(v.received));
    return std::nan("");
  }
  escape(&checksum);
  return checksum;
}

struct CycleCase {
  const char* name;
  double (*run)(int iterations);
};

constexpr std::array kCases{
    CycleCase{"latency_histogram", case_latency_histogram},
    CycleCase{"lockstep_step", case_lockstep_step},
    CycleCase{"periodic_thread_callback", case_periodic_thread_callback},
    CycleCase{"arm_model_panda", case_arm_model_panda},
    CycleCase{"arm_model_avatar_left", case_arm_model_avatar_left},
    CycleCase{"arm_tasks_sim_ode", case_arm_tasks_sim_ode},
    CycleCase{"arm_tasks_tracker_mode", case_arm_tasks_tracker_mode},
    CycleCase{"arm_tasks_faults", case_arm_tasks_faults},
    CycleCase{"arm_tasks_slow_calls", case_arm_tasks_slow_calls},
    CycleCase{"arm_tasks_deadline_miss", case_arm_tasks_deadline_miss},
    CycleCase{"limit_avoidance", case_limit_avoidance},
    CycleCase{"dls_ik", case_dls_ik},
    CycleCase{"oscillation_observer", case_oscillation_observer},
    CycleCase{"passivity_layer", case_passivity_layer},
    CycleCase{"controllers_workout", case_controllers_workout},
    CycleCase{"rdt_ft_read", case_rdt_ft_read},
};

// ---- deliberate violations (negative tests) ------------------------------------------------

pthread_mutex_t g_mutex = PTHREAD_MUTEX_INITIALIZER;

int violate(const std::string& what) {
  void* volatile sink = nullptr;
  auto body = [&](int) noexcept TELEMAND_NONBLOCKING {
    if (what == "malloc") {
      sink = std::malloc(64);
      std::free(sink);
    } else if (what == "lock") {
      pthread_mutex_lock(&g_mutex);
      pthread_mutex_unlock(&g_mutex);
    } else if (what == "sleep") {
      const timespec us{0, 1000};
      nanosleep(&us, nullptr);
    }
  };
  if (what != "malloc" && what != "lock" && what != "sleep") {
    std::fprintf(stderr, "rtsan_cycles: --violate expects malloc, lock or sleep, got '%s'\n", what.c_str());
    return 2;
  }
  repeat(1, body);
  std::printf("rtsan_cycles: NOT DETECTED: '%s' inside a nonblocking function went unreported\n", what.c_str());
  return 3;
}

int run_case(const CycleCase& c) {
  const std::uint64_t t0 = monotonic_ns();
  const double checksum = c.run(kIterations);
  const double ms = static_cast<double>(monotonic_ns() - t0) * 1e-6;
  std::printf("rtsan_cycles: %-26s ok (%.1f ms, checksum %.6g)\n", c.name, ms, checksum);
  return std::isfinite(checksum) ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string arg1 = argc > 1 ? argv[1] : "";
    if (arg1 == "--violate" && argc > 2) {
      return violate(argv[2]);
    }
    if (arg1 == "--list") {
      for (const auto& c : kCases) {
        std::printf("%s\n", c.name);
      }
      return 0;
    }
    if (arg1 == "--case" && argc > 2) {
      for (const auto& c : kCases) {
        if (std::strcmp(c.name, argv[2]) == 0) {
          return run_case(c);
        }
      }
      std::fprintf(stderr, "rtsan_cycles: no case '%s' (see --list)\n", argv[2]);
      return 2;
    }
    if (!arg1.empty()) {
      std::fprintf(stderr, "usage: %s [--list | --case NAME | --violate malloc|lock|sleep]\n", argv[0]);
      return 2;
    }
    int failures = 0;
    for (const auto& c : kCases) {
      failures += run_case(c);
    }
    return failures == 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rtsan_cycles: set-up failed: %s\n", e.what());
    return 1;
  }
}
