// Channels: one per ring of an attached segment whose record type this build knows, as MCAP
// (record --format mcap) and the Foxglove live server (serve) publish them. A channel has a topic,
// a schema (name, encoding, text) and a message encoding; a ChannelReader reads its ring and turns
// each record into message bytes. Schemas and messages are generated from the same visitors as
// the CSV columns (fields.hpp, layout_fields.hpp: every field of the shm layout tables), so a new
// record field reaches every format without new code. docs/recording.md describes the result.
//
// Stable interface (used by record, serve and the daemon's flight recorder):
//   Encoding                      kCdr: schema "ros2msg", messages "cdr" (the default);
//                                 kJson: schema "jsonschema", messages "json"
//   topic_of(ring)                "/telemand/" + ring name with '.' replaced by '/':
//                                 "sample.avatar_left" -> "/telemand/sample/avatar_left",
//                                 "events" -> "/telemand/events"
//   channels_of(entries, enc, names)
//                                 the Channel of each ring (directory order; names: only those,
//                                 in the given order, each must exist and be of a known type)
//   Channel::open(segment)        a ChannelReader from the next record published on
//   ChannelReader::next(out, stamp)
//                                 replaces out with the next record's message bytes (buffer
//                                 reused: no allocation once its capacity suffices) and gives
//                                 the record's stamp_ns; false when no new record
//   ChannelReader::next_raw(out, stamp)
//                                 the next record's bytes as in the ring (no serialization)
//   ChannelReader::lost()         records overwritten before they were read (RingReader::lost)
//   ChannelReader::run_time_ns()  the last record's time on the run clock (see there)
//   serialize(type_name, enc, raw, out)
//                                 one raw record (record_size bytes) of that type to message bytes
//
// ros2msg + CDR: each record is one flat message "telemand_shm/msg/<RecordType>"; a field per
// CSV column stem (same names), in CSV order: integers as uint32/int32/uint64/int64 (their C++
// type), doubles as float64, double arrays as fixed-size float64[N] (N = the CSV columns
// <stem>_<suffix>), enumerated labels and text as string. Messages are CDR (XCDR1) little
// endian: the 4-byte encapsulation header 00 01 00 00, then the fields, each aligned to its size
// (8 for 64-bit, 4 for 32-bit and string lengths) from the end of that header; a string is a
// uint32 length counting the terminating NUL, the bytes, the NUL.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "telemand/shm/segment.hpp"

namespace telemandctl::channels {

enum class Encoding { kCdr, kJson };

/// "cdr" / "json" -> Encoding; throws CtlError (usage) naming the accepted values.
Encoding parse_encoding(std::string_view text, std::string_view context);

/// Reads one ring from the next record on and serializes each record.
class ChannelReader {
 public:
  virtual ~ChannelReader() = default;
  /// The next record's message bytes into out (out is replaced; its capacity is reused) and its
  /// stamp_ns; false when no new record is published.
  virtual bool next(std::string& out, std::uint64_t& stamp_ns) = 0;
  /// The next record as it is in the ring (record_size bytes into out) and its stamp_ns, without
  /// serializing it (the daemon's flight recorder serializes when it writes); false when no new
  /// record is published. Allocates nothing.
  virtual bool next_raw(void* out, std::uint64_t& stamp_ns) = 0;
  /// Records overwritten before they were read.
  virtual std::uint64_t lost() const = 0;
  /// The run-clock time of the record next() returned last: its stamp_ns, except for a
  /// DaemonStatus of a lockstep run (clock_mode 1), whose stamp_ns is CLOCK_MONOTONIC while the
  /// run clock is simulated time: its sim_time_ns (docs/shm.md "Time base of stamp_ns").
  virtual std::uint64_t run_time_ns() const = 0;
  /// Records returned by next().
  std::uint64_t count() const { return count_; }

 protected:
  std::uint64_t count_ = 0;
};

struct Schema {
  std::string name;      // "telemand_shm/msg/ArmSample"
  std::string encoding;  // "ros2msg" | "jsonschema"
  std::string data;      // the schema text
};

struct Channel {
  std::string ring;         // ring name, "sample.avatar_left"
  std::string topic;        // topic_of(ring)
  std::string record_type;  // C++ record type name, "ArmSample"
  std::uint32_t record_size = 0;
  const Schema* schema = nullptr;  // shared by the channels of one record type; lives forever
  std::string message_encoding;    // "cdr" | "json"
  Encoding encoding = Encoding::kCdr;
  /// A reader of this channel's ring in `segment` (which must outlive it), starting at the next
  /// record published.
  std::unique_ptr<ChannelReader> open(const telemand::shm::Segment& segment) const;
};

std::string topic_of(std::string_view ring);

/// The schema of a known record type ("ArmSample", ...); nullptr when unknown.
const Schema* schema_of(std::string_view record_type, Encoding encoding);

/// Channels of the directory entries whose record type this build knows, in directory order.
/// With names: exactly those rings, in that order; an unknown name (CtlError usage) or a ring of
/// an unknown record type (CtlError incompatible) is refused with the ring list / fingerprint.
std::vector<Channel> channels_of(const std::vector<telemand::shm::RingDirectoryEntry>& directory, Encoding encoding,
                                 const std::vector<std::string>& names = {});

/// One raw record of `record_type` (record_size bytes, any alignment) to message bytes (out is
/// replaced). False when the type is unknown.
bool serialize(std::string_view record_type, Encoding encoding, const void* raw, std::string& out);

/// stamp_ns of a raw record of `record_type` (its layout table's "stamp_ns" field); 0 when none.
std::uint64_t stamp_of(std::string_view record_type, const void* raw);

}  // namespace telemandctl::channels
