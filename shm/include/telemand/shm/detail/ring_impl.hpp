// Broadcast ring templates (included at the end of segment.hpp). Protocol: docs/shm.md
// "Writer protocol" and "Reader algorithm". One seqlock per slot:
//   slot = [u64 seq][payload: record_size bytes][padding to the stride]
//   seq == 2t+1: ticket t being written; seq == 2t+2: ticket t complete; 0: never written.
// Payload words are copied with relaxed 64-bit atomics so that a reader racing a writer is a
// well-defined (and TSan-clean) torn read that the seq re-check then rejects.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "telemand/shm/realtime.hpp"

namespace telemand::shm {
namespace detail {

inline constexpr std::uint32_t kSlotSeqBytes = 8;    // payload starts at this slot offset
inline constexpr std::uint32_t kSlotAlign = 64;      // slots start on cache lines
inline constexpr int kReaderMaxAttempts = 8;         // try_read: lap recoveries per call
inline constexpr std::uint64_t kLatestMaxProbe = 8;  // read_latest: in-progress tickets skipped

/// Bytes per slot: seq word + payload rounded up to a multiple of 64, so that no two slots
/// share a cache line (a writer on slot k never invalidates the line a reader copies from k-1).
constexpr std::uint32_t slot_stride_for(std::uint32_t record_size) noexcept TELEMAND_NONBLOCKING {
  return (kSlotSeqBytes + record_size + kSlotAlign - 1) / kSlotAlign * kSlotAlign;
}

inline std::atomic_ref<std::uint64_t> slot_seq(std::byte* slot) noexcept TELEMAND_NONBLOCKING {
  return std::atomic_ref<std::uint64_t>(*reinterpret_cast<std::uint64_t*>(slot));
}

template <class T>
inline void store_payload(std::byte* slot, const T& record) noexcept TELEMAND_NONBLOCKING {
  const auto* src = reinterpret_cast<const unsigned char*>(&record);
  auto* dst = reinterpret_cast<std::uint64_t*>(slot + kSlotSeqBytes);
  for (std::size_t i = 0; i < sizeof(T) / 8; ++i) {
    std::uint64_t word;
    std::memcpy(&word, src + 8 * i, 8);
    // relaxed: ordered after the claim by the release fence, before completion by the release store
    std::atomic_ref<std::uint64_t>(dst[i]).store(word, std::memory_order_relaxed);
  }
}

template <class T>
inline void load_payload(std::byte* slot, T& record) noexcept TELEMAND_NONBLOCKING {
  auto* dst = reinterpret_cast<unsigned char*>(&record);
  auto* src = reinterpret_cast<std::uint64_t*>(slot + kSlotSeqBytes);
  for (std::size_t i = 0; i < sizeof(T) / 8; ++i) {
    // relaxed: validity is decided by the seq re-check after the acquire fence
    const std::uint64_t word = std::atomic_ref<std::uint64_t>(src[i]).load(std::memory_order_relaxed);
    std::memcpy(dst + 8 * i, &word, 8);
  }
}

template <class T>
constexpr void check_record_type() noexcept {
  static_assert(std::is_trivially_copyable_v<T>, "ring records must be trivially copyable");
  static_assert(sizeof(T) % 8 == 0, "ring records are copied as 64-bit words: size must be a multiple of 8");
  static_assert(std::atomic_ref<std::uint64_t>::is_always_lock_free, "shm rings need lock-free 64-bit atomics");
}

/// Throws ShmError when the ring is missing or holds another record type (setup only).
void check_ring_type(const RawRing& ring, std::uint32_t record_size, std::uint64_t fingerprint, const char* type_name);

/// Reads ticket n if it is complete and intact. Returns 0: ok, 1: not yet written, 2: lapped
/// (the slot holds a newer ticket or was overwritten while being copied).
template <class T>
inline int read_ticket(std::byte* slot, std::uint64_t n, T& out) noexcept TELEMAND_NONBLOCKING {
  const std::uint64_t want = 2 * n + 2;
  // acquire: pairs with the writer's release store of 2n+2, so its payload stores are visible
  const std::uint64_t s1 = slot_seq(slot).load(std::memory_order_acquire);
  if (s1 < want) return 1;
  if (s1 > want) return 2;
  load_payload(slot, out);
  // acquire fence: pairs with a newer writer's release fence after its claim; if any payload word
  // we read came from that writer, its claim (seq odd, > 2n+2) is visible to the load below
  std::atomic_thread_fence(std::memory_order_acquire);
  // relaxed: ordered by the fence above
  const std::uint64_t s2 = slot_seq(slot).load(std::memory_order_relaxed);
  return s2 == s1 ? 0 : 2;
}

}  // namespace detail

template <class T>
RingWriter<T>::RingWriter(RawRing ring) : ring_(ring) {
  detail::check_record_type<T>();
  detail::check_ring_type(ring, sizeof(T), record_fingerprint<T>(), "writer");
}

template <class T>
void RingWriter<T>::publish(const T& record) noexcept TELEMAND_NONBLOCKING {
  RingHeader* h = ring_.header();
  if (h == nullptr) return;
  // relaxed: the RMW alone makes tickets unique; publication is ordered by the slot's seq
  const std::uint64_t t = h->write_index.fetch_add(1, std::memory_order_relaxed);
  std::byte* slot = ring_.slots() + (t & (h->capacity - 1)) * std::uint64_t{h->slot_stride};
  std::atomic_ref<std::uint64_t> seq = detail::slot_seq(slot);
  if ((h->flags & kRingMultiWriter) != 0) {
    // Several writers: claim the slot exclusively, so that two writers a full ring apart never
    // interleave their payloads. A claim is only taken from a completed older ticket; a slot
    // still being written (older writer preempted for a whole lap) or already holding a newer
    // ticket makes this record a lost one, the writer never waits.
    // relaxed: ordering of the payload comes from the fence below
    std::uint64_t s = seq.load(std::memory_order_relaxed);
    do {
      if ((s & 1) != 0 || s > 2 * t) return;
    } while (!seq.compare_exchange_weak(s, 2 * t + 1, std::memory_order_relaxed, std::memory_order_relaxed));
  } else {
    // relaxed: made visible before any payload word by the release fence below
    seq.store(2 * t + 1, std::memory_order_relaxed);
  }
  // release fence: pairs with the reader's acquire fence (a reader that sees one of our payload
  // words also sees seq == 2t+1 on its re-check and rejects the copy)
  std::atomic_thread_fence(std::memory_order_release);
  detail::store_payload(slot, record);
  // release: pairs with the reader's acquire load of seq; 2t+2 publishes the whole payload
  seq.store(2 * t + 2, std::memory_order_release);
}

template <class T>
std::uint64_t RingWriter<T>::published() const noexcept TELEMAND_NONBLOCKING {
  RingHeader* h = ring_.header();
  // relaxed: a counter snapshot, no data is read on its strength
  return h == nullptr ? 0 : h->write_index.load(std::memory_order_relaxed);
}

template <class T>
RingReader<T>::RingReader(RawRing ring, bool from_oldest) : ring_(ring) {
  detail::check_record_type<T>();
  detail::check_ring_type(ring, sizeof(T), record_fingerprint<T>(), "reader");
  RingHeader* h = ring_.header();
  if (h == nullptr) return;  // unreachable (checked above); keeps GCC's flow analysis quiet
  // relaxed: only a starting ticket; what is readable is decided by each slot's seq
  const std::uint64_t w = h->write_index.load(std::memory_order_relaxed);
  next_ = (from_oldest && w > h->capacity) ? w - h->capacity : (from_oldest ? 0 : w);
}

template <class T>
typename RingReader<T>::Result RingReader<T>::try_read(T& out) noexcept TELEMAND_NONBLOCKING {
  RingHeader* h = ring_.header();
  if (h == nullptr) return Result::kEmpty;
  const std::uint64_t cap = h->capacity;
  for (int attempt = 0; attempt < detail::kReaderMaxAttempts; ++attempt) {
    const std::uint64_t n = next_;
    std::byte* slot = ring_.slots() + (n & (cap - 1)) * std::uint64_t{h->slot_stride};
    const int r = detail::read_ticket(slot, n, out);
    if (r == 0) {
      next_ = n + 1;
      return Result::kOk;
    }
    // acquire: a fresher index only makes the lap recovery skip less often; correctness of the
    // accounting does not depend on it (next_ always advances by what is counted lost)
    const std::uint64_t w = h->write_index.load(std::memory_order_acquire);
    if (r == 1 && w <= n + cap) {
      // Not written yet: n >= w is empty; n < w means its writer is mid-publish. Wait for it
      // rather than skip, so a fast reader never loses a record it could have had.
      return Result::kEmpty;
    }
    // Lapped: ticket n is gone. Resume at the oldest ticket still in the ring; every skipped
    // ticket is counted, so lost() + records read == next_index() - start.
    const std::uint64_t oldest = w > cap ? w - cap : 0;
    const std::uint64_t resume = std::max(n + 1, oldest);
    lost_ += resume - n;
    next_ = resume;
  }
  return Result::kEmpty;
}

template <class T>
bool RingReader<T>::read_latest(T& out) noexcept TELEMAND_NONBLOCKING {
  RingHeader* h = ring_.header();
  if (h == nullptr) return false;
  const std::uint64_t cap = h->capacity;
  for (int attempt = 0; attempt < detail::kReaderMaxAttempts; ++attempt) {
    // acquire: as in try_read, the slot seq decides validity
    const std::uint64_t w = h->write_index.load(std::memory_order_acquire);
    if (w == 0) return false;
    const std::uint64_t lowest = w > cap ? w - cap : 0;
    bool retry = false;
    // Newest first; tickets still being written are passed over (at most one per writer).
    for (std::uint64_t m = w; m > lowest && w - m < detail::kLatestMaxProbe && !retry;) {
      --m;
      std::byte* slot = ring_.slots() + (m & (cap - 1)) * std::uint64_t{h->slot_stride};
      const int r = detail::read_ticket(slot, m, out);
      if (r == 0) {
        next_ = std::max(next_, m + 1);
        return true;
      }
      retry = (r == 2);  // overwritten meanwhile: start again from a fresh write index
    }
    if (!retry) return false;
  }
  return false;
}

template <class T>
bool RingReader<T>::skip_stalled() noexcept TELEMAND_NONBLOCKING {
  RingHeader* h = ring_.header();
  if (h == nullptr) return false;
  // acquire: as in try_read
  const std::uint64_t w = h->write_index.load(std::memory_order_acquire);
  if (next_ >= w) return false;
  std::byte* slot = ring_.slots() + (next_ & (h->capacity - 1)) * std::uint64_t{h->slot_stride};
  // acquire: pairs with the writer's release store of 2n+2
  if (detail::slot_seq(slot).load(std::memory_order_acquire) >= 2 * next_ + 2) return false;
  ++next_;
  ++lost_;
  return true;
}

}  // namespace telemand::shm
