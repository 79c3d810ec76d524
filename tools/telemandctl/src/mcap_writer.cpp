#include "mcap_writer.hpp"

#include <zstd.h>

#include <array>
#include <cstring>

#include "common.hpp"

namespace telemandctl::mcap {

namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

void put_u8(std::string& out, std::uint8_t v) {
  out += static_cast<char>(v);
}
void put_u16(std::string& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFFu);
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFFu);
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out += static_cast<char>((v >> (8 * i)) & 0xFFu);
}
void put_str(std::string& out, std::string_view s) {
  put_u32(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}
/// Opcode and a placeholder for the content length; returns where the length goes.
std::size_t begin_record(std::string& out, std::uint8_t op) {
  put_u8(out, op);
  const std::size_t at = out.size();
  put_u64(out, 0);
  return at;
}
void end_record(std::string& out, std::size_t length_at) {
  const std::uint64_t len = out.size() - (length_at + 8);
  for (int i = 0; i < 8; ++i) out[length_at + i] = static_cast<char>((len >> (8 * i)) & 0xFFu);
}

}  // namespace

std::uint32_t crc32(std::uint32_t crc, const void* data, std::size_t size) noexcept {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = kCrcTable[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

Compression parse_compression(std::string_view text, std::string_view context) {
  if (text == "zstd") return Compression::kZstd;
  if (text == "none" || text.empty()) return Compression::kNone;
  throw CtlError(kExitUsage,
                 std::string(context) + ": unknown compression '" + std::string(text) + "' (expected zstd or none)");
}

Writer::Writer(Sink sink, WriterOptions options) : sink_(std::move(sink)), options_(std::move(options)) {
  chunk_.reserve(options_.chunk_size + (std::size_t{64} << 10));
  if (options_.compression == Compression::kZstd) {
    zstd_ = ZSTD_createCCtx();
    if (zstd_ == nullptr) throw CtlError(kExitFailure, "mcap: cannot create a zstd compression context");
  }
  out_.clear();
  out_.append(kMagic, sizeof kMagic);
  const std::size_t at = begin_record(out_, kHeader);
  put_str(out_, options_.profile);
  put_str(out_, options_.library);
  end_record(out_, at);
  emit(out_);
}

Writer::~Writer() {
  if (zstd_ != nullptr) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_));
}

void Writer::emit(std::string_view bytes) {
  data_crc_ = crc32(data_crc_, bytes.data(), bytes.size());
  offset_ += bytes.size();
  sink_(bytes);
}

void Writer::schema_record(std::string& out, const SchemaRec& s) const {
  const std::size_t at = begin_record(out, kSchema);
  put_u16(out, s.id);
  put_str(out, s.name);
  put_str(out, s.encoding);
  put_str(out, s.data);  // uint32 length-prefixed bytes
  end_record(out, at);
}

void Writer::channel_record(std::string& out, const ChannelRec& c) const {
  const std::size_t at = begin_record(out, kChannel);
  put_u16(out, c.id);
  put_u16(out, c.schema_id);
  put_str(out, c.topic);
  put_str(out, c.message_encoding);
  put_u32(out, 0);  // metadata: empty Map<string, string>
  end_record(out, at);
}

std::uint16_t Writer::add_schema(std::string_view name, std::string_view encoding, std::string_view data) {
  if (schemas_.size() >= 0xFFFEu) throw CtlError(kExitFailure, "mcap: too many schemas");
  schemas_.push_back(
      {static_cast<std::uint16_t>(schemas_.size() + 1), std::string(name), std::string(encoding), std::string(data)});
  schema_record(chunk_, schemas_.back());
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding) {
  if (channels_.size() >= 0xFFFFu) throw CtlError(kExitFailure, "mcap: too many channels");
  ChannelRec c{static_cast<std::uint16_t>(channels_.size()),
               schema_id,
               std::string(topic),
               std::string(message_encoding),
               0,
               {}};
  channel_record(chunk_, c);
  channels_.push_back(std::move(c));
  return channels_.back().id;
}

void Writer::add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
                         std::uint64_t publish_time, std::string_view data) {
  ChannelRec& c = channels_.at(channel_id);
  c.index.push_back(log_time);
  c.index.push_back(chunk_.size());
  const std::size_t at = begin_record(chunk_, kMessage);
  put_u16(chunk_, channel_id);
  put_u32(chunk_, sequence);
  put_u64(chunk_, log_time);
  put_u64(chunk_, publish_time);
  chunk_.append(data);
  end_record(chunk_, at);
  if (!chunk_has_messages_ || log_time < chunk_start_) chunk_start_ = log_time;
  if (!chunk_has_messages_ || log_time > chunk_end_) chunk_end_ = log_time;
  if (message_count_ == 0 || log_time < start_time_) start_time_ = log_time;
  if (message_count_ == 0 || log_time > end_time_) end_time_ = log_time;
  chunk_has_messages_ = true;
  ++c.messages;
  ++message_count_;
  if (chunk_.size() >= options_.chunk_size) close_chunk();
}

void Writer::close_chunk() {
  if (chunk_.empty()) return;
  const std::uint32_t crc = crc32(0, chunk_.data(), chunk_.size());
  std::string_view records = chunk_;
  const char* compression = "";
  if (options_.compression == Compression::kZstd) {
    compressed_.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_), compressed_.data(), compressed_.size(),
                                            chunk_.data(), chunk_.size(), options_.zstd_level);
    if (ZSTD_isError(n) != 0) throw CtlError(kExitFailure, std::string("mcap: zstd: ") + ZSTD_getErrorName(n));
    records = std::string_view(compressed_.data(), n);
    compression = "zstd";
  }
  const std::uint64_t chunk_offset = offset_;
  out_.clear();
  const std::size_t at = begin_record(out_, kChunk);
  put_u64(out_, chunk_has_messages_ ? chunk_start_ : 0);
  put_u64(out_, chunk_has_messages_ ? chunk_end_ : 0);
  put_u64(out_, chunk_.size());
  put_u32(out_, crc);
  put_str(out_, compression);
  put_u64(out_, records.size());
  {
    // The content length covers the records, which are emitted from their own buffer.
    const std::uint64_t len = (out_.size() - (at + 8)) + records.size();
    for (int i = 0; i < 8; ++i) out_[at + i] = static_cast<char>((len >> (8 * i)) & 0xFFu);
  }
  emit(out_);
  emit(records);
  const std::uint64_t chunk_length = offset_ - chunk_offset;

  // One MessageIndex per channel with messages in this chunk, in channel id order.
  out_.clear();
  std::string offsets;  // Map<uint16, uint64> entries of the ChunkIndex
  const std::uint64_t index_start = offset_;
  for (ChannelRec& c : channels_) {
    if (c.index.empty()) continue;
    put_u16(offsets, c.id);
    put_u64(offsets, index_start + out_.size());
    const std::size_t mi = begin_record(out_, kMessageIndex);
    put_u16(out_, c.id);
    put_u32(out_, static_cast<std::uint32_t>(c.index.size() * 8));
    for (std::uint64_t v : c.index) put_u64(out_, v);
    end_record(out_, mi);
    c.index.clear();
  }
  const std::uint64_t index_length = out_.size();
  emit(out_);

  std::string ci;
  const std::size_t ci_at = begin_record(ci, kChunkIndex);
  put_u64(ci, chunk_has_messages_ ? chunk_start_ : 0);
  put_u64(ci, chunk_has_messages_ ? chunk_end_ : 0);
  put_u64(ci, chunk_offset);
  put_u64(ci, chunk_length);
  put_u32(ci, static_cast<std::uint32_t>(offsets.size()));
  ci += offsets;
  put_u64(ci, index_length);
  put_str(ci, compression);
  put_u64(ci, records.size());
  put_u64(ci, chunk_.size());
  end_record(ci, ci_at);
  chunk_indexes_.push_back(std::move(ci));

  chunk_.clear();
  chunk_has_messages_ = false;
}

void Writer::finish() {
  if (finished_) return;
  finished_ = true;
  close_chunk();

  out_.clear();
  const std::size_t de = begin_record(out_, kDataEnd);
  put_u32(out_, data_crc_);  // CRC of everything before the DataEnd record
  end_record(out_, de);
  emit(out_);

  // Summary: groups by opcode, each with a SummaryOffset.
  const std::uint64_t summary_start = offset_;
  std::string summary;
  struct Group {
    std::uint8_t op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t op, auto&& write) {
    const std::size_t begin = summary.size();
    write();
    if (summary.size() > begin) groups.push_back({op, summary_start + begin, summary.size() - begin});
  };
  group(kSchema, [&] {
    for (const SchemaRec& s : schemas_) schema_record(summary, s);
  });
  group(kChannel, [&] {
    for (const ChannelRec& c : channels_) channel_record(summary, c);
  });
  group(kStatistics, [&] {
    const std::size_t at = begin_record(summary, kStatistics);
    put_u64(summary, message_count_);
    put_u16(summary, static_cast<std::uint16_t>(schemas_.size()));
    put_u32(summary, static_cast<std::uint32_t>(channels_.size()));
    put_u32(summary, 0);  // attachments
    put_u32(summary, 0);  // metadata
    put_u32(summary, static_cast<std::uint32_t>(chunk_indexes_.size()));
    put_u64(summary, message_count_ != 0 ? start_time_ : 0);
    put_u64(summary, message_count_ != 0 ? end_time_ : 0);
    put_u32(summary, static_cast<std::uint32_t>(channels_.size() * 10));
    for (const ChannelRec& c : channels_) {
      put_u16(summary, c.id);
      put_u64(summary, c.messages);
    }
    end_record(summary, at);
  });
  group(kChunkIndex, [&] {
    for (const std::string& ci : chunk_indexes_) summary += ci;
  });
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  for (const Group& g : groups) {
    const std::size_t at = begin_record(summary, kSummaryOffset);
    put_u8(summary, g.op);
    put_u64(summary, g.start);
    put_u64(summary, g.length);
    end_record(summary, at);
  }
  // Footer: its length is written before the CRC, which covers the summary through
  // summary_offset_start (the footer's opcode and length included).
  put_u8(summary, kFooter);
  put_u64(summary, 8 + 8 + 4);
  put_u64(summary, summary_start);
  put_u64(summary, summary_offset_start);
  put_u32(summary, crc32(0, summary.data(), summary.size()));
  summary.append(kMagic, sizeof kMagic);
  emit(summary);
}

}  // namespace telemandctl::mcap
