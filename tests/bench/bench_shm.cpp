// Shared-memory ring costs (Google Benchmark; `make bench`). Each benchmark runs 10 repetitions
// and reports mean / median / stddev / max of the per-operation time over the repetitions.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>

#include "telemand/shm/segment.hpp"

namespace telemand::shm {
namespace {

// One segment for the whole run, with the daemon's ring set plus a multi-writer ArmSample ring.
Segment& bench_segment() {
  static Segment seg = [] {
    auto rings = daemon_ring_specs(true);
    rings.push_back(RingSpec::of<ArmSample>("bench.mw", 4096, /*multi_writer=*/true));
    return Segment::create("bench_" + std::to_string(getpid()), rings);
  }();
  return seg;
}

ArmSample sample_record() {
  ArmSample s{};
  s.n_joints = 7;
  for (std::uint32_t j = 0; j < kMaxJoints; ++j) s.q_rad[j] = 0.1 * j;
  s.beta = 1.0;
  return s;
}

void BM_PublishArmSample(benchmark::State& state) {
  RingWriter<ArmSample> w(bench_segment().ring("sample.avatar_left"));
  ArmSample s = sample_record();
  for (auto _ : state) {
    ++s.cycle;
    w.publish(s);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(sizeof s));
}

void BM_PublishArmSampleMultiWriterRing(benchmark::State& state) {
  RingWriter<ArmSample> w(bench_segment().ring("bench.mw"));
  ArmSample s = sample_record();
  for (auto _ : state) {
    ++s.cycle;
    w.publish(s);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_PublishAndReadArmSample(benchmark::State& state) {
  RawRing ring = bench_segment().ring("sample.avatar_right");
  RingWriter<ArmSample> w(ring);
  RingReader<ArmSample> r(ring);
  ArmSample s = sample_record(), out{};
  for (auto _ : state) {
    ++s.cycle;
    w.publish(s);
    if (r.try_read(out) != RingReader<ArmSample>::Result::kOk) state.SkipWithError("read failed");
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_ReadLatestArmSample(benchmark::State& state) {
  RawRing ring = bench_segment().ring("sample.operator_left");
  RingWriter<ArmSample> w(ring);
  ArmSample s = sample_record(), out{};
  for (int i = 0; i < 5000; ++i) w.publish(s);
  RingReader<ArmSample> r(ring);
  for (auto _ : state) {
    if (!r.read_latest(out)) state.SkipWithError("read_latest failed");
    benchmark::DoNotOptimize(out);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_PublishTeleopCommand(benchmark::State& state) {
  RingWriter<TeleopCommand> w(bench_segment().ring("cmd.left"));
  TeleopCommand c{};
  for (auto _ : state) {
    ++c.seq;
    w.publish(c);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_TryReadEmpty(benchmark::State& state) {
  RingReader<AvatarFeedback> r(bench_segment().ring("fb.left"));
  AvatarFeedback f{};
  for (auto _ : state) {
    benchmark::DoNotOptimize(r.try_read(f));
  }
}

void max_of(benchmark::internal::Benchmark* b) {
  b->Repetitions(10)->ReportAggregatesOnly(true)->ComputeStatistics("max", [](const std::vector<double>& v) {
    return *std::max_element(v.begin(), v.end());
  });
}

BENCHMARK(BM_PublishArmSample)->Apply(max_of);
BENCHMARK(BM_PublishArmSampleMultiWriterRing)->Apply(max_of);
BENCHMARK(BM_PublishAndReadArmSample)->Apply(max_of);
BENCHMARK(BM_ReadLatestArmSample)->Apply(max_of);
BENCHMARK(BM_PublishTeleopCommand)->Apply(max_of);
BENCHMARK(BM_TryReadEmpty)->Apply(max_of);

}  // namespace
}  // namespace telemand::shm

BENCHMARK_MAIN();
