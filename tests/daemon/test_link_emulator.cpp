// One direction of the single process's link emulation as the receiving arm runs it
// (daemon/include/telemand/daemon/link_emulator.hpp): records pushed once per 1 ms cycle (stamp =
// the sender's cycle time, seq from 1), taken with pop() every cycle. Expected, from the rules of
// rt/link_model.hpp and link_emulator.hpp:
//   - the receiver holds the newest record by seq: the seqs it is handed rise strictly, also with
//     reordering and duplicates (an older copy released after a newer one is discarded, stale);
//   - nothing is handed over before its stamp + delay_ms;
//   - with reordering some copies do come due after a newer record (stale > 0), without it none
//     does; with every record duplicated every second copy is stale (stale = arrived − lost);
//   - every copy that entered the queue leaves it once: after draining, delivered + stale +
//     superseded = arrived − lost + duplicated − queue_full;
//   - full queue: 5000 records with the same stamp into a queue sized for 100 ms at 1 ms
//     (100 + 2 + 16 = 118 slots), nothing released yet: the first 118 are held, the other 4882
//     refused (queue_full); then the newest held one (seq 118) is what the receiver gets;
//   - inactive parameters: the record passes unchanged in the same cycle (no storage).
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "telemand/daemon/link_emulator.hpp"

namespace {

using telemand::daemon::LinkEmulator;
using telemand::rt::LinkCounts;
using telemand::rt::LinkParams;

constexpr std::uint64_t kMs = 1'000'000;

struct Rec {
  std::uint64_t stamp_ns = 0;
  std::uint64_t seq = 0;
};

struct EmuRun {
  std::vector<Rec> delivered;       // the records handed over, in order
  std::vector<std::uint64_t> at_ns;  // the cycle time each was handed over at
  LinkCounts counts;
};

EmuRun run(const LinkParams& p, std::uint64_t seed, std::uint64_t cycles, std::uint64_t drain_cycles) {
  LinkEmulator<Rec> e;
  e.configure(p, seed, kMs);
  EmuRun r;
  for (std::uint64_t k = 0; k < cycles + drain_cycles; ++k) {
    const std::uint64_t now = k * kMs;
    if (k < cycles) e.push(Rec{now, k + 1});
    Rec out;
    if (e.pop(now, out)) {
      r.delivered.push_back(out);
      r.at_ns.push_back(now);
    }
  }
  r.counts = e.counts();
  return r;
}

LinkParams lossy_reordering() {
  LinkParams p;
  p.delay_ms = 80;
  p.jitter_ms = 40;
  p.loss = 0.05;
  p.reorder = 0.1;
  p.reorder_ms = 15;
  p.duplicate = 0.05;
  p.burst_mean_ms = 200;
  p.burst_fraction = 0.02;
  p.outlier_probability = 0.001;
  p.outlier_max_ms = 1000;
  return p;
}

TEST(LinkEmulator, ReceiverKeepsTheNewestBySeqAndNothingComesEarly) {
  const LinkParams p = lossy_reordering();
  const EmuRun r = run(p, 5, 30000, 2000);
  ASSERT_GT(r.delivered.size(), 1000U);
  for (std::size_t i = 0; i < r.delivered.size(); ++i) {
    ASSERT_GE(r.at_ns[i], r.delivered[i].stamp_ns + 80 * kMs) << "record seq " << r.delivered[i].seq << " early";
    if (i > 0) {
      ASSERT_GT(r.delivered[i].seq, r.delivered[i - 1].seq) << "an older record after a newer one";
    }
  }
  EXPECT_GT(r.counts.stale, 0U) << "reordering 10 % by 15 ms at 1 ms spacing must bring older copies late";
  EXPECT_GT(r.counts.reordered, 0U);
  EXPECT_EQ(r.counts.delivered, r.delivered.size());
  EXPECT_EQ(r.counts.queue_full, 0U) << "one record per period fits the queue sized for it";
  EXPECT_EQ(r.counts.delivered + r.counts.stale + r.counts.superseded,
            r.counts.arrived - r.counts.lost + r.counts.duplicated - r.counts.queue_full);
}

TEST(LinkEmulator, WithoutReorderNoCopyComesLateButDuplicates) {
  LinkParams p = lossy_reordering();
  p.reorder = 0;
  p.duplicate = 0;
  const EmuRun r = run(p, 5, 30000, 2000);
  EXPECT_EQ(r.counts.stale, 0U) << "order kept: no older record is ever released after a newer one";
  // Every record twice, the copy 0.1 ms later: the first copy of each is handed over or
  // superseded (order kept), the second is always stale: stale = arrived − lost exactly.
  p.duplicate = 1.0;
  const EmuRun d = run(p, 5, 30000, 2000);
  EXPECT_EQ(d.counts.stale, d.counts.arrived - d.counts.lost);
  EXPECT_EQ(d.counts.delivered + d.counts.superseded, d.counts.arrived - d.counts.lost);
}

TEST(LinkEmulator, FullQueueRefusesNewRecords) {
  LinkParams p;
  p.delay_ms = 100;
  LinkEmulator<Rec> e;
  e.configure(p, 1, kMs);
  ASSERT_EQ(e.capacity(), 118U);
  for (std::uint64_t k = 0; k < 5000; ++k) e.push(Rec{0, k + 1});
  EXPECT_EQ(e.counts().queue_full, 5000U - 118U);
  Rec out;
  EXPECT_FALSE(e.pop(100 * kMs - 1, out)) << "before stamp + delay";
  ASSERT_TRUE(e.pop(100 * kMs, out));
  EXPECT_EQ(out.seq, 118U) << "the newest record the queue took";
  EXPECT_EQ(e.counts().superseded, 117U);
  // Room again: the next record goes in and comes out 100 ms later.
  e.push(Rec{200 * kMs, 6000});
  EXPECT_FALSE(e.pop(299 * kMs, out));
  ASSERT_TRUE(e.pop(300 * kMs, out));
  EXPECT_EQ(out.seq, 6000U);
}

TEST(LinkEmulator, InactiveParamsPassNothingThrough) {
  LinkEmulator<Rec> e;
  e.configure(LinkParams{}, 1, kMs);
  EXPECT_FALSE(e.active());
  EXPECT_EQ(e.capacity(), 0U);
}

TEST(LinkEmulator, ConstantDelayOnlyIsTheOldDelayLine) {
  // 30 ms, nothing else: every record is handed over exactly 30 cycles after it was sent.
  LinkParams p;
  p.delay_ms = 30;
  const EmuRun r = run(p, 1, 1000, 100);
  ASSERT_EQ(r.delivered.size(), 1000U);
  for (std::size_t i = 0; i < r.delivered.size(); ++i) {
    EXPECT_EQ(r.at_ns[i], r.delivered[i].stamp_ns + 30 * kMs);
    EXPECT_EQ(r.delivered[i].seq, i + 1);
  }
}

}  // namespace
