// Minimal JSON writer for the run report (no dependency needed for a flat report).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace telemand::daemon {

class Json {
 public:
  Json& begin_object() { open('{'); return *this; }
  Json& end_object() { close('}'); return *this; }
  Json& begin_array() { open('['); return *this; }
  Json& end_array() { close(']'); return *this; }
  Json& key(const std::string& k) {
    comma();
    out_ += quote(k) + ": ";
    after_key_ = true;
    return *this;
  }
  Json& value(const std::string& v) { scalar(quote(v)); return *this; }
  Json& value(const char* v) { return value(std::string(v)); }
  Json& value(bool v) { scalar(v ? "true" : "false"); return *this; }
  Json& value(double v) {
    if (!std::isfinite(v)) { scalar("null"); return *this; }
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%.9g", v);
    scalar(buf);
    return *this;
  }
  Json& value(std::uint64_t v) { scalar(std::to_string(v)); return *this; }
  Json& value(int v) { scalar(std::to_string(v)); return *this; }
  const std::string& str() const { return out_; }

  static std::string quote(const std::string& s) {
    std::string o = "\"";
    for (const char c : s) {
      switch (c) {
        case '"': o += "\\\""; break;
        case '\\': o += "\\\\"; break;
        case '\n': o += "\\n"; break;
        case '\t': o += "\\t"; break;
        case '\r': o += "\\r"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof(buf), "\\u%04x", c);
            o += buf;
          } else {
            o += c;
          }
      }
    }
    return o + "\"";
  }

 private:
  void comma() {
    if (!first_.empty() && !first_.back()) out_ += ", ";
    if (!first_.empty()) first_.back() = false;
  }
  void scalar(const std::string& s) {
    if (!after_key_) comma();
    after_key_ = false;
    out_ += s;
  }
  void open(char c) {
    if (!after_key_) comma();
    after_key_ = false;
    out_ += c;
    first_.push_back(true);
  }
  void close(char c) {
    first_.pop_back();
    out_ += c;
  }
  std::string out_;
  std::vector<bool> first_;
  bool after_key_ = false;
};

}  // namespace telemand::daemon
