// A small JSON reader for the client messages of `telemandctl serve` (Foxglove WebSocket
// protocol, text frames): objects, arrays, strings, numbers, true/false/null. Input comes from
// untrusted network clients, so it is bounded: nesting depth kMaxDepth, the caller caps the
// text size (serve: 64 KiB a message), and every error names the byte offset.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace telemandctl::serve_json {

inline constexpr int kMaxDepth = 32;

struct Value {
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject };
  Kind kind = Kind::kNull;
  bool boolean = false;
  double number = 0.0;
  std::string string;
  std::vector<Value> array;
  std::map<std::string, Value, std::less<>> object;  // a repeated key keeps the last value

  /// The member `key` of an object, or nullptr (also when this is not an object).
  const Value* find(std::string_view key) const;
  /// True for a number that is an integer in [0, 2^32).
  bool is_uint32() const;
};

/// Parses one JSON text. Throws ParseError on malformed input or nesting deeper than kMaxDepth.
Value parse(std::string_view text);

struct ParseError {
  std::size_t offset;  // byte offset of the problem in the text
  std::string what;    // "expected ':' after an object key", ...
};

/// "string", "number", ... for messages.
const char* kind_name(Value::Kind kind);

}  // namespace telemandctl::serve_json
