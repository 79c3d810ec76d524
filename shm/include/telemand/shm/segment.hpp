// POSIX shared-memory segment of one daemon instance and the broadcast rings inside it.
// Byte layout: docs/shm.md. Setup functions throw ShmError (message says what and why);
// ring publish/read are noexcept, lock-free, allocation-free and make no system call. What the
// 1 kHz cycle calls is marked `noexcept TELEMAND_NONBLOCKING` (shm/realtime.hpp).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "telemand/shm/realtime.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/ring_names.hpp"

namespace telemand::shm {

inline constexpr char kMagic[8] = {'T', 'E', 'L', 'E', 'M', 'A', 'N', 'D'};
inline constexpr std::uint32_t kLayoutVersion = 6;
inline constexpr std::size_t kRingNameLen = 32;  // including NUL

/// 64-bit fingerprint of all record layouts (sizes and field offsets of records.hpp).
std::uint64_t layout_fingerprint() noexcept;
/// Fingerprint of one record type (name, size and field offsets), stored per ring.
template <class T>
std::uint64_t record_fingerprint() noexcept;

class ShmError : public std::runtime_error {
 public:
  enum class Code {
    kNoDaemon,
    kBusy,
    kBadMagic,
    kVersionMismatch,
    kFingerprintMismatch,
    kNoSuchRing,
    kSystem,
    kInvalidArgument,  // bad instance name ([A-Za-z0-9_-]{1,48}) or ring spec
  };
  ShmError(Code code, const std::string& what) : std::runtime_error(what), code_(code) {}
  Code code() const noexcept { return code_; }

 private:
  Code code_;
};

/// Segment header at offset 0 (see docs/shm.md for the exact layout).
struct alignas(64) SegmentHeader {
  char magic[8];
  std::uint32_t layout_version;
  std::uint32_t header_size;  // sizeof(SegmentHeader)
  std::uint64_t layout_fingerprint;
  std::uint64_t total_size;  // bytes of the whole segment
  std::int32_t owner_pid;
  std::uint32_t ring_count;
  std::uint64_t directory_offset;   // from segment start
  std::uint64_t start_realtime_ns;  // CLOCK_REALTIME at creation
  char instance[64];
  alignas(64) std::atomic<std::uint64_t> heartbeat_ns;  // CLOCK_MONOTONIC of owner, updated >= 10 Hz
  std::atomic<std::uint32_t> state;                     // 0 starting, 1 running, 2 stopping, 3 stopped
  std::uint32_t reserved0;
};

/// Values of SegmentHeader::state.
enum class SegmentState : std::uint32_t { kStarting = 0, kRunning = 1, kStopping = 2, kStopped = 3 };

/// RingDirectoryEntry::flags / RingHeader::flags bits.
inline constexpr std::uint32_t kRingMultiWriter = 1u << 0;

struct RingDirectoryEntry {
  char name[kRingNameLen];
  std::uint64_t offset;  // of the RingHeader, from segment start
  std::uint64_t type_fingerprint;
  std::uint32_t record_size;
  std::uint32_t capacity;     // power of two
  std::uint32_t slot_stride;  // bytes per slot
  std::uint32_t flags;        // bit 0: multi-writer
};

/// Ring header; slots follow at offset + sizeof(RingHeader).
struct alignas(64) RingHeader {
  std::uint32_t record_size;
  std::uint32_t capacity;
  std::uint32_t slot_stride;
  std::uint32_t flags;
  std::uint64_t type_fingerprint;
  alignas(64) std::atomic<std::uint64_t> write_index;  // next ticket; own cache line
};

struct RingSpec {
  std::string name;
  std::uint32_t record_size = 0;
  std::uint32_t capacity = 0;  // rounded up to a power of two
  std::uint64_t type_fingerprint = 0;
  bool multi_writer = false;
  template <class T>
  static RingSpec of(std::string name, std::uint32_t capacity, bool multi_writer = false) {
    return RingSpec{std::move(name), sizeof(T), capacity, record_fingerprint<T>(), multi_writer};
  }
};

/// Untyped view of one ring inside a mapped segment.
class RawRing {
 public:
  RawRing() = default;
  RawRing(RingHeader* header, std::byte* slots) noexcept : header_(header), slots_(slots) {}
  bool valid() const noexcept TELEMAND_NONBLOCKING { return header_ != nullptr; }
  RingHeader* header() const noexcept TELEMAND_NONBLOCKING { return header_; }
  std::byte* slots() const noexcept TELEMAND_NONBLOCKING { return slots_; }

 private:
  RingHeader* header_ = nullptr;
  std::byte* slots_ = nullptr;
};

/// A mapped segment. Owner: create(); inspectors: attach() (read-only).
class Segment {
 public:
  /// Creates "/telemand.<instance>" (mode 0640) holding the given rings. Refuses (ShmError kBusy,
  /// naming the owner pid) while another live process owns it; replaces a dead owner's segment.
  /// The owner holds an advisory lock on the segment for its whole life.
  static Segment create(const std::string& instance, const std::vector<RingSpec>& rings, unsigned mode = 0640);
  /// Maps an existing segment; checks magic, layout version and fingerprint.
  static Segment attach(const std::string& instance, bool writable = false);
  /// "/telemand.<instance>"
  static std::string object_name(const std::string& instance);

  Segment(Segment&&) noexcept;
  Segment& operator=(Segment&&) noexcept;
  Segment(const Segment&) = delete;
  Segment& operator=(const Segment&) = delete;
  ~Segment();  // unmaps; the owner also unlinks

  SegmentHeader& header() const noexcept TELEMAND_NONBLOCKING;
  /// Ring by name; throws ShmError kNoSuchRing. Checks the record fingerprint when given.
  RawRing ring(std::string_view name, std::uint64_t expected_fingerprint = 0) const;
  std::vector<RingDirectoryEntry> directory() const;
  /// True when the owner process runs: kill(owner_pid, 0) succeeds and /proc/<pid>/stat does
  /// not show a zombie ('Z') or dead ('X') process — for inspectors (docs/shm.md "Liveness").
  bool owner_alive() const noexcept;
  /// Owner: stores CLOCK_MONOTONIC ns in header.heartbeat_ns; call at >= 10 Hz. noexcept, no syscall.
  void heartbeat(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING;

  /// Owner: publishes the life-cycle state (header.state). noexcept, no syscall.
  void set_state(SegmentState state) noexcept TELEMAND_NONBLOCKING;
  /// Creator: pid of the dead owner whose stale segment create() unlinked and replaced; 0 when
  /// nothing was replaced, -1 when the stale object had no readable header.
  int replaced_stale_pid() const noexcept;
  /// Creator: "replaced stale segment of dead pid N" (empty when nothing was replaced).
  const std::string& notice() const noexcept;
  bool is_owner() const noexcept;
  bool writable() const noexcept;
  /// Shared-memory object name, e.g. "/telemand.default".
  const std::string& name() const noexcept;
  std::size_t size_bytes() const noexcept;

 private:
  friend class RequestChannel;
  Segment() = default;
  static Segment create_object(const std::string& object, const std::string& instance,
                               const std::vector<RingSpec>& rings, unsigned mode);
  static Segment attach_object(const std::string& object, const std::string& instance, bool writable);
  struct Impl;
  Impl* impl_ = nullptr;
};

/// Single-writer (or multi-writer: tickets by fetch_add) broadcast ring. The writer never waits.
/// Needs a writable mapping (the owner, or attach(instance, /*writable=*/true)).
template <class T>
class RingWriter {
 public:
  RingWriter() = default;
  /// Throws ShmError kFingerprintMismatch when the ring holds another record type.
  explicit RingWriter(RawRing ring);
  /// Publishes one record; overwrites the oldest when readers lag. On a multi-writer ring a
  /// record is dropped (never interleaved) if another writer still occupies its slot a full lap
  /// later. Realtime context: noexcept, lock-free, no allocation, no syscall.
  void publish(const T& record) noexcept TELEMAND_NONBLOCKING;
  std::uint64_t published() const noexcept TELEMAND_NONBLOCKING;

 private:
  RawRing ring_;
};

/// One reader's cursor. Readers never disturb the writer or each other.
template <class T>
class RingReader {
 public:
  enum class Result { kOk, kEmpty };
  RingReader() = default;
  /// Starts at the oldest record still in the ring (from_oldest) or at the next new one.
  /// Throws ShmError kFingerprintMismatch when the ring holds another record type.
  explicit RingReader(RawRing ring, bool from_oldest = false);
  /// Copies the next record into out. Records overwritten before they were read are skipped and
  /// counted in lost() (exactly, for a single writer). A record whose writer is mid-publish is
  /// waited for (kEmpty), not skipped. Realtime context: noexcept, no allocation, no syscall.
  Result try_read(T& out) noexcept TELEMAND_NONBLOCKING;
  /// Copies the newest record (skipping, without counting as lost). False when none yet.
  /// Realtime context.
  bool read_latest(T& out) noexcept TELEMAND_NONBLOCKING;
  /// Skips the next record when the writer of its ticket has not completed it although its
  /// ticket was taken (a writer that died or was stopped mid-publish, or a multi-writer record
  /// dropped on a slot collision, see docs/shm.md). Counts it as lost. Returns true when skipped.
  /// Use after the writers are known to be done, or after a timeout. noexcept, no syscall.
  bool skip_stalled() noexcept TELEMAND_NONBLOCKING;
  std::uint64_t lost() const noexcept TELEMAND_NONBLOCKING { return lost_; }
  std::uint64_t next_index() const noexcept TELEMAND_NONBLOCKING { return next_; }

 private:
  RawRing ring_;
  std::uint64_t next_ = 0;
  std::uint64_t lost_ = 0;
};

/// The rings the daemon creates in its segment (docs/shm.md "Rings of the daemon"), in order:
/// cmd.left, cmd.right, fb.left, fb.right, sample.<arm> x4, [sim.<arm> x4], events, replies
/// (names: ring_names.hpp). The daemon appends its own "status" ring of DaemonStatus, and in the
/// roles operator and avatar the "link" ring of LinkQuality.
std::vector<RingSpec> daemon_ring_specs(bool with_sim);
inline constexpr std::uint32_t kRequestsCapacity = 64;

/// telemandctl -> daemon requests: the separate segment "/telemand.<instance>.req" (mode 0660,
/// group-writable, while the state segment stays read-only for the group) holding one
/// multi-writer ring "requests" of Request (capacity 64).
class RequestChannel {
 public:
  /// Daemon side: creates the request segment (same busy/stale rules as Segment::create).
  static RequestChannel create(const std::string& instance, unsigned mode = 0660);
  /// telemandctl side: maps the request segment writable; ShmError kNoDaemon when missing.
  static RequestChannel attach(const std::string& instance);
  /// "/telemand.<instance>.req"
  static std::string object_name(const std::string& instance);

  /// Daemon: next request, in send order. Skips (and counts in lost()) a ticket whose sender
  /// stalled mid-send for longer than stall_timeout_ns. noexcept; clock_gettime only.
  bool try_pop(Request& out, std::uint64_t stall_timeout_ns = 1'000'000'000) noexcept;
  /// telemandctl: enqueues a request; false when the daemon has marked the segment stopped.
  /// Requests are never blocked; if more than 64 are pending the oldest are lost. noexcept.
  bool send(const Request& request) noexcept;
  std::uint64_t lost() const noexcept { return reader_.lost(); }
  Segment& segment() noexcept { return segment_; }

 private:
  explicit RequestChannel(Segment segment);
  Segment segment_;
  RawRing ring_;
  RingReader<Request> reader_;
  RingWriter<Request> writer_;
  std::uint64_t stalled_ticket_ = ~std::uint64_t{0};
  std::uint64_t stalled_since_ns_ = 0;
};

}  // namespace telemand::shm

#include "telemand/shm/detail/ring_impl.hpp"
