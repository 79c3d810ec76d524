// Benchmark (printed, not asserted): compute time per arm cycle and the lockstep real-time factor
// of the default scenario, with the model-only cost (KDL FK + Jacobian + gravity + Coriolis of
// one Panda) measured in the same run as the baseline.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <regex>
#include <string>
#include <unistd.h>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/rt/arm_model.hpp"
#include "telemand/rt/periodic.hpp"

using namespace telemand;

namespace {

struct Figures {
  double median, p99, p999, max;
};

Figures figures(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))]; };
  return {at(0.5), at(0.99), at(0.999), v.back()};
}

double json_number(const std::string& json, const std::string& path_regex) {
  std::smatch m;
  if (std::regex_search(json, m, std::regex(path_regex + R"(\s*:\s*([-0-9.eE+]+))"))) return std::stod(m[1]);
  return -1.0;
}

}  // namespace

int main() {
  const std::string src = TELEMAND_SOURCE_DIR;
  daemon::Overrides ov;
  ov.clock = daemon::ClockMode::kLockstep;
  ov.instance = "bench_cycle_" + std::to_string(getpid());
  ov.duration_s = 20.0;
  daemon::DaemonConfig cfg = daemon::load_config(src + "/config/telemand.yaml", ov);

  // Baseline: the model calls every controller needs, one Panda arm of the avatar.
  auto model = rt::ArmModel::load(cfg.arms[2].model);
  rt::JointVec q(model->n_joints()), dq(model->n_joints()), tau(model->n_joints());
  for (int i = 0; i < model->n_joints(); ++i) q[i] = cfg.arms[2].q_initial_rad[static_cast<std::size_t>(i)];
  dq.setConstant(0.1);
  rt::Jacobian J;
  Eigen::Isometry3d T;
  std::vector<double> base;
  for (int k = 0; k < 20000; ++k) {
    const std::uint64_t t0 = rt::monotonic_ns();
    model->fk(q, T);
    model->jacobian_root(q, J);
    model->gravity(q, tau);
    model->coriolis(q, dq, tau);
    base.push_back(static_cast<double>(rt::monotonic_ns() - t0) / 1e3);
    q[0] += 1e-5;
  }
  const Figures b = figures(base);
  std::printf("baseline model calls (fk+J+g+C, one Panda): median %.2f us  p99 %.2f  p99.9 %.2f  max %.2f\n", b.median,
              b.p99, b.p999, b.max);

  daemon::Runtime runtime(cfg, [](const char*, const std::string&) {});
  std::atomic<bool> stop{false};
  runtime.run(stop);
  const std::string r = runtime.report_json();
  std::printf("lockstep, 20 s of %s: wall %.3f s, real-time factor %.1f (target >= 10 on one core)\n",
              cfg.scenario_path.c_str(), json_number(r, "\"wall_time_s\""), json_number(r, "\"real_time_factor\""));
  for (const char* arm : {"operator_left", "operator_right", "avatar_left", "avatar_right"}) {
    const std::string a = std::string("\"") + arm + R"("\s*:\s*\{[^}]*?"compute_ns"\s*:\s*\{[^}]*?)";
    const double med = json_number(r, a + "\"median\"") / 1e3;
    const double p99 = json_number(r, a + "\"p99\"") / 1e3;
    const double p999 = json_number(r, a + "\"p999\"") / 1e3;
    const double max = json_number(r, a + "\"max\"") / 1e3;
    std::printf("%-15s cycle compute: median %.1f us  p99 %.1f  p99.9 %.1f  max %.1f  (median %.1fx baseline)\n", arm,
                med, p99, p999, max, med / b.median);
  }
  std::printf("report: %s\n", r.c_str());
  return 0;
}
