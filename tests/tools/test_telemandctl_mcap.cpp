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
  ASSERT_TRUE(wait_sim_time(instance, daemon, t0 + 3.0)) << daemon.output();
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

  // The checker fails on a difference: the same files, one ArmSample stamp_ns of the last CSV row
  // changed by one in its last digit.
  std::string tampered_cmd = "node '" + kSrc + "/tests/tools/mcap_reference_check.js' '" + node_modules() + "' '" + mcap + "'";
  const std::string tampered = tmp_path("tampered.csv");
  for (const auto& c : csvs) {
    if (c.find("ArmSample") == std::string::npos) {
      tampered_cmd += " '" + c + "'";
      continue;
    }
    std::string text = read_file(c);
    const std::size_t last = text.rfind('\n', text.size() - 2) + 1;  // start of the last row
    const std::size_t stamp_end = text.find(',', text.find(',', last) + 1);  // after ring, stamp_ns
    char& digit = text[stamp_end - 1];
    digit = digit == '9' ? '0' : static_cast<char>(digit + 1);
    std::ofstream(tampered) << text;
    tampered_cmd += " '" + tampered + "'";
  }
  EXPECT_EQ(run_shell(tampered_cmd, out), 1) << out;
  EXPECT_NE(out.find("column stamp_ns: message "), std::string::npos) << out;

  ::unlink(tampered.c_str());
  ::unlink(mcap.c_str());
  for (const auto& c : csvs) ::unlink(c.c_str());
}

/// Records a short fast lockstep run (speed_factor 0) to an MCAP file; returns its path.
std::string record_short_run(const std::string& tag, const std::vector<std::string>& extra = {}) {
  const std::string instance = unique_instance(tag);
  ShmCleanup cleanup(instance);
  ConfigDir cfg("speed_factor: 0");
  Daemon daemon(cfg.path(), instance);
  EXPECT_TRUE(wait_sim_time(instance, daemon, 0.2)) << daemon.output();
  const std::string mcap = tmp_path(tag + ".mcap");
  std::vector<std::string> args = {"--instance", instance, "record", "--out", mcap};
  args.insert(args.end(), extra.begin(), extra.end());
  CtlProcess rec(args);
  const double t0 = sim_time_s(instance);
  EXPECT_TRUE(wait_sim_time(instance, daemon, t0 + 2.0)) << daemon.output();
  daemon.stop();
  const RunResult r = rec.wait();
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return mcap;
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// --compression none: uncompressed chunks, read back by the reference reader (every check of
// mcap_reference_check.js but the CSV comparison).
TEST(TelemandctlMcap, UncompressedChunksPassTheReferenceReader) {
  std::string out;
  ASSERT_EQ(run_shell("command -v node", out), 0) << "node not found on PATH (Debian package nodejs; make deps)";
  const std::string mcap = record_short_run("none", {"--compression", "none"});
  const int rc = run_shell("node '" + kSrc + "/tests/tools/mcap_reference_check.js' '" + node_modules() + "' '" +
                               mcap + "' -",
                           out);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(" none chunks ("), std::string::npos) << out;
  std::printf("%s", out.c_str());
  ::unlink(mcap.c_str());
}

// plot reads the MCAP back (its own reader): the default choice is every q_rad_* field of the
// sample channels that is not all zero; named fields work across channels.
TEST(TelemandctlMcap, PlotReadsTheRecording) {
  std::string out;
  if (run_shell("command -v gnuplot", out) != 0) GTEST_SKIP() << "gnuplot not installed (gnuplot-nox)";
  const std::string mcap = record_short_run("plot");
  const std::string png = tmp_path("plot.png");
  const RunResult r = run_ctl({"plot", mcap, "--out", png, "--columns", "beta,F_hand_fz", "--rings",
                               "sample.avatar_left,fb.left"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // beta and F_hand_fz of sample.avatar_left, F_hand_fz of fb.left (AvatarFeedback has no beta).
  EXPECT_NE(r.err.find("plotted 3 series"), std::string::npos) << r.err;
  EXPECT_GT(file_size(png), 1000);
  const RunResult bad = run_ctl({"plot", mcap, "--out", png, "--columns", "no_such_field"});
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("column 'no_such_field' is not a field of any channel"), std::string::npos) << bad.err;
  ::unlink(png.c_str());
  ::unlink(mcap.c_str());
}

// Malformed MCAP input to plot: a clear error naming the offset, exit 2, never a crash. The
// offsets are worked out from the file layout (docs/recording.md): magic 8 bytes, the Header
// record 9 + 4 + 0 (profile "") + 4 + 14 ("telemand 0.1.0") = 31 bytes, so the first Chunk
// record starts at offset 39; its content starts with 8 + 8 + 8 + 4 + (4 + 4 "zstd") + 8 = 44
// bytes of fields before the compressed records.
TEST(TelemandctlMcap, PlotRefusesTruncatedAndCorruptFiles) {
  const std::string mcap = record_short_run("bad");
  const std::string good = read_file(mcap);
  ASSERT_GT(good.size(), 10000u);
  ASSERT_EQ(good.substr(39, 1), std::string(1, '\x06')) << "the first Chunk is not at offset 39";
  const std::string path = tmp_path("bad.mcap"), png = tmp_path("bad.png");
  struct Case {
    const char* what;
    std::string bytes;
    std::string message;
  };
  std::string corrupt = good;
  corrupt[39 + 9 + 44 + 100] = static_cast<char>(corrupt[39 + 9 + 44 + 100] ^ 0x5A);
  std::string huge = good;
  huge[39 + 8] = '\x7f';  // the chunk's length: top byte 0x7f
  const std::vector<Case> cases = {
      {"truncated in the first chunk", good.substr(0, 39 + 9 + 500),
       "offset 39: record opcode 0x06 claims"},
      {"only the magic", good.substr(0, 8), "offset 8: the file ends without a DataEnd record"},
      {"not an MCAP file", "ring,stamp_ns\n", "offset 0: not an MCAP file"},
      {"corrupt chunk data", corrupt, "offset 39: "},
      {"impossible record length", huge, "offset 39: record opcode 0x06 claims"},
  };
  for (const Case& c : cases) {
    write_bytes(path, c.bytes);
    const RunResult r = run_ctl({"plot", path, "--out", png});
    EXPECT_EQ(r.exit_code, 2) << c.what << ": " << r.err;
    EXPECT_NE(r.err.find("telemandctl: plot: " + path + ": " + c.message), std::string::npos) << c.what << ": " << r.err;
  }
  // The corrupt chunk: zstd refuses it or its CRC32 does not match; either names the chunk.
  write_bytes(path, corrupt);
  const RunResult r = run_ctl({"plot", path, "--out", png});
  EXPECT_TRUE(r.err.find("chunk") != std::string::npos) << r.err;
  ::unlink(path.c_str());
  ::unlink(png.c_str());
  ::unlink(mcap.c_str());
}

}  // namespace
