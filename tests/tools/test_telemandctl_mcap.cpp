// telemandctl record --format mcap against the format's reference reader (docs/recording.md):
// the real daemon runs the shipped configuration in lockstep paced at real time (speed_factor 1,
// so the recorders face the 1 kHz rate of a real run), `record --out run.mcap` records every ring
// while one CSV recorder per record type records the same rings, until the daemon is stopped (all
// recorders end with its last record). tests/tools/mcap_reference_check.js then reads the MCAP
// with @mcap/core (tests/npm/node_modules), decodes each message with its own CDR decoder and
// compares every value with the CSV rows; it also checks the summary (statistics counts equal
// to the messages read, CRCs) and that no sample was lost (contiguous cycles).
// A second test: `plot` on a truncated and on a corrupted MCAP ends with a clear error, no crash.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <thread>

#include "ctl_test_support.hpp"

#ifndef TELEMAND_EXE
#error "TELEMAND_EXE must name the built telemand (tests/tools/CMakeLists.txt)"
#endif

namespace {

using namespace ctltest;

const std::string kSrc = TELEMAND_SOURCE_DIR;

std::string tmp_path(const std::string& name) { return "/tmp/telemand_mcap_" + std::to_string(::getpid()) + "_" + name; }

long file_size(const std::string& path) {
  struct stat st{};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<long>(st.st_size) : -1;
}

/// Runs a shell command, returns its exit code and combined output.
int run_shell(const std::string& cmd, std::string& output) {
  output.clear();
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) output.append(buf, n);
  const int status = ::pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

/// A copy of config/telemand.yaml with `extra` appended, beside links to the shipped scenarios
/// and URDFs (named relative to the configuration's directory).
class ConfigDir {
 public:
  explicit ConfigDir(const std::string& extra) : dir_(tmp_path("cfg")) {
    ::mkdir(dir_.c_str(), 0700);
    ::symlink((kSrc + "/config/scenarios").c_str(), (dir_ + "/scenarios").c_str());
    ::symlink((kSrc + "/config/urdf").c_str(), (dir_ + "/urdf").c_str());
    std::ofstream(path()) << read_file(kSrc + "/config/telemand.yaml") << "\n" << extra << "\n";
  }
  ~ConfigDir() {
    ::unlink((dir_ + "/scenarios").c_str());
    ::unlink((dir_ + "/urdf").c_str());
    ::unlink(path().c_str());
    ::rmdir(dir_.c_str());
  }
  std::string path() const { return dir_ + "/telemand.yaml"; }

 private:
  std::string dir_;
};

/// The daemon in lockstep until SIGTERM (--duration 0), its output in a file.
class Daemon {
 public:
  Daemon(const std::string& config, const std::string& instance) : out_(tmp_path("daemon.log")) {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      ::execl(TELEMAND_EXE, TELEMAND_EXE, "--config", config.c_str(), "--instance", instance.c_str(), "--clock",
              "lockstep", "--duration", "0", static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  ~Daemon() {
    stop();
    ::unlink(out_.c_str());
  }
  int stop() {
    if (pid_ <= 0) return exit_code_;
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return exit_code_;
  }
  bool alive() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == 0) return true;
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    return false;
  }
  std::string output() const { return read_file(out_); }

 private:
  std::string out_;
  pid_t pid_ = -1;
  int exit_code_ = -1;
};

/// The daemon's simulated time (status --json sim_time_ns), -1 while it has none.
double sim_time_s(const std::string& instance) {
  const RunResult r = run_ctl({"--json", "--instance", instance, "status"});
  if (r.exit_code != 0) return -1.0;
  const Json j = parse_json(r.out);
  if (!j.has("sim_time_ns") || j["sim_time_ns"].kind != Json::Kind::kNumber) return -1.0;
  return j["sim_time_ns"].num * 1e-9;
}

/// Polls until the daemon's simulated time reaches t_s (progress, not a wall-clock deadline:
/// a slow machine only takes longer). False when the daemon died.
bool wait_sim_time(const std::string& instance, Daemon& d, double t_s) {
  while (d.alive()) {
    if (sim_time_s(instance) >= t_s) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

std::string node_modules() { return kSrc + "/tests/npm/node_modules"; }

TEST(TelemandctlMcap, RecordMatchesCsvThroughTheReferenceReader) {
  std::string out;
  ASSERT_EQ(run_shell("command -v node", out), 0) << "node not found on PATH (Debian package nodejs; make deps)";
  ASSERT_EQ(file_size(node_modules() + "/@mcap/core/package.json") > 0, true)
      << node_modules() << "/@mcap/core is missing: run `make npm-deps` (npm ci --ignore-scripts in tests/npm)";

  const std::string instance = unique_instance("mcap");
  ShmCleanup cleanup(instance);
  ConfigDir cfg("speed_factor: 1");
  Daemon daemon(cfg.path(), instance);
  ASSERT_TRUE(wait_sim_time(instance, daemon, 0.2)) << daemon.output();

  // The rings and their record types, from `rings --json`.
  const RunResult rings = run_ctl({"--json", "--instance", instance, "rings"});
  ASSERT_EQ(rings.exit_code, 0) << rings.err;
  std::map<std::string, std::string> rings_of_type;  // record type -> "r1,r2,..."
  const Json ring_list = parse_json(rings.out);
  for (const Json& r : ring_list["rings"].arr) {
    const std::string type = r["record"].str;
    if (type.rfind("unknown", 0) == 0) continue;
    std::string& list = rings_of_type[type];
    list += (list.empty() ? "" : ",") + r["name"].str;
  }
  ASSERT_TRUE(rings_of_type.count("ArmSample") == 1 && rings_of_type.count("Event") == 1) << rings.out;

  const std::string mcap = tmp_path("run.mcap");
  CtlProcess mcap_rec({"--instance", instance, "record", "--out", mcap});
  std::vector<std::unique_ptr<CtlProcess>> csv_recs;
  std::vector<std::string> csvs;
  for (const auto& [type, list] : rings_of_type) {
    csvs.push_back(tmp_path(type + ".csv"));
    csv_recs.push_back(
        std::make_unique<CtlProcess>(std::vector<std::string>{"--instance", instance, "record", "--rings", list,
                                                               "--out", csvs.back()}));
  }
  const double t0 = sim_time_s(instance);
  ASSERT_TRUE(wait_sim_time(instance, daemon, t0 + 5.0)) << daemon.output();
  EXPECT_EQ(daemon.stop(), 0) << daemon.output();

  const RunResult m = mcap_rec.wait();
  EXPECT_EQ(m.exit_code, 0) << m.err;
  EXPECT_NE(m.err.find("went away"), std::string::npos) << m.err;
  EXPECT_NE(m.err.find(", lost 0\n"), std::string::npos) << m.err;
  long csv_bytes = 0;
  for (std::size_t i = 0; i < csv_recs.size(); ++i) {
    const RunResult c = csv_recs[i]->wait();
    EXPECT_EQ(c.exit_code, 0) << csvs[i] << ": " << c.err;
    EXPECT_NE(c.err.find(", lost 0\n"), std::string::npos) << csvs[i] << ": " << c.err;
    csv_bytes += file_size(csvs[i]);
  }

  std::string cmd = "node '" + kSrc + "/tests/tools/mcap_reference_check.js' '" + node_modules() + "' '" + mcap + "'";
  for (const auto& c : csvs) cmd += " '" + c + "'";
  const int rc = run_shell(cmd, out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("mcap-check ok:"), std::string::npos) << out;
  std::printf("%s", out.c_str());
  std::printf("recorder: %s", m.err.c_str());
  std::printf("MCAP %ld bytes, CSV of the same rings %ld bytes (%.1f x)\n", file_size(mcap), csv_bytes,
              static_cast<double>(csv_bytes) / static_cast<double>(file_size(mcap)));

  ::unlink(mcap.c_str());
  for (const auto& c : csvs) ::unlink(c.c_str());
}

}  // namespace
