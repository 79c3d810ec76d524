// telemandctl ack / mode / reload: one Request into the daemon's request channel
// ("/telemand.<instance>.req", docs/shm.md "Requests"). The state segment stays read-only; the
// daemon reports the outcome in the event ring.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

#include "common.hpp"
#include "format.hpp"
#include "telemand/shm/json_writer.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

constexpr std::uint32_t kAllArms = 0xFFFFFFFFu;

std::uint32_t parse_arm(const std::string& command, const std::string& text) {
  if (text == "all") return kAllArms;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    if (text == arm_label(i)) return i;
  }
  throw CtlError(kExitUsage, command + ": unknown arm '" + text +
                                 "' (operator_left, operator_right, avatar_left, avatar_right or all)");
}

const char* request_name(shm::RequestType t) {
  switch (t) {
    case shm::RequestType::kAck:
      return "ack";
    case shm::RequestType::kMode:
      return "mode";
    case shm::RequestType::kReload:
      return "reload";
    default:
      return "request";
  }
}

}  // namespace

void send_request(const Attached& a, shm::Request& req, const std::string& command) {
  const std::string req_path = "/dev/shm" + shm::RequestChannel::object_name(a.instance);
  std::optional<shm::RequestChannel> channel;
  try {
    channel.emplace(shm::RequestChannel::attach(a.instance));
  } catch (const shm::ShmError& e) {
    if (e.code() == shm::ShmError::Code::kNoDaemon) {
      throw CtlError(kExitNoDaemon, "instance '" + a.instance + "' accepts no requests (no " + req_path + ")");
    }
    if (e.code() == shm::ShmError::Code::kVersionMismatch || e.code() == shm::ShmError::Code::kFingerprintMismatch) {
      throw CtlError(kExitIncompatible, std::string(e.what()) + "; use the telemandctl of that telemand build");
    }
    throw CtlError(kExitFailure, command + ": " + e.what());
  }
  const auto pid = static_cast<std::uint32_t>(::getpid());
  if (req.stamp_ns == 0) req.stamp_ns = monotonic_ns();
  if (req.id == 0) req.id = (std::uint64_t{pid} << 32) | 1u;
  if (req.sender_pid == 0) req.sender_pid = pid;
  if (!channel->send(req)) {
    throw CtlError(kExitNoDaemon, "daemon pid " + std::to_string(a.segment.header().owner_pid) + " of instance '" +
                                      a.instance + "' is stopping; request not sent");
  }
}

int cmd_request(const Options& opt) {
  ArgCursor args(opt.command, opt.args);
  shm::Request req{};
  std::string arg;
  if (opt.command == "ack") {
    req.type = static_cast<std::uint32_t>(shm::RequestType::kAck);
    if (args.done()) throw CtlError(kExitUsage, "ack: which arm? (telemandctl ack avatar_left, or ack all)");
    req.arm = parse_arm("ack", args.positional());
  } else if (opt.command == "mode") {
    req.type = static_cast<std::uint32_t>(shm::RequestType::kMode);
    req.arm = kAllArms;
    if (args.done()) throw CtlError(kExitUsage, "mode: which mode? (telemandctl mode NAME)");
    arg = args.positional();
    if (arg.empty() || arg.size() >= sizeof req.arg) {
      throw CtlError(kExitUsage, strf("mode: the mode name must have 1 to %zu characters", sizeof req.arg - 1));
    }
  } else {
    req.type = static_cast<std::uint32_t>(shm::RequestType::kReload);
    req.arm = kAllArms;
  }
  if (!args.done()) args.unexpected();

  // The daemon must be alive; a stale request segment would swallow the request silently.
  const Attached a = attach_daemon(opt.instance, true);
  std::memcpy(req.arg, arg.data(), arg.size());  // zero-initialised: stays NUL-terminated
  send_request(a, req, opt.command);

  const shm::RequestType type = static_cast<shm::RequestType>(req.type);
  if (opt.json) {
    std::string out;
    JsonWriter w(out);
    w.begin_object();
    w.field("sent", true);
    w.field("request", request_name(type));
    w.field("id", req.id);
    w.field("arm", arm_label(req.arm) == "daemon" ? std::string("all") : arm_label(req.arm));
    if (!arg.empty()) w.field("arg", arg);
    w.end_object();
    out += '\n';
    write_stdout(out, opt.command);
  } else {
    std::string what = request_name(type);
    if (type == shm::RequestType::kAck) what += std::string(" ") + (req.arm == kAllArms ? "all" : arm_label(req.arm));
    if (!arg.empty()) what += " " + arg;
    write_stdout(strf("sent '%s' to instance '%s' (request id 0x%016llx); the daemon reports the outcome in "
                      "'telemandctl events'\n",
                      what.c_str(), opt.instance.c_str(), static_cast<unsigned long long>(req.id)),
                 opt.command);
  }
  return kExitOk;
}

}  // namespace telemandctl
