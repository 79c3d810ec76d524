// Visitors over fields.hpp: CSV header, CSV row, JSON object members.
#pragma once

#include <charconv>
#include <concepts>
#include <cstdint>
#include <string>
#include <string_view>

#include "telemand/shm/json_writer.hpp"

namespace telemandctl {

/// Appends one CSV cell, quoted when it contains a separator, quote or line break (RFC 4180).
inline void append_csv_text(std::string& out, std::string_view s) {
  if (s.find_first_of(",\"\r\n") == std::string_view::npos) {
    out.append(s);
    return;
  }
  out += '"';
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
}

/// Column names, each preceded by ',' (the caller writes the leading "ring" column).
struct CsvHeaderVisitor {
  std::string& out;
  void column(std::string_view name) {
    out += ',';
    out.append(name);
  }
  template <std::integral I>
  void integer(std::string_view name, I) {
    column(name);
  }
  void real(std::string_view name, double) { column(name); }
  void reals(std::string_view name, const double*, std::size_t n, const char* const* suffixes) {
    for (std::size_t i = 0; i < n; ++i) {
      out += ',';
      out.append(name);
      out += '_';
      if (suffixes != nullptr) {
        out += suffixes[i];
      } else {
        out += std::to_string(i);
      }
    }
  }
  void label(std::string_view name, std::string_view) { column(name); }
  void text(std::string_view name, std::string_view) { column(name); }
};

/// Values, each preceded by ','. Doubles in the shortest form that reads back to the same bits.
struct CsvRowVisitor {
  std::string& out;
  template <std::integral I>
  void integer(std::string_view, I v) {
    char buf[24];
    buf[0] = ',';
    auto res = std::to_chars(buf + 1, buf + sizeof buf, v);
    out.append(buf, res.ptr);
  }
  void append_real(double v) {
    char buf[32];
    buf[0] = ',';
    auto res = std::to_chars(buf + 1, buf + sizeof buf, v);
    out.append(buf, res.ptr);
  }
  void real(std::string_view, double v) { append_real(v); }
  void reals(std::string_view, const double* p, std::size_t n, const char* const*) {
    for (std::size_t i = 0; i < n; ++i) append_real(p[i]);
  }
  void label(std::string_view, std::string_view v) {
    out += ',';
    append_csv_text(out, v);
  }
  void text(std::string_view, std::string_view v) {
    out += ',';
    append_csv_text(out, v);
  }
};

/// JSON members; arrays stay arrays (suffixes dropped).
struct JsonVisitor {
  JsonWriter& w;
  template <std::integral I>
  void integer(std::string_view name, I v) {
    w.field(name, v);
  }
  void real(std::string_view name, double v) { w.field(name, v); }
  void reals(std::string_view name, const double* p, std::size_t n, const char* const*) { w.array_field(name, p, n); }
  void label(std::string_view name, std::string_view v) { w.field(name, v); }
  void text(std::string_view name, std::string_view v) { w.field(name, v); }
};

}  // namespace telemandctl
