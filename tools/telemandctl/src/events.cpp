// telemandctl events: the events and replies rings from their oldest records, merged by time;
// --follow keeps printing.
#include <algorithm>
#include <cstdio>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "fields.hpp"
#include "format.hpp"
#include "telemand/shm/json_writer.hpp"
#include "visitors.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

constexpr double kFollowPollS = 0.02;

std::string format_event(const shm::Event& e, const char* ring, bool json) {
  std::string out;
  if (json) {
    JsonWriter w(out);
    w.begin_object();
    w.field("ring", ring);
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

/// One Event ring (events, or the daemon's answers to requests in replies) from its oldest record.
struct EventSource {
  const char* name;
  shm::RingReader<shm::Event> reader;
  std::uint64_t reported_lost = 0;
  std::vector<shm::Event> batch;
};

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
  const auto* entry = find_entry(dir, shm::kEventsRing);
  if (entry == nullptr) throw CtlError(kExitFailure, "events: instance '" + a.instance + "' has no events ring");
  const auto* replies = find_entry(dir, shm::kRepliesRing);
  if (!carries<shm::Event>(*entry) || (replies != nullptr && !carries<shm::Event>(*replies))) {
    throw CtlError(kExitIncompatible, std::string("events: the ") +
                                          (carries<shm::Event>(*entry) ? shm::kRepliesRing : shm::kEventsRing) +
                                          " ring carries a record type this telemandctl does not know; use the "
                                          "telemandctl of that telemand build");
  }
  // Answers to requests have their own ring (a daemon before it had none): both, merged by time.
  std::vector<EventSource> sources;
  sources.push_back({shm::kEventsRing, shm::RingReader<shm::Event>(a.segment.ring(shm::kEventsRing), true), 0, {}});
  if (replies != nullptr) {
    sources.push_back({shm::kRepliesRing, shm::RingReader<shm::Event>(a.segment.ring(shm::kRepliesRing), true), 0, {}});
  }
  install_stop_signals();

  auto drain = [&] {
    using Item = std::pair<const shm::Event*, const char*>;
    std::vector<Item> merged, ring_items, next;
    for (EventSource& src : sources) {
      src.batch.clear();
      shm::Event e{};
      while (src.reader.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) src.batch.push_back(e);
      if (src.reader.lost() != src.reported_lost) {
        std::fflush(stdout);
        std::fprintf(stderr, "telemandctl: events: %llu %s were overwritten before they could be read\n",
                     static_cast<unsigned long long>(src.reader.lost() - src.reported_lost), src.name);
        src.reported_lost = src.reader.lost();
      }
      // Merged by stamp_ns; each ring keeps its own order, equal stamps keep ring order (events first).
      ring_items.clear();
      for (const shm::Event& x : src.batch) ring_items.emplace_back(&x, src.name);
      next.clear();
      std::merge(merged.begin(), merged.end(), ring_items.begin(), ring_items.end(), std::back_inserter(next),
                 [](const Item& x, const Item& y) { return x.first->stamp_ns < y.first->stamp_ns; });
      merged.swap(next);
    }
    std::string out;
    for (const auto& [e, ring] : merged) out += format_event(*e, ring, opt.json);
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
