// The flight recorder's parts without a run (docs/recording.md "Flight recorder"): the window
// store over one full default window, the capacities and the memory of the shipped configuration
// against figures worked out from docs/shm.md's record sizes, the overrun-burst rule on a hand-made
// series, file names, the disk budget on hand-made files, and the config errors (file:line:col
// and key). The whole recorder in a lockstep run: tests/system/test_flight_recorder.cpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/flight_recorder.hpp"
#include "telemand/daemon/runtime.hpp"

using namespace telemand::daemon;
namespace fs = std::filesystem;

namespace {

const std::string kSrc = TELEMAND_SOURCE_DIR;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

DaemonConfig shipped(const std::string& tag) {
  Overrides ov;
  ov.clock = ClockMode::kLockstep;
  ov.instance = "test_fr_" + tag + "_" + std::to_string(getpid());
  return load_config(kSrc + "/config/telemand.yaml", ov);
}

struct TempDir {
  fs::path path;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "telemand_fr_XXXXXX").string();
    path = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void make_file(const fs::path& p, std::size_t bytes) {
  std::ofstream out(p, std::ios::binary);
  out << std::string(bytes, 'x');
}

}  // namespace

// One full default window (30 s) at 1 kHz: 40 s of records (stamps 0, 1 ms, ..., 39.999 s) pushed
// into the store the recorder gives a sample ring of the shipped configuration; the 30 s before
// the newest record are all still there: stamps 9.999 s .. 39.999 s, 30 * 1000 + 1 records.
TEST(FlightWindow, HoldsOneFullDefaultWindow) {
  const DaemonConfig cfg = shipped("window");
  ASSERT_EQ(cfg.flight_recorder.seconds, 30.0);
  ASSERT_EQ(cfg.period_ns, 1'000'000u);
  // (30 s + 2 s headroom) / 1 ms.
  const std::uint64_t cap = flight_capacity(cfg, "sample.avatar_right");
  EXPECT_EQ(cap, 32'000u);
  RecordWindow w(1392, cap);
  EXPECT_EQ(w.bytes(), 32'000u * (1392u + 16u));
  std::vector<std::uint64_t> rec(1392 / 8, 0);
  constexpr std::uint64_t kPushed = 40'000;
  for (std::uint64_t k = 0; k < kPushed; ++k) {
    rec[0] = k;
    rec[173] = ~k;  // the record's last word
    w.push(rec.data(), k * 1'000'000ull, k * 1'000'000ull + 7);
  }
  EXPECT_EQ(w.pushed(), kPushed);
  EXPECT_EQ(w.oldest(), kPushed - 32'000u);
  std::vector<std::uint64_t> out(1392 / 8, 0);
  std::uint64_t log = 0, pub = 0;
  EXPECT_FALSE(w.copy(w.oldest() - 1, out.data(), log, pub)) << "overwritten";
  EXPECT_FALSE(w.copy(kPushed, out.data(), log, pub)) << "not pushed yet";
  const std::uint64_t t = (kPushed - 1) * 1'000'000ull;  // the trigger: the newest record
  const std::uint64_t lo = t - 30'000'000'000ull;
  std::uint64_t n = 0, first = ~std::uint64_t{0}, last = 0;
  for (std::uint64_t i = w.oldest(); i < w.pushed(); ++i) {
    ASSERT_TRUE(w.copy(i, out.data(), log, pub));
    ASSERT_EQ(out[0], i);
    ASSERT_EQ(out[173], ~i);
    ASSERT_EQ(pub, log + 7);
    if (log < lo || log > t) continue;
    ++n;
    first = std::min(first, log);
    last = std::max(last, log);
  }
  EXPECT_EQ(n, 30'001u);
  EXPECT_EQ(first, 9'999'000'000u);
  EXPECT_EQ(last, 39'999'000'000u);
}

// Capacities of the shipped configuration (role both, four arms, 1 ms period, 30 s window) and
// the memory the recorder allocates for it, from the record sizes of docs/shm.md (layout 6): ArmSample 1520,
// SimProbe 264, TeleopCommand 320, AvatarFeedback 320, DaemonStatus 1072, DeviceTable 4496,
// Event 128 bytes, each slot 16 bytes more (log and publish time):
//   sample.* 4 x 32000 x 1536 = 196,608,000     sim.*    4 x 32000 x 280 = 35,840,000
//   cmd.*    2 x 32000 x  336 =  21,504,000     fb.*     2 x 32000 x 336 = 21,504,000
//   status   321 x 1088       =     349,248     devices  321 x 4512      =  1,448,352
//   events, replies 2 x 4096 x 144 = 1,179,648 plus one scratch record of the largest type
//   (4496 / 8 + 1 words = 4504 bytes): 278,437,752 bytes (278.4 MB).
TEST(FlightWindow, MemoryOfTheShippedConfiguration) {
  DaemonConfig cfg = shipped("memory");
  EXPECT_EQ(flight_capacity(cfg, "status"), 321u);  // 32 s x 10 Hz + 1
  EXPECT_EQ(flight_capacity(cfg, "devices"), 321u);
  EXPECT_EQ(flight_capacity(cfg, "events"), 4096u);
  EXPECT_EQ(flight_capacity(cfg, "cmd.left"), 32'000u);
  TempDir dir;
  cfg.flight_recorder.enabled = true;
  cfg.flight_recorder.directory = dir.path.string();
  cfg.scenario_path.clear();
  cfg.reload.watch = false;
  const Runtime runtime(cfg);
  ASSERT_NE(runtime.flight_recorder(), nullptr);
  EXPECT_EQ(runtime.flight_recorder()->memory_bytes(), 278'437'752u);
  // An arm that does not run keeps one record of its rings.
  cfg.arms[0].present = false;
  EXPECT_EQ(flight_capacity(cfg, "sample.operator_left"), 1u);
  EXPECT_EQ(flight_capacity(cfg, "sim.operator_left"), 1u);
  EXPECT_EQ(flight_capacity(cfg, "cmd.left"), 32'000u);  // avatar_left still runs
}

// threshold 10, one status record every 100 ms; the baseline is the newest record at or before
// now - 1 s, or 0 at the start:
//   0.1 s 0, 0.2 s 3, 0.3 s 9       -> 9 since the start: no
//   0.4 s 10                        -> 10: fires
//   0.5 s 12                        -> 12: still the same burst, no
//   1.5 s 12 (baseline 0.5 s: 12)   -> 0: the burst ends
//   1.6 s 21 (baseline 0.5 s: 12)   -> 9: no
//   1.7 s 22 (baseline 0.5 s: 12)   -> 10: fires again
//   1.8 s 22 (baseline 0.5 s: 12)   -> 10: same burst, no
TEST(FlightOverrun, BurstWithinOneSecond) {
  OverrunBurst b(10);
  constexpr std::uint64_t kMs = 1'000'000;
  EXPECT_FALSE(b.update(100 * kMs, 0));
  EXPECT_FALSE(b.update(200 * kMs, 3));
  EXPECT_FALSE(b.update(300 * kMs, 9));
  EXPECT_TRUE(b.update(400 * kMs, 10));
  EXPECT_FALSE(b.update(500 * kMs, 12));
  EXPECT_FALSE(b.update(1500 * kMs, 12));
  EXPECT_FALSE(b.update(1600 * kMs, 21));
  EXPECT_TRUE(b.update(1700 * kMs, 22));
  EXPECT_FALSE(b.update(1800 * kMs, 22));
  OverrunBurst off(0);  // overrun_burst 0: never
  EXPECT_FALSE(off.update(100 * kMs, 1000));
}

// 2026-12-22T12:15:30Z is 1797941730 s after the epoch (calendar.timegm).
TEST(FlightFiles, NameHasInstanceUtcTimeAndTrigger) {
  const std::uint64_t wall = 1'797'941'730ull * 1'000'000'000ull + 123'456'789ull;
  EXPECT_EQ(flight_file_name("default", wall, FlightTrigger::kStop), "flight-default-20261222T121530.123Z-stop.mcap");
  EXPECT_EQ(flight_file_name("lab", wall, FlightTrigger::kLinkDown), "flight-lab-20261222T121530.123Z-link_down.mcap");
  EXPECT_EQ(flight_file_name("abcdefghijklmnopqrstuvwxyz_long", wall, FlightTrigger::kDump),
            "flight-abcdefghijklmnopqrstuvwx-20261222T121530.123Z-dump.mcap");
}

// Budget 1,000,000 bytes. The recorder's own files (instance "inst"): 10:00 400,000, 11:00
// 300,000, 12:00 200,000 bytes = 900,000. Foreign files: another instance, a name outside the
// pattern, a text file. A write of 500,000: 1,400,000 > budget -> the 10:00 file goes (1,000,000
// fits). Then a write of 900,000: 500,000 + 900,000 -> 11:00 goes (1,100,000), then 12:00
// (900,000). The foreign files stay.
TEST(FlightFiles, DiskBudgetRemovesTheOldestOwnFiles) {
  TempDir dir;
  const fs::path d = dir.path;
  make_file(d / "flight-inst-20261222T110000.000Z-dump.mcap", 300'000);
  make_file(d / "flight-inst-20261222T100000.000Z-stop.mcap", 400'000);
  make_file(d / "flight-inst-20261222T120000.000Z-fault.mcap", 200'000);
  make_file(d / "flight-inst-b-20261222T080000.000Z-stop.mcap", 500'000);  // instance "inst-b"
  make_file(d / "flight-inst-20261222T090000.000Z-notes.mcap", 500'000);   // not a trigger
  make_file(d / "notes.txt", 10);

  const auto own = flight_files(d.string(), "inst");
  ASSERT_EQ(own.size(), 3u);
  EXPECT_EQ(own[0].name, "flight-inst-20261222T100000.000Z-stop.mcap");
  EXPECT_EQ(own[0].bytes, 400'000u);
  EXPECT_EQ(own[2].name, "flight-inst-20261222T120000.000Z-fault.mcap");

  auto removed = enforce_disk_budget(d.string(), "inst", 1'000'000, 500'000);
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_EQ(removed[0], "flight-inst-20261222T100000.000Z-stop.mcap");
  EXPECT_FALSE(fs::exists(d / removed[0]));
  EXPECT_TRUE(fs::exists(d / "flight-inst-20261222T110000.000Z-dump.mcap"));

  removed = enforce_disk_budget(d.string(), "inst", 1'000'000, 900'000);
  ASSERT_EQ(removed.size(), 2u);
  EXPECT_EQ(removed[0], "flight-inst-20261222T110000.000Z-dump.mcap");
  EXPECT_EQ(removed[1], "flight-inst-20261222T120000.000Z-fault.mcap");
  EXPECT_TRUE(fs::exists(d / "flight-inst-b-20261222T080000.000Z-stop.mcap"));
  EXPECT_TRUE(fs::exists(d / "flight-inst-20261222T090000.000Z-notes.mcap"));
  EXPECT_TRUE(fs::exists(d / "notes.txt"));
  EXPECT_TRUE(flight_files(d.string(), "inst").empty());
  ASSERT_EQ(flight_files(d.string(), "inst-b").size(), 1u);
}

// Bad values: the file's line and column of the value and the key, what was expected and found.
// The block is appended to the shipped file's text, so its lines are known: the shipped file has
// L lines (ends with a newline); "flight_recorder:" is line L + 1, the key line L + 2, and the
// value starts at column 3 + len(key) + 2 + 1.
TEST(FlightConfig, BadValuesNameFileLineColumnAndKey) {
  const std::string text = slurp(kSrc + "/config/telemand.yaml");
  ASSERT_FALSE(text.empty());
  ASSERT_EQ(text.back(), '\n');
  const auto lines = static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  const std::string file = kSrc + "/config/telemand_flight_probe.yaml";  // never written
  struct Case {
    std::string key, value, expected, found;
  };
  const std::vector<Case> cases = {
      {"seconds", "0", "expected a finite number", "found \"0\""},
      {"seconds", "601", "expected a finite number", "found \"601\""},
      {"disk_budget_mb", "0.5", "expected a finite number", "found \"0.5\""},
      {"overrun_burst", "-1", "expected", "found \"-1\""},
      {"enabled", "maybe", "expected", "found \"maybe\""},
      {"directory", "\"\"", "expected a directory path", "found an empty string"},
  };
  for (const Case& c : cases) {
    const std::string doc = text + "flight_recorder:\n  " + c.key + ": " + c.value + "\n";
    const std::string where = file + ":" + std::to_string(lines + 2) + ":" + std::to_string(3 + c.key.size() + 2) +
                              ": flight_recorder." + c.key + ": ";
    try {
      (void)load_config_text(doc, file);
      ADD_FAILURE() << c.key << ": " << c.value << " accepted";
    } catch (const ConfigError& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(where, 0), 0u) << m;
      EXPECT_NE(m.find(c.expected), std::string::npos) << m;
      EXPECT_NE(m.find(c.found), std::string::npos) << m;
    }
  }
  // An unknown key in the block: named, with the known ones.
  try {
    (void)load_config_text(text + "flight_recorder:\n  secnds: 3\n", file);
    ADD_FAILURE() << "unknown key accepted";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("flight_recorder.secnds"), std::string::npos) << m;
    EXPECT_NE(m.find(std::to_string(lines + 2) + ":3"), std::string::npos) << m;
  }
}

// A directory the recorder cannot write: an error at start naming flight_recorder.directory and
// its position in the file.
TEST(FlightConfig, UnwritableDirectoryIsAnErrorAtStart) {
  if (::geteuid() == 0) GTEST_SKIP() << "root writes everywhere";
  const std::string text = slurp(kSrc + "/config/telemand.yaml");
  const auto lines = static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  const std::string file = kSrc + "/config/telemand_flight_probe.yaml";
  Overrides ov;
  ov.clock = ClockMode::kLockstep;
  ov.instance = "test_fr_dir_" + std::to_string(getpid());
  DaemonConfig cfg = load_config_text(
      text + "flight_recorder:\n  enabled: true\n  directory: /proc/telemand_flight\n", file, ov);
  cfg.scenario_path.clear();
  cfg.reload.watch = false;
  try {
    const Runtime runtime(cfg);
    ADD_FAILURE() << "started with an unwritable flight_recorder.directory";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind(file + ":" + std::to_string(lines + 3) + ":14: flight_recorder.directory: ", 0), 0u) << m;
    EXPECT_NE(m.find("expected a writable directory"), std::string::npos) << m;
    EXPECT_NE(m.find("/proc/telemand_flight"), std::string::npos) << m;
  }
}
