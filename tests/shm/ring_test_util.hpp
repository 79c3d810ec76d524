// Helpers for the shm tests: a ring in private memory (same layout as in a segment), records
// whose every word is derived from an index, and a checksum that exposes torn copies.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

#include "telemand/shm/segment.hpp"

namespace telemand::shm::test {

/// A ring header + slots in heap memory, laid out exactly as inside a segment.
class LocalRing {
 public:
  LocalRing(std::uint32_t record_size, std::uint32_t capacity, std::uint64_t fingerprint, bool multi_writer)
      : stride_(detail::slot_stride_for(record_size)), capacity_(capacity) {
    bytes_ = sizeof(RingHeader) + std::size_t{capacity} * stride_;
    mem_ = static_cast<std::byte*>(std::aligned_alloc(64, (bytes_ + 63) / 64 * 64));
    std::memset(mem_, 0, bytes_);
    header_ = new (mem_) RingHeader{};
    header_->record_size = record_size;
    header_->capacity = capacity;
    header_->slot_stride = stride_;
    header_->flags = multi_writer ? kRingMultiWriter : 0;
    header_->type_fingerprint = fingerprint;
  }
  template <class T>
  static LocalRing of(std::uint32_t capacity, bool multi_writer = false) {
    return LocalRing(sizeof(T), capacity, record_fingerprint<T>(), multi_writer);
  }
  LocalRing(LocalRing&& o) noexcept
      : mem_(o.mem_), header_(o.header_), bytes_(o.bytes_), stride_(o.stride_), capacity_(o.capacity_) {
    o.mem_ = nullptr;
  }
  LocalRing(const LocalRing&) = delete;
  LocalRing& operator=(const LocalRing&) = delete;
  LocalRing& operator=(LocalRing&&) = delete;
  ~LocalRing() { std::free(mem_); }

  RawRing raw() const { return RawRing(header_, mem_ + sizeof(RingHeader)); }
  RingHeader& header() const { return *header_; }
  /// The seq word of slot i, read directly (layout: docs/shm.md "Slot layout").
  std::uint64_t slot_seq(std::uint64_t slot) const {
    std::uint64_t v;
    std::memcpy(&v, mem_ + sizeof(RingHeader) + slot * stride_, 8);
    return v;
  }
  void set_slot_seq(std::uint64_t slot, std::uint64_t v) {
    std::memcpy(mem_ + sizeof(RingHeader) + slot * stride_, &v, 8);
  }

 private:
  std::byte* mem_ = nullptr;
  RingHeader* header_ = nullptr;
  std::size_t bytes_ = 0;
  std::uint32_t stride_ = 0;
  std::uint32_t capacity_ = 0;
};

inline std::uint64_t mix64(std::uint64_t x) {  // splitmix64 finaliser
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// ArmSample numbered i: cycle = i, every other word a function of i, reserved0 = checksum.
inline ArmSample numbered_sample(std::uint64_t i) {
  ArmSample s;
  auto* w = reinterpret_cast<unsigned char*>(&s);
  for (std::size_t k = 0; k < sizeof s / 8; ++k) {
    const std::uint64_t v = mix64(i * 1000 + k);
    std::memcpy(w + 8 * k, &v, 8);
  }
  s.cycle = i;
  s.reserved0 = 0;
  std::uint64_t sum = 0;
  for (std::size_t k = 0; k < sizeof s / 8; ++k) {
    std::uint64_t v;
    std::memcpy(&v, w + 8 * k, 8);
    sum = mix64(sum ^ v);
  }
  s.reserved0 = sum;
  return s;
}

/// True when the record is exactly numbered_sample(s.cycle) (no torn or foreign word).
inline bool sample_intact(const ArmSample& s) {
  const ArmSample expect = numbered_sample(s.cycle);
  return std::memcmp(&expect, &s, sizeof s) == 0;
}

/// Event written by `writer` as its k-th record; code holds a checksum over all other words.
inline Event numbered_event(std::uint32_t writer, std::uint32_t k) {
  Event e;
  std::memset(&e, 0, sizeof e);
  e.stamp_ns = (std::uint64_t{writer} << 32) | k;
  e.arm = writer;
  e.severity = k % 3;
  e.from_state = k;
  e.to_state = ~k;
  for (std::size_t b = 0; b < sizeof e.text; ++b) {
    e.text[b] = static_cast<char>(mix64(e.stamp_ns * 131 + b) & 0x7f);
  }
  std::uint64_t sum = 0;
  const auto* p = reinterpret_cast<const unsigned char*>(&e);
  for (std::size_t b = 0; b < sizeof e; ++b) sum = sum * 1099511628211ULL + p[b];
  e.code = static_cast<std::uint32_t>(sum ^ (sum >> 32));
  return e;
}

inline bool event_intact(const Event& e) {
  const Event expect = numbered_event(e.arm, static_cast<std::uint32_t>(e.stamp_ns & 0xffffffffu));
  return (e.stamp_ns >> 32) == e.arm && std::memcmp(&expect, &e, sizeof e) == 0;
}

/// Instance name unique to this process and call.
inline std::string unique_instance(const char* tag) {
  static int counter = 0;
  return std::string("t") + tag + "_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
}

}  // namespace telemand::shm::test
