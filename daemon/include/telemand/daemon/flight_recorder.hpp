// The flight recorder (docs/recording.md "Flight recorder"): the daemon keeps the last
// flight_recorder.seconds of every ring of its segment in memory, outside the arm threads, and
// writes that window to an MCAP file (the channels and schemas of `telemandctl record --format
// mcap`) when an arm stops or faults, the link goes down, an arm's deadline misses burst, or on
// `telemandctl dump`.
//
// Reading: every ring has a reader of its own (channels::ChannelReader::next_raw, raw records)
// and a RecordWindow: a circular store allocated and touched at start, sized for the window plus
// kHeadroomNs (per cycle rings: one record per period; status and devices: 10 Hz; events and
// replies: kEventRecords). Realtime clock: a thread of its own ("tm-flight", SCHED_OTHER) polls
// every 10 ms; lockstep: the lockstep loop polls after every chunk of 100 periods (deterministic,
// nothing lost: the rings hold 4096 records).
// Writing: a second thread ("tm-flight-wr") serializes the window of a trigger from the stores
// while the reader goes on pushing; a record overwritten before the writer copied it is skipped
// and counted (RecordWindow::copy). The window is in ring stamps (the run clock; lockstep:
// simulated time): the records with log time in [T - seconds, T], T the trigger's stamp.
// Nothing here runs on an arm thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::daemon {

/// What made the recorder write (the file name's last part: flight_trigger_name).
enum class FlightTrigger : std::uint32_t { kStop = 0, kFault = 1, kLinkDown = 2, kOverrun = 3, kDump = 4 };
/// "stop", "fault", "link_down", "overrun", "dump".
const char* flight_trigger_name(FlightTrigger t) noexcept;

/// Records kept beyond the window, so that a write started at the trigger finds its oldest
/// records still there (the writer runs faster than the run clock: docs/recording.md).
inline constexpr std::uint64_t kHeadroomNs = 2'000'000'000ull;
/// Records kept of the events and replies rings (bursty: a count, not a rate).
inline constexpr std::uint64_t kEventRecords = 4096;
/// A trigger within this much run clock of the last accepted one is merged into it.
inline constexpr std::uint64_t kMergeNs = 1'000'000'000ull;

/// One ring's window: `capacity` records of `record_size` bytes (a multiple of 8) with their log
/// and publish times, allocated and zeroed in the constructor. One thread pushes, others copy:
/// every word is a relaxed atomic, and a copy checks afterwards that the slot was not reused.
class RecordWindow {
 public:
  RecordWindow(std::uint32_t record_size, std::uint64_t capacity);
  /// Stores a record (overwrites the oldest when full). Allocates nothing.
  void push(const void* record, std::uint64_t log_time_ns, std::uint64_t publish_time_ns) noexcept;
  /// Records pushed so far (the next record's index).
  std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  /// Index of the oldest record still stored.
  std::uint64_t oldest() const noexcept;
  /// Copies record `index` (oldest() <= index < pushed()); false when it is not (or no longer)
  /// stored: the pusher overwrote it meanwhile.
  bool copy(std::uint64_t index, void* out, std::uint64_t& log_time_ns, std::uint64_t& publish_time_ns) const noexcept;
  std::uint64_t capacity() const noexcept { return capacity_; }
  std::uint32_t record_size() const noexcept { return record_size_; }
  /// Bytes allocated: capacity * (record_size + 16).
  std::uint64_t bytes() const noexcept { return capacity_ * (std::uint64_t{record_size_} + 16); }

 private:
  std::uint32_t record_size_;
  std::uint64_t capacity_;
  std::uint64_t words_;  // per slot: 2 (times) + record_size / 8
  std::unique_ptr<std::uint64_t[]> slots_;
  std::atomic<std::uint64_t> head_{0};     // pushes completed
  std::atomic<std::uint64_t> started_{0};  // pushes begun (a copy checks it after reading)
};

/// Records kept for a ring of the segment (its name and the configuration): per cycle rings
/// (sample.*, sim.*, cmd.*, fb.*, link) (seconds + headroom) / period, rings of an arm or side
/// that does not run 1; status and devices (seconds + headroom) * 10 + 1; events and replies
/// kEventRecords.
std::uint64_t flight_capacity(const DaemonConfig& cfg, const std::string& ring);

/// The overrun-burst trigger of one arm: fed with the arm's cumulative deadline misses at each
/// status record, it fires when the misses counted since the record at or before one second
/// earlier (or since the start) reach `threshold`, and again only after a record below it.
class OverrunBurst {
 public:
  explicit OverrunBurst(std::uint32_t threshold) : threshold_(threshold) {}
  /// true when this record starts a burst.
  bool update(std::uint64_t now_ns, std::uint64_t misses) noexcept;

 private:
  static constexpr std::size_t kHistory = 64;
  std::uint32_t threshold_;
  std::uint64_t time_[kHistory]{}, misses_[kHistory]{};
  std::size_t count_ = 0;  // records seen
  bool in_burst_ = false;
};

/// "flight-<instance>-<YYYYMMDD>T<hhmmss>.<mmm>Z-<trigger>.mcap" for CLOCK_REALTIME `wall_ns` (UTC;
/// the instance cut to its first 24 characters).
std::string flight_file_name(const std::string& instance, std::uint64_t wall_ns, FlightTrigger trigger);
/// The recorder's files of `instance` in `directory` (names of flight_file_name's pattern, a
/// "-<n>" before ".mcap" allowed), oldest first (by the time in the name), with their sizes.
struct FlightFile {
  std::string name;
  std::uint64_t bytes = 0;
};
std::vector<FlightFile> flight_files(const std::string& directory, const std::string& instance);
/// Removes the oldest of those files until they and `incoming` bytes fit in `budget_bytes`;
/// returns the names removed. Files of other patterns are never touched.
std::vector<std::string> enforce_disk_budget(const std::string& directory, const std::string& instance,
                                             std::uint64_t budget_bytes, std::uint64_t incoming);

class FlightRecorder {
 public:
  using EventFn = std::function<void(std::uint32_t code, shm::EventSeverity severity, const std::string& text)>;
  using LogFn = void (*)(const char* level, const std::string& message);
  /// Checks the directory (created when missing; ConfigError at flight_recorder.directory when it
  /// is not a writable directory), opens a reader and allocates a window for every ring of a known
  /// record type. `event` publishes to the events ring (any thread).
  FlightRecorder(const DaemonConfig& cfg, const shm::Segment& segment, EventFn event, LogFn log);
  ~FlightRecorder();
  FlightRecorder(const FlightRecorder&) = delete;
  FlightRecorder& operator=(const FlightRecorder&) = delete;

  /// Starts the writer thread, and with own_reader the reader thread (realtime clock).
  void start(bool own_reader);
  /// Reads every ring once (the lockstep loop; the reader thread).
  void poll();
  /// `telemandctl dump`: a dump trigger at the newest record's stamp (thread-safe; taken at the
  /// next poll).
  void request_dump() noexcept;
  /// Stops the reader thread, polls a last time, hands every pending trigger to the writer and
  /// waits for it to write them. Idempotent; the destructor calls it.
  void finish();

  std::uint64_t memory_bytes() const noexcept;
  std::uint64_t files_written() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace telemand::daemon
