#include "common.hpp"
#include "telemand/shm/role.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "telemand/shm/events.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

bool ArgCursor::flag(std::string_view name) {
  if (done() || args_[pos_] != name) return false;
  ++pos_;
  return true;
}

std::optional<std::string> ArgCursor::option(std::string_view name) {
  if (done()) return std::nullopt;
  const std::string& a = args_[pos_];
  if (a == name) {
    if (pos_ + 1 >= args_.size()) {
      throw CtlError(kExitUsage, command_ + ": option " + std::string(name) + " needs a value");
    }
    pos_ += 2;
    return args_[pos_ - 1];
  }
  if (a.size() > name.size() && a.compare(0, name.size(), name) == 0 && a[name.size()] == '=') {
    ++pos_;
    return a.substr(name.size() + 1);
  }
  return std::nullopt;
}

std::string ArgCursor::positional() {
  if (done()) throw CtlError(kExitUsage, command_ + ": missing argument");
  return args_[pos_++];
}

void ArgCursor::unexpected() const {
  throw CtlError(kExitUsage,
                 command_ + ": unexpected argument '" + args_[pos_] + "' (telemandctl help shows the options)");
}

double parse_seconds(const std::string& command, std::string_view option, const std::string& text) {
  double v = 0.0;
  const char* end = text.data() + text.size();
  auto res = std::from_chars(text.data(), end, v);
  if (res.ec != std::errc() || res.ptr != end || !std::isfinite(v) || v < 0.0) {
    throw CtlError(kExitUsage, command + ": " + std::string(option) + " expects seconds >= 0, got '" + text + "'");
  }
  return v;
}

long parse_long(const std::string& command, std::string_view option, const std::string& text, long min, long max) {
  long v = 0;
  const char* end = text.data() + text.size();
  auto res = std::from_chars(text.data(), end, v);
  if (res.ec != std::errc() || res.ptr != end || v < min || v > max) {
    throw CtlError(kExitUsage, command + ": " + std::string(option) + " expects an integer in [" + std::to_string(min) +
                                   ", " + std::to_string(max) + "], got '" + text + "'");
  }
  return v;
}

namespace {

// Same rule as the shm library (segment.cpp), checked here so the path below is well formed.
void validate_instance(const std::string& instance) {
  constexpr std::size_t kMaxInstanceLen = 48;
  bool ok = !instance.empty() && instance.size() <= kMaxInstanceLen;
  for (char c : instance) {
    const bool allowed =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
    ok = ok && allowed;
  }
  if (!ok) {
    throw CtlError(kExitUsage, "invalid instance name '" + instance + "': use 1 to 48 characters from A-Z a-z 0-9 _ -");
  }
}

// Reads the first bytes of the segment file (not mapped) to report what an incompatible segment
// contains. False when the file cannot be read.
bool read_raw_header(const std::string& path, std::uint32_t& version, std::uint64_t& fingerprint) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  unsigned char buf[offsetof(shm::SegmentHeader, total_size)];
  const ssize_t n = ::pread(fd, buf, sizeof buf, 0);
  ::close(fd);
  if (n != static_cast<ssize_t>(sizeof buf)) return false;
  std::memcpy(&version, buf + offsetof(shm::SegmentHeader, layout_version), sizeof version);
  std::memcpy(&fingerprint, buf + offsetof(shm::SegmentHeader, layout_fingerprint), sizeof fingerprint);
  return true;
}

// The object exists but its creator has not written the header yet: shorter than a header, or
// the magic still zero.
bool starting_up(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  struct stat st{};
  char magic[sizeof shm::kMagic] = {};
  bool starting = false;
  if (::fstat(fd, &st) == 0) {
    starting = static_cast<std::size_t>(st.st_size) < sizeof(shm::SegmentHeader) ||
               (::pread(fd, magic, sizeof magic, 0) == static_cast<ssize_t>(sizeof magic) &&
                std::all_of(magic, magic + sizeof magic, [](char c) { return c == 0; }));
  }
  ::close(fd);
  return starting;
}

std::string strf_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

Attached attach_daemon(const std::string& instance, bool require_alive) {
  validate_instance(instance);
  const std::string path = "/dev/shm" + shm::Segment::object_name(instance);
  const std::string no_daemon = "no telemand instance '" + instance + "' is running (no " + path + ")";
  struct stat st{};
  if (::stat(path.c_str(), &st) != 0 && errno == ENOENT) throw CtlError(kExitNoDaemon, no_daemon);

  std::optional<shm::Segment> segment;
  // A daemon that is starting has created the object but not written its header yet: wait for
  // it a little instead of calling its segment foreign.
  constexpr double kStartingWaitS = 2.0;
  const std::uint64_t give_up_ns = monotonic_ns() + static_cast<std::uint64_t>(kStartingWaitS * 1e9);
  try {
    for (;;) {
      try {
        segment.emplace(shm::Segment::attach(instance, false));
        break;
      } catch (const shm::ShmError& e) {
        if (e.code() != shm::ShmError::Code::kBadMagic || !starting_up(path)) throw;
        if (monotonic_ns() >= give_up_ns) {
          throw CtlError(kExitNoDaemon, "instance '" + instance + "' is not running yet: " + path +
                                            " has not been initialised within " + strf_seconds(kStartingWaitS) +
                                            " s (a daemon still starting, or one that died while starting)");
        }
        sleep_s(0.02);
      }
    }
  } catch (const shm::ShmError& e) {
    std::uint32_t version = 0;
    std::uint64_t fingerprint = 0;
    const bool have_header = read_raw_header(path, version, fingerprint);
    switch (e.code()) {
      case shm::ShmError::Code::kNoDaemon:
        throw CtlError(kExitNoDaemon, no_daemon);
      case shm::ShmError::Code::kVersionMismatch:
        throw CtlError(kExitIncompatible, "segment of instance '" + instance + "' has layout version " +
                                              (have_header ? std::to_string(version) : std::string("?")) +
                                              ", this telemandctl understands " + std::to_string(shm::kLayoutVersion) +
                                              "; use the telemandctl of that telemand build");
      case shm::ShmError::Code::kFingerprintMismatch:
        throw CtlError(kExitIncompatible, "segment of instance '" + instance + "' has layout fingerprint " +
                                              (have_header ? hex64(fingerprint) : std::string("?")) +
                                              ", this telemandctl understands " + hex64(shm::layout_fingerprint()) +
                                              "; use the telemandctl of that telemand build");
      case shm::ShmError::Code::kInvalidArgument:
        throw CtlError(kExitUsage, e.what());
      case shm::ShmError::Code::kBadMagic:
        throw CtlError(kExitIncompatible, path + " is not a telemand segment (" + e.what() + ")");
      default:
        throw CtlError(kExitFailure, std::string("cannot attach to instance '") + instance + "': " + e.what());
    }
  }
  Attached a{instance, std::move(*segment), path};
  if (require_alive && !a.segment.owner_alive()) throw CtlError(kExitNoDaemon, stale_message(a));
  return a;
}

std::string stale_message(const Attached& a) {
  return "daemon pid " + std::to_string(a.segment.header().owner_pid) + " is not running (stale segment " + a.path +
         ")";
}

Liveness liveness(const Attached& a) {
  Liveness l;
  const shm::SegmentHeader& h = a.segment.header();
  l.owner_alive = a.segment.owner_alive();
  // acquire: pairs with Segment::set_state's release, so records published before "stopped"
  // are visible to the final drain.
  l.state = h.state.load(std::memory_order_acquire);
  // relaxed: a standalone timestamp
  const std::uint64_t beat = h.heartbeat_ns.load(std::memory_order_relaxed);
  if (beat != 0) {
    const std::uint64_t now = monotonic_ns();
    l.heartbeat_age_s = now > beat ? static_cast<double>(now - beat) * 1e-9 : 0.0;
  }
  return l;
}

bool daemon_gone(const Liveness& l) {
  constexpr double kHeartbeatTimeoutS = 2.0;  // the daemon beats at >= 10 Hz
  return !l.owner_alive || l.state == 3 || (l.heartbeat_age_s && *l.heartbeat_age_s > kHeartbeatTimeoutS);
}

const char* segment_state_name(std::uint32_t state) {
  switch (state) {
    case 0:
      return "starting";
    case 1:
      return "running";
    case 2:
      return "stopping";
    case 3:
      return "stopped";
    default:
      return "unknown";
  }
}

const shm::RingDirectoryEntry* find_entry(const std::vector<shm::RingDirectoryEntry>& dir, std::string_view name) {
  for (const auto& e : dir) {
    if (entry_name(e) == name) return &e;
  }
  return nullptr;
}

std::string entry_name(const shm::RingDirectoryEntry& e) {
  return bounded_string(e.name, sizeof e.name);
}

std::string ring_list(const std::vector<shm::RingDirectoryEntry>& dir) {
  std::string s;
  for (const auto& e : dir) {
    if (!s.empty()) s += ", ";
    s += entry_name(e);
  }
  return s;
}

std::string arm_label(std::uint32_t arm) {
  if (arm == 0xFFFFFFFFu) return "daemon";
  if (arm < shm::kNumArms) return shm::arm_name(static_cast<shm::ArmId>(arm));
  return "arm#" + std::to_string(arm);
}

std::string state_label(std::uint32_t state) {
  if (state <= static_cast<std::uint32_t>(shm::ArmState::kStalled)) {
    return shm::arm_state_name(static_cast<shm::ArmState>(state));
  }
  return "state#" + std::to_string(state);
}

std::string severity_label(std::uint32_t severity) {
  switch (severity) {
    case 0:
      return "info";
    case 1:
      return "warning";
    case 2:
      return "error";
    default:
      return "severity#" + std::to_string(severity);
  }
}

std::string event_code_label(std::uint32_t code) {
  std::string name = shm::event_code_name(code);
  if (name != "unknown") return name;
  return "code#" + std::to_string(code);
}

const char* clock_mode_label(std::uint32_t mode) {
  switch (mode) {
    case 0:
      return "realtime";
    case 1:
      return "lockstep";
    default:
      return "unknown";
  }
}

const char* role_label(std::uint32_t role) {
  return telemand::shm::role_name(role);
}

std::string bounded_string(const char* p, std::size_t capacity) {
  return std::string(p, ::strnlen(p, capacity));
}

bool stdout_ok() {
  // fflush first: the error of a buffered write shows only when the buffer goes out.
  const bool flushed = std::fflush(stdout) == 0;
  return flushed && std::ferror(stdout) == 0;
}

void write_stdout(const std::string& text, const std::string& command) {
  errno = 0;
  const bool written = std::fwrite(text.data(), 1, text.size(), stdout) == text.size();
  if (written && stdout_ok()) return;
  const int err = errno != 0 ? errno : EIO;
  throw CtlError(kExitFailure, command + ": cannot write to standard output: " + std::strerror(err));
}

void sleep_s(double seconds) {
  if (seconds <= 0.0) return;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(seconds);
  ts.tv_nsec = static_cast<long>((seconds - static_cast<double>(ts.tv_sec)) * 1e9);
  // An interrupting signal ends the sleep early; callers re-check their stop flag.
  ::nanosleep(&ts, nullptr);
}

namespace {
volatile std::sig_atomic_t g_stop = 0;
extern "C" void telemandctl_on_stop_signal(int) {
  g_stop = 1;
}
}  // namespace

void install_stop_signals() {
  struct sigaction sa{};
  sa.sa_handler = telemandctl_on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
}

bool stop_requested() {
  return g_stop != 0;
}

double force_norm(const double* F) {
  return std::sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]);
}

double tracking_error_mm(const shm::ArmSample& s) {
  const double dx = s.p_common_goal[0] - s.p_common_hand[0];
  const double dy = s.p_common_goal[1] - s.p_common_hand[1];
  const double dz = s.p_common_goal[2] - s.p_common_hand[2];
  return 1000.0 * std::sqrt(dx * dx + dy * dy + dz * dz);
}

bool is_avatar(std::uint32_t arm) {
  return arm == static_cast<std::uint32_t>(shm::ArmId::kAvatarLeft) ||
         arm == static_cast<std::uint32_t>(shm::ArmId::kAvatarRight);
}

}  // namespace telemandctl
