// telemandctl calibrate ft <arm>: asks the daemon to calibrate the arm's wrist F/T sensor (bias,
// tool mass and centre of mass) and follows the event ring until the result. The request goes
// through the request segment like ack/mode/reload; the daemon reports progress and the outcome
// as events (shm/events.hpp), a refusal in the replies ring:
//   kEventCalibration (20)       progress for the arm; the text of the final one starts "done"
//   kEventCalibrationFailed (21) refused or failed for the arm
//   kEventRequestRejected (13)   a daemon without calibration support ("... from pid <ours> ...")
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "fields.hpp"
#include "format.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/json_writer.hpp"
#include "visitors.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

constexpr double kPollS = 0.02;

std::string event_line(const shm::Event& e, bool json) {
  std::string out;
  if (json) {
    JsonWriter w(out);
    w.begin_object();
    JsonVisitor v{w};
    fields::visit(e, v);
    w.end_object();
  } else {
    out = strf("%14.6f  %-15s %-8s %-20s %s", static_cast<double>(e.stamp_ns) * 1e-9, arm_label(e.arm).c_str(),
               severity_label(e.severity).c_str(), event_code_label(e.code).c_str(),
               bounded_string(e.text, sizeof e.text).c_str());
  }
  return out + '\n';
}

}  // namespace

int cmd_calibrate(const Options& opt) {
  ArgCursor args("calibrate", opt.args);
  if (args.done()) throw CtlError(kExitUsage, "calibrate: what? (telemandctl calibrate ft <arm>)");
  const std::string what = args.positional();
  if (what != "ft") throw CtlError(kExitUsage, "calibrate: unknown target '" + what + "' (only: ft)");
  if (args.done()) {
    throw CtlError(kExitUsage, "calibrate ft: which arm? (operator_left, operator_right, avatar_left, avatar_right)");
  }
  const std::string arm_text = args.positional();
  std::uint32_t arm = shm::kNumArms;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (arm_text == arm_label(i)) arm = i;
  }
  if (arm == shm::kNumArms) {
    throw CtlError(kExitUsage, "calibrate ft: unknown arm '" + arm_text +
                                   "' (operator_left, operator_right, avatar_left or avatar_right)");
  }
  double timeout_s = 120.0;
  while (!args.done()) {
    if (auto v = args.option("--timeout")) {
      timeout_s = parse_seconds("calibrate", "--timeout", *v);
    } else {
      args.unexpected();
    }
  }

  const Attached a = attach_daemon(opt.instance, true);
  const auto dir = a.segment.directory();
  const auto* entry = find_entry(dir, shm::kEventsRing);
  if (entry == nullptr || !carries<shm::Event>(*entry)) {
    throw CtlError(kExitIncompatible, "calibrate: instance '" + a.instance +
                                          "' has no events ring this telemandctl can read, so the result "
                                          "could not be shown; use the telemandctl of that telemand build");
  }
  // The readers start at the next record: only events after the request are considered. A
  // refusal is an answer to the request (replies ring); progress and the result are events.
  std::vector<shm::RingReader<shm::Event>> readers;
  readers.emplace_back(a.segment.ring(shm::kEventsRing));
  if (const auto* replies = find_entry(dir, shm::kRepliesRing); replies != nullptr && carries<shm::Event>(*replies)) {
    readers.emplace_back(a.segment.ring(shm::kRepliesRing));
  }

  const std::uint32_t pid = static_cast<std::uint32_t>(::getpid());
  shm::Request req{};
  req.type = static_cast<std::uint32_t>(shm::RequestType::kCalibrateFt);
  req.arm = arm;
  req.sender_pid = pid;
  req.id = (std::uint64_t{pid} << 32) | 1u;
  req.stamp_ns = monotonic_ns();
  std::snprintf(req.arg, sizeof req.arg, "ft");
  send_request(a, req, "calibrate");
  install_stop_signals();
  if (!opt.json) {
    write_stdout(strf("sent 'calibrate ft %s' to instance '%s' (request id 0x%016llx); waiting up to %g s for the "
                      "result\n",
                      arm_text.c_str(), a.instance.c_str(), static_cast<unsigned long long>(req.id), timeout_s),
                 "calibrate");
  }

  const std::string our_pid = "pid " + std::to_string(pid);
  const std::uint64_t end_ns = monotonic_ns() + static_cast<std::uint64_t>(timeout_s * 1e9);
  for (;;) {
    shm::Event e{};
    for (auto& events : readers) {
      while (events.try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
        const std::string text = bounded_string(e.text, sizeof e.text);
        const bool ours_rejected = e.code == shm::kEventRequestRejected && text.find(our_pid) != std::string::npos &&
                                   (e.arm == arm || e.arm == 0xFFFFFFFFu);
        const bool for_arm =
            e.arm == arm && (e.code == shm::kEventCalibration || e.code == shm::kEventCalibrationFailed);
        if (!ours_rejected && !for_arm) continue;
        write_stdout(event_line(e, opt.json), "calibrate");
        if (ours_rejected || e.code == shm::kEventCalibrationFailed) {
          std::fprintf(stderr, "telemandctl: calibrate ft %s: the daemon refused or aborted the calibration: %s\n",
                       arm_text.c_str(), text.c_str());
          return kExitRejected;
        }
        if (text.rfind("done", 0) == 0) return kExitOk;
      }
    }
    if (stop_requested()) {
      std::fprintf(stderr, "telemandctl: calibrate ft %s: interrupted; the daemon carries on with the request\n",
                   arm_text.c_str());
      return kExitFailure;
    }
    if (daemon_gone(liveness(a))) {
      throw CtlError(kExitNoDaemon, strf("calibrate ft %s: daemon pid %d of instance '%s' went away before the "
                                         "calibration finished",
                                         arm_text.c_str(), a.segment.header().owner_pid, a.instance.c_str()));
    }
    if (monotonic_ns() >= end_ns) {
      throw CtlError(kExitFailure, strf("calibrate ft %s: no result within %g s (--timeout); see telemandctl events",
                                        arm_text.c_str(), timeout_s));
    }
    sleep_s(kPollS);
  }
}

}  // namespace telemandctl
