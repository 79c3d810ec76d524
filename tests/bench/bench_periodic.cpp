// Wake-up latency of PeriodicThread at 1 kHz with an empty callback, against the same-run
// baseline of a bare absolute clock_nanosleep loop on a thread with identical RT settings.
// The ratio shows what the class adds (std::function dispatch, statistics, overrun arithmetic);
// the absolute numbers show what the machine gives (SCHED_FIFO or not, VM noise).
//
//   bench_periodic [--seconds S] [--priority P] [--cpu C]
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "telemand/rt/periodic.hpp"

namespace {

using namespace telemand::rt;

constexpr std::uint64_t kPeriodNs = 1'000'000;

struct Summary {
  std::uint64_t p50 = 0, p99 = 0, p999 = 0, max = 0;
  std::size_t n = 0;
};

// Exact order statistics: the ceil(q*n)-th smallest sample.
Summary summarize(std::vector<std::uint64_t> v) {
  Summary s;
  s.n = v.size();
  if (v.empty()) {
    return s;
  }
  std::sort(v.begin(), v.end());
  auto at = [&v](double q) {
    const auto rank = static_cast<std::size_t>(q * static_cast<double>(v.size()) + 0.999999);
    return v[std::min(v.size(), std::max<std::size_t>(rank, 1)) - 1];
  };
  s.p50 = at(0.5);
  s.p99 = at(0.99);
  s.p999 = at(0.999);
  s.max = v.back();
  return s;
}

// The baseline: the loop PeriodicThread runs, minus the class. Appends `cycles` latencies.
void bare_loop(const RtConfig& config, std::uint64_t cycles, std::vector<std::uint64_t>& out,
               RtSetupStatus& status) {
  std::thread t([&] {
    status = apply_rt_settings(config);
    const std::uint64_t start = monotonic_ns() + 10 * kPeriodNs;
    for (std::uint64_t k = 0; k < cycles; ++k) {
      const std::uint64_t deadline = start + k * kPeriodNs;
      timespec ts{static_cast<time_t>(deadline / 1'000'000'000),
                  static_cast<long>(deadline % 1'000'000'000)};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      }
      out.push_back(monotonic_ns() - deadline);  // reserved by the caller: no allocation
    }
  });
  t.join();
}

// Appends `cycles` latencies seen by the callback; returns the thread's overrun count.
std::uint64_t periodic_thread(const RtConfig& config, std::uint64_t cycles,
                              std::vector<std::uint64_t>& out, RtSetupStatus& status) {
  const std::size_t target = out.size() + cycles;
  std::atomic<bool> done{false};
  PeriodicThread thread;
  status = thread.start("bench_periodic", config, monotonic_ns() + 10 * kPeriodNs,
                        [&](const CycleInfo& info) {
                          if (out.size() < target) {
                            out.push_back(info.wake_latency_ns);
                          } else {
                            done.store(true, std::memory_order_release);
                          }
                        });
  while (!done.load(std::memory_order_acquire)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  thread.request_stop();
  thread.join();
  return thread.stats().overruns.load();
}

double ratio(std::uint64_t a, std::uint64_t b) {
  return b == 0 ? 0.0 : static_cast<double>(a) / static_cast<double>(b);
}

void print_row(const char* name, const Summary& s) {
  std::printf("  %-22s %8zu %9.1f %9.1f %9.1f %9.1f\n", name, s.n, s.p50 * 1e-3, s.p99 * 1e-3,
              s.p999 * 1e-3, s.max * 1e-3);
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 5.0;
  RtConfig config;
  config.period_ns = kPeriodNs;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--seconds") {
      seconds = std::atof(argv[i + 1]);
    } else if (key == "--priority") {
      config.priority = std::atoi(argv[i + 1]);
    } else if (key == "--cpu") {
      config.cpu = std::atoi(argv[i + 1]);
    } else {
      std::fprintf(stderr, "usage: %s [--seconds S] [--priority P] [--cpu C]\n", argv[0]);
      return 2;
    }
  }
  const auto cycles = static_cast<std::uint64_t>(seconds * 1e9 / static_cast<double>(kPeriodNs));

  // Interleaved blocks, so both variants see the same background load (the VM is shared).
  constexpr int kBlocks = 10;
  const std::uint64_t per_block = std::max<std::uint64_t>(1, cycles / kBlocks);
  std::printf("bench_periodic: %.1f s at 1 kHz per variant in %d interleaved blocks, priority %d, "
              "cpu %d\n",
              seconds, kBlocks, config.priority, config.cpu);
  std::vector<std::uint64_t> bare_ns, class_ns;
  bare_ns.reserve(per_block * kBlocks);
  class_ns.reserve(per_block * kBlocks);
  RtSetupStatus bare_status, class_status;
  std::uint64_t overruns = 0;
  for (int b = 0; b < kBlocks; ++b) {
    bare_loop(config, per_block, bare_ns, bare_status);
    overruns += periodic_thread(config, per_block, class_ns, class_status);
  }
  const Summary bare = summarize(bare_ns);
  const Summary cls = summarize(class_ns);

  std::printf("  SCHED_FIFO: %s%s%s\n", class_status.fifo ? "yes" : "no",
              class_status.message.empty() ? "" : " - ", class_status.message.c_str());
  std::printf("  wake-up latency (us)   %8s %9s %9s %9s %9s\n", "cycles", "median", "p99",
              "p99.9", "max");
  print_row("clock_nanosleep loop", bare);
  print_row("PeriodicThread", cls);
  std::printf("  ratio PeriodicThread / loop: median %.2f, p99 %.2f, p99.9 %.2f, max %.2f\n",
              ratio(cls.p50, bare.p50), ratio(cls.p99, bare.p99), ratio(cls.p999, bare.p999),
              ratio(cls.max, bare.max));
  std::printf("  PeriodicThread overruns (skipped deadlines): %llu\n",
              static_cast<unsigned long long>(overruns));
  return 0;
}
