// telemandctl dump [--timeout S]: asks the daemon's flight recorder to write its window now
// (request type 7, docs/recording.md "Flight recorder"). The daemon announces the file in the
// events ring (event 60 flight_record, text "<file name> (<triggers>)", or 61
// flight_record_failed); a daemon whose recorder is off answers in the replies ring
// ("dump from pid <ours>: ...", request_rejected). This command prints the file's path and exits
// 0, or exits 5 when refused, 1 when the write failed or nothing came within --timeout.
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "common.hpp"
#include "format.hpp"
#include "telemand/shm/events.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

int cmd_dump(const Options& opt) {
  ArgCursor args("dump", opt.args);
  double timeout_s = 60.0;
  while (!args.done()) {
    if (auto v = args.option("--timeout")) {
      timeout_s = parse_seconds("dump", "--timeout", *v);
    } else {
      args.unexpected();
    }
  }
  const Attached a = attach_daemon(opt.instance, true);
  const auto dir = a.segment.directory();
  const auto* events = find_entry(dir, shm::kEventsRing);
  const auto* replies = find_entry(dir, shm::kRepliesRing);
  if (events == nullptr || !carries<shm::Event>(*events) || replies == nullptr || !carries<shm::Event>(*replies)) {
    throw CtlError(kExitIncompatible, "dump: instance '" + a.instance +
                                          "' has no events or replies ring this telemandctl can read; use the "
                                          "telemandctl of that telemand build");
  }
  // Both readers start at the next record: only answers to this request count.
  shm::RingReader<shm::Event> event_r(a.segment.ring(shm::kEventsRing));
  shm::RingReader<shm::Event> reply_r(a.segment.ring(shm::kRepliesRing));

  const auto pid = static_cast<std::uint32_t>(::getpid());
  shm::Request req{};
  req.type = static_cast<std::uint32_t>(shm::RequestType::kDump);
  req.arm = 0xFFFFFFFFu;
  req.sender_pid = pid;
  req.id = (std::uint64_t{pid} << 32) | 1u;
  req.stamp_ns = monotonic_ns();
  send_request(a, req, "dump");
  install_stop_signals();

  const std::string ours = "dump from pid " + std::to_string(pid);
  const std::uint64_t end_ns = req.stamp_ns + static_cast<std::uint64_t>(timeout_s * 1e9);
  for (;;) {
    shm::Event e{};
    while (reply_r.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
      const std::string text = bounded_string(e.text, sizeof e.text);
      if (text.rfind(ours, 0) != 0 && text.find("from pid " + std::to_string(pid)) == std::string::npos) continue;
      std::fprintf(stderr, "telemandctl: dump: refused by the daemon: %s\n", text.c_str());
      return kExitRejected;
    }
    while (event_r.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
      if (e.code != shm::kEventFlightRecord && e.code != shm::kEventFlightRecordFailed) continue;
      const std::string text = bounded_string(e.text, sizeof e.text);
      // "<name> (<trigger>+...)": the file of this dump names "dump" among its triggers (a dump
      // within 1 s of another trigger is merged into that trigger's file).
      const std::size_t paren = text.rfind(" (");
      const std::string triggers = paren == std::string::npos ? text : text.substr(paren);
      if (triggers.find("dump") == std::string::npos) continue;
      if (e.code == shm::kEventFlightRecordFailed) {
        std::fprintf(stderr, "telemandctl: dump: the flight recorder failed: %s\n", text.c_str());
        return kExitFailure;
      }
      write_stdout(text.substr(0, paren) + "\n", "dump");
      return kExitOk;
    }
    if (stop_requested()) {
      std::fprintf(stderr, "telemandctl: dump: interrupted\n");
      return kExitFailure;
    }
    if (daemon_gone(liveness(a))) {
      throw CtlError(kExitNoDaemon, strf("dump: daemon pid %d of instance '%s' went away", a.segment.header().owner_pid,
                                         a.instance.c_str()));
    }
    if (monotonic_ns() >= end_ns) {
      throw CtlError(kExitFailure,
                     strf("dump: no flight record within %g s (--timeout); see telemandctl events", timeout_s));
    }
    const timespec ts{0, 5'000'000};
    nanosleep(&ts, nullptr);
  }
}

}  // namespace telemandctl
