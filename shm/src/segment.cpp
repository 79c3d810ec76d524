// Creation, attachment and validation of a telemand shared-memory segment (docs/shm.md).
#include "telemand/shm/segment.hpp"

#include <fcntl.h>
#include <pwd.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <new>
#include <set>
#include <utility>

namespace telemand::shm {
namespace {

constexpr std::size_t kAlign = 64;
constexpr std::size_t kMaxInstanceLen = 48;
constexpr std::uint32_t kMaxRecordSize = 1u << 20;
constexpr std::uint32_t kMaxCapacity = 1u << 24;
// Bounded retries of create(): each retry follows a create/unlink race with another process
// or a short wait for a peer that holds the lock while initialising or replacing a segment.
constexpr int kMaxCreateAttempts = 200;
constexpr long kBusyRetrySleepNs = 2'000'000;

static_assert(sizeof(SegmentHeader) == 192 && offsetof(SegmentHeader, heartbeat_ns) == 128);
static_assert(sizeof(RingDirectoryEntry) == 64);
static_assert(sizeof(RingHeader) == 128 && offsetof(RingHeader, write_index) == 64);
static_assert(std::atomic<std::uint64_t>::is_always_lock_free && std::atomic<std::uint32_t>::is_always_lock_free,
              "shm header atomics must be lock-free to work across processes");

std::size_t align_up(std::size_t v, std::size_t a) {
  return (v + a - 1) / a * a;
}

std::string errno_text(int err) {
  char buf[128];
  // GNU strerror_r returns the message pointer (may not use buf).
  return std::string(strerror_r(err, buf, sizeof buf));
}

[[noreturn]] void throw_system(const std::string& what, int err) {
  throw ShmError(ShmError::Code::kSystem, what + ": " + errno_text(err));
}

void validate_instance(const std::string& instance) {
  bool ok = !instance.empty() && instance.size() <= kMaxInstanceLen;
  for (char c : instance) {
    const bool allowed =
        (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
    ok = ok && allowed;
  }
  if (!ok) {
    throw ShmError(ShmError::Code::kInvalidArgument,
                   "invalid instance name '" + instance + "': use 1 to 48 characters from A-Z a-z 0-9 _ -");
  }
}

std::string dev_shm_path(const std::string& object) {
  return "/dev/shm" + object;
}

std::string hex64(std::uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016" PRIx64, v);
  return buf;
}

// True when the object name still refers to the file open as fd (nobody unlinked/replaced it).
bool still_linked(int fd, const std::string& object) {
  struct stat by_fd{};
  struct stat by_path{};
  if (fstat(fd, &by_fd) != 0 || stat(dev_shm_path(object).c_str(), &by_path) != 0) return false;
  return by_fd.st_dev == by_path.st_dev && by_fd.st_ino == by_path.st_ino;
}

// Owner pid recorded in an existing object's header, or -1 when it has no readable header.
int read_owner_pid(int fd) {
  unsigned char raw[sizeof(SegmentHeader)];
  const ssize_t n = pread(fd, raw, sizeof raw, 0);
  if (n != static_cast<ssize_t>(sizeof raw)) return -1;
  std::int32_t pid = 0;
  std::memcpy(&pid, raw + offsetof(SegmentHeader, owner_pid), sizeof pid);
  return pid > 0 ? pid : -1;
}

bool process_alive(int pid) {
  return pid > 0 && (kill(pid, 0) == 0 || errno == EPERM);
}

// State letter of a process from /proc/<pid>/stat ("pid (comm) S ..."; comm may hold spaces and
// parentheses, so the state follows the last ')'). 0 when unreadable.
char process_state(int pid) {
  char path[32];
  std::snprintf(path, sizeof path, "/proc/%d/stat", pid);
  const int fd = open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return 0;
  char buf[512];
  const ssize_t n = read(fd, buf, sizeof buf - 1);
  close(fd);
  if (n <= 0) return 0;
  buf[n] = '\0';
  const char* close_paren = std::strrchr(buf, ')');
  if (close_paren == nullptr || close_paren[1] != ' ') return 0;
  return close_paren[2];
}

// The owner as an inspector judges it (docs/shm.md "Liveness"): kill(pid, 0) succeeds (or is
// refused with EPERM) and the process is not a zombie ('Z') or dead ('X'). A killed daemon stays
// a zombie until its parent reaps it; kill(pid, 0) succeeds on a zombie.
bool process_running(int pid) {
  if (!process_alive(pid)) return false;
  const char state = process_state(pid);
  return state != 'Z' && state != 'X';
}

// "nobody (uid 65534)", or "uid 1234" for a uid without a passwd entry.
std::string user_text(uid_t uid) {
  passwd pw{};
  passwd* found = nullptr;
  char buf[1024];
  std::string id = "uid " + std::to_string(uid);
  if (getpwuid_r(uid, &pw, buf, sizeof buf, &found) == 0 && found != nullptr && found->pw_name != nullptr) {
    return std::string(found->pw_name) + " (" + id + ")";
  }
  return id;
}

// An existing object is ours to judge (a lock holder's pid from its header, or stale and to be
// replaced) only when it is a regular file of this process's user: anything in /dev/shm that
// another user created says nothing about our instance, and its header may be forged.
void refuse_unless_ours(const struct stat& st, const std::string& path, const std::string& instance) {
  const uid_t self = geteuid();
  if (!S_ISREG(st.st_mode)) {
    throw ShmError(ShmError::Code::kBusy, path + " exists but is not a regular file (owner " + user_text(st.st_uid) +
                                              "): refusing to use it for instance '" + instance +
                                              "'; remove it or use --instance to start another");
  }
  if (st.st_uid != self) {
    throw ShmError(ShmError::Code::kBusy,
                   path + " belongs to user " + user_text(st.st_uid) + ", not to this daemon's user " +
                       user_text(self) + ": refusing to use or remove another user's object for instance '" + instance +
                       "'; remove it (after checking what created it) or use --instance to start another");
  }
}

std::uint64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}

struct PlannedRing {
  RingSpec spec;
  std::uint32_t capacity = 0;
  std::uint32_t stride = 0;
  std::uint64_t offset = 0;
};

struct Plan {
  std::vector<PlannedRing> rings;
  std::uint64_t directory_offset = 0;
  std::uint64_t total_size = 0;
};

Plan plan_layout(const std::vector<RingSpec>& specs) {
  Plan plan;
  std::set<std::string> names;
  plan.directory_offset = align_up(sizeof(SegmentHeader), kAlign);
  std::uint64_t at = align_up(plan.directory_offset + specs.size() * sizeof(RingDirectoryEntry), kAlign);
  for (const RingSpec& s : specs) {
    const std::string where = "ring spec '" + s.name + "': ";
    if (s.name.empty() || s.name.size() >= kRingNameLen) {
      throw ShmError(ShmError::Code::kInvalidArgument,
                     where + "name must have 1 to " + std::to_string(kRingNameLen - 1) + " characters");
    }
    if (!names.insert(s.name).second) {
      throw ShmError(ShmError::Code::kInvalidArgument, where + "duplicate ring name");
    }
    if (s.record_size == 0 || s.record_size % 8 != 0 || s.record_size > kMaxRecordSize) {
      throw ShmError(ShmError::Code::kInvalidArgument, where + "record_size " + std::to_string(s.record_size) +
                                                           " must be a non-zero multiple of 8 up to " +
                                                           std::to_string(kMaxRecordSize));
    }
    if (s.capacity == 0 || s.capacity > kMaxCapacity) {
      throw ShmError(ShmError::Code::kInvalidArgument, where + "capacity " + std::to_string(s.capacity) +
                                                           " must be in 1.." + std::to_string(kMaxCapacity));
    }
    PlannedRing r;
    r.spec = s;
    r.capacity = std::bit_ceil(s.capacity);
    r.stride = detail::slot_stride_for(s.record_size);
    r.offset = at;
    at = align_up(at + sizeof(RingHeader) + std::uint64_t{r.capacity} * r.stride, kAlign);
    plan.rings.push_back(std::move(r));
  }
  const long page = sysconf(_SC_PAGESIZE);
  plan.total_size = align_up(at, page > 0 ? static_cast<std::size_t>(page) : 4096);
  return plan;
}

}  // namespace

struct Segment::Impl {
  int fd = -1;
  std::byte* base = nullptr;
  std::size_t size = 0;
  bool owner = false;
  bool writable = false;
  std::string object;
  std::string instance;
  int replaced_stale_pid = 0;
  std::string notice;

  ~Impl() {
    if (base != nullptr) {
      if (owner) {
        auto* h = reinterpret_cast<SegmentHeader*>(base);
        // release: readers that see "stopped" also see every record published before
        h->state.store(static_cast<std::uint32_t>(SegmentState::kStopped), std::memory_order_release);
      }
      munmap(base, size);
    }
    if (fd >= 0) {
      // Unlink only our own object: a successor may already have replaced a segment we no
      // longer own (it cannot while we hold the lock, but a forked child may outlive us).
      if (owner && still_linked(fd, object)) shm_unlink(object.c_str());
      close(fd);  // releases the flock
    }
  }
};

std::string Segment::object_name(const std::string& instance) {
  validate_instance(instance);
  return "/telemand." + instance;
}

Segment Segment::create(const std::string& instance, const std::vector<RingSpec>& rings, unsigned mode) {
  return create_object(object_name(instance), instance, rings, mode);
}

Segment Segment::attach(const std::string& instance, bool writable) {
  return attach_object(object_name(instance), instance, writable);
}

Segment Segment::create_object(const std::string& object, const std::string& instance,
                               const std::vector<RingSpec>& rings, unsigned mode) {
  validate_instance(instance);
  const Plan plan = plan_layout(rings);
  const std::string path = dev_shm_path(object);
  int replaced_pid = 0;

  for (int attempt = 0; attempt < kMaxCreateAttempts; ++attempt) {
    int fd = shm_open(object.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, mode);
    if (fd >= 0) {
      // Lock, then check the name still refers to our file: a peer that found our fresh object
      // unlocked may have judged it stale and unlinked it before we locked.
      if (flock(fd, LOCK_EX | LOCK_NB) != 0 || !still_linked(fd, object)) {
        close(fd);
        continue;
      }
      Segment seg;
      seg.impl_ = new Impl;
      Impl& m = *seg.impl_;
      m.fd = fd;
      m.owner = true;
      m.writable = true;
      m.object = object;
      m.instance = instance;
      m.replaced_stale_pid = replaced_pid;
      if (replaced_pid > 0) {
        m.notice = "replaced stale segment " + path + " of dead pid " + std::to_string(replaced_pid);
      } else if (replaced_pid < 0) {
        m.notice = "replaced stale segment " + path + " (no readable header)";
      }
      // fchmod: shm_open's mode is filtered by the umask; the permissions are part of the contract.
      if (fchmod(fd, mode) != 0) throw_system("fchmod " + path, errno);
      if (ftruncate(fd, static_cast<off_t>(plan.total_size)) != 0) {
        throw_system("ftruncate " + path + " to " + std::to_string(plan.total_size) + " bytes", errno);
      }
      void* p = mmap(nullptr, plan.total_size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
      if (p == MAP_FAILED) throw_system("mmap " + path, errno);
      m.base = static_cast<std::byte*>(p);
      m.size = plan.total_size;

      auto* h = new (m.base) SegmentHeader{};
      h->owner_pid = getpid();  // first, so that a concurrent creator can name us while we initialise
      // Zero-fill explicitly (ftruncate already gives zeros): it also faults every page in now,
      // not in the first real-time cycles.
      std::memset(m.base + sizeof(SegmentHeader), 0, plan.total_size - sizeof(SegmentHeader));
      h->layout_version = kLayoutVersion;
      h->header_size = sizeof(SegmentHeader);
      h->layout_fingerprint = layout_fingerprint();
      h->total_size = plan.total_size;
      h->ring_count = static_cast<std::uint32_t>(plan.rings.size());
      h->directory_offset = plan.directory_offset;
      h->start_realtime_ns = realtime_ns();
      std::memcpy(h->instance, instance.data(), instance.size());
      auto* dir = reinterpret_cast<RingDirectoryEntry*>(m.base + plan.directory_offset);
      for (std::size_t i = 0; i < plan.rings.size(); ++i) {
        const PlannedRing& r = plan.rings[i];
        const std::uint32_t flags = r.spec.multi_writer ? kRingMultiWriter : 0;
        RingDirectoryEntry& e = *new (&dir[i]) RingDirectoryEntry{};
        std::memcpy(e.name, r.spec.name.data(), r.spec.name.size());
        e.offset = r.offset;
        e.type_fingerprint = r.spec.type_fingerprint;
        e.record_size = r.spec.record_size;
        e.capacity = r.capacity;
        e.slot_stride = r.stride;
        e.flags = flags;
        auto* rh = new (m.base + r.offset) RingHeader{};
        rh->record_size = r.spec.record_size;
        rh->capacity = r.capacity;
        rh->slot_stride = r.stride;
        rh->flags = flags;
        rh->type_fingerprint = r.spec.type_fingerprint;
      }
      // The magic goes in last: an attacher that sees it sees a complete header and directory.
      std::atomic_thread_fence(std::memory_order_release);
      std::memcpy(h->magic, kMagic, sizeof kMagic);
      return seg;
    }
    if (errno != EEXIST) throw_system("cannot create shared memory " + path, errno);

    // Read-only is enough to lock, read the header and judge the object; shm_open never follows
    // a symbolic link.
    fd = shm_open(object.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK, 0);
    if (fd < 0) {
      const int err = errno;
      if (err == ENOENT) continue;  // removed between our two opens: try creating again
      struct stat by_path{};
      if (err == EACCES && lstat(path.c_str(), &by_path) == 0) refuse_unless_ours(by_path, path, instance);
      throw_system("cannot open existing " + path + " to check whether its owner is alive", err);
    }
    struct stat existing{};
    if (fstat(fd, &existing) != 0) {
      const int err = errno;
      close(fd);
      throw_system("fstat " + path, err);
    }
    try {
      refuse_unless_ours(existing, path, instance);
    } catch (...) {
      close(fd);
      throw;
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const int pid = read_owner_pid(fd);
      close(fd);
      if (err != EWOULDBLOCK) throw_system("flock " + path, err);
      if (process_alive(pid) || attempt + 1 == kMaxCreateAttempts) {
        throw ShmError(ShmError::Code::kBusy, "instance '" + instance + "' is already running (pid " +
                                                  (pid > 0 ? std::to_string(pid) : std::string("unknown")) +
                                                  "); use --instance to start another");
      }
      // Locked by a process that is not a live owner: a peer initialising or replacing it.
      const timespec pause{0, kBusyRetrySleepNs};
      nanosleep(&pause, nullptr);
      continue;
    }
    // Unlocked: its owner died without cleaning up. Remove it (we hold the lock and the name
    // is still this file, so no live owner can lose its segment) and create a fresh one.
    if (still_linked(fd, object)) {
      replaced_pid = read_owner_pid(fd);
      shm_unlink(object.c_str());
    }
    close(fd);
  }
  throw ShmError(ShmError::Code::kSystem, "could not create " + path + " after " + std::to_string(kMaxCreateAttempts) +
                                              " attempts: other processes keep creating and removing it");
}

Segment Segment::attach_object(const std::string& object, const std::string& instance, bool writable) {
  validate_instance(instance);
  const std::string path = dev_shm_path(object);
  const int fd = shm_open(object.c_str(), (writable ? O_RDWR : O_RDONLY) | O_CLOEXEC, 0);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) {
      throw ShmError(ShmError::Code::kNoDaemon, "no telemand instance '" + instance + "' is running (no " + path + ")");
    }
    if (err == EACCES) {
      struct stat st{};
      std::string detail;
      if (stat(path.c_str(), &st) == 0) {
        char buf[96];
        std::snprintf(buf, sizeof buf, " (owner uid %u, group gid %u, mode %04o)", static_cast<unsigned>(st.st_uid),
                      static_cast<unsigned>(st.st_gid), static_cast<unsigned>(st.st_mode & 07777));
        detail = buf;
      }
      throw ShmError(ShmError::Code::kSystem, "permission denied opening " + path + detail + " for " +
                                                  (writable ? "writing" : "reading") +
                                                  ": run as the daemon's user or a member of its group");
    }
    throw_system("cannot open " + path, err);
  }
  Segment seg;
  seg.impl_ = new Impl;
  Impl& m = *seg.impl_;
  m.fd = fd;
  m.writable = writable;
  m.object = object;
  m.instance = instance;

  struct stat st{};
  if (fstat(fd, &st) != 0) throw_system("fstat " + path, errno);
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size < sizeof(SegmentHeader)) {
    throw ShmError(ShmError::Code::kBadMagic, path + " is " + std::to_string(size) +
                                                  " bytes, smaller than a segment header (" +
                                                  std::to_string(sizeof(SegmentHeader)) +
                                                  "): not a telemand segment, or its daemon is still starting");
  }
  void* p = mmap(nullptr, size, PROT_READ | (writable ? PROT_WRITE : 0), MAP_SHARED, fd, 0);
  if (p == MAP_FAILED) throw_system("mmap " + path, errno);
  m.base = static_cast<std::byte*>(p);
  m.size = size;
  close(m.fd);  // the mapping stays valid; only the owner keeps its fd (for the lock)
  m.fd = -1;

  const auto* h = reinterpret_cast<const SegmentHeader*>(m.base);
  if (std::memcmp(h->magic, kMagic, sizeof kMagic) != 0) {
    const bool zero = std::all_of(h->magic, h->magic + sizeof h->magic, [](char c) { return c == 0; });
    throw ShmError(ShmError::Code::kBadMagic, path + (zero ? " is not initialised yet (daemon still starting?)"
                                                           : " is not a telemand segment (magic is not \"TELEMAND\")"));
  }
  // acquire fence: pairs with the creator's release fence before it wrote the magic
  std::atomic_thread_fence(std::memory_order_acquire);
  if (h->layout_version != kLayoutVersion) {
    throw ShmError(ShmError::Code::kVersionMismatch, path + ": segment layout version " +
                                                         std::to_string(h->layout_version) +
                                                         ", this tool understands " + std::to_string(kLayoutVersion));
  }
  if (h->header_size != sizeof(SegmentHeader) || h->layout_fingerprint != layout_fingerprint()) {
    throw ShmError(ShmError::Code::kFingerprintMismatch,
                   path + ": segment layout fingerprint " + hex64(h->layout_fingerprint) + " (header " +
                       std::to_string(h->header_size) + " bytes), this tool expects " + hex64(layout_fingerprint()) +
                       " (header " + std::to_string(sizeof(SegmentHeader)) +
                       " bytes): daemon and tool were built from different record layouts; rebuild both");
  }
  const auto corrupt = [&](const std::string& why) {
    return ShmError(ShmError::Code::kBadMagic, path + " is corrupt: " + why);
  };
  if (h->total_size > size) {
    throw corrupt("header says " + std::to_string(h->total_size) + " bytes, object has " + std::to_string(size));
  }
  if (h->directory_offset % kAlign != 0 ||
      h->directory_offset + std::uint64_t{h->ring_count} * sizeof(RingDirectoryEntry) > h->total_size) {
    throw corrupt("ring directory outside the segment");
  }
  const auto* dir = reinterpret_cast<const RingDirectoryEntry*>(m.base + h->directory_offset);
  for (std::uint32_t i = 0; i < h->ring_count; ++i) {
    const RingDirectoryEntry& e = dir[i];
    const std::string name(e.name, strnlen(e.name, kRingNameLen));
    if (e.capacity == 0 || !std::has_single_bit(e.capacity) || e.slot_stride < e.record_size + detail::kSlotSeqBytes ||
        e.offset % kAlign != 0 ||
        e.offset + sizeof(RingHeader) + std::uint64_t{e.capacity} * e.slot_stride > h->total_size) {
      throw corrupt("ring '" + name + "' has an invalid directory entry");
    }
    const auto* rh = reinterpret_cast<const RingHeader*>(m.base + e.offset);
    if (rh->record_size != e.record_size || rh->capacity != e.capacity || rh->slot_stride != e.slot_stride ||
        rh->type_fingerprint != e.type_fingerprint) {
      throw corrupt("ring '" + name + "' header disagrees with its directory entry");
    }
  }
  return seg;
}

Segment::Segment(Segment&& other) noexcept : impl_(std::exchange(other.impl_, nullptr)) {}

Segment& Segment::operator=(Segment&& other) noexcept {
  if (this != &other) {
    delete impl_;
    impl_ = std::exchange(other.impl_, nullptr);
  }
  return *this;
}

Segment::~Segment() {
  delete impl_;
}

SegmentHeader& Segment::header() const noexcept TELEMAND_NONBLOCKING {
  return *reinterpret_cast<SegmentHeader*>(impl_->base);
}

std::vector<RingDirectoryEntry> Segment::directory() const {
  const SegmentHeader& h = header();
  const auto* dir = reinterpret_cast<const RingDirectoryEntry*>(impl_->base + h.directory_offset);
  return std::vector<RingDirectoryEntry>(dir, dir + h.ring_count);
}

RawRing Segment::ring(std::string_view name, std::uint64_t expected_fingerprint) const {
  const SegmentHeader& h = header();
  const auto* dir = reinterpret_cast<const RingDirectoryEntry*>(impl_->base + h.directory_offset);
  std::string known;
  for (std::uint32_t i = 0; i < h.ring_count; ++i) {
    const std::string_view entry_name(dir[i].name, strnlen(dir[i].name, kRingNameLen));
    if (entry_name == name) {
      if (expected_fingerprint != 0 && dir[i].type_fingerprint != expected_fingerprint) {
        throw ShmError(ShmError::Code::kFingerprintMismatch,
                       "ring '" + std::string(name) + "' in " + dev_shm_path(impl_->object) +
                           " holds records with fingerprint " + hex64(dir[i].type_fingerprint) + ", expected " +
                           hex64(expected_fingerprint) + " (different record type or layout)");
      }
      std::byte* at = impl_->base + dir[i].offset;
      return RawRing(reinterpret_cast<RingHeader*>(at), at + sizeof(RingHeader));
    }
    known += (known.empty() ? "" : ", ") + std::string(entry_name);
  }
  throw ShmError(ShmError::Code::kNoSuchRing, "segment " + dev_shm_path(impl_->object) + " has no ring '" +
                                                  std::string(name) + "' (rings: " + known + ")");
}

bool Segment::owner_alive() const noexcept {
  if (impl_->owner) return true;
  return process_running(header().owner_pid);
}

void Segment::heartbeat(std::uint64_t now_ns) noexcept TELEMAND_NONBLOCKING {
  // relaxed: a standalone timestamp; no other data is published through it
  header().heartbeat_ns.store(now_ns, std::memory_order_relaxed);
}

void Segment::set_state(SegmentState state) noexcept TELEMAND_NONBLOCKING {
  // release: an inspector reading "running"/"stopped" (acquire) sees the records written before
  header().state.store(static_cast<std::uint32_t>(state), std::memory_order_release);
}

int Segment::replaced_stale_pid() const noexcept {
  return impl_->replaced_stale_pid;
}
const std::string& Segment::notice() const noexcept {
  return impl_->notice;
}
bool Segment::is_owner() const noexcept {
  return impl_->owner;
}
bool Segment::writable() const noexcept {
  return impl_->writable;
}
const std::string& Segment::name() const noexcept {
  return impl_->object;
}
std::size_t Segment::size_bytes() const noexcept {
  return impl_->size;
}

namespace detail {

void check_ring_type(const RawRing& ring, std::uint32_t record_size, std::uint64_t fingerprint, const char* role) {
  if (!ring.valid()) {
    throw ShmError(ShmError::Code::kNoSuchRing, std::string("ring ") + role + " built from an empty RawRing");
  }
  const RingHeader& h = *ring.header();
  if (h.record_size != record_size || h.type_fingerprint != fingerprint) {
    throw ShmError(ShmError::Code::kFingerprintMismatch,
                   std::string("ring ") + role + " type mismatch: ring holds " + std::to_string(h.record_size) +
                       "-byte records with fingerprint " + hex64(h.type_fingerprint) + ", this " + role + " expects " +
                       std::to_string(record_size) + " bytes, " + hex64(fingerprint));
  }
}

}  // namespace detail
}  // namespace telemand::shm
