// Broadcast ring semantics (docs/shm.md "Writer protocol", "Reader algorithm"), single thread
// unless stated. Expected values are counted by hand from the ticket arithmetic.
#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "shm/ring_test_util.hpp"

namespace telemand::shm {
namespace {

using test::LocalRing;
using test::numbered_event;
using test::numbered_sample;
using Reader = RingReader<ArmSample>;

TEST(Ring, EmptyRingReadsNothing) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  Reader r(ring.raw());
  ArmSample s{};
  EXPECT_EQ(r.try_read(s), Reader::Result::kEmpty);
  EXPECT_FALSE(r.read_latest(s));
  EXPECT_FALSE(r.skip_stalled());
  EXPECT_EQ(r.lost(), 0u);
  EXPECT_EQ(r.next_index(), 0u);
}

TEST(Ring, PublishThenReadInOrder) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  Reader r(ring.raw());
  for (std::uint64_t i = 0; i < 5; ++i) w.publish(numbered_sample(i));
  EXPECT_EQ(w.published(), 5u);
  for (std::uint64_t i = 0; i < 5; ++i) {
    ArmSample s{};
    ASSERT_EQ(r.try_read(s), Reader::Result::kOk);
    EXPECT_EQ(s.cycle, i);
    EXPECT_TRUE(test::sample_intact(s));
  }
  ArmSample s{};
  EXPECT_EQ(r.try_read(s), Reader::Result::kEmpty);
  EXPECT_EQ(r.lost(), 0u);
  // Slot i holds ticket i complete: seq = 2i + 2.
  for (std::uint64_t i = 0; i < 5; ++i) EXPECT_EQ(ring.slot_seq(i), 2 * i + 2);
  EXPECT_EQ(ring.slot_seq(5), 0u);
}

TEST(Ring, ReaderStartsAtNextNewRecordByDefault) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  for (std::uint64_t i = 0; i < 3; ++i) w.publish(numbered_sample(i));
  Reader fresh(ring.raw());
  Reader oldest(ring.raw(), /*from_oldest=*/true);
  ArmSample s{};
  EXPECT_EQ(fresh.try_read(s), Reader::Result::kEmpty);
  ASSERT_EQ(oldest.try_read(s), Reader::Result::kOk);
  EXPECT_EQ(s.cycle, 0u);
  w.publish(numbered_sample(3));
  ASSERT_EQ(fresh.try_read(s), Reader::Result::kOk);
  EXPECT_EQ(s.cycle, 3u);
}

TEST(Ring, WrapsAroundWithoutLossWhenTheReaderKeepsUp) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  Reader r(ring.raw());
  std::uint64_t next = 0;
  for (int round = 0; round < 7; ++round) {  // 7 x 5 = 35 records through 8 slots
    for (int k = 0; k < 5; ++k) w.publish(numbered_sample(next + static_cast<std::uint64_t>(k)));
    for (int k = 0; k < 5; ++k) {
      ArmSample s{};
      ASSERT_EQ(r.try_read(s), Reader::Result::kOk);
      EXPECT_EQ(s.cycle, next++);
      EXPECT_TRUE(test::sample_intact(s));
    }
  }
  EXPECT_EQ(r.lost(), 0u);
  // Ticket 34 is in slot 34 % 8 = 2, complete: 2*34 + 2 = 70.
  EXPECT_EQ(ring.slot_seq(2), 70u);
}

TEST(Ring, LostCountIsExactWhenTheReaderLagsByMoreThanTheCapacity) {
  constexpr std::uint64_t kCap = 16;
  for (const std::uint64_t lag : {kCap + 1, kCap + 37, 5 * kCap, 5 * kCap + 3}) {
    LocalRing ring = LocalRing::of<ArmSample>(kCap);
    RingWriter<ArmSample> w(ring.raw());
    Reader r(ring.raw());
    for (std::uint64_t i = 0; i < lag; ++i) w.publish(numbered_sample(i));
    // Only the newest kCap records survive: tickets lag-16 .. lag-1; lag-16 were overwritten.
    std::uint64_t received = 0;
    ArmSample s{};
    ASSERT_EQ(r.try_read(s), Reader::Result::kOk);
    EXPECT_EQ(s.cycle, lag - kCap) << "lag " << lag;
    EXPECT_EQ(r.lost(), lag - kCap);
    ++received;
    while (r.try_read(s) == Reader::Result::kOk) {
      EXPECT_EQ(s.cycle, lag - kCap + received);
      ++received;
    }
    EXPECT_EQ(received, kCap);
    EXPECT_EQ(r.lost() + received, lag);
  }
}

TEST(Ring, LostCountIsExactAcrossRepeatedLaps) {
  constexpr std::uint64_t kCap = 8;
  LocalRing ring = LocalRing::of<ArmSample>(kCap);
  RingWriter<ArmSample> w(ring.raw());
  Reader r(ring.raw());
  std::uint64_t published = 0, received = 0, expected_lost = 0;
  // Each round: publish 3*cap + round, read 2 records. The first read of a round jumps over
  // everything except the newest cap records.
  for (std::uint64_t round = 0; round < 10; ++round) {
    const std::uint64_t burst = 3 * kCap + round;
    const std::uint64_t behind = published + burst - r.next_index();
    for (std::uint64_t k = 0; k < burst; ++k) w.publish(numbered_sample(published++));
    if (behind > kCap) expected_lost += behind - kCap;
    for (int k = 0; k < 2; ++k) {
      ArmSample s{};
      ASSERT_EQ(r.try_read(s), Reader::Result::kOk);
      EXPECT_EQ(s.cycle, r.next_index() - 1);
      ++received;
    }
    EXPECT_EQ(r.lost(), expected_lost) << "round " << round;
  }
  ArmSample s{};
  while (r.try_read(s) == Reader::Result::kOk) ++received;
  EXPECT_EQ(r.lost() + received, published);
}

TEST(Ring, ReadLatestSkipsWithoutCountingLost) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  Reader r(ring.raw());
  for (std::uint64_t i = 0; i < 10; ++i) w.publish(numbered_sample(i));
  ArmSample s{};
  ASSERT_TRUE(r.read_latest(s));
  EXPECT_EQ(s.cycle, 9u);
  EXPECT_TRUE(test::sample_intact(s));
  EXPECT_EQ(r.lost(), 0u);
  EXPECT_EQ(r.try_read(s), Reader::Result::kEmpty);
  w.publish(numbered_sample(10));
  ASSERT_EQ(r.try_read(s), Reader::Result::kOk);
  EXPECT_EQ(s.cycle, 10u);
  EXPECT_EQ(r.lost(), 0u);
}

TEST(Ring, RecordInProgressIsWaitedForNotSkipped) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  Reader r(ring.raw());
  for (std::uint64_t i = 0; i < 3; ++i) w.publish(numbered_sample(i));
  // A writer that took ticket 3 and stopped after its claim (seq = 2*3+1).
  ASSERT_EQ(ring.header().write_index.fetch_add(1), 3u);
  ring.set_slot_seq(3, 7);
  ArmSample s{};
  ASSERT_TRUE(r.read_latest(s));  // newest complete record, passing over ticket 3
  EXPECT_EQ(s.cycle, 2u);
  EXPECT_EQ(r.try_read(s), Reader::Result::kEmpty);
  EXPECT_EQ(r.try_read(s), Reader::Result::kEmpty);
  EXPECT_EQ(r.next_index(), 3u);
  EXPECT_EQ(r.lost(), 0u);
  // Once the writer is known to be gone the reader may skip its ticket, counting it lost.
  EXPECT_TRUE(r.skip_stalled());
  EXPECT_EQ(r.lost(), 1u);
  EXPECT_FALSE(r.skip_stalled());
  w.publish(numbered_sample(4));
  ASSERT_EQ(r.try_read(s), Reader::Result::kOk);
  EXPECT_EQ(s.cycle, 4u);
}

TEST(Ring, OverwrittenSlotIsDetectedAsLapped) {
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  Reader r(ring.raw());
  w.publish(numbered_sample(0));
  // Ticket 8 (same slot 0) claimed but not finished: seq 17 > 2*0+2.
  ring.header().write_index.store(9);
  ring.set_slot_seq(0, 17);
  ArmSample s{};
  EXPECT_EQ(r.try_read(s), Reader::Result::kEmpty);  // tickets 1..7 never written here
  EXPECT_EQ(r.lost(), 1u);                           // ticket 0 is gone
  EXPECT_EQ(r.next_index(), 1u);                     // oldest possibly intact: 9 - 8 = 1
}

TEST(Ring, ReadOnlyMappingCanBeRead) {
  // The reader never stores into the ring (inspectors map the segment PROT_READ).
  LocalRing ring = LocalRing::of<ArmSample>(8);
  RingWriter<ArmSample> w(ring.raw());
  for (std::uint64_t i = 0; i < 4; ++i) w.publish(numbered_sample(i));
  std::vector<unsigned char> before(sizeof(RingHeader) + 8 * detail::slot_stride_for(sizeof(ArmSample)));
  std::memcpy(before.data(), ring.raw().header(), before.size());
  Reader r(ring.raw(), true);
  ArmSample s{};
  while (r.try_read(s) == Reader::Result::kOk) {
  }
  ASSERT_TRUE(r.read_latest(s));
  EXPECT_EQ(std::memcmp(before.data(), ring.raw().header(), before.size()), 0);
}

TEST(Ring, SlotStrideIsPayloadPlusSeqRoundedToCacheLines) {
  EXPECT_EQ(detail::slot_stride_for(sizeof(ArmSample)), 1536u);     // 8 + 1520 = 1528 -> 24 lines
  EXPECT_EQ(detail::slot_stride_for(sizeof(TeleopCommand)), 384u);  // 8 + 320 = 328 -> 6 lines
  EXPECT_EQ(detail::slot_stride_for(sizeof(Event)), 192u);          // 8 + 128 = 136 -> 3 lines
  EXPECT_EQ(detail::slot_stride_for(56), 64u);
}

TEST(Ring, WrongRecordTypeIsRejectedAtSetup) {
  LocalRing ring = LocalRing::of<Event>(8);
  EXPECT_THROW(RingWriter<ArmSample>{ring.raw()}, ShmError);
  EXPECT_THROW(RingReader<Request>{ring.raw()}, ShmError);  // same size (128), other fingerprint
  EXPECT_THROW(RingReader<Event>{RawRing{}}, ShmError);
}

TEST(MultiWriterRing, ConcurrentWritersGetUniqueTickets) {
  constexpr std::uint32_t kWriters = 4, kPerWriter = 1000;
  LocalRing ring = LocalRing::of<Event>(4096, /*multi_writer=*/true);
  std::vector<std::thread> threads;
  for (std::uint32_t id = 0; id < kWriters; ++id) {
    threads.emplace_back([&ring, id] {
      RingWriter<Event> w(ring.raw());
      for (std::uint32_t k = 0; k < kPerWriter; ++k) w.publish(numbered_event(id, k));
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(ring.header().write_index.load(), kWriters * kPerWriter);
  RingReader<Event> r(ring.raw(), /*from_oldest=*/true);
  std::vector<std::uint32_t> next(kWriters, 0);
  Event e{};
  std::uint32_t received = 0;
  while (r.try_read(e) == RingReader<Event>::Result::kOk) {
    ASSERT_TRUE(test::event_intact(e));
    ASSERT_LT(e.arm, kWriters);
    EXPECT_EQ(e.stamp_ns & 0xffffffffu, next[e.arm]);  // each writer's records in its own order
    ++next[e.arm];
    ++received;
  }
  EXPECT_EQ(received, kWriters * kPerWriter);
  EXPECT_EQ(r.lost(), 0u);
}

TEST(MultiWriterRing, CollidingWriterDropsInsteadOfInterleaving) {
  constexpr std::uint32_t kCap = 8;
  LocalRing ring = LocalRing::of<Event>(kCap, /*multi_writer=*/true);
  // Writer A takes ticket 0 and stalls after claiming slot 0 (seq 1).
  ASSERT_EQ(ring.header().write_index.fetch_add(1), 0u);
  ring.set_slot_seq(0, 1);
  RingWriter<Event> w(ring.raw());
  for (std::uint32_t k = 1; k <= kCap; ++k) w.publish(numbered_event(1, k));  // tickets 1..8
  // Ticket 8 maps to slot 0, still owned by A: it is dropped, slot 0 keeps A's claim.
  EXPECT_EQ(ring.slot_seq(0), 1u);
  for (std::uint32_t slot = 1; slot < kCap; ++slot) EXPECT_EQ(ring.slot_seq(slot), 2u * slot + 2);

  RingReader<Event> r(ring.raw(), /*from_oldest=*/true);  // starts at 9 - 8 = 1
  Event e{};
  for (std::uint32_t k = 1; k < kCap; ++k) {
    ASSERT_EQ(r.try_read(e), RingReader<Event>::Result::kOk);
    EXPECT_EQ(e.stamp_ns & 0xffffffffu, k);
  }
  EXPECT_EQ(r.try_read(e), RingReader<Event>::Result::kEmpty);  // ticket 8: taken, never written
  EXPECT_TRUE(r.skip_stalled());
  EXPECT_EQ(r.lost(), 1u);
  w.publish(numbered_event(1, 9));  // ticket 9 -> slot 1, normal
  ASSERT_EQ(r.try_read(e), RingReader<Event>::Result::kOk);
  EXPECT_EQ(e.stamp_ns & 0xffffffffu, 9u);
}

TEST(MultiWriterRing, StaleWriterBehindANewerTicketDrops) {
  constexpr std::uint32_t kCap = 4;
  LocalRing ring = LocalRing::of<Event>(kCap, /*multi_writer=*/true);
  RingWriter<Event> w(ring.raw());
  // Slot 0 already holds ticket 4 complete (seq 10); a late writer of ticket 0 must not claim it.
  ring.set_slot_seq(0, 10);
  w.publish(numbered_event(0, 0));  // gets ticket 0
  EXPECT_EQ(ring.slot_seq(0), 10u);
}

}  // namespace
}  // namespace telemand::shm
