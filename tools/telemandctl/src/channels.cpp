#include "channels.hpp"

#include <bit>
#include <concepts>
#include <cstddef>
#include <cstring>
#include <type_traits>

#include "common.hpp"
#include "fields.hpp"
#include "format.hpp"
#include "record_types.hpp"
#include "telemand/shm/json_writer.hpp"
#include "visitors.hpp"

namespace telemandctl::channels {

namespace shm = telemand::shm;

static_assert(std::endian::native == std::endian::little, "CDR_LE is written by copying native little-endian bytes");

namespace {

constexpr std::size_t kCdrHeaderSize = 4;
constexpr char kCdrHeader[kCdrHeaderSize] = {0x00, 0x01, 0x00, 0x00};  // CDR_LE, options 0

template <std::integral I>
constexpr const char* ros2_integer_type() {
  if constexpr (std::is_same_v<I, bool>) {
    return "bool";
  } else if constexpr (std::is_signed_v<I>) {
    if constexpr (sizeof(I) == 1) return "int8";
    if constexpr (sizeof(I) == 2) return "int16";
    if constexpr (sizeof(I) == 4) return "int32";
    return "int64";
  } else {
    if constexpr (sizeof(I) == 1) return "uint8";
    if constexpr (sizeof(I) == 2) return "uint16";
    if constexpr (sizeof(I) == 4) return "uint32";
    return "uint64";
  }
}

/// ros2msg text: one "<type> <name>" line per field.
struct Ros2MsgSchemaVisitor {
  std::string& out;
  void line(std::string_view type, std::string_view name) {
    out.append(type);
    out += ' ';
    out.append(name);
    out += '\n';
  }
  template <std::integral I>
  void integer(std::string_view name, I) {
    line(ros2_integer_type<I>(), name);
  }
  void real(std::string_view name, double) { line("float64", name); }
  void reals(std::string_view name, const double*, std::size_t n, const char* const*) {
    line("float64[" + std::to_string(n) + "]", name);
  }
  void label(std::string_view name, std::string_view) { line("string", name); }
  void text(std::string_view name, std::string_view) { line("string", name); }
};

/// JSON schema "properties" members.
struct JsonSchemaVisitor {
  JsonWriter& w;
  void simple(std::string_view name, const char* type) { w.key(name).begin_object().field("type", type).end_object(); }
  template <std::integral I>
  void integer(std::string_view name, I) {
    simple(name, std::is_same_v<I, bool> ? "boolean" : "integer");
  }
  void real(std::string_view name, double) { simple(name, "number"); }
  void reals(std::string_view name, const double*, std::size_t n, const char* const*) {
    w.key(name).begin_object().field("type", "array");
    w.key("items").begin_object().field("type", "number").end_object();
    w.field("minItems", static_cast<std::uint64_t>(n)).field("maxItems", static_cast<std::uint64_t>(n)).end_object();
  }
  void label(std::string_view name, std::string_view) { simple(name, "string"); }
  void text(std::string_view name, std::string_view) { simple(name, "string"); }
};

/// CDR (XCDR1, little endian) body after the encapsulation header; alignment is counted from
/// the end of the header.
struct CdrVisitor {
  std::string& out;
  void align(std::size_t a) {
    const std::size_t pos = out.size() - kCdrHeaderSize;
    const std::size_t pad = (a - pos % a) % a;
    out.append(pad, '\0');
  }
  template <class V>
  void raw(const V& v) {
    align(sizeof(V));
    out.append(reinterpret_cast<const char*>(&v), sizeof(V));
  }
  template <std::integral I>
  void integer(std::string_view, I v) {
    raw(v);
  }
  void real(std::string_view, double v) { raw(v); }
  void reals(std::string_view, const double* p, std::size_t n, const char* const*) {
    align(sizeof(double));
    out.append(reinterpret_cast<const char*>(p), n * sizeof(double));
  }
  void string(std::string_view s) {
    raw(static_cast<std::uint32_t>(s.size() + 1));
    out.append(s);
    out += '\0';
  }
  void label(std::string_view, std::string_view v) { string(v); }
  void text(std::string_view, std::string_view v) { string(v); }
};

template <class T>
void serialize_typed(const T& record, Encoding encoding, std::string& out) {
  out.clear();
  if (encoding == Encoding::kCdr) {
    out.append(kCdrHeader, kCdrHeaderSize);
    CdrVisitor v{out};
    fields::visit(record, v);
  } else {
    JsonWriter w(out);
    w.begin_object();
    JsonVisitor v{w};
    fields::visit(record, v);
    w.end_object();
  }
}

template <class T>
std::uint64_t stamp_typed(const T& record) {
  return record.stamp_ns;
}

template <class T>
class TypedChannelReader final : public ChannelReader {
 public:
  TypedChannelReader(shm::RawRing ring, Encoding encoding) : reader_(ring, false), encoding_(encoding) {}
  bool next(std::string& out, std::uint64_t& stamp_ns) override {
    if (reader_.try_read(*record_) != shm::RingReader<T>::Result::kOk) return false;
    serialize_typed(*record_, encoding_, out);
    stamp_ns = stamp_typed(*record_);
    ++count_;
    return true;
  }
  bool next_raw(void* out, std::uint64_t& stamp_ns) override {
    if (reader_.try_read(*record_) != shm::RingReader<T>::Result::kOk) return false;
    std::memcpy(out, record_.get(), sizeof(T));
    stamp_ns = stamp_typed(*record_);
    ++count_;
    return true;
  }
  std::uint64_t lost() const override { return reader_.lost(); }
  std::uint64_t run_time_ns() const override {
    if constexpr (std::is_same_v<T, shm::DaemonStatus>) {
      constexpr std::uint32_t kLockstep = 1;  // DaemonStatus::clock_mode
      if (record_->clock_mode == kLockstep) return record_->sim_time_ns;
    }
    return stamp_typed(*record_);
  }

 private:
  shm::RingReader<T> reader_;
  Encoding encoding_;
  std::unique_ptr<T> record_ = std::make_unique<T>();
};

struct Codec {
  const char* name;
  std::uint64_t fingerprint;
  std::uint32_t size;
  Schema cdr;
  Schema json;
  void (*serialize)(const void* raw, Encoding encoding, std::string& out);
  std::uint64_t (*stamp)(const void* raw);
  std::unique_ptr<ChannelReader> (*open)(shm::RawRing ring, Encoding encoding);
};

template <class T>
Codec make_codec() {
  const char* name = fields::RecordName<T>::kName;
  const auto zero = std::make_unique<T>();
  Codec c{name, shm::record_fingerprint<T>(), sizeof(T), {}, {}, nullptr, nullptr, nullptr};

  c.cdr.name = std::string("telemand_shm/msg/") + name;
  c.cdr.encoding = "ros2msg";
  c.cdr.data = std::string("# telemand shared-memory record ") + name +
               " (docs/shm.md), one field per CSV column stem (docs/telemandctl.md)\n";
  Ros2MsgSchemaVisitor sv{c.cdr.data};
  fields::visit(*zero, sv);

  c.json.name = std::string("telemand_shm.") + name;
  c.json.encoding = "jsonschema";
  JsonWriter w(c.json.data);
  w.begin_object().field("title", c.json.name).field("type", "object");
  w.key("properties").begin_object();
  JsonSchemaVisitor jv{w};
  fields::visit(*zero, jv);
  w.end_object().end_object();

  c.serialize = [](const void* raw, Encoding encoding, std::string& out) {
    const auto record = std::make_unique<T>();
    std::memcpy(record.get(), raw, sizeof(T));
    serialize_typed(*record, encoding, out);
  };
  c.stamp = [](const void* raw) {
    std::uint64_t stamp = 0;
    std::memcpy(&stamp, static_cast<const unsigned char*>(raw) + offsetof(T, stamp_ns), sizeof stamp);
    return stamp;
  };
  c.open = [](shm::RawRing ring, Encoding encoding) -> std::unique_ptr<ChannelReader> {
    return std::make_unique<TypedChannelReader<T>>(ring, encoding);
  };
  return c;
}

const std::vector<Codec>& codecs() {
  static const std::vector<Codec> all = [] {
    std::vector<Codec> v;
    v.push_back(make_codec<shm::ArmSample>());
    v.push_back(make_codec<shm::TeleopCommand>());
    v.push_back(make_codec<shm::AvatarFeedback>());
    v.push_back(make_codec<shm::SimProbe>());
    v.push_back(make_codec<shm::DaemonStatus>());
    v.push_back(make_codec<shm::Event>());
    v.push_back(make_codec<shm::LinkQuality>());
    v.push_back(make_codec<shm::DeviceTable>());
    return v;
  }();
  return all;
}

const Codec* codec_named(std::string_view name) {
  for (const Codec& c : codecs()) {
    if (name == c.name) return &c;
  }
  return nullptr;
}

const Codec* codec_of(const shm::RingDirectoryEntry& e) {
  for (const Codec& c : codecs()) {
    if (c.fingerprint == e.type_fingerprint && c.size == e.record_size) return &c;
  }
  return nullptr;
}

Channel make_channel(const shm::RingDirectoryEntry& e, const Codec& c, Encoding encoding) {
  Channel ch;
  ch.ring = entry_name(e);
  ch.topic = topic_of(ch.ring);
  ch.record_type = c.name;
  ch.record_size = c.size;
  ch.schema = encoding == Encoding::kCdr ? &c.cdr : &c.json;
  ch.message_encoding = encoding == Encoding::kCdr ? "cdr" : "json";
  ch.encoding = encoding;
  return ch;
}

}  // namespace

Encoding parse_encoding(std::string_view text, std::string_view context) {
  if (text == "cdr") return Encoding::kCdr;
  if (text == "json") return Encoding::kJson;
  throw CtlError(kExitUsage, std::string(context) + ": unknown message encoding '" + std::string(text) +
                                 "' (expected cdr or json)");
}

std::string topic_of(std::string_view ring) {
  std::string t = "/telemand/";
  for (char c : ring) t += c == '.' ? '/' : c;
  return t;
}

const Schema* schema_of(std::string_view record_type, Encoding encoding) {
  const Codec* c = codec_named(record_type);
  if (c == nullptr) return nullptr;
  return encoding == Encoding::kCdr ? &c->cdr : &c->json;
}

std::vector<Channel> channels_of(const std::vector<shm::RingDirectoryEntry>& directory, Encoding encoding,
                                 const std::vector<std::string>& names) {
  std::vector<Channel> out;
  if (names.empty()) {
    for (const auto& e : directory) {
      if (const Codec* c = codec_of(e)) out.push_back(make_channel(e, *c, encoding));
    }
    return out;
  }
  for (const std::string& name : names) {
    const auto* e = find_entry(directory, name);
    if (e == nullptr) {
      throw CtlError(kExitUsage, "no ring '" + name + "' (rings: " + ring_list(directory) + ")");
    }
    const Codec* c = codec_of(*e);
    if (c == nullptr) {
      throw CtlError(kExitIncompatible,
                     "ring '" + name + "' carries a record type this telemandctl does not know (type fingerprint " +
                         strf("0x%016llx", static_cast<unsigned long long>(e->type_fingerprint)) +
                         "); use the telemandctl of that telemand build");
    }
    for (const Channel& ch : out) {
      if (ch.ring == name) throw CtlError(kExitUsage, "ring '" + name + "' given twice");
    }
    out.push_back(make_channel(*e, *c, encoding));
  }
  return out;
}

std::unique_ptr<ChannelReader> Channel::open(const shm::Segment& segment) const {
  const Codec* c = codec_named(record_type);
  if (c == nullptr) throw CtlError(kExitIncompatible, "record type '" + record_type + "' is not known");
  return c->open(segment.ring(ring, c->fingerprint), encoding);
}

bool serialize(std::string_view record_type, Encoding encoding, const void* raw, std::string& out) {
  const Codec* c = codec_named(record_type);
  if (c == nullptr) return false;
  c->serialize(raw, encoding, out);
  return true;
}

std::uint64_t stamp_of(std::string_view record_type, const void* raw) {
  const Codec* c = codec_named(record_type);
  return c == nullptr ? 0 : c->stamp(raw);
}

}  // namespace telemandctl::channels
