// Is `telemandctl record` lossless at full rate for at least 10 minutes? Runs the real daemon in
// lockstep (as fast as the CPU allows: several times real time, so the recorder has to keep up
// with a multiple of the 4 x 1 kHz it faces in a real-time run) for --sim-s simulated seconds
// (default 600), records every sample ring to a CSV for the whole run, then checks the file
// itself: per ring, the cycle column must count up by exactly one from the first row to the last
// (an independent check of the recorder's own "lost" count). Prints the figures, exits 0 when
// lost = 0, no gap, and every ring holds >= --sim-s seconds minus the start-up of the recorder.
//
//   build/tests/bench/bench_record [--sim-s S] [--out FILE.csv] [--keep]
//
// The CSV (about 1.9 kB per row, 4000 rows per simulated second: ~4.5 GB for 600 s) goes to a
// temporary file in /tmp, removed afterwards unless --keep.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

const std::string kTelemand = std::string(TELEMAND_BINARY_DIR) + "/daemon/telemand";
const std::string kCtl = std::string(TELEMAND_BINARY_DIR) + "/tools/telemandctl/telemandctl";
const std::string kConfig = std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml";

pid_t spawn(const std::vector<std::string>& args, const std::string& out, const std::string& err) {
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int in = ::open("/dev/null", O_RDONLY);
    ::dup2(in, 0);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_for(pid_t pid, rusage* usage) {
  int status = 0;
  while (::wait4(pid, &status, 0, usage) < 0) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double seconds(const timeval& tv) {
  return static_cast<double>(tv.tv_sec) + 1e-6 * static_cast<double>(tv.tv_usec);
}

}  // namespace

int main(int argc, char** argv) {
  double sim_s = 600.0;
  std::string out;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sim-s" && i + 1 < argc) {
      sim_s = std::atof(argv[++i]);
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (a == "--keep") {
      keep = true;
    } else {
      std::fprintf(stderr, "usage: bench_record [--sim-s S] [--out FILE.csv] [--keep]\n");
      return 2;
    }
  }
  const std::string tag = std::to_string(::getpid());
  const std::string instance = "bench_record_" + tag;
  if (out.empty()) out = "/tmp/bench_record_" + tag + ".csv";
  const std::string dlog = "/tmp/bench_record_" + tag + ".daemon.log";
  const std::string rlog = "/tmp/bench_record_" + tag + ".record.log";

  std::printf(
      "bench_record: telemand lockstep run of %.0f simulated s, telemandctl record of every sample ring to %s\n", sim_s,
      out.c_str());
  std::fflush(stdout);
  const auto t0 = std::chrono::steady_clock::now();
  char dur[32];
  std::snprintf(dur, sizeof dur, "%g", sim_s);
  const pid_t daemon =
      spawn({kTelemand, "--config", kConfig, "--clock", "lockstep", "--duration", dur, "--instance", instance},
            "/dev/null", dlog);
  // The recorder attaches as soon as the segment is readable (the first simulated milliseconds
  // pass before that; they are not part of the recording).
  bool up = false;
  for (int i = 0; i < 3000 && !up; ++i) {
    const std::string probe = kCtl + " --instance " + instance + " rings > /dev/null 2>&1";
    up = std::system(probe.c_str()) == 0;
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!up) {
    std::fprintf(stderr, "bench_record: the daemon did not come up:\n%s\n", slurp(dlog).c_str());
    ::kill(daemon, SIGKILL);
    return 1;
  }
  const auto t_rec = std::chrono::steady_clock::now();
  const pid_t rec = spawn({kCtl, "--instance", instance, "record", "--out", out}, "/dev/null", rlog);
  rusage ru_rec{}, ru_daemon{};
  const int rec_code = wait_for(rec, &ru_rec);
  const auto t_end = std::chrono::steady_clock::now();
  const int daemon_code = wait_for(daemon, &ru_daemon);
  const double wall_s = std::chrono::duration<double>(t_end - t_rec).count();
  const std::string summary = slurp(rlog);
  std::printf("daemon exit %d, recorder exit %d after %.1f s wall (%.1f s since start)\n", daemon_code, rec_code,
              wall_s, std::chrono::duration<double>(t_end - t0).count());
  std::printf("recorder: %s", summary.c_str());
  std::printf("recorder CPU: %.1f s user + %.1f s system (%.0f %% of one core over the recording)\n",
              seconds(ru_rec.ru_utime), seconds(ru_rec.ru_stime),
              100.0 * (seconds(ru_rec.ru_utime) + seconds(ru_rec.ru_stime)) / wall_s);
  std::printf("daemon CPU: %.1f s user + %.1f s system\n", seconds(ru_daemon.ru_utime), seconds(ru_daemon.ru_stime));

  // Independent check of the file: contiguous cycles per ring.
  std::ifstream csv(out);
  std::string line;
  std::getline(csv, line);
  std::size_t cycle_col = 0, col = 0;
  for (std::size_t start = 0;; ++col) {
    const std::size_t comma = line.find(',', start);
    if (line.substr(start, comma - start) == "cycle") cycle_col = col;
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  struct Ring {
    std::uint64_t rows = 0, first = 0, last = 0, gaps = 0, missing = 0;
  };
  std::map<std::string, Ring> rings;
  std::uint64_t bytes = line.size() + 1;
  while (std::getline(csv, line)) {
    bytes += line.size() + 1;
    std::size_t p = line.find(',');
    const std::string ring = line.substr(0, p);
    for (std::size_t c = 1; c < cycle_col; ++c) p = line.find(',', p + 1);
    const std::uint64_t cycle = std::strtoull(line.c_str() + p + 1, nullptr, 10);
    Ring& r = rings[ring];
    if (r.rows == 0) {
      r.first = cycle;
    } else if (cycle != r.last + 1) {
      ++r.gaps;
      r.missing += cycle > r.last ? cycle - r.last - 1 : 0;
    }
    r.last = cycle;
    ++r.rows;
  }
  bool ok = rec_code == 0 && daemon_code == 0 && summary.find(", lost 0\n") != std::string::npos && rings.size() == 4;
  std::uint64_t rows = 0;
  for (const auto& [name, r] : rings) {
    rows += r.rows;
    const double rec_s = static_cast<double>(r.rows) * 1e-3;
    std::printf("  %-22s rows %9llu  cycles %llu..%llu  (%.1f s at 1 kHz)  gaps %llu (missing %llu)\n", name.c_str(),
                static_cast<unsigned long long>(r.rows), static_cast<unsigned long long>(r.first),
                static_cast<unsigned long long>(r.last), rec_s, static_cast<unsigned long long>(r.gaps),
                static_cast<unsigned long long>(r.missing));
    // The recording starts a little after the daemon; everything after that must be there.
    ok = ok && r.gaps == 0 && rec_s >= sim_s - 2.0;
  }
  std::printf("file: %llu rows, %.2f GB; %.0f rows/s of wall time = %.1f x the 4000 rows/s of a real-time run\n",
              static_cast<unsigned long long>(rows), static_cast<double>(bytes) * 1e-9,
              static_cast<double>(rows) / wall_s, static_cast<double>(rows) / wall_s / 4000.0);
  std::printf("bench_record: %s\n", ok ? "LOSSLESS (lost 0, no gap in any ring)" : "FAILED");
  if (!keep) ::unlink(out.c_str());
  ::unlink(dlog.c_str());
  ::unlink(rlog.c_str());
  return ok ? 0 : 1;
}
