// telemand: the real-time bimanual force-feedback telemanipulation daemon.
// Exit codes: 0 ok, 1 runtime fault, 2 bad arguments or configuration.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"
#include "telemand/plugins/loader.hpp"
#include "telemand/rt/scenario.hpp"
#include "telemand/shm/segment.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

constexpr const char* kUsage =
    "usage: telemand --config FILE [--clock realtime|lockstep] [--duration S] [--scenario FILE]\n"
    "                [--instance NAME] [--role both|operator|avatar] [--report FILE.json] [--check-config]\n"
    "  --config FILE      configuration (YAML, see docs/config.md)\n"
    "  --clock MODE       realtime (default; 1 kHz threads) or lockstep (simulation, deterministic)\n"
    "  --duration S       stop after S seconds of run time (default: config duration_s; 0 = until a signal)\n"
    "  --scenario FILE    scenario for the virtual operator (overrides the config's `scenario`)\n"
    "  --instance NAME    shared-memory instance name (default: config `instance`, else \"default\")\n"
    "  --role ROLE        both (default), operator or avatar\n"
    "  --report FILE      write the run report as JSON when the run ends\n"
    "  --check-config     validate the configuration, models, scenario and plugin, then exit 0 or 2\n"
    "exit codes: 0 ok, 1 runtime fault, 2 bad arguments or configuration\n";

[[noreturn]] void usage_error(const std::string& msg) {
  std::fprintf(stderr, "telemand: %s\n%s", msg.c_str(), kUsage);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace telemand;
  std::string config_path, report_path;
  daemon::Overrides ov;
  bool check_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](const char* what) -> std::string {
      if (i + 1 >= argc) usage_error(a + " needs " + what);
      return argv[++i];
    };
    if (a == "--config") {
      config_path = next("a file");
    } else if (a == "--clock") {
      const std::string c = next("realtime or lockstep");
      if (c == "realtime") {
        ov.clock = daemon::ClockMode::kRealtime;
      } else if (c == "lockstep") {
        ov.clock = daemon::ClockMode::kLockstep;
      } else {
        usage_error("--clock: expected realtime or lockstep, found \"" + c + "\"");
      }
    } else if (a == "--duration") {
      const std::string d = next("seconds");
      char* end = nullptr;
      const double v = std::strtod(d.c_str(), &end);
      if (d.empty() || *end != '\0' || !(v >= 0.0) || v > 1e7) usage_error("--duration: expected seconds >= 0, found \"" + d + "\"");
      ov.duration_s = v;
    } else if (a == "--scenario") {
      ov.scenario_path = next("a file");
    } else if (a == "--instance") {
      ov.instance = next("a name");
    } else if (a == "--role") {
      const std::string r = next("both, operator or avatar");
      if (r == "both") {
        ov.role = daemon::Role::kBoth;
      } else if (r == "operator") {
        ov.role = daemon::Role::kOperator;
      } else if (r == "avatar") {
        ov.role = daemon::Role::kAvatar;
      } else {
        usage_error("--role: expected both, operator or avatar, found \"" + r + "\"");
      }
    } else if (a == "--report") {
      report_path = next("a file");
    } else if (a == "--check-config") {
      check_only = true;
    } else if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else {
      usage_error("unknown argument \"" + a + "\"");
    }
  }
  if (config_path.empty()) usage_error("--config FILE is required");

  daemon::DaemonConfig cfg;
  try {
    cfg = daemon::load_config(config_path, ov);
    if (check_only) {
      daemon::check_config(cfg);
      std::printf("telemand: configuration %s is valid\n", cfg.file.c_str());
      return 0;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemand: configuration error: %s\n", e.what());
    return 2;
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::unique_ptr<daemon::Runtime> runtime;
  try {
    runtime = std::make_unique<daemon::Runtime>(cfg);
  } catch (const shm::ShmError& e) {
    std::fprintf(stderr, "telemand: %s\n", e.what());
    return e.code() == shm::ShmError::Code::kBusy ? 2 : 1;
  } catch (const daemon::ConfigError& e) {
    std::fprintf(stderr, "telemand: configuration error: %s\n", e.what());
    return 2;
  } catch (const rt::ModelError& e) {
    std::fprintf(stderr, "telemand: model error: %s\n", e.what());
    return 2;
  } catch (const rt::ScenarioError& e) {
    std::fprintf(stderr, "telemand: %s\n", e.what());
    return 2;
  } catch (const plugins::PluginError& e) {
    std::fprintf(stderr, "telemand: plugin error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemand: cannot start: %s\n", e.what());
    return 1;
  }

  std::fprintf(stderr,
               "telemand: running instance '%s' (clock %s, role %s, config %s)\n"
               "telemand: attach the inspector with:  telemandctl --instance %s status   (or: top, record, events)\n"
               "telemand: stop with Ctrl-C (SIGINT) or SIGTERM\n",
               cfg.instance.c_str(), daemon::clock_name(cfg.clock), daemon::role_name(cfg.role), cfg.file.c_str(),
               cfg.instance.c_str());
  int code = 1;
  try {
    code = runtime->run(g_stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemand: runtime fault: %s\n", e.what());
    code = 1;
  }
  std::fprintf(stderr, "telemand: stopped after %.3f s (exit code %d)\n", runtime->elapsed_s(), code);
  if (!report_path.empty()) {
    std::ofstream out(report_path);
    out << runtime->report_json() << "\n";
    if (!out) {
      std::fprintf(stderr, "telemand: cannot write report %s\n", report_path.c_str());
      if (code == 0) code = 1;
    }
  }
  return code;
}
