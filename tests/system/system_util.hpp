// Helpers of the scenario tests (tests/system/test_*.cpp): build a whole-daemon Runtime from
// config/telemand.yaml with a scenario of config/scenarios/, run it in lockstep time and record
// every arm sample, simulation probe and event through the shared-memory rings, as telemandctl
// would read them. Header-only; test code (may allocate, may throw).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cmath>
#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/periodic.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::systest {

inline std::string source_path(const std::string& rel) {
  return std::string(TELEMAND_SOURCE_DIR) + "/" + rel;
}

/// The shipped configuration in lockstep time with `scenario` (a file of config/scenarios/), run
/// once (no loop), on an instance of its own.
inline daemon::DaemonConfig load_scenario_config(const std::string& scenario, const std::string& tag) {
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.scenario_path = source_path("config/scenarios/" + scenario);
  ov.instance = "test_" + tag + "_" + std::to_string(getpid());
  daemon::DaemonConfig cfg = daemon::load_config(source_path("config/telemand.yaml"), ov);
  cfg.loop_scenario = false;
  return cfg;
}

namespace detail {
inline void merge_yaml(YAML::Node dst, const YAML::Node& src) {
  for (const auto& kv : src) {
    const std::string key = kv.first.as<std::string>();
    if (kv.second.IsMap() && dst[key] && dst[key].IsMap()) {
      merge_yaml(dst[key], kv.second);
    } else {
      dst[key] = kv.second;
    }
  }
}
}  // namespace detail

/// Merges `yaml` (a map of sim_ode options, docs/sim_ode.md) into the config's backend.options,
/// key by key (maps recursively, everything else replaced).
inline void merge_backend_options(daemon::DaemonConfig& cfg, const std::string& yaml) {
  YAML::Node base =
      cfg.backend.options_yaml.empty() ? YAML::Node(YAML::NodeType::Map) : YAML::Load(cfg.backend.options_yaml);
  if (!base.IsMap()) base = YAML::Node(YAML::NodeType::Map);
  detail::merge_yaml(base, YAML::Load(yaml));
  YAML::Emitter out;
  out << base;
  cfg.backend.options_yaml = out.c_str();
}

/// Everything the rings carried during a run, one entry per cycle (ArmSample, SimProbe).
struct Recording {
  std::array<std::vector<shm::ArmSample>, shm::kNumArms> samples;
  std::array<std::vector<shm::SimProbe>, shm::kNumArms> probes;
  std::vector<shm::Event> events;  // the events ring, then each chunk's replies (answers to requests)
  std::array<std::uint64_t, shm::kNumArms> lost{};
};

/// A Runtime in lockstep time whose rings are drained into a Recording after every chunk
/// (ring capacity 4096: chunks of at most 1000 cycles lose nothing).
class LockstepRun {
 public:
  explicit LockstepRun(daemon::DaemonConfig cfg) : runtime_(std::make_unique<daemon::Runtime>(std::move(cfg))) {
    const shm::Segment& seg = runtime_->segment();
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      const auto id = static_cast<shm::ArmId>(i);
      sample_[i] = shm::RingReader<shm::ArmSample>(seg.ring(shm::sample_ring_name(id)));
      probe_[i] = shm::RingReader<shm::SimProbe>(seg.ring(shm::sim_ring_name(id)));
    }
    events_ = shm::RingReader<shm::Event>(seg.ring(shm::kEventsRing), true);
    replies_ = shm::RingReader<shm::Event>(seg.ring(shm::kRepliesRing), true);
  }

  /// Advances n cycles in chunks of at most 500, draining the rings after each.
  void step(std::uint64_t n) {
    while (n > 0) {
      const std::uint64_t k = std::min<std::uint64_t>(n, 500);
      runtime_->step_lockstep(k);
      drain();
      n -= k;
    }
  }
  /// Runs the daemon's own lockstep loop instead (Runtime::run: requests are handled and the
  /// supervision hook called every 100 simulated ms, as in the daemon) to its end: one scenario
  /// length plus the 300 ms safe hold. `between_chunks(sim_time_s)` runs on that loop's thread
  /// after the rings have been drained. Returns run()'s exit code.
  int run_daemon(const std::function<void(double)>& between_chunks) {
    runtime_->set_supervision_hook([this, &between_chunks](const daemon::Supervision& s) {
      drain();
      between_chunks(s.sim_time_s);
    });
    const std::atomic<bool> stop{false};
    const int rc = runtime_->run(stop);
    drain();
    return rc;
  }
  std::uint64_t cycles() const { return rec_.samples[0].size(); }
  const Recording& rec() const { return rec_; }
  daemon::Runtime& runtime() { return *runtime_; }

 private:
  void drain() {
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      shm::ArmSample s;
      while (sample_[i].try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) rec_.samples[i].push_back(s);
      shm::SimProbe p;
      while (probe_[i].try_read(p) == shm::RingReader<shm::SimProbe>::Result::kOk) rec_.probes[i].push_back(p);
      rec_.lost[i] = sample_[i].lost() + probe_[i].lost();
    }
    shm::Event e;
    while (events_.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) rec_.events.push_back(e);
    while (replies_.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) rec_.events.push_back(e);
  }

  std::unique_ptr<daemon::Runtime> runtime_;
  std::array<shm::RingReader<shm::ArmSample>, shm::kNumArms> sample_;
  std::array<shm::RingReader<shm::SimProbe>, shm::kNumArms> probe_;
  shm::RingReader<shm::Event> events_;
  shm::RingReader<shm::Event> replies_;
  Recording rec_;
};

/// What `telemandctl ack <arm>` sends (tools/telemandctl/src/requests.cpp).
inline void send_ack(const std::string& instance, shm::ArmId arm) {
  shm::RequestChannel channel = shm::RequestChannel::attach(instance);
  shm::Request req{};
  req.type = static_cast<std::uint32_t>(shm::RequestType::kAck);
  req.arm = static_cast<std::uint32_t>(arm);
  req.sender_pid = static_cast<std::uint32_t>(getpid());
  req.id = (std::uint64_t{req.sender_pid} << 32) | 1u;
  req.stamp_ns = rt::monotonic_ns();
  ASSERT_TRUE(channel.send(req));
}

/// The arm models of the configuration (URDF limits: ArmModel::limits()).
inline std::unique_ptr<rt::ArmModel> arm_model(const daemon::DaemonConfig& cfg, shm::ArmId id) {
  return daemon::load_arm_model(cfg, cfg.arms[static_cast<std::size_t>(id)]);
}

inline Eigen::Vector3d vec3(const double* p) {
  return Eigen::Vector3d(p[0], p[1], p[2]);
}
inline Eigen::Matrix3d rotation(const double* quat) {
  return Eigen::Quaterniond(quat[0], quat[1], quat[2], quat[3]).normalized().toRotationMatrix();
}
inline shm::ArmState state_of(const shm::ArmSample& s) {
  return static_cast<shm::ArmState>(s.state);
}

/// |DFT| of x[begin, begin + n) at frequency f_hz (sample period dt_s), Hann window, normalised
/// so that a sinusoid of amplitude A at f_hz gives A (an independent direct DFT).
inline double hann_amplitude(const std::vector<double>& x, std::size_t begin, std::size_t n, double f_hz, double dt_s) {
  std::complex<double> sum = 0.0;
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) mean += x[begin + i];
  mean /= static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 0.5 - 0.5 * std::cos(2.0 * M_PI * static_cast<double>(i) / static_cast<double>(n));
    const double ph = -2.0 * M_PI * f_hz * static_cast<double>(i) * dt_s;
    sum += w * (x[begin + i] - mean) * std::complex<double>(std::cos(ph), std::sin(ph));
  }
  return std::abs(sum) * 4.0 / static_cast<double>(n);
}

}  // namespace telemand::systest
