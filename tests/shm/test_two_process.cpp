// A writer process and a read-only reader process on one segment: every published record is
// either received intact or counted lost, and the lost count equals the real gaps.
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "shm/ring_test_util.hpp"

namespace telemand::shm {
namespace {

constexpr std::uint64_t kRecords = 200'000;
constexpr std::uint32_t kCapacity = 4096;

struct ReaderReport {
  std::uint64_t received = 0;
  std::uint64_t lost = 0;
  std::uint64_t corrupt = 0;        // payload checksum failed
  std::uint64_t misnumbered = 0;    // record is not ticket next-1, or the gap != lost increase
  std::uint64_t lost_events = 0;    // reads after which lost() had grown
  int error = 0;                    // 1: exception, 2: gave up waiting
};

// Reads until every one of kRecords is accounted for. slow: sleeps 1 ms every 256 records, far
// slower than the writer, so that the writer laps it.
ReaderReport read_all(const std::string& instance, bool slow, int ready_fd) {
  ReaderReport rep;
  try {
    Segment view = Segment::attach(instance);  // read-only
    RingReader<ArmSample> reader(view.ring("sample"), /*from_oldest=*/true);
    const char ready = 'r';
    if (write(ready_fd, &ready, 1) != 1) rep.error = 1;
    ArmSample s{};
    std::uint64_t idle_spins = 0;
    while (rep.received + reader.lost() < kRecords) {
      const std::uint64_t n0 = reader.next_index();
      const std::uint64_t lost0 = reader.lost();
      if (reader.try_read(s) != RingReader<ArmSample>::Result::kOk) {
        if (++idle_spins > 2'000'000'000ULL) {  // the writer died; do not hang the suite
          rep.error = 2;
          break;
        }
        continue;
      }
      idle_spins = 0;
      ++rep.received;
      if (!test::sample_intact(s)) ++rep.corrupt;
      if (s.cycle != n0 + (reader.lost() - lost0) || s.cycle + 1 != reader.next_index()) ++rep.misnumbered;
      if (reader.lost() != lost0) ++rep.lost_events;
      if (slow && rep.received % 256 == 0) {
        const timespec pause{0, 1'000'000};
        nanosleep(&pause, nullptr);
      }
    }
    rep.lost = reader.lost();
  } catch (const std::exception&) {
    rep.error = 1;
  }
  return rep;
}

ReaderReport run(bool slow) {
  const std::string inst = test::unique_instance(slow ? "slow" : "fast");
  Segment seg = Segment::create(inst, {RingSpec::of<ArmSample>("sample", kCapacity)});
  RingWriter<ArmSample> writer(seg.ring("sample"));
  int ready[2], result[2];
  EXPECT_EQ(pipe(ready), 0);
  EXPECT_EQ(pipe(result), 0);
  const pid_t child = fork();
  if (child == 0) {
    const ReaderReport rep = read_all(inst, slow, ready[1]);
    const ssize_t n = write(result[1], &rep, sizeof rep);
    _exit(n == static_cast<ssize_t>(sizeof rep) ? 0 : 3);
  }
  EXPECT_GT(child, 0);
  char c = 0;
  EXPECT_EQ(read(ready[0], &c, 1), 1);
  // Records are generated up front so the writer runs at full ring speed.
  std::vector<ArmSample> records(1024);
  for (std::uint64_t i = 0; i < kRecords; ++i) {
    if (i % records.size() == 0) {
      for (std::size_t k = 0; k < records.size(); ++k) records[k] = test::numbered_sample(i + k);
    }
    writer.publish(records[i % records.size()]);
  }
  EXPECT_EQ(writer.published(), kRecords);
  ReaderReport rep;
  EXPECT_EQ(read(result[0], &rep, sizeof rep), static_cast<ssize_t>(sizeof rep));
  int status = 0;
  EXPECT_EQ(waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  for (int fd : {ready[0], ready[1], result[0], result[1]}) close(fd);
  return rep;
}

TEST(TwoProcess, FullSpeedReaderAccountsForEveryRecord) {
  const ReaderReport rep = run(/*slow=*/false);
  EXPECT_EQ(rep.error, 0);
  EXPECT_EQ(rep.corrupt, 0u);
  EXPECT_EQ(rep.misnumbered, 0u);
  EXPECT_EQ(rep.received + rep.lost, kRecords);
  RecordProperty("received", static_cast<int>(rep.received));
  RecordProperty("lost", static_cast<int>(rep.lost));
  std::printf("full-speed reader: received %llu, lost %llu in %llu lap events\n",
              static_cast<unsigned long long>(rep.received), static_cast<unsigned long long>(rep.lost),
              static_cast<unsigned long long>(rep.lost_events));
}

TEST(TwoProcess, SlowReaderCountsLostExactly) {
  const ReaderReport rep = run(/*slow=*/true);
  EXPECT_EQ(rep.error, 0);
  EXPECT_EQ(rep.corrupt, 0u);
  EXPECT_EQ(rep.misnumbered, 0u);  // every gap in the ticket numbers equals the lost() increase
  EXPECT_GT(rep.lost, 0u);
  EXPECT_EQ(rep.received + rep.lost, kRecords);
  std::printf("slow reader: received %llu, lost %llu in %llu lap events\n",
              static_cast<unsigned long long>(rep.received), static_cast<unsigned long long>(rep.lost),
              static_cast<unsigned long long>(rep.lost_events));
}

}  // namespace
}  // namespace telemand::shm
