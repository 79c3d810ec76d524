// printf-style formatting into std::string, and small statistics helpers.
#pragma once

#include <algorithm>
#include <cstdarg>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace telemandctl {

[[gnu::format(printf, 1, 2)]] inline std::string strf(const char* format, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, format);
  const int n = std::vsnprintf(buf, sizeof buf, format, ap);
  va_end(ap);
  if (n < 0) return {};
  if (static_cast<std::size_t>(n) < sizeof buf) return std::string(buf, static_cast<std::size_t>(n));
  std::string big(static_cast<std::size_t>(n) + 1, '\0');
  va_start(ap, format);
  std::vsnprintf(big.data(), big.size(), format, ap);
  va_end(ap);
  big.resize(static_cast<std::size_t>(n));
  return big;
}

/// Nearest-rank percentile: the ceil(p/100 * n)-th smallest value (integer arithmetic, so p99 of
/// 100 values is exactly the 99th). Sorts the values; 0 for an empty set.
inline std::uint64_t percentile(std::vector<std::uint64_t>& v, unsigned percent) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  std::size_t rank = (std::size_t{percent} * v.size() + 99) / 100;
  rank = std::clamp<std::size_t>(rank, 1, v.size());
  return v[rank - 1];
}

/// Nanoseconds as microseconds with one decimal.
inline std::string us(std::uint64_t ns) {
  return strf("%.1f", static_cast<double>(ns) / 1000.0);
}

}  // namespace telemandctl
