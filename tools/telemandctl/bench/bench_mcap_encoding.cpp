// Measures the two message encodings of telemandctl's channels (channels.hpp) on real records:
// reads N ArmSample records of sample.avatar_left from a running telemand instance, then
// serializes all of them as CDR and as JSON (several rounds, best round reported), and
// compresses each stream with zstd level 3 in 1 MiB pieces as the MCAP writer does.
//   bench_mcap_encoding INSTANCE [N]      (docs/recording.md "Encoding")
// Not a test: it prints figures.
#include <zstd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "channels.hpp"
#include "telemand/shm/records.hpp"
#include "telemand/shm/segment.hpp"

namespace shm = telemand::shm;
namespace ch = telemandctl::channels;

namespace {

std::size_t zstd_size(const std::string& stream) {
  std::size_t total = 0;
  std::string out(ZSTD_compressBound(1u << 20), '\0');
  for (std::size_t at = 0; at < stream.size(); at += 1u << 20) {
    const std::size_t n = std::min<std::size_t>(1u << 20, stream.size() - at);
    total += ZSTD_compress(out.data(), out.size(), stream.data() + at, n, 3);
  }
  return total;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_mcap_encoding INSTANCE [N]\n");
    return 2;
  }
  const std::size_t n = argc > 2 ? std::stoul(argv[2]) : 5000;
  const shm::Segment seg = shm::Segment::attach(argv[1]);
  shm::RingReader<shm::ArmSample> reader(seg.ring("sample.avatar_left", shm::record_fingerprint<shm::ArmSample>()),
                                         false);
  std::vector<shm::ArmSample> records(n);
  for (std::size_t i = 0; i < n;) {
    if (reader.try_read(records[i]) == shm::RingReader<shm::ArmSample>::Result::kOk) {
      ++i;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  const auto nd = static_cast<double>(n);
  for (const ch::Encoding enc : {ch::Encoding::kCdr, ch::Encoding::kJson}) {
    std::string msg, stream;
    double best = 1e30;
    for (int round = 0; round < 5; ++round) {
      stream.clear();
      const auto t0 = std::chrono::steady_clock::now();
      for (const auto& r : records) {
        ch::serialize("ArmSample", enc, &r, msg);
        stream += msg;
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      best = std::min(best, s);
    }
    std::printf("%s: %zu ArmSample records, %.1f bytes/record, %.2f us/record (best of 5), zstd-3 %.1f bytes/record\n",
                enc == ch::Encoding::kCdr ? "cdr " : "json", n, static_cast<double>(stream.size()) / nd,
                best * 1e6 / nd, static_cast<double>(zstd_size(stream)) / nd);
  }
  return 0;
}
