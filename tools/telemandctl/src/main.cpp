// telemandctl: inspects a running telemand through its shared-memory segment (read-only).
// Commands and exit codes: docs/telemandctl.md.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "common.hpp"
#include "serve.hpp"
#include "telemand/shm/segment.hpp"

namespace {

constexpr const char* kUsage =
    "usage: telemandctl [--instance NAME] [--json] <command> [options]\n"
    "\n"
    "Attaches read-only to the shared memory of the telemand instance NAME (default \"default\",\n"
    "segment /dev/shm/telemand.NAME).\n"
    "\n"
    "commands:\n"
    "  status                      daemon and per-arm thread status (--json: one JSON object)\n"
    "  top [--duration S] [--once] [--terms]\n"
    "                              live per-arm view at 5 Hz; 'q' or Ctrl-C quits, 't' toggles the\n"
    "                              per-joint torque-term table (--terms: shown from the start)\n"
    "                              (--json: one JSON object per frame and line)\n"
    "  record --out FILE.csv|FILE.mcap [--format csv|mcap] [--duration S] [--rings R1,R2,...]\n"
    "         [--strict] [--poll-ms N] [--encoding cdr|json] [--compression zstd|none]\n"
    "                              every record of the rings to CSV (default: all sample.* rings)\n"
    "                              or to MCAP (default: every ring; docs/recording.md);\n"
    "                              --out - writes to stdout; without --duration until Ctrl-C\n"
    "  events [--follow]           the event ring from the oldest record (--json: JSON lines)\n"
    "  rings                       the segment's ring directory (--json: one JSON object)\n"
    "  ack <arm|all>               acknowledge a safety stop (request to the daemon)\n"
    "  mode <name>                 switch the control mode (request to the daemon)\n"
    "  reload                      reload the configuration (request to the daemon)\n"
    "                              requests are only enqueued; the outcome shows in 'events'\n"
    "  recover <arm|all> [--timeout S]\n"
    "                              recover the arm's latched device faults (the backend's recover,\n"
    "                              then ack) and wait until it tracks again (default 15 s); prints\n"
    "                              the daemon's answer and the time from the request to tracking\n"
    "  calibrate ft <arm> [--timeout S]\n"
    "                              calibrate the arm's wrist F/T sensor and wait for the result\n"
    "                              (default 120 s); prints the daemon's calibration events\n"
    "  dump [--timeout S]          the daemon's flight recorder writes its window to an MCAP file\n"
    "                              now; prints the file's name (in flight_recorder.directory) once\n"
    "                              the daemon announces it (default wait 60 s)\n"
    "  plot FILE.csv|FILE.mcap --out FILE.png [--columns C1,...] [--rings R1,...] [--x COLUMN]\n"
    "       [--title T] [--size WxH] [--max-points N]\n"
    "                              time series of a recorded CSV drawn with gnuplot (no daemon needed)\n"
    "  metrics FILE.csv [--max-shift-ms N]\n"
    "                              evaluation metrics of recorded arm samples: temporal-shift latency,\n"
    "                              2-30 Hz force oscillation (docs/metrics.md; no daemon needed)\n"
    "  serve [--port N] [--bind ADDR] [--encoding cdr|json] [--queue-kib N] [--queue-messages N]\n"
    "        [--poll-ms N]\n"
    "                              the rings live over the Foxglove WebSocket protocol (read-only;\n"
    "                              default 127.0.0.1:8765; docs/telemandctl.md \"serve\")\n"
    "  help                        this text\n"
    "\n"
    "exit codes: 0 ok, 1 failure (I/O, permission, record --strict lost records, no gnuplot,\n"
    "            calibrate timeout), 2 usage, 3 no daemon or stale segment, 4 incompatible segment\n"
    "            (version/fingerprint), 5 request refused by the daemon (calibrate, recover, dump)\n";

telemandctl::Options parse_global(int argc, char** argv) {
  using telemandctl::CtlError;
  telemandctl::Options opt;
  // Global options are accepted before and after the command word.
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--instance" || a == "-i") {
      if (i + 1 >= argc) throw CtlError(telemandctl::kExitUsage, "option " + a + " needs a value");
      opt.instance = argv[++i];
    } else if (a.rfind("--instance=", 0) == 0) {
      opt.instance = a.substr(11);
    } else if (a == "--json") {
      opt.json = true;
    } else if (opt.command.empty() && (a == "-h" || a == "--help")) {
      opt.command = "help";
    } else if (opt.command.empty()) {
      if (!a.empty() && a[0] == '-') throw CtlError(telemandctl::kExitUsage, "unknown option '" + a + "'");
      opt.command = a;
    } else {
      opt.args.push_back(a);
    }
  }
  return opt;
}

int run(int argc, char** argv) {
  using namespace telemandctl;
  const Options opt = parse_global(argc, argv);
  if (opt.command.empty()) {
    std::fputs(kUsage, stderr);
    return kExitUsage;
  }
  if (opt.command == "help") {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  if (opt.command == "status") return cmd_status(opt);
  if (opt.command == "top") return cmd_top(opt);
  if (opt.command == "record") return cmd_record(opt);
  if (opt.command == "events") return cmd_events(opt);
  if (opt.command == "rings") return cmd_rings(opt);
  if (opt.command == "ack" || opt.command == "mode" || opt.command == "reload") return cmd_request(opt);
  if (opt.command == "calibrate") return cmd_calibrate(opt);
  if (opt.command == "recover") return cmd_recover(opt);
  if (opt.command == "plot") return cmd_plot(opt);
  if (opt.command == "dump") return cmd_dump(opt);
  if (opt.command == "metrics") return cmd_metrics(opt);
  if (opt.command == "serve") return cmd_serve(opt);
  throw CtlError(kExitUsage, "unknown command '" + opt.command + "' (telemandctl help lists the commands)");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const int code = run(argc, argv);
    // A command that wrote without checking (or whose last buffered write failed) must not
    // report success for output that never arrived.
    if (!telemandctl::stdout_ok()) {
      std::fprintf(stderr, "telemandctl: cannot write to standard output: %s\n", std::strerror(errno));
      return code == telemandctl::kExitOk ? telemandctl::kExitFailure : code;
    }
    return code;
  } catch (const telemandctl::CtlError& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "telemandctl: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "telemandctl: %s\n", e.what());
    return telemandctl::kExitFailure;
  }
}
