#include "telemand/daemon/log.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace telemand::daemon {

LogLevel log_level_from_name(const char* name) noexcept {
  if (name == nullptr) return LogLevel::kInfo;
  if (std::strcmp(name, "error") == 0) return LogLevel::kError;
  if (std::strcmp(name, "warning") == 0 || std::strcmp(name, "warn") == 0) return LogLevel::kWarning;
  if (std::strcmp(name, "notice") == 0) return LogLevel::kNotice;
  if (std::strcmp(name, "debug") == 0) return LogLevel::kDebug;
  return LogLevel::kInfo;
}

const char* log_level_name(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::kError:
      return "error";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kNotice:
      return "notice";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kDebug:
      return "debug";
  }
  return "info";
}

bool stderr_is_journal() noexcept {
  // systemd.exec(5) JOURNAL_STREAM: "<device>:<inode>" of the stream, both decimal.
  const char* env = std::getenv("JOURNAL_STREAM");
  if (env == nullptr) return false;
  // "DEV:INO", both decimal, nothing after.
  char* end = nullptr;
  errno = 0;
  const std::uintmax_t dev = std::strtoumax(env, &end, 10);
  if (errno != 0 || end == env || *end != ':') return false;
  const char* ino_text = end + 1;
  const std::uintmax_t ino = std::strtoumax(ino_text, &end, 10);
  if (errno != 0 || end == ino_text || *end != '\0') return false;
  struct stat st{};
  if (::fstat(STDERR_FILENO, &st) != 0) return false;
  return static_cast<std::uintmax_t>(st.st_dev) == dev && static_cast<std::uintmax_t>(st.st_ino) == ino;
}

std::string format_log_line(LogLevel level, const std::string& message, bool journal) {
  std::string prefix;
  std::string continuation;
  if (journal) {
    // journald reads the priority of every line separately, so each line carries it.
    prefix = "<" + std::to_string(static_cast<int>(level)) + ">";
    continuation = prefix;
  } else {
    prefix = "telemand: ";
    if (level != LogLevel::kInfo && level != LogLevel::kNotice) prefix += std::string(log_level_name(level)) + ": ";
    continuation = "  ";
  }
  std::string out = prefix;
  out.reserve(prefix.size() + message.size() + 8);
  for (std::size_t i = 0; i < message.size(); ++i) {
    const char c = message[i];
    out += c;
    if (c == '\n' && i + 1 < message.size()) out += continuation;
  }
  if (out.empty() || out.back() != '\n') out += '\n';
  return out;
}

void log(LogLevel level, const std::string& message) {
  static const bool journal = stderr_is_journal();
  const std::string line = format_log_line(level, message, journal);
  const char* p = line.data();
  std::size_t left = line.size();
  while (left > 0) {
    const ssize_t n = ::write(STDERR_FILENO, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // nowhere to report a failing stderr
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

void log_line(const char* level, const std::string& message) {
  log(log_level_from_name(level), message);
}

}  // namespace telemand::daemon
