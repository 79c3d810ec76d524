// telemandctl record: every record of the chosen rings to one CSV file (one record type) or one
// MCAP file (every ring, a channel each: channels.hpp, mcap_writer.hpp), lossless while the
// poll loop keeps up (ring capacity 4096 = 4 s of headroom at 1 kHz); the file is written by a
// thread of its own so that a stalling disk does not stop the reading.
#include <cerrno>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "channels.hpp"
#include "common.hpp"
#include "format.hpp"
#include "mcap_writer.hpp"
#include "record_types.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

constexpr std::size_t kFlushBytes = 1u << 20;      // write in 1 MiB chunks
constexpr std::size_t kMaxRecordsPerDrain = 1024;  // bound the buffer between flushes
constexpr double kLivenessPeriodS = 0.1;

enum class FileFormat { kCsv, kMcap };

struct RecordOptions {
  std::optional<double> duration_s;
  std::optional<FileFormat> format;  // default: by the --out extension (.mcap), else CSV
  channels::Encoding encoding = channels::Encoding::kCdr;
  mcap::Compression compression = mcap::Compression::kZstd;
  std::string out;
  std::vector<std::string> rings;
  bool strict = false;
  long poll_ms = 2;
};

RecordOptions parse(const Options& opt) {
  RecordOptions r;
  ArgCursor args("record", opt.args);
  while (!args.done()) {
    if (auto v = args.option("--duration")) {
      r.duration_s = parse_seconds("record", "--duration", *v);
    } else if (auto f = args.option("--format")) {
      if (*f == "csv") {
        r.format = FileFormat::kCsv;
      } else if (*f == "mcap") {
        r.format = FileFormat::kMcap;
      } else {
        throw CtlError(kExitUsage, "record: --format expects csv or mcap, got '" + *f + "'");
      }
    } else if (auto e = args.option("--encoding")) {
      r.encoding = channels::parse_encoding(*e, "record: --encoding");
    } else if (auto c = args.option("--compression")) {
      r.compression = mcap::parse_compression(*c, "record: --compression");
    } else if (auto o = args.option("--out")) {
      r.out = *o;
    } else if (auto l = args.option("--rings")) {
      std::size_t start = 0;
      while (start <= l->size()) {
        const std::size_t comma = l->find(',', start);
        const std::string name = l->substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        if (!name.empty()) r.rings.push_back(name);
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      if (r.rings.empty()) throw CtlError(kExitUsage, "record: --rings needs at least one ring name");
    } else if (auto p = args.option("--poll-ms")) {
      r.poll_ms = parse_long("record", "--poll-ms", *p, 1, 10000);
    } else if (args.flag("--strict")) {
      r.strict = true;
    } else {
      args.unexpected();
    }
  }
  if (r.out.empty()) throw CtlError(kExitUsage, "record: --out FILE.csv is required (--out - for stdout)");
  if (!r.format) {
    const bool mcap_ext = r.out.size() >= 5 && r.out.compare(r.out.size() - 5, 5, ".mcap") == 0;
    r.format = mcap_ext ? FileFormat::kMcap : FileFormat::kCsv;
  }
  return r;
}

/// The CSV file, written by a thread of its own: the drain loop only formats into 1 MiB chunks
/// and hands them over, so a disk that stalls for a while (page-cache write-back, a slow
/// medium) delays the file, not the reading of the rings (4 s of headroom at 1 kHz). Up to
/// kMaxQueuedBytes wait in memory; beyond that the drain loop waits for the disk.
class Output {
 public:
  explicit Output(const std::string& path) : path_(path) {
    if (path == "-") {
      file_ = stdout;
    } else {
      file_ = std::fopen(path.c_str(), "w");
      if (file_ == nullptr) {
        throw CtlError(kExitFailure, "record: cannot write '" + path + "': " + std::strerror(errno));
      }
    }
    buffer_.reserve(kFlushBytes + (1u << 16));
    writer_ = std::thread([this] { write_loop(); });
  }
  ~Output() {
    stop_writer();
    if (file_ != nullptr && file_ != stdout) std::fclose(file_);
  }
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;

  std::string& buffer() { return buffer_; }
  void flush_if_full() {
    if (buffer_.size() >= kFlushBytes) flush();
  }
  /// Hands the buffer to the writer thread.
  void flush() {
    if (buffer_.empty()) return;
    std::unique_lock<std::mutex> lock(mutex_);
    space_.wait(lock, [this] { return queued_bytes_ < kMaxQueuedBytes || !error_.empty(); });
    if (!error_.empty()) throw CtlError(kExitFailure, error_);
    queued_bytes_ += buffer_.size();
    queue_.push_back(std::move(buffer_));
    lock.unlock();
    work_.notify_one();
    buffer_ = std::string();
    buffer_.reserve(kFlushBytes + (1u << 16));
  }
  /// Writes everything, closes the file; throws on a write error.
  void close() {
    flush();
    stop_writer();
    if (!error_.empty()) throw CtlError(kExitFailure, error_);
    const bool ok = file_ == stdout ? std::fflush(file_) == 0 : std::fclose(file_) == 0;
    file_ = nullptr;
    if (!ok) throw CtlError(kExitFailure, "record: writing '" + path_ + "' failed: " + std::strerror(errno));
  }

 private:
  static constexpr std::size_t kMaxQueuedBytes = std::size_t{256} << 20;  // ~23 s of samples at 1 kHz x 4

  void write_loop() {
    for (;;) {
      std::string chunk;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        work_.wait(lock, [this] { return !queue_.empty() || done_; });
        if (queue_.empty()) return;  // done and drained
        chunk = std::move(queue_.front());
        queue_.pop_front();
      }
      const bool ok = error_.empty() && std::fwrite(chunk.data(), 1, chunk.size(), file_) == chunk.size();
      std::lock_guard<std::mutex> lock(mutex_);
      if (!ok && error_.empty()) error_ = "record: writing '" + path_ + "' failed: " + std::strerror(errno);
      queued_bytes_ -= chunk.size();
      space_.notify_one();
    }
  }
  void stop_writer() {
    if (!writer_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    work_.notify_one();
    writer_.join();
  }

  std::string path_;
  std::FILE* file_ = nullptr;
  std::string buffer_;  // being filled by the drain loop
  std::mutex mutex_;    // guards queue_, queued_bytes_, done_, error_
  std::condition_variable work_, space_;
  std::deque<std::string> queue_;
  std::size_t queued_bytes_ = 0;
  bool done_ = false;
  std::string error_;
  std::thread writer_;
};

/// Polls until --duration, a stop signal or the daemon going away, calling drain_all each
/// poll and once more at the end; returns the "went away" message (empty otherwise).
template <class Drain>
std::string poll_loop(const Attached& a, const RecordOptions& r, std::uint64_t start_ns, Drain&& drain_all) {
  const double poll_s = static_cast<double>(r.poll_ms) * 1e-3;
  const std::uint64_t end_ns = r.duration_s ? start_ns + static_cast<std::uint64_t>(*r.duration_s * 1e9) : UINT64_MAX;
  std::uint64_t next_liveness_ns = start_ns;
  std::string gone_message;
  for (;;) {
    drain_all();
    const std::uint64_t now = monotonic_ns();
    if (now >= end_ns || stop_requested()) break;
    if (now >= next_liveness_ns) {
      next_liveness_ns = now + static_cast<std::uint64_t>(kLivenessPeriodS * 1e9);
      if (daemon_gone(liveness(a))) {
        gone_message = strf(
            "record: daemon pid %d of instance '%s' went away after %.1f s of recording; the file "
            "holds everything it published until then",
            a.segment.header().owner_pid, a.instance.c_str(), static_cast<double>(now - start_ns) * 1e-9);
        break;
      }
    }
    sleep_s(poll_s);
  }
  drain_all();  // what was published up to the stop moment
  return gone_message;
}

/// The closing report: "recorded N records (per ring: R n, ...), lost L"; returns L.
template <class Sources>
std::uint64_t report(const Sources& sources) {
  std::uint64_t total = 0, lost = 0;
  std::string per_ring;
  for (const auto& [name, s] : sources) {
    total += s->count();
    lost += s->lost();
    if (!per_ring.empty()) per_ring += ", ";
    per_ring += name + " " + std::to_string(s->count());
    if (s->lost() != 0) per_ring += " (lost " + std::to_string(s->lost()) + ")";
  }
  std::fprintf(stderr, "recorded %llu records (per ring: %s), lost %llu\n", static_cast<unsigned long long>(total),
               per_ring.c_str(), static_cast<unsigned long long>(lost));
  return lost;
}

/// record --format mcap: every known ring (or --rings) as one channel each of one MCAP file.
int record_mcap(const RecordOptions& r, const Attached& a) {
  const auto dir = a.segment.directory();
  std::vector<channels::Channel> chans;
  try {
    chans = channels::channels_of(dir, r.encoding, r.rings);
  } catch (const CtlError& e) {
    throw CtlError(e.exit_code(), "record: " + std::string(e.what()) + " in instance '" + a.instance + "'");
  }
  if (chans.empty()) {
    throw CtlError(kExitFailure, "record: instance '" + a.instance +
                                     "' has no ring of a record type this telemandctl knows (rings: " + ring_list(dir) +
                                     ")");
  }
  // Readers start at the next record, so the file holds exactly what is published from now on.
  std::vector<std::pair<std::string, std::unique_ptr<channels::ChannelReader>>> readers;
  readers.reserve(chans.size());
  for (const auto& c : chans) readers.emplace_back(c.ring, c.open(a.segment));
  const std::uint64_t start_ns = monotonic_ns();

  install_stop_signals();
  Output out(r.out);
  mcap::WriterOptions wo;
  wo.profile = "";
  wo.library = std::string("telemand ") + TELEMAND_VERSION_STRING;
  wo.compression = r.compression;
  mcap::Writer writer(
      [&out](std::string_view bytes) {
        out.buffer().append(bytes);
        out.flush_if_full();
      },
      wo);
  std::vector<std::pair<const channels::Schema*, std::uint16_t>> schema_ids;
  std::vector<std::uint16_t> channel_ids;
  std::vector<std::uint32_t> sequence(chans.size(), 0);
  for (const auto& c : chans) {
    std::uint16_t sid = 0;
    for (const auto& [schema, id] : schema_ids) {
      if (schema == c.schema) sid = id;
    }
    if (sid == 0) {
      sid = writer.add_schema(c.schema->name, c.schema->encoding, c.schema->data);
      schema_ids.emplace_back(c.schema, sid);
    }
    channel_ids.push_back(writer.add_channel(sid, c.topic, c.message_encoding));
  }

  std::string message;
  message.reserve(std::size_t{16} << 10);
  // log_time is the run clock (docs/recording.md): stamp_ns, except in lockstep runs for the
  // status and devices records, which are stamped with CLOCK_MONOTONIC: a status record gives
  // its sim_time_ns, a devices record (published with each status record) its stamp moved by the
  // latest status record's CLOCK_MONOTONIC - run clock difference.
  std::int64_t monotonic_minus_run = 0;
  auto drain_all = [&] {
    for (std::size_t i = 0; i < readers.size(); ++i) {
      channels::ChannelReader& reader = *readers[i].second;
      const std::string& type = chans[i].record_type;
      std::uint64_t stamp = 0;
      for (std::size_t n = 0; n < kMaxRecordsPerDrain && reader.next(message, stamp); ++n) {
        std::uint64_t log_time = stamp;
        if (type == "DaemonStatus") {
          log_time = reader.run_time_ns();
          monotonic_minus_run = static_cast<std::int64_t>(stamp - log_time);
        } else if (type == "DeviceTable") {
          log_time = stamp - static_cast<std::uint64_t>(monotonic_minus_run);
        }
        writer.add_message(channel_ids[i], ++sequence[i], log_time, stamp, message);
      }
    }
  };
  const std::string gone_message = poll_loop(a, r, start_ns, drain_all);
  writer.finish();
  out.close();

  if (!gone_message.empty()) std::fprintf(stderr, "telemandctl: %s\n", gone_message.c_str());
  const std::uint64_t lost = report(readers);
  return r.strict && lost > 0 ? kExitFailure : kExitOk;
}

}  // namespace

int cmd_record(const Options& opt) {
  const RecordOptions r = parse(opt);
  const Attached a = attach_daemon(opt.instance, true);
  if (r.format == FileFormat::kMcap) return record_mcap(r, a);
  const auto dir = a.segment.directory();
  // Resolve the rings and their record type; one CSV holds one record type.
  struct Chosen {
    std::string name;
    const RecordType* type;
  };
  std::vector<Chosen> chosen;
  if (r.rings.empty()) {
    for (const auto& e : dir) {
      const std::string name = entry_name(e);
      if (name.rfind(shm::kSampleRingPrefix, 0) == 0 && carries<shm::ArmSample>(e))
        chosen.push_back({name, record_type_of(e)});
    }
    if (chosen.empty()) {
      throw CtlError(kExitFailure,
                     "record: instance '" + a.instance + "' has no sample.* rings (rings: " + ring_list(dir) + ")");
    }
  } else {
    for (const std::string& name : r.rings) {
      const auto* e = find_entry(dir, name);
      if (e == nullptr) {
        throw CtlError(kExitUsage, "record: no ring '" + name + "' in instance '" + a.instance +
                                       "' (rings: " + ring_list(dir) + ")");
      }
      const RecordType* type = record_type_of(*e);
      if (type == nullptr) {
        throw CtlError(kExitIncompatible, "record: ring '" + name +
                                              "' carries a record type this telemandctl does not know "
                                              "(type fingerprint " +
                                              strf("0x%016llx", static_cast<unsigned long long>(e->type_fingerprint)) +
                                              "); use the telemandctl of that telemand build");
      }
      for (const Chosen& c : chosen) {
        if (c.name == name) throw CtlError(kExitUsage, "record: ring '" + name + "' given twice");
        if (c.type != type) {
          throw CtlError(kExitUsage, "record: rings of different record types cannot share one CSV ('" + c.name +
                                         "' is " + c.type->name + ", '" + name + "' is " + type->name +
                                         "); record them in separate runs");
        }
      }
      chosen.push_back({name, type});
    }
  }

  // Readers start at the next record, so the file holds exactly what is published from now on.
  std::vector<std::unique_ptr<CsvSource>> sources;
  sources.reserve(chosen.size());
  for (const Chosen& c : chosen) sources.push_back(c.type->make_source(a.segment.ring(c.name), c.name));
  const std::uint64_t start_ns = monotonic_ns();

  install_stop_signals();
  Output out(r.out);
  out.buffer() += chosen.front().type->csv_header;
  out.buffer() += '\n';

  auto drain_all = [&] {
    for (auto& s : sources) {
      while (s->drain(out.buffer(), kMaxRecordsPerDrain) == kMaxRecordsPerDrain) out.flush_if_full();
      out.flush_if_full();
    }
  };
  const std::string gone_message = poll_loop(a, r, start_ns, drain_all);
  out.close();

  if (!gone_message.empty()) std::fprintf(stderr, "telemandctl: %s\n", gone_message.c_str());
  std::vector<std::pair<std::string, const CsvSource*>> named;
  named.reserve(sources.size());
  for (const auto& s : sources) named.emplace_back(s->ring_name(), s.get());
  const std::uint64_t lost = report(named);
  return r.strict && lost > 0 ? kExitFailure : kExitOk;
}

}  // namespace telemandctl
