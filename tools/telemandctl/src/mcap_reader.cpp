#include "mcap_reader.hpp"

#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "common.hpp"
#include "format.hpp"
#include "mcap_writer.hpp"

namespace telemandctl::mcap {

namespace {

/// Bounds-checked little-endian reads from one record's content.
class Cursor {
 public:
  Cursor(std::string_view bytes, std::string where) : bytes_(bytes), where_(std::move(where)) {}
  std::uint64_t uint(std::size_t size, const char* what) {
    need(size, what);
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < size; ++i) v |= std::uint64_t{static_cast<unsigned char>(bytes_[pos_ + i])} << (8 * i);
    pos_ += size;
    return v;
  }
  std::string_view bytes(std::uint64_t size, const char* what) {
    need(size, what);
    const std::string_view s = bytes_.substr(pos_, static_cast<std::size_t>(size));
    pos_ += static_cast<std::size_t>(size);
    return s;
  }
  std::string string(const char* what) {
    const std::uint64_t n = uint(4, what);
    return std::string(bytes(n, what));
  }
  std::string_view rest() const { return bytes_.substr(pos_); }

 private:
  void need(std::uint64_t size, const char* what) const {
    if (size > bytes_.size() - pos_) {
      throw CtlError(kExitUsage, strf("%s: %s needs %llu bytes, the record has %zu left", where_.c_str(), what,
                                      static_cast<unsigned long long>(size), bytes_.size() - pos_));
    }
  }
  std::string_view bytes_;
  std::size_t pos_ = 0;
  std::string where_;
};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

}  // namespace

void read_messages(
    const std::string& path, std::string_view context,
    const std::function<void(const std::map<std::uint16_t, ReadSchema>&, const std::map<std::uint16_t, ReadChannel>&,
                             const ReadMessage&)>& on_message) {
  const std::string ctx(context);
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (!file) throw CtlError(kExitFailure, ctx + ": cannot read '" + path + "': " + std::strerror(errno));
  std::fseek(file.get(), 0, SEEK_END);
  const long end = std::ftell(file.get());
  std::fseek(file.get(), 0, SEEK_SET);
  const std::uint64_t file_size = end < 0 ? 0 : static_cast<std::uint64_t>(end);
  auto error = [&](std::uint64_t offset, const std::string& what) {
    return CtlError(kExitUsage, strf("%s: %s: offset %llu: %s", ctx.c_str(), path.c_str(),
                                     static_cast<unsigned long long>(offset), what.c_str()));
  };

  char magic[sizeof kMagic];
  if (std::fread(magic, 1, sizeof magic, file.get()) != sizeof magic || std::memcmp(magic, kMagic, sizeof magic) != 0) {
    throw error(0, "not an MCAP file (the first 8 bytes are not the MCAP magic 89 4D 43 41 50 30 0D 0A)");
  }
  std::map<std::uint16_t, ReadSchema> schemas;
  std::map<std::uint16_t, ReadChannel> channels;
  std::string content, decompressed;
  std::uint64_t offset = sizeof magic;
  bool header_seen = false;

  // Handles one Schema / Channel / Message record (at the top level or inside a chunk).
  auto handle = [&](std::uint8_t op, std::string_view body, const std::string& where) {
    Cursor c(body, where);
    if (op == kSchema) {
      ReadSchema s;
      s.id = static_cast<std::uint16_t>(c.uint(2, "Schema id"));
      s.name = c.string("Schema name");
      s.encoding = c.string("Schema encoding");
      s.data = c.string("Schema data");
      if (s.id != 0) schemas[s.id] = std::move(s);
    } else if (op == kChannel) {
      ReadChannel ch;
      ch.id = static_cast<std::uint16_t>(c.uint(2, "Channel id"));
      ch.schema_id = static_cast<std::uint16_t>(c.uint(2, "Channel schema_id"));
      ch.topic = c.string("Channel topic");
      ch.message_encoding = c.string("Channel message_encoding");
      (void)c.bytes(c.uint(4, "Channel metadata"), "Channel metadata");
      channels[ch.id] = std::move(ch);
    } else if (op == kMessage) {
      ReadMessage m;
      m.channel_id = static_cast<std::uint16_t>(c.uint(2, "Message channel_id"));
      m.sequence = static_cast<std::uint32_t>(c.uint(4, "Message sequence"));
      m.log_time = c.uint(8, "Message log_time");
      m.publish_time = c.uint(8, "Message publish_time");
      m.data = c.rest();
      if (channels.count(m.channel_id) == 0) {
        throw CtlError(kExitUsage, strf("%s: message on channel %u before its Channel record", where.c_str(),
                                        static_cast<unsigned>(m.channel_id)));
      }
      on_message(schemas, channels, m);
    }
  };

  for (;;) {
    unsigned char head[9];
    const std::size_t got = std::fread(head, 1, sizeof head, file.get());
    if (got == 0)
      throw error(offset, "the file ends without a DataEnd record (truncated: the recording did not finish)");
    if (got < sizeof head) throw error(offset, strf("truncated record header (%zu of 9 bytes)", got));
    const std::uint8_t op = head[0];
    std::uint64_t len = 0;
    for (int i = 0; i < 8; ++i) len |= std::uint64_t{head[1 + i]} << (8 * i);
    if (op == 0) throw error(offset, "record opcode 0 (not a valid opcode: the file is corrupt)");
    if (len > file_size - (offset + 9)) {
      throw error(offset, strf("record opcode 0x%02x claims %llu bytes, the file has %llu left (truncated or corrupt)",
                               op, static_cast<unsigned long long>(len),
                               static_cast<unsigned long long>(file_size - (offset + 9))));
    }
    content.resize(static_cast<std::size_t>(len));
    if (len != 0 && std::fread(content.data(), 1, content.size(), file.get()) != content.size()) {
      throw error(offset, "read error: " + std::string(std::strerror(errno)));
    }
    const std::string where =
        strf("%s: %s: offset %llu", ctx.c_str(), path.c_str(), static_cast<unsigned long long>(offset));
    if (!header_seen && op != kHeader) throw error(offset, strf("first record is opcode 0x%02x, not a Header", op));
    header_seen = true;
    if (op == kDataEnd) break;
    if (op == kChunk) {
      Cursor c(content, where + " (Chunk)");
      (void)c.uint(8, "Chunk message_start_time");
      (void)c.uint(8, "Chunk message_end_time");
      const std::uint64_t usize = c.uint(8, "Chunk uncompressed_size");
      const auto crc = static_cast<std::uint32_t>(c.uint(4, "Chunk uncompressed_crc"));
      const std::string compression = c.string("Chunk compression");
      const std::string_view records = c.bytes(c.uint(8, "Chunk records"), "Chunk records");
      if (usize > (std::uint64_t{1} << 32))
        throw error(offset,
                    strf("chunk uncompressed_size %llu is implausible", static_cast<unsigned long long>(usize)));
      std::string_view plain;
      if (compression.empty()) {
        if (records.size() != usize)
          throw error(offset, "uncompressed chunk: records size differs from uncompressed_size");
        plain = records;
      } else if (compression == "zstd") {
        decompressed.resize(static_cast<std::size_t>(usize));
        const std::size_t n = ZSTD_decompress(decompressed.data(), decompressed.size(), records.data(), records.size());
        if (ZSTD_isError(n) != 0)
          throw error(offset, std::string("zstd chunk does not decompress: ") + ZSTD_getErrorName(n));
        if (n != usize) throw error(offset, "zstd chunk decompresses to a size other than its uncompressed_size");
        plain = decompressed;
      } else {
        throw error(offset,
                    "chunk compression '" + compression + "' is not supported (this reader knows zstd and none)");
      }
      if (crc != 0 && crc32(0, plain.data(), plain.size()) != crc)
        throw error(offset, "chunk CRC32 mismatch (corrupt chunk)");
      std::size_t pos = 0;
      while (pos < plain.size()) {
        if (plain.size() - pos < 9) throw error(offset, strf("chunk record at chunk offset %zu is truncated", pos));
        const auto iop = static_cast<std::uint8_t>(plain[pos]);
        std::uint64_t ilen = 0;
        for (int i = 0; i < 8; ++i) ilen |= std::uint64_t{static_cast<unsigned char>(plain[pos + 1 + i])} << (8 * i);
        if (ilen > plain.size() - pos - 9)
          throw error(offset, strf("chunk record at chunk offset %zu overruns the chunk", pos));
        handle(iop, plain.substr(pos + 9, static_cast<std::size_t>(ilen)), where + strf(" (chunk offset %zu)", pos));
        pos += 9 + static_cast<std::size_t>(ilen);
      }
    } else {
      handle(op, content, where);
    }
    offset += 9 + len;
  }
}

std::vector<MsgField> parse_ros2msg(std::string_view text, std::string_view context) {
  std::vector<MsgField> out;
  std::size_t line_no = 0, start = 0;
  while (start < text.size()) {
    std::size_t nl = text.find('\n', start);
    if (nl == std::string_view::npos) nl = text.size();
    std::string line(text.substr(start, nl - start));
    start = nl + 1;
    ++line_no;
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    while (!line.empty() && (line.back() == ' ' || line.back() == '\t' || line.back() == '\r')) line.pop_back();
    std::size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos) continue;
    line = line.substr(b);
    if (line.rfind("===", 0) == 0) break;
    const std::size_t sp = line.find_first_of(" \t");
    const std::size_t name_at = sp == std::string::npos ? sp : line.find_first_not_of(" \t", sp);
    if (name_at == std::string::npos || line.find_first_of(" \t=", name_at) != std::string::npos) {
      throw CtlError(kExitUsage, strf("%.*s: schema line %zu '%s' is not '<type> <name>'",
                                      static_cast<int>(context.size()), context.data(), line_no, line.c_str()));
    }
    MsgField f;
    f.type = line.substr(0, sp);
    f.name = line.substr(name_at);
    const std::size_t br = f.type.find('[');
    if (br != std::string::npos) {
      if (f.type.back() != ']' || br + 2 > f.type.size() - 1) {
        throw CtlError(kExitUsage, strf("%.*s: schema line %zu: '%s' is not a fixed-size array type",
                                        static_cast<int>(context.size()), context.data(), line_no, f.type.c_str()));
      }
      const std::string n = f.type.substr(br + 1, f.type.size() - br - 2);
      f.type.resize(br);
      f.count = static_cast<std::uint32_t>(parse_long(std::string(context), "schema array length", n, 1, 1 << 20));
    }
    static constexpr const char* kKnown[] = {"bool",   "int8",  "uint8",  "int16",   "uint16",  "int32",
                                             "uint32", "int64", "uint64", "float32", "float64", "string"};
    bool known = false;
    for (const char* k : kKnown) known = known || f.type == k;
    if (!known) {
      throw CtlError(kExitUsage,
                     strf("%.*s: schema line %zu: type '%s' is not a primitive (nested messages are not read)",
                          static_cast<int>(context.size()), context.data(), line_no, f.type.c_str()));
    }
    out.push_back(std::move(f));
  }
  return out;
}

void decode_cdr(const std::vector<MsgField>& fields, std::string_view data, std::vector<Value>& out,
                std::string_view context) {
  out.clear();
  auto fail = [&](const std::string& what) {
    return CtlError(kExitUsage,
                    std::string(context) + ": CDR message of " + std::to_string(data.size()) + " bytes: " + what);
  };
  if (data.size() < 4 || data[0] != 0x00 || data[1] != 0x01) throw fail("no CDR_LE encapsulation header (00 01)");
  std::size_t pos = 4;
  auto take = [&](std::size_t size, const std::string& name) {
    pos += (size - (pos - 4) % size) % size;
    if (size > data.size() || pos > data.size() - size) throw fail("ends inside field '" + name + "'");
    const std::size_t at = pos;
    pos += size;
    return data.data() + at;
  };
  for (const MsgField& f : fields) {
    const std::uint32_t n = f.count == 0 ? 1 : f.count;
    for (std::uint32_t i = 0; i < n; ++i) {
      Value v;
      if (f.type == "string") {
        std::uint32_t len = 0;
        std::memcpy(&len, take(4, f.name), 4);
        if (len == 0 || len > data.size() - pos) throw fail("string '" + f.name + "' overruns the message");
        v.numeric = false;
        v.text.assign(data.data() + pos, len - 1);
        pos += len;
      } else if (f.type == "float64") {
        std::memcpy(&v.number, take(8, f.name), 8);
      } else if (f.type == "float32") {
        float x = 0;
        std::memcpy(&x, take(4, f.name), 4);
        v.number = x;
      } else if (f.type == "bool" || f.type == "uint8" || f.type == "int8") {
        const auto b = static_cast<unsigned char>(*take(1, f.name));
        v.number = f.type == "int8" ? static_cast<double>(static_cast<signed char>(b)) : b;
      } else if (f.type == "uint16" || f.type == "int16") {
        std::uint16_t x = 0;
        std::memcpy(&x, take(2, f.name), 2);
        v.number = f.type == "int16" ? static_cast<double>(static_cast<std::int16_t>(x)) : x;
      } else if (f.type == "uint32" || f.type == "int32") {
        std::uint32_t x = 0;
        std::memcpy(&x, take(4, f.name), 4);
        v.number = f.type == "int32" ? static_cast<double>(static_cast<std::int32_t>(x)) : x;
      } else {  // uint64, int64
        std::uint64_t x = 0;
        std::memcpy(&x, take(8, f.name), 8);
        v.number = f.type == "int64" ? static_cast<double>(static_cast<std::int64_t>(x)) : static_cast<double>(x);
      }
      out.push_back(std::move(v));
    }
  }
}

}  // namespace telemandctl::mcap
