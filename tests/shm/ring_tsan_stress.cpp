// Multi-thread ring stress, built with -fsanitize=thread (target shm_test_ring_tsan, not a
// gtest: a plain main() so that no uninstrumented library is involved). Every accepted record
// is checked against its checksum, so a torn read that slipped through the seqlock would show;
// TSan (halt_on_error=1) proves the protocol has no data race. Exit code 0 = pass.
#include <atomic>
#include <cstdio>
#include <thread>
#include <vector>

#include "shm/ring_test_util.hpp"

namespace telemand::shm {
namespace {

struct ReaderTally {
  std::uint64_t received = 0;
  std::uint64_t lost = 0;
  std::uint64_t corrupt = 0;
  std::uint64_t out_of_order = 0;  // a writer's records must arrive in its own order
  std::uint64_t misnumbered = 0;   // single writer: record k is ticket k, gaps == lost increase
};

template <class T>
bool intact(const T& r);
template <>
bool intact<Event>(const Event& e) {
  return test::event_intact(e);
}
template <>
bool intact<ArmSample>(const ArmSample& s) {
  return test::sample_intact(s);
}

// Reads until the writers are done and every ticket is accounted for.
template <class T>
ReaderTally read_until_done(RawRing ring, const std::atomic<bool>& done, std::uint32_t writers, bool single_writer) {
  ReaderTally t;
  RingReader<T> reader(ring, /*from_oldest=*/true);
  std::vector<std::int64_t> last(writers, -1);
  T rec{};
  for (;;) {
    const std::uint64_t n0 = reader.next_index();
    const std::uint64_t lost0 = reader.lost();
    if (reader.try_read(rec) == RingReader<T>::Result::kOk) {
      ++t.received;
      if (!intact(rec)) {
        ++t.corrupt;
        continue;
      }
      std::uint32_t writer = 0;
      std::uint64_t k = 0;
      if constexpr (std::is_same_v<T, Event>) {
        writer = rec.arm;
        k = rec.stamp_ns & 0xffffffffu;
      } else {
        k = rec.cycle;
      }
      if (writer >= writers || static_cast<std::int64_t>(k) <= last[writer]) ++t.out_of_order;
      if (writer < writers) last[writer] = static_cast<std::int64_t>(k);
      if (single_writer && k != n0 + (reader.lost() - lost0)) ++t.misnumbered;
      continue;
    }
    // acquire: pairs with the release store after the writers joined
    if (!done.load(std::memory_order_acquire)) {
      std::this_thread::yield();
      continue;
    }
    // Writers are gone: an unfinished ticket can only be a dropped multi-writer record.
    if (reader.skip_stalled()) continue;
    // relaxed: the writers were joined before `done` was set
    if (reader.next_index() >= ring.header()->write_index.load(std::memory_order_relaxed)) break;
  }
  t.lost = reader.lost();
  return t;
}

template <class T>
int run_case(const char* label, std::uint32_t writers, std::uint32_t readers, std::uint64_t per_writer,
             std::uint32_t capacity) {
  const bool multi = writers > 1;
  const std::string inst = test::unique_instance("tsan");
  Segment seg = Segment::create(inst, {RingSpec::of<T>("stress", capacity, multi)});
  RawRing ring = seg.ring("stress");
  std::atomic<bool> done{false};
  std::vector<ReaderTally> tallies(readers);
  std::vector<std::thread> reader_threads;
  for (std::uint32_t i = 0; i < readers; ++i) {
    reader_threads.emplace_back(
        [&, i] { tallies[i] = read_until_done<T>(ring, done, writers, /*single_writer=*/!multi); });
  }
  std::vector<std::thread> writer_threads;
  for (std::uint32_t w = 0; w < writers; ++w) {
    writer_threads.emplace_back([&, w] {
      RingWriter<T> writer(ring);
      for (std::uint64_t k = 0; k < per_writer; ++k) {
        if constexpr (std::is_same_v<T, Event>) {
          writer.publish(test::numbered_event(w, static_cast<std::uint32_t>(k)));
        } else {
          writer.publish(test::numbered_sample(k));
        }
      }
    });
  }
  for (auto& t : writer_threads) t.join();
  // release: readers that see done also see that no writer is left
  done.store(true, std::memory_order_release);
  for (auto& t : reader_threads) t.join();

  const std::uint64_t published = ring.header()->write_index.load();
  int failures = 0;
  if (published != writers * per_writer) ++failures;
  for (std::uint32_t i = 0; i < readers; ++i) {
    const ReaderTally& t = tallies[i];
    const bool ok = t.corrupt == 0 && t.out_of_order == 0 && t.misnumbered == 0 && t.received + t.lost == published;
    std::printf("%s reader %u: received %llu lost %llu corrupt %llu out_of_order %llu misnumbered %llu -> %s\n", label,
                i, static_cast<unsigned long long>(t.received), static_cast<unsigned long long>(t.lost),
                static_cast<unsigned long long>(t.corrupt), static_cast<unsigned long long>(t.out_of_order),
                static_cast<unsigned long long>(t.misnumbered), ok ? "ok" : "FAIL");
    if (!ok) ++failures;
  }
  return failures;
}

}  // namespace
}  // namespace telemand::shm

int main() {
  using namespace telemand::shm;
  int failures = 0;
  // Small capacities so that readers are lapped and writers collide often.
  failures += run_case<Event>("1 writer x 1e6 events, 3 readers:", 1, 3, 1'000'000, 256);
  failures += run_case<Event>("3 writers x 333334 events (multi-writer), 2 readers:", 3, 2, 333'334, 256);
  failures += run_case<ArmSample>("1 writer x 1e5 arm samples, 2 readers:", 1, 2, 100'000, 64);
  std::printf("%s\n", failures == 0 ? "PASS" : "FAIL");
  return failures == 0 ? 0 : 1;
}
