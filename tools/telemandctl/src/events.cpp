// telemandctl events: the event ring from its oldest record; --follow keeps printing.
#include <cstdio>
#include <string>

#include "common.hpp"
#include "fields.hpp"
#include "format.hpp"
#include "json.hpp"
#include "visitors.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

constexpr double kFollowPollS = 0.02;

std::string format_event(const shm::Event& e, bool json) {
  std::string out;
  if (json) {
    JsonWriter w(out);
    w.begin_object();
    JsonVisitor v{w};
    fields::visit(e, v);
    w.end_object();
  } else {
    out = strf("%14.6f  %-15s %-8s %-3u %-16s", static_cast<double>(e.stamp_ns) * 1e-9, arm_label(e.arm).c_str(),
               severity_label(e.severity).c_str(), e.code, event_code_label(e.code).c_str());
    if (e.from_state != e.to_state) {
      out += strf(" %s -> %s", state_label(e.from_state).c_str(), state_label(e.to_state).c_str());
    }
    const std::string text = bounded_string(e.text, sizeof e.text);
    if (!text.empty()) out += "  " + text;
  }
  out += '\n';
  return out;
}

}  // namespace

int cmd_events(const Options& opt) {
  bool follow = false;
  ArgCursor args("events", opt.args);
  while (!args.done()) {
    if (args.flag("--follow") || args.flag("-f")) {
      follow = true;
    } else {
      args.unexpected();
    }
  }
  // A dead daemon's events are still worth reading (post mortem): print them, then report.
  const Attached a = attach_daemon(opt.instance, false);
  const auto dir = a.segment.directory();
  const auto* entry = find_entry(dir, "events");
  if (entry == nullptr) throw CtlError(kExitFailure, "events: instance '" + a.instance + "' has no events ring");
  if (!carries<shm::Event>(*entry)) {
    throw CtlError(kExitIncompatible,
                   "events: the events ring carries a record type this telemandctl does not know; use the "
                   "telemandctl of that telemand build");
  }
  shm::RingReader<shm::Event> reader(a.segment.ring("events"), true);
  install_stop_signals();

  std::uint64_t reported_lost = 0;
  auto drain = [&] {
    shm::Event e{};
    std::string out;
    while (reader.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) out += format_event(e, opt.json);
    if (reader.lost() != reported_lost) {
      std::fflush(stdout);
      std::fprintf(stderr, "telemandctl: events: %llu events were overwritten before they could be read\n",
                   static_cast<unsigned long long>(reader.lost() - reported_lost));
      reported_lost = reader.lost();
    }
    write_stdout(out, follow ? "events --follow" : "events");
  };

  drain();
  if (!a.segment.owner_alive()) throw CtlError(kExitNoDaemon, stale_message(a));
  if (!follow) return kExitOk;

  while (!stop_requested()) {
    sleep_s(kFollowPollS);
    drain();
    if (daemon_gone(liveness(a))) {
      drain();
      std::fprintf(stderr, "telemandctl: events: daemon pid %d of instance '%s' went away\n",
                   a.segment.header().owner_pid, a.instance.c_str());
      return kExitOk;
    }
  }
  return kExitOk;
}

}  // namespace telemandctl
