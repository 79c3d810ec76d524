// A linear reader of MCAP files (the data section: Header, Schema, Channel, Message records,
// and Chunks, decompressed (zstd or none) and CRC-checked), for telemandctl plot; and a decoder of
// flat ros2msg + CDR messages (the kind channels.hpp writes). Every length is checked against
// the file and the record that holds it: a truncated or corrupt file ends with a CtlError
// naming the file, the byte offset and what was expected, never with a crash.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace telemandctl::mcap {

struct ReadSchema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct ReadChannel {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
};
struct ReadMessage {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  std::string_view data;  // valid during the callback
};

/// Reads `path` from the start to DataEnd; calls on_message for each message, after the Channel
/// (and Schema) it refers to was seen. Throws CtlError (exit 2) "<context>: <path>: offset N: ...".
void read_messages(
    const std::string& path, std::string_view context,
    const std::function<void(const std::map<std::uint16_t, ReadSchema>&, const std::map<std::uint16_t, ReadChannel>&,
                             const ReadMessage&)>& on_message);

/// One field of a flat ros2msg schema: "<type> <name>" or "<type>[N] <name>".
struct MsgField {
  std::string type;         // bool, int8..uint64, float32, float64, string
  std::uint32_t count = 0;  // 0: scalar, else fixed array length
  std::string name;
};
/// Parses a flat ros2msg schema (comments and blank lines skipped; a "===" separator ends it).
/// Throws CtlError (exit 2) naming the line.
std::vector<MsgField> parse_ros2msg(std::string_view text, std::string_view context);

/// One decoded value: numbers as double, text in `text` (numeric == false).
struct Value {
  bool numeric = true;
  double number = 0.0;
  std::string text;
};
/// Decodes one CDR (XCDR1, little endian) message of the schema into values, one per scalar and
/// per array element, in schema order. Throws CtlError (exit 2) when it does not fit.
void decode_cdr(const std::vector<MsgField>& fields, std::string_view data, std::vector<Value>& out,
                std::string_view context);

}  // namespace telemandctl::mcap
