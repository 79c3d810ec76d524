// Shared pieces of telemandctl: exit codes, errors, options, attaching to a daemon's segment.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "telemand/shm/clock.hpp"
#include "telemand/shm/json_writer.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemandctl {

/// Exit codes (docs/telemandctl.md "Exit codes").
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,       // I/O error, permission denied, `record --strict` lost records
  kExitUsage = 2,         // bad arguments, unknown command, unsupported request
  kExitNoDaemon = 3,      // no segment, or the segment's owner is dead (stale)
  kExitIncompatible = 4,  // layout version / fingerprint / record type mismatch
  kExitRejected = 5,      // the daemon refused the request (calibrate)
};

/// An error that ends the program with a message ("telemandctl: <what>") and an exit code.
class CtlError : public std::runtime_error {
 public:
  CtlError(int exit_code, const std::string& what) : std::runtime_error(what), exit_code_(exit_code) {}
  int exit_code() const noexcept { return exit_code_; }

 private:
  int exit_code_;
};

/// Global options plus the command and its own arguments.
struct Options {
  std::string instance = "default";
  bool json = false;
  std::string command;
  std::vector<std::string> args;  // the command's arguments, global options removed
};

/// Parses "--name VALUE" / "--name=VALUE" style options of one command.
class ArgCursor {
 public:
  ArgCursor(std::string command, const std::vector<std::string>& args) : command_(std::move(command)), args_(args) {}
  bool done() const { return pos_ >= args_.size(); }
  const std::string& peek() const { return args_[pos_]; }
  /// True (and consumes it) when the next argument is the flag `name`.
  bool flag(std::string_view name);
  /// When the next argument is `name VALUE` or `name=VALUE`, consumes it and returns VALUE.
  std::optional<std::string> option(std::string_view name);
  /// Consumes a positional argument.
  std::string positional();
  [[noreturn]] void unexpected() const;
  const std::string& command() const { return command_; }

 private:
  std::string command_;
  const std::vector<std::string>& args_;
  std::size_t pos_ = 0;
};

double parse_seconds(const std::string& command, std::string_view option, const std::string& text);
long parse_long(const std::string& command, std::string_view option, const std::string& text, long min, long max);

/// The daemon's segment, mapped read-only, with its identity.
struct Attached {
  std::string instance;
  telemand::shm::Segment segment;
  std::string path;  // /dev/shm/telemand.<instance>
};

/// Attaches read-only; maps every failure to a CtlError with the documented message and code.
/// With require_alive, a dead owner is an error (exit 3, "stale segment").
Attached attach_daemon(const std::string& instance, bool require_alive);
std::string stale_message(const Attached& a);

/// Liveness of the daemon as seen by an inspector.
struct Liveness {
  bool owner_alive = false;
  std::uint32_t state = 0;                // SegmentHeader::state
  std::optional<double> heartbeat_age_s;  // none when the daemon never beat
};
Liveness liveness(const Attached& a);
/// The daemon has gone away: owner dead, state "stopped", or heartbeat older than 2 s.
bool daemon_gone(const Liveness& l);
const char* segment_state_name(std::uint32_t state);

/// Directory entry by name, or nullptr.
const telemand::shm::RingDirectoryEntry* find_entry(const std::vector<telemand::shm::RingDirectoryEntry>& dir,
                                                    std::string_view name);
std::string entry_name(const telemand::shm::RingDirectoryEntry& e);
/// The ring names of a directory, ", "-separated (for messages naming what is there).
std::string ring_list(const std::vector<telemand::shm::RingDirectoryEntry>& dir);
/// True when the ring carries records of type T (fingerprint and size match).
template <class T>
bool carries(const telemand::shm::RingDirectoryEntry& e) {
  return e.type_fingerprint == telemand::shm::record_fingerprint<T>() && e.record_size == sizeof(T);
}

/// Names that are safe for out-of-range values read from shared memory.
std::string arm_label(std::uint32_t arm);
std::string state_label(std::uint32_t state);
std::string severity_label(std::uint32_t severity);
/// Name of an Event code ("state_change", ...; shm/events.hpp), "code#N" when unknown.
std::string event_code_label(std::uint32_t code);
const char* clock_mode_label(std::uint32_t mode);
const char* role_label(std::uint32_t role);
/// Ring name of an arm's samples: "sample.operator_left" (arm < kNumArms).
inline std::string sample_ring_name(std::uint32_t arm) {
  return telemand::shm::sample_ring_name(static_cast<telemand::shm::ArmId>(arm));
}
/// Bounded copy of a NUL-terminated char array from shared memory.
std::string bounded_string(const char* p, std::size_t capacity);

/// Writes text to stdout and flushes it. A failed write (a full disk, a closed pipe) throws
/// CtlError(kExitFailure, "<command>: cannot write to standard output: <reason>").
void write_stdout(const std::string& text, const std::string& command);
/// Flushes stdout; false (with errno set) when any earlier write to it failed.
bool stdout_ok();

/// The segment's time base (shm/clock.hpp).
using telemand::shm::monotonic_ns;
/// The --json writer (shm/json_writer.hpp, compact style).
using telemand::shm::JsonWriter;
/// Sleeps; a stop signal ends the sleep early.
void sleep_s(double seconds);

/// SIGINT, SIGTERM and SIGHUP set a flag (no SA_RESTART, so sleeps and poll() return early).
void install_stop_signals();
bool stop_requested();

/// Translational norm of a wrench (first three components), N.
double force_norm(const double* F);
/// |p_common_goal - p_common_hand| in mm.
double tracking_error_mm(const telemand::shm::ArmSample& s);
bool is_avatar(std::uint32_t arm);

// Commands; each returns the exit code.
int cmd_status(const Options& opt);
int cmd_top(const Options& opt);
int cmd_record(const Options& opt);
int cmd_events(const Options& opt);
int cmd_rings(const Options& opt);
int cmd_request(const Options& opt);  // ack, mode, reload
int cmd_calibrate(const Options& opt);
int cmd_recover(const Options& opt);  // recover <arm|all>: backend recover, ack, wait for tracking
int cmd_plot(const Options& opt);
int cmd_dump(const Options& opt);  // dump: the flight recorder writes its window (request type 7)
int cmd_metrics(const Options& opt);

/// Enqueues `req` (type, arm, arg set by the caller; stamp, id, sender filled in when zero) into
/// the daemon's request segment. CtlError: no request segment or daemon stopping (3),
/// incompatible (4), other failures (1).
void send_request(const Attached& a, telemand::shm::Request& req, const std::string& command);

}  // namespace telemandctl
