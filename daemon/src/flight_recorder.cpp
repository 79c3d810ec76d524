#include "telemand/daemon/flight_recorder.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <thread>

#include "channels.hpp"
#include "mcap_writer.hpp"
#include "telemand/shm/clock.hpp"
#include "telemand/shm/events.hpp"
#include "telemand/shm/ring_names.hpp"

namespace telemand::daemon {

namespace fs = std::filesystem;
namespace ch = telemandctl::channels;
namespace mcap = telemandctl::mcap;

const char* flight_trigger_name(FlightTrigger t) noexcept {
  switch (t) {
    case FlightTrigger::kStop:
      return "stop";
    case FlightTrigger::kFault:
      return "fault";
    case FlightTrigger::kLinkDown:
      return "link_down";
    case FlightTrigger::kOverrun:
      return "overrun";
    case FlightTrigger::kDump:
      return "dump";
  }
  return "unknown";
}

// --- RecordWindow --------------------------------------------------------------------------------

RecordWindow::RecordWindow(std::uint32_t record_size, std::uint64_t capacity)
    : record_size_(record_size),
      capacity_(std::max<std::uint64_t>(capacity, 1)),
      words_(2 + record_size / 8),
      // Value-initialised: every page is written here, at start, not by the first pushes.
      slots_(std::make_unique<std::uint64_t[]>(capacity_ * words_)) {
  if (record_size % 8 != 0) throw std::invalid_argument("RecordWindow: record size not a multiple of 8");
}

void RecordWindow::push(const void* record, std::uint64_t log_time_ns, std::uint64_t publish_time_ns) noexcept {
  const std::uint64_t h = head_.load(std::memory_order_relaxed);
  // A seqlock per store: `started_` (here the slot's first word, below) tells a copier that the
  // slot is being rewritten before any of its words changes.
  started_.store(h + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  std::uint64_t* s = &slots_[(h % capacity_) * words_];
  std::atomic_ref<std::uint64_t>(s[0]).store(log_time_ns, std::memory_order_relaxed);
  std::atomic_ref<std::uint64_t>(s[1]).store(publish_time_ns, std::memory_order_relaxed);
  const auto* p = static_cast<const unsigned char*>(record);
  for (std::uint64_t w = 0; w + 2 < words_; ++w) {
    std::uint64_t v = 0;
    std::memcpy(&v, p + w * 8, 8);
    std::atomic_ref<std::uint64_t>(s[2 + w]).store(v, std::memory_order_relaxed);
  }
  head_.store(h + 1, std::memory_order_release);
}

std::uint64_t RecordWindow::oldest() const noexcept {
  const std::uint64_t h = pushed();
  return h > capacity_ ? h - capacity_ : 0;
}

bool RecordWindow::copy(std::uint64_t index, void* out, std::uint64_t& log_time_ns,
                        std::uint64_t& publish_time_ns) const noexcept {
  const std::uint64_t h = head_.load(std::memory_order_acquire);
  // Completed pushes are the indices below h; index + capacity reuses this slot.
  if (index >= h || index + capacity_ < h) return false;
  std::uint64_t* s = &slots_[(index % capacity_) * words_];
  log_time_ns = std::atomic_ref<std::uint64_t>(s[0]).load(std::memory_order_relaxed);
  publish_time_ns = std::atomic_ref<std::uint64_t>(s[1]).load(std::memory_order_relaxed);
  auto* p = static_cast<unsigned char*>(out);
  for (std::uint64_t w = 0; w + 2 < words_; ++w) {
    const std::uint64_t v = std::atomic_ref<std::uint64_t>(s[2 + w]).load(std::memory_order_relaxed);
    std::memcpy(p + w * 8, &v, 8);
  }
  std::atomic_thread_fence(std::memory_order_acquire);
  // A push started since (index + capacity or later) may have changed the words read.
  return index + capacity_ >= started_.load(std::memory_order_relaxed);
}

// --- capacities, overrun bursts, file names, budget ------------------------------------------------

namespace {

bool arm_present(const DaemonConfig& cfg, std::uint32_t i) {
  const bool op = i < 2;
  return cfg.arms[i].present && (cfg.role == Role::kBoth || (cfg.role == Role::kOperator) == op);
}

bool starts_with(const std::string& s, const char* prefix) {
  return s.rfind(prefix, 0) == 0;
}

}  // namespace

std::uint64_t flight_capacity(const DaemonConfig& cfg, const std::string& ring) {
  const double window_ns = cfg.flight_recorder.seconds * 1e9 + static_cast<double>(kHeadroomNs);
  const auto per_cycle = static_cast<std::uint64_t>(std::ceil(window_ns / static_cast<double>(cfg.period_ns)));
  if (ring == shm::kEventsRing || ring == shm::kRepliesRing) return kEventRecords;
  if (ring == shm::kStatusRing || ring == shm::kDevicesRing)
    return static_cast<std::uint64_t>(std::ceil(window_ns * 10.0 / 1e9)) + 1;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const auto id = static_cast<shm::ArmId>(i);
    if (ring == shm::sample_ring_name(id) || ring == shm::sim_ring_name(id)) return arm_present(cfg, i) ? per_cycle : 1;
  }
  for (std::uint32_t side = 0; side < 2; ++side) {
    if (ring == shm::command_ring_name(side) || ring == shm::feedback_ring_name(side))
      return arm_present(cfg, side) || arm_present(cfg, side + 2) ? per_cycle : 1;
  }
  return per_cycle;  // link and any other ring: at most one record per period
}

bool OverrunBurst::update(std::uint64_t now_ns, std::uint64_t misses) noexcept {
  // Baseline: the newest record at or before now - 1 s; none (the first second): 0 at the start.
  std::uint64_t base = 0;
  const std::size_t stored = std::min(count_, kHistory);
  bool found = false;
  for (std::size_t k = 0; k < stored; ++k) {
    const std::size_t at = (count_ - 1 - k) % kHistory;
    if (now_ns >= 1'000'000'000ull && time_[at] <= now_ns - 1'000'000'000ull) {
      base = misses_[at];
      found = true;
      break;
    }
  }
  if (!found && count_ > kHistory) base = misses_[count_ % kHistory];  // history shorter than 1 s: its oldest
  time_[count_ % kHistory] = now_ns;
  misses_[count_ % kHistory] = misses;
  ++count_;
  const bool burst = threshold_ > 0 && misses >= base && misses - base >= threshold_;
  const bool fire = burst && !in_burst_;
  in_burst_ = burst;
  return fire;
}

std::string flight_file_name(const std::string& instance, std::uint64_t wall_ns, FlightTrigger trigger) {
  const auto secs = static_cast<std::time_t>(wall_ns / 1'000'000'000ull);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%S", &tm);
  char ms[8];
  std::snprintf(ms, sizeof ms, ".%03uZ", static_cast<unsigned>((wall_ns / 1'000'000ull) % 1000));
  return "flight-" + instance.substr(0, 24) + "-" + stamp + ms + "-" + flight_trigger_name(trigger) + ".mcap";
}

std::vector<FlightFile> flight_files(const std::string& directory, const std::string& instance) {
  // Instance names are [A-Za-z0-9_-]: nothing to escape. The time part must follow the instance,
  // so "flight-a-..." never matches the files of instance "a-b".
  const std::regex pattern("^flight-" + instance.substr(0, 24) +
                           R"(-(\d{8}T\d{6}\.\d{3}Z)-(stop|fault|link_down|overrun|dump)(-(\d+))?\.mcap$)");
  struct Entry {
    std::string stamp;
    unsigned long n;
    FlightFile file;
  };
  std::vector<Entry> found;
  std::error_code ec;
  for (fs::directory_iterator it(directory, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::smatch m;
    if (!std::regex_match(name, m, pattern)) continue;
    std::error_code sec;
    if (!it->is_regular_file(sec)) continue;
    const std::uint64_t size = it->file_size(sec);
    if (sec) continue;
    found.push_back({m[1].str(), m[4].matched ? std::stoul(m[4].str()) : 0ul, {name, size}});
  }
  std::sort(found.begin(), found.end(), [](const Entry& a, const Entry& b) {
    if (a.stamp != b.stamp) return a.stamp < b.stamp;
    if (a.n != b.n) return a.n < b.n;
    return a.file.name < b.file.name;
  });
  std::vector<FlightFile> out;
  out.reserve(found.size());
  for (auto& e : found) out.push_back(std::move(e.file));
  return out;
}

std::vector<std::string> enforce_disk_budget(const std::string& directory, const std::string& instance,
                                             std::uint64_t budget_bytes, std::uint64_t incoming) {
  const std::vector<FlightFile> files = flight_files(directory, instance);
  std::uint64_t total = incoming;
  for (const FlightFile& f : files) total += f.bytes;
  std::vector<std::string> removed;
  for (const FlightFile& f : files) {
    if (total <= budget_bytes) break;
    std::error_code ec;
    if (fs::remove(fs::path(directory) / f.name, ec)) {
      removed.push_back(f.name);
      total -= f.bytes;
    }
  }
  return removed;
}

// --- FlightRecorder --------------------------------------------------------------------------------

namespace {

constexpr std::uint64_t kSettleNs = 200'000'000ull;  // run clock after a trigger before it is written
constexpr std::size_t kMaxQueued = 4;                // pending triggers; more merge into the newest
constexpr std::size_t kMaxKinds = 5;

struct Trigger {
  std::uint64_t id = 0;
  std::uint64_t t_ns = 0;     // run clock: the window ends here
  std::uint64_t wall_ns = 0;  // CLOCK_REALTIME when accepted (the file name)
  std::array<FlightTrigger, kMaxKinds> kinds{};
  std::size_t n_kinds = 0;
  std::uint64_t merged = 0;  // triggers merged into this one
  void add(FlightTrigger k) {
    for (std::size_t i = 0; i < n_kinds; ++i) {
      if (kinds[i] == k) return;
    }
    if (n_kinds < kMaxKinds) kinds[n_kinds++] = k;
  }
  std::string kinds_text() const {
    std::string s;
    for (std::size_t i = 0; i < n_kinds; ++i) s += (i ? "+" : "") + std::string(flight_trigger_name(kinds[i]));
    return s;
  }
};

std::uint64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string number_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

std::string mb_text(std::uint64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f MB", static_cast<double>(bytes) * 1e-6);
  return b;
}

}  // namespace

struct FlightRecorder::Impl {
  struct Chan {
    ch::Channel channel;
    std::unique_ptr<ch::ChannelReader> reader;
    std::unique_ptr<RecordWindow> window;
    bool per_cycle = false, events = false, status = false, devices = false;
  };

  FlightRecorderConfig cfg;
  std::string instance;
  EventFn event;
  LogFn log;
  std::uint64_t window_ns = 0;
  std::vector<Chan> chans;
  std::vector<std::uint64_t> scratch;  // one record of the largest size (8-byte words)
  std::array<OverrunBurst, shm::kNumArms> bursts{OverrunBurst(0), OverrunBurst(0), OverrunBurst(0), OverrunBurst(0)};

  // Reader side (one thread at a time: the reader thread, or the lockstep loop, then finish()).
  std::uint64_t max_seen_ns = 0;  // the newest log time of a per cycle ring
  std::int64_t monotonic_minus_run = 0;
  std::vector<Trigger> armed;  // accepted, waiting for kSettleNs of run clock
  bool have_last = false;
  std::uint64_t last_t_ns = 0, last_id = 0, next_id = 1;
  std::atomic<bool> dump_requested{false};

  // Writer side.
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Trigger> queue;  // guarded by mutex
  bool stopping = false;      // guarded by mutex: the writer ends when the queue is empty
  std::thread writer, reader_thread;
  std::atomic<bool> reader_stop{false};
  std::atomic<std::uint64_t> files{0};
  bool finished = false;

  void add_trigger(FlightTrigger kind, std::uint64_t t_ns);
  void release_armed(bool all);
  void poll();
  void write_loop();
  void write(const Trigger& t);
};

void FlightRecorder::Impl::add_trigger(FlightTrigger kind, std::uint64_t t_ns) {
  const std::uint64_t gap = t_ns > last_t_ns ? t_ns - last_t_ns : last_t_ns - t_ns;
  if (have_last && gap < kMergeNs) {
    for (Trigger& a : armed) {
      if (a.id == last_id) {
        a.add(kind);
        ++a.merged;
        return;
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    for (Trigger& q : queue) {
      if (q.id == last_id) {
        q.add(kind);
        ++q.merged;
      }
    }
    return;  // already being written (or written): that file covers it
  }
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (queue.size() + armed.size() >= kMaxQueued) {
      Trigger& newest = armed.empty() ? queue.back() : armed.back();
      newest.add(kind);
      ++newest.merged;
      return;
    }
  }
  Trigger t;
  t.id = next_id++;
  t.t_ns = t_ns;
  t.wall_ns = realtime_ns();
  t.add(kind);
  armed.push_back(t);
  have_last = true;
  last_t_ns = t_ns;
  last_id = t.id;
}

void FlightRecorder::Impl::release_armed(bool all) {
  std::vector<Trigger> ready;
  for (auto it = armed.begin(); it != armed.end();) {
    const bool dump = it->n_kinds > 0 && it->kinds[0] == FlightTrigger::kDump;
    if (all || dump || max_seen_ns >= it->t_ns + kSettleNs) {
      ready.push_back(*it);
      it = armed.erase(it);
    } else {
      ++it;
    }
  }
  if (ready.empty()) return;
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (auto& t : ready) queue.push_back(t);
  }
  cv.notify_all();
}

void FlightRecorder::Impl::poll() {
  for (Chan& c : chans) {
    std::uint64_t stamp = 0;
    while (c.reader->next_raw(scratch.data(), stamp)) {
      // log_time as `telemandctl record --format mcap` gives it (docs/recording.md).
      std::uint64_t log_time = stamp;
      if (c.status) {
        log_time = c.reader->run_time_ns();
        monotonic_minus_run = static_cast<std::int64_t>(stamp - log_time);
      } else if (c.devices) {
        log_time = stamp - static_cast<std::uint64_t>(monotonic_minus_run);
      }
      c.window->push(scratch.data(), log_time, stamp);
      if (c.per_cycle) max_seen_ns = std::max(max_seen_ns, log_time);
      if (c.events) {
        shm::Event e{};
        std::memcpy(&e, scratch.data(), sizeof e);
        if (e.code == shm::kEventLinkDown) {
          add_trigger(FlightTrigger::kLinkDown, e.stamp_ns);
        } else if (e.arm < shm::kNumArms && e.to_state != e.from_state) {
          if (e.to_state == static_cast<std::uint32_t>(shm::ArmState::kStopped))
            add_trigger(FlightTrigger::kStop, e.stamp_ns);
          if (e.to_state == static_cast<std::uint32_t>(shm::ArmState::kFault))
            add_trigger(FlightTrigger::kFault, e.stamp_ns);
        }
      }
      if (c.status) {
        shm::DaemonStatus s{};
        std::memcpy(&s, scratch.data(), sizeof s);
        for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
          if ((s.arm_mask & (1u << i)) == 0) continue;
          if (bursts[i].update(log_time, s.arms[i].deadline_misses)) add_trigger(FlightTrigger::kOverrun, log_time);
        }
      }
    }
  }
  // A dump ends at the newest record read: in lockstep the last cycle of the chunk just run.
  if (dump_requested.exchange(false)) add_trigger(FlightTrigger::kDump, max_seen_ns);
  release_armed(false);
}

void FlightRecorder::Impl::write_loop() {
  for (;;) {
    Trigger t;
    {
      std::unique_lock<std::mutex> lock(mutex);
      cv.wait(lock, [this] { return !queue.empty() || stopping; });
      if (queue.empty()) return;
      t = queue.front();
      queue.pop_front();
    }
    try {
      write(t);
    } catch (const std::exception& e) {
      log("error", std::string("flight recorder: ") + e.what());
      event(shm::kEventFlightRecordFailed, shm::EventSeverity::kError,
            t.kinds_text() + ": " + std::string(e.what()).substr(0, 80));
    }
  }
}

void FlightRecorder::Impl::write(const Trigger& t) {
  const std::uint64_t lo = t.t_ns >= window_ns ? t.t_ns - window_ns : 0;
  mcap::WriterOptions wo;
  wo.profile = "";
  wo.library = std::string("telemand ") + TELEMAND_VERSION_STRING;
  wo.compression = mcap::Compression::kZstd;
  std::string bytes;
  mcap::Writer writer([&bytes](std::string_view b) { bytes.append(b); }, wo);
  // Schemas and channels in the order `telemandctl record --format mcap` adds them.
  std::vector<std::pair<const ch::Schema*, std::uint16_t>> schema_ids;
  std::vector<std::uint16_t> channel_ids;
  for (const Chan& c : chans) {
    std::uint16_t sid = 0;
    for (const auto& [schema, id] : schema_ids) {
      if (schema == c.channel.schema) sid = id;
    }
    if (sid == 0) {
      sid = writer.add_schema(c.channel.schema->name, c.channel.schema->encoding, c.channel.schema->data);
      schema_ids.emplace_back(c.channel.schema, sid);
    }
    channel_ids.push_back(writer.add_channel(sid, c.channel.topic, c.channel.message_encoding));
  }
  // A cursor per channel over [oldest, pushed) as the write starts; messages merged by log time.
  struct Cursor {
    std::uint64_t next = 0, end = 0, log = 0, pub = 0;
    std::vector<std::uint64_t> raw;
    bool has = false;
    std::uint32_t sequence = 0;
  };
  std::vector<Cursor> cur(chans.size());
  std::uint64_t overwritten = 0;
  const auto advance = [&](std::size_t k) {
    Cursor& c = cur[k];
    c.has = false;
    while (c.next < c.end) {
      const std::uint64_t i = c.next++;
      if (!chans[k].window->copy(i, c.raw.data(), c.log, c.pub)) {
        ++overwritten;
        continue;
      }
      if (c.log < lo || c.log > t.t_ns) continue;
      c.has = true;
      return;
    }
  };
  for (std::size_t k = 0; k < chans.size(); ++k) {
    cur[k].raw.resize(chans[k].window->record_size() / 8 + 1);
    cur[k].end = chans[k].window->pushed();
    cur[k].next = chans[k].window->oldest();
    advance(k);
  }
  std::string message;
  std::uint64_t first = ~std::uint64_t{0}, last = 0;
  for (;;) {
    std::size_t best = chans.size();
    for (std::size_t k = 0; k < chans.size(); ++k) {
      if (cur[k].has && (best == chans.size() || cur[k].log < cur[best].log)) best = k;
    }
    if (best == chans.size()) break;
    Cursor& c = cur[best];
    ch::serialize(chans[best].channel.record_type, chans[best].channel.encoding, c.raw.data(), message);
    writer.add_message(channel_ids[best], ++c.sequence, c.log, c.pub, message);
    first = std::min(first, c.log);
    last = std::max(last, c.log);
    advance(best);
  }
  writer.finish();

  const auto budget = static_cast<std::uint64_t>(cfg.disk_budget_mb * 1e6);
  std::string name = flight_file_name(instance, t.wall_ns, t.kinds[0]);
  if (bytes.size() > budget) {
    const std::string text = name + ": " + mb_text(bytes.size()) + " over flight_recorder.disk_budget_mb: not written";
    log("error", "flight recorder: " + text);
    event(shm::kEventFlightRecordFailed, shm::EventSeverity::kError, text);
    return;
  }
  for (const std::string& removed : enforce_disk_budget(cfg.directory, instance, budget, bytes.size()))
    log("info", "flight recorder: removed " + removed + " (flight_recorder.disk_budget_mb " +
                    number_text(cfg.disk_budget_mb) + ")");
  // A name already taken (two files within a millisecond) gets "-2", "-3", ...
  for (int n = 2; fs::exists(fs::path(cfg.directory) / name); ++n)
    name = name.substr(0, name.rfind(flight_trigger_name(t.kinds[0]))) + flight_trigger_name(t.kinds[0]) + "-" +
           std::to_string(n) + ".mcap";
  const fs::path final_path = fs::path(cfg.directory) / name;
  const fs::path part = fs::path(cfg.directory) / ("." + name + ".part");
  {
    std::ofstream out(part, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      const std::string why = std::strerror(errno);
      std::error_code ec;
      fs::remove(part, ec);
      throw std::runtime_error("cannot write " + part.string() + ": " + why);
    }
  }
  std::error_code ec;
  fs::rename(part, final_path, ec);
  if (ec) throw std::runtime_error("cannot rename " + part.string() + ": " + ec.message());
  files.fetch_add(1, std::memory_order_relaxed);
  char span[96];
  std::snprintf(span, sizeof span, "log time %.3f .. %.3f s, trigger at %.3f s",
                first == ~std::uint64_t{0} ? 0.0 : static_cast<double>(first) * 1e-9, static_cast<double>(last) * 1e-9,
                static_cast<double>(t.t_ns) * 1e-9);
  log("info", "flight recorder: wrote " + final_path.string() + " (" + t.kinds_text() +
                  "): " + std::to_string(writer.message_count()) + " messages, " + mb_text(bytes.size()) + ", " + span +
                  (overwritten ? "; " + std::to_string(overwritten) + " records overwritten before written" : ""));
  event(shm::kEventFlightRecord, shm::EventSeverity::kInfo, name + " (" + t.kinds_text() + ")");
}

FlightRecorder::FlightRecorder(const DaemonConfig& cfg, const shm::Segment& segment, EventFn event, LogFn log)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.cfg = cfg.flight_recorder;
  m.instance = cfg.instance;
  m.event = std::move(event);
  m.log = log;
  m.window_ns = static_cast<std::uint64_t>(std::llround(m.cfg.seconds * 1e9));
  for (auto& b : m.bursts) b = OverrunBurst(m.cfg.overrun_burst);

  const std::string& dir = m.cfg.directory;
  std::error_code ec;
  if (!fs::exists(dir, ec)) fs::create_directories(dir, ec);
  std::string problem;
  if (ec) {
    problem = ec.message();
  } else if (!fs::is_directory(dir, ec)) {
    problem = "not a directory";
  } else if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    problem = std::strerror(errno);
  }
  if (!problem.empty()) {
    throw ConfigError(cfg.where("flight_recorder.directory") + ": expected a writable directory for the flight " +
                      "recorder (or flight_recorder.enabled: false), found '" + dir + "': " + problem);
  }

  std::uint32_t largest = 8;
  for (ch::Channel& c : ch::channels_of(segment.directory(), ch::Encoding::kCdr)) {
    Impl::Chan k;
    const std::string ring = c.ring;
    k.events = ring == shm::kEventsRing;
    k.status = c.record_type == "DaemonStatus";
    k.devices = c.record_type == "DeviceTable";
    k.per_cycle = starts_with(ring, shm::kSampleRingPrefix) || starts_with(ring, shm::kSimRingPrefix) ||
                  starts_with(ring, "cmd.") || starts_with(ring, "fb.");
    k.window = std::make_unique<RecordWindow>(c.record_size, flight_capacity(cfg, ring));
    k.reader = c.open(segment);
    largest = std::max(largest, c.record_size);
    k.channel = std::move(c);
    m.chans.push_back(std::move(k));
  }
  m.scratch.assign(largest / 8 + 1, 0);
  char text[160];
  std::snprintf(text, sizeof text, "flight recorder: %g s of %zu rings in memory (%s allocated); files to ",
                m.cfg.seconds, m.chans.size(), mb_text(memory_bytes()).c_str());
  m.log("info", text + dir + " (flight_recorder.disk_budget_mb " + number_text(m.cfg.disk_budget_mb) + ")");
}

FlightRecorder::~FlightRecorder() {
  try {
    finish();
  } catch (...) {  // NOLINT(bugprone-empty-catch): nothing to report to at destruction
  }
}

void FlightRecorder::start(bool own_reader) {
  Impl& m = *impl_;
  m.writer = std::thread([&m] { m.write_loop(); });
  pthread_setname_np(m.writer.native_handle(), "tm-flight-wr");
  if (own_reader) {
    m.reader_thread = std::thread([&m] {
      while (!m.reader_stop.load(std::memory_order_relaxed)) {
        m.poll();
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    pthread_setname_np(m.reader_thread.native_handle(), "tm-flight");
  }
}

void FlightRecorder::poll() {
  impl_->poll();
}

void FlightRecorder::request_dump() noexcept {
  impl_->dump_requested.store(true, std::memory_order_relaxed);
}

void FlightRecorder::finish() {
  Impl& m = *impl_;
  if (m.finished) return;
  m.finished = true;
  m.reader_stop.store(true);
  if (m.reader_thread.joinable()) m.reader_thread.join();
  m.poll();
  m.release_armed(true);
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.stopping = true;
  }
  m.cv.notify_all();
  if (m.writer.joinable()) {
    m.writer.join();
  } else {
    m.write_loop();  // never started: write what is pending here
  }
}

std::uint64_t FlightRecorder::memory_bytes() const noexcept {
  std::uint64_t n = impl_->scratch.size() * 8;
  for (const auto& c : impl_->chans) n += c.window->bytes();
  return n;
}

std::uint64_t FlightRecorder::files_written() const noexcept {
  return impl_->files.load(std::memory_order_relaxed);
}

}  // namespace telemand::daemon
