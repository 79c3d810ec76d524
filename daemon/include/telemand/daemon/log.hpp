// The daemon's log lines on stderr, readable both in a terminal and in the systemd journal
// (docs/service.md "Logging"). Not for the arm threads: setup and supervision code only.
#pragma once

#include <string>

namespace telemand::daemon {

/// Syslog priorities (sd-daemon(3) "<N>" prefixes).
enum class LogLevel : int { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

/// "info" -> kInfo, "warning"/"warn" -> kWarning, "error" -> kError, "notice", "debug"; anything
/// else is kInfo (the Runtime's LogFn passes levels as words).
LogLevel log_level_from_name(const char* name) noexcept;
const char* log_level_name(LogLevel level) noexcept;

/// True when stderr is the journal: $JOURNAL_STREAM ("<device>:<inode>", set by systemd for a
/// service whose output goes to the journal) names the device and inode of file descriptor 2.
/// A child whose stderr was redirected elsewhere inherits the variable but fails the comparison.
bool stderr_is_journal() noexcept;

/// The text written for one message. Journal: every line "<N>message" (journald takes the
/// priority from the prefix and strips it). Terminal or file: "telemand: message" for info and
/// notice, "telemand: warning: message", "telemand: error: message", "telemand: debug: message";
/// continuation lines of a multi-line message are indented by two spaces. Ends with '\n'.
std::string format_log_line(LogLevel level, const std::string& message, bool journal);

/// Writes one message to stderr with a single write() so lines from different threads never
/// interleave. The journal decision is taken once, at the first call.
void log(LogLevel level, const std::string& message);

/// Adapter with the Runtime's LogFn signature (runtime.hpp): level as a word.
void log_line(const char* level, const std::string& message);

}  // namespace telemand::daemon
