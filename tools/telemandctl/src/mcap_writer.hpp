// A writer of MCAP files (https://mcap.dev/spec, major version 0), written here from the
// specification because Debian ships no C++ MCAP library. It writes
//   magic, Header, then Chunks (Schema, Channel and Message records, compressed with zstd or
//   stored uncompressed), each followed by one MessageIndex per channel of the chunk, DataEnd
//   (with the CRC32 of the data section), the summary section (Schema, Channel, Statistics,
//   ChunkIndex records, grouped by opcode), one SummaryOffset per group, Footer (summary CRC32),
//   magic.
// Output goes to a sink in pieces (a chunk and its indexes at a time), so the caller decides how
// bytes reach the disk (telemandctl record hands them to its writer thread). Buffers are reused:
// adding a message allocates nothing once the chunk buffer and the per-channel indexes have grown
// to their steady size. Not thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace telemandctl::mcap {

inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

enum class Compression { kNone, kZstd };

/// "zstd" / "none" (or "") -> Compression; throws CtlError (usage) naming the accepted values.
Compression parse_compression(std::string_view text, std::string_view context);

/// CRC-32 (ISO-HDLC / zlib: reflected polynomial 0xEDB88320, initial and final XOR 0xFFFFFFFF),
/// continued from `crc` (0 to start).
std::uint32_t crc32(std::uint32_t crc, const void* data, std::size_t size) noexcept;

struct WriterOptions {
  std::string profile;  // Header.profile ("" : no well-known profile)
  std::string library;  // Header.library, e.g. "telemand 0.8.0"
  Compression compression = Compression::kZstd;
  int zstd_level = 3;
  std::size_t chunk_size = std::size_t{1} << 20;  // a chunk is closed when its records exceed this
};

class Writer {
 public:
  using Sink = std::function<void(std::string_view bytes)>;
  /// Writes the magic and the Header to the sink.
  Writer(Sink sink, WriterOptions options);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Returns the schema id (1, 2, ...).
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// Returns the channel id (0, 1, ...). schema_id 0: no schema.
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding);
  /// One Message record into the current chunk (closed and written when full).
  void add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                   std::string_view data);
  /// Writes the open chunk, DataEnd, the summary and the footer. Nothing may be added after.
  void finish();

  std::uint64_t message_count() const { return message_count_; }
  std::uint64_t bytes_written() const { return offset_; }
  std::uint32_t chunk_count() const { return static_cast<std::uint32_t>(chunk_indexes_.size()); }

 private:
  struct SchemaRec {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct ChannelRec {
    std::uint16_t id, schema_id;
    std::string topic, message_encoding;
    std::uint64_t messages = 0;
    std::vector<std::uint64_t> index;  // (log_time, offset) pairs of the open chunk, flattened
  };
  void emit(std::string_view bytes);
  void close_chunk();
  void schema_record(std::string& out, const SchemaRec& s) const;
  void channel_record(std::string& out, const ChannelRec& c) const;

  Sink sink_;
  WriterOptions options_;
  std::uint64_t offset_ = 0;    // bytes given to the sink
  std::uint32_t data_crc_ = 0;  // CRC32 of every byte given to the sink until DataEnd
  std::vector<SchemaRec> schemas_;
  std::vector<ChannelRec> channels_;
  std::string chunk_;  // records of the open chunk, uncompressed
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::string compressed_, out_;            // reused buffers
  std::vector<std::string> chunk_indexes_;  // serialized ChunkIndex records
  void* zstd_ = nullptr;                    // ZSTD_CCtx
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  bool finished_ = false;
};

}  // namespace telemandctl::mcap
