// The JSON writer of the documented text formats both processes emit: the daemon's run report
// (docs/report.md) and telemandctl --json (docs/telemandctl.md). Objects, arrays, strings
// (escaped; invalid UTF-8 replaced by U+FFFD so the output always parses), integers, doubles
// (non-finite values as null) and booleans, appended to a std::string. Header-only.
#pragma once

#include <charconv>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace telemand::shm {

/// kCompact (telemandctl --json): no spaces, doubles in their shortest round-trip form.
/// kReport (run report): ", " between members, ": " after a key, doubles as printf "%.9g".
enum class JsonStyle { kCompact, kReport };

class JsonWriter {
 public:
  /// Writes into a buffer of its own (str()).
  explicit JsonWriter(JsonStyle style = JsonStyle::kCompact) : out_(&own_), style_(style) {}
  /// Appends to `out`, which must outlive the writer.
  explicit JsonWriter(std::string& out, JsonStyle style = JsonStyle::kCompact) : out_(&out), style_(style) {}
  JsonWriter(const JsonWriter&) = delete;
  JsonWriter& operator=(const JsonWriter&) = delete;

  JsonWriter& begin_object() { return open('{'); }
  JsonWriter& end_object() { return close('}'); }
  JsonWriter& begin_array() { return open('['); }
  JsonWriter& end_array() { return close(']'); }

  JsonWriter& key(std::string_view k) {
    separate();
    append_string(k);
    *out_ += style_ == JsonStyle::kReport ? ": " : ":";
    after_key_ = true;
    return *this;
  }

  JsonWriter& value(std::string_view s) {
    separate();
    append_string(s);
    return *this;
  }
  JsonWriter& value(const char* s) { return value(std::string_view(s)); }
  JsonWriter& value(const std::string& s) { return value(std::string_view(s)); }
  JsonWriter& value(bool b) {
    separate();
    *out_ += b ? "true" : "false";
    return *this;
  }
  template <std::integral I>
  JsonWriter& value(I v) {
    separate();
    char buf[24];
    auto res = std::to_chars(buf, buf + sizeof buf, v);
    out_->append(buf, res.ptr);
    return *this;
  }
  JsonWriter& value(double v) {
    separate();
    if (!std::isfinite(v)) {
      *out_ += "null";
      return *this;
    }
    char buf[32];
    if (style_ == JsonStyle::kReport) {
      const int n = std::snprintf(buf, sizeof buf, "%.9g", v);
      out_->append(buf, static_cast<std::size_t>(n));
    } else {
      auto res = std::to_chars(buf, buf + sizeof buf, v);
      out_->append(buf, res.ptr);
    }
    return *this;
  }
  JsonWriter& null() {
    separate();
    *out_ += "null";
    return *this;
  }

  /// key + value in one call.
  template <class V>
  JsonWriter& field(std::string_view k, const V& v) {
    key(k);
    return value(v);
  }
  JsonWriter& null_field(std::string_view k) {
    key(k);
    return null();
  }
  /// key + array of doubles.
  JsonWriter& array_field(std::string_view k, const double* v, std::size_t n) {
    key(k);
    begin_array();
    for (std::size_t i = 0; i < n; ++i) value(v[i]);
    return end_array();
  }

  /// The text written so far (the own buffer, or the string given to the constructor).
  const std::string& str() const { return *out_; }

 private:
  JsonWriter& open(char c) {
    separate();
    *out_ += c;
    first_.push_back(true);
    return *this;
  }
  JsonWriter& close(char c) {
    *out_ += c;
    if (!first_.empty()) first_.pop_back();
    return *this;
  }
  // Writes the separator between members unless this is the first member or follows a key.
  void separate() {
    if (after_key_) {
      after_key_ = false;
      return;
    }
    if (first_.empty()) return;
    if (first_.back()) {
      first_.back() = false;
    } else {
      *out_ += style_ == JsonStyle::kReport ? ", " : ",";
    }
  }

  // Length of the valid UTF-8 sequence starting at s[i], 0 when invalid.
  static std::size_t utf8_length(std::string_view s, std::size_t i) {
    const auto b0 = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (b0 >= 0xC2 && b0 <= 0xDF) {
      n = 2;
      cp = b0 & 0x1Fu;
    } else if (b0 >= 0xE0 && b0 <= 0xEF) {
      n = 3;
      cp = b0 & 0x0Fu;
    } else if (b0 >= 0xF0 && b0 <= 0xF4) {
      n = 4;
      cp = b0 & 0x07u;
    } else {
      return 0;
    }
    if (i + n > s.size()) return 0;
    for (std::size_t k = 1; k < n; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0u) != 0x80u) return 0;
      cp = (cp << 6) | (b & 0x3Fu);
    }
    // Overlong forms, surrogates and values beyond U+10FFFF are invalid.
    if ((n == 3 && cp < 0x800) || (n == 4 && (cp < 0x10000 || cp > 0x10FFFF)) || (cp >= 0xD800 && cp <= 0xDFFF)) {
      return 0;
    }
    return n;
  }

  void append_string(std::string_view s) {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string& out = *out_;
    out += '"';
    for (std::size_t i = 0; i < s.size();) {
      const auto c = static_cast<unsigned char>(s[i]);
      if (c == '"' || c == '\\') {
        out += '\\';
        out += static_cast<char>(c);
      } else if (c == '\n') {
        out += "\\n";
      } else if (c == '\t') {
        out += "\\t";
      } else if (c == '\r') {
        out += "\\r";
      } else if (c < 0x20 || c == 0x7F) {
        out += "\\u00";
        out += kHex[c >> 4];
        out += kHex[c & 0xF];
      } else if (c >= 0x80) {
        const std::size_t n = utf8_length(s, i);
        if (n == 0) {
          out += "\\ufffd";
          ++i;
        } else {
          out.append(s.substr(i, n));
          i += n;
        }
        continue;
      } else {
        out += static_cast<char>(c);
      }
      ++i;
    }
    out += '"';
  }

  std::string own_;
  std::string* out_;
  JsonStyle style_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

}  // namespace telemand::shm
