// The flight recorder in a whole-daemon lockstep run (docs/recording.md "Flight recorder"):
// config/scenarios/high_five.yaml with the rigid block of test_safety_stop.cpp, so the right
// avatar arm makes a safety stop at about 6 s; the run ends at 7.5 s. flight_recorder.seconds 4
// (a shorter window than the default 30 s to stay fast; the full default window is checked on
// the window store in tests/daemon/test_flight_recorder.cpp). A dump request (what `telemandctl
// dump` sends: request type 7) at 4.5 s simulated. Each file is read back with the format's
// reference reader (@mcap/core, tests/npm; flight_record_summary.js) and compared with what the
// run itself says, read from its rings as telemandctl would:
//   - two files, each announced by event 60 flight_record whose text starts with the file name:
//     one "(stop...)" one "(dump)"; both in the directory, named flight-<instance>-<UTC>-<trigger>;
//   - the stop file: T = the stamp of the safety stop event (code 4, avatar_right); every sample,
//     sim, cmd and fb channel holds the records of [T - 4 s, T]: stamps are whole milliseconds
//     in lockstep, so first = T - 4 s, last = T, count = 4 s x 1000 + 1 (the window x rate, + 1:
//     both ends included); the status channel 4 s x 10 Hz +- 1; every ring of the segment is a
//     channel of the file, with the schema of its record type;
//   - the dump file: the same 4 s before its end (the newest record when the dump was taken, the
//     end of the 100-cycle chunk after the request: within 4.5 .. 4.7 s).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "system/system_util.hpp"
#include "telemand/daemon/flight_recorder.hpp"
#include "telemand/shm/ring_names.hpp"

using namespace telemand;
namespace fs = std::filesystem;

namespace {

constexpr std::uint64_t kWindowNs = 4'000'000'000ull;
constexpr std::uint64_t kMs = 1'000'000ull;

constexpr const char* kNoTable = "avatar_world: {table: {enabled: false}}";
constexpr const char* kBlock =
    "avatar_world: {obstacles: [{name: block, size_m: [0.30, 0.16, 0.10], xyz_m: [0.40, -0.20, -0.481], "
    "rpy_rad: [0, 0, 0]}]}";

struct TopicFigures {
  std::uint64_t count = 0, first = 0, last = 0;
  bool sequence_ok = false;
  std::string schema;
};

// The JSON line of flight_record_summary.js, parsed just enough (flat keys, strings, numbers).
std::map<std::string, TopicFigures> summarize(const std::string& file, std::uint64_t& messages) {
  const std::string nm = std::string(TELEMAND_SOURCE_DIR) + "/tests/npm/node_modules";
  if (!fs::exists(nm + "/@mcap/core")) {
    ADD_FAILURE() << "tests/npm/node_modules/@mcap/core is missing: run `make npm-deps` (npm ci in tests/npm)";
    return {};
  }
  const std::string cmd =
      "node " + std::string(TELEMAND_SOURCE_DIR) + "/tests/system/flight_record_summary.js " + nm + " '" + file + "'";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p != nullptr && std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int rc = p != nullptr ? ::pclose(p) : -1;
  EXPECT_EQ(rc, 0) << cmd << "\n" << out;
  std::map<std::string, TopicFigures> topics;
  const auto num = [&](std::size_t from, const std::string& key) -> std::uint64_t {
    const std::size_t k = out.find("\"" + key + "\":", from);
    if (k == std::string::npos) return 0;
    std::size_t v = k + key.size() + 3;
    if (out[v] == '"') ++v;
    return std::strtoull(out.c_str() + v, nullptr, 10);
  };
  messages = num(out.find("\"statistics\""), "messages");
  const std::size_t schemas_at = out.find("\"schemas\":{");
  for (std::size_t at = out.find("\"topics\":{"); (at = out.find("\"/telemand/", at)) != std::string::npos;) {
    const std::size_t end = out.find('"', at + 1);
    const std::string topic = out.substr(at + 1, end - at - 1);
    TopicFigures f;
    f.count = num(end, "count");
    f.first = num(end, "first");
    f.last = num(end, "last");
    const std::size_t seq = out.find("\"sequence_ok\":", end);
    f.sequence_ok = out.compare(seq + 14, 4, "true") == 0;
    const std::size_t s = out.find("\"" + topic + "\":\"", schemas_at);
    if (s != std::string::npos) {
      const std::size_t v = s + topic.size() + 4;
      f.schema = out.substr(v, out.find('"', v) - v);
    }
    topics[topic] = f;
    at = out.find('}', end);
  }
  return topics;
}

std::string topic_of(const std::string& ring) {
  std::string t = "/telemand/" + ring;
  for (std::size_t i = 10; i < t.size(); ++i) {
    if (t[i] == '.') t[i] = '/';
  }
  return t;
}

bool per_cycle(const std::string& ring) {
  return ring.rfind("sample.", 0) == 0 || ring.rfind("sim.", 0) == 0 || ring.rfind("cmd.", 0) == 0 ||
         ring.rfind("fb.", 0) == 0;
}

// The window [T - 4 s, T] of every ring in the file read back.
void check_window(const std::string& file, std::uint64_t t_ns, const std::vector<shm::RingDirectoryEntry>& dir) {
  std::uint64_t messages = 0;
  const auto topics = summarize(file, messages);
  std::printf("%s: %llu messages, %zu channels, trigger at %.3f s\n", fs::path(file).filename().c_str(),
              static_cast<unsigned long long>(messages), topics.size(), static_cast<double>(t_ns) * 1e-9);
  EXPECT_EQ(topics.size(), dir.size()) << "a channel per ring of the segment";
  for (const auto& e : dir) {
    const std::string ring(e.name, ::strnlen(e.name, sizeof e.name));
    const auto it = topics.find(topic_of(ring));
    if (it == topics.end()) {
      ADD_FAILURE() << "no channel for ring " << ring;
      continue;
    }
    const TopicFigures& f = it->second;
    std::printf("  %-24s %6llu messages, log time %.3f .. %.3f s\n", ring.c_str(),
                static_cast<unsigned long long>(f.count), static_cast<double>(f.first) * 1e-9,
                static_cast<double>(f.last) * 1e-9);
    if (per_cycle(ring)) {
      EXPECT_EQ(f.first, t_ns - kWindowNs) << ring;
      EXPECT_EQ(f.last, t_ns) << ring;
      EXPECT_NEAR(static_cast<double>(f.count), 4.0 * 1000.0, 1.0 + 1e-9) << ring;
      EXPECT_TRUE(f.sequence_ok) << ring << ": sequence 1, 2, ... in log time order";
    }
    if (ring == shm::kStatusRing) {
      EXPECT_NEAR(static_cast<double>(f.count), 4.0 * 10.0, 1.0 + 1e-9) << ring;
      EXPECT_GE(f.first, t_ns - kWindowNs) << ring;
      EXPECT_LE(f.last, t_ns) << ring;
      EXPECT_EQ(f.schema, "telemand_shm/msg/DaemonStatus");
    }
    const char* expected_schema = ring.rfind("sample.", 0) == 0 ? "telemand_shm/msg/ArmSample"
                                  : ring.rfind("sim.", 0) == 0  ? "telemand_shm/msg/SimProbe"
                                  : ring.rfind("cmd.", 0) == 0  ? "telemand_shm/msg/TeleopCommand"
                                  : ring.rfind("fb.", 0) == 0   ? "telemand_shm/msg/AvatarFeedback"
                                                                : nullptr;
    if (expected_schema != nullptr) {
      EXPECT_EQ(f.schema, expected_schema) << ring;
    }
  }
}

}  // namespace

TEST(FlightRecorder, SafetyStopAndDumpWriteTheWindowBeforeThem) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("high_five.yaml", "flight");
  systest::merge_backend_options(cfg, kNoTable);
  systest::merge_backend_options(cfg, kBlock);
  cfg.duration_s = 7.5;
  std::string tmpl = (fs::temp_directory_path() / "telemand_flight_XXXXXX").string();
  const fs::path dir = ::mkdtemp(tmpl.data());
  cfg.flight_recorder.enabled = true;
  cfg.flight_recorder.seconds = 4.0;
  cfg.flight_recorder.directory = dir.string();

  systest::LockstepRun run(cfg);
  const std::vector<shm::RingDirectoryEntry> ring_dir = run.runtime().segment().directory();
  bool sent = false;
  const int rc = run.run_daemon([&](double sim_time_s) {
    if (!sent && sim_time_s >= 4.5 - 1e-9) {  // what `telemandctl dump` sends
      shm::RequestChannel channel = shm::RequestChannel::attach(cfg.instance);
      shm::Request req{};
      req.type = static_cast<std::uint32_t>(shm::RequestType::kDump);
      req.arm = 0xFFFFFFFFu;
      req.sender_pid = static_cast<std::uint32_t>(getpid());
      req.id = (std::uint64_t{req.sender_pid} << 32) | 1u;
      req.stamp_ns = rt::monotonic_ns();
      ASSERT_TRUE(channel.send(req));
      sent = true;
    }
  });
  EXPECT_EQ(rc, 0);
  ASSERT_TRUE(sent);
  const systest::Recording& rec = run.rec();

  // The stop, as the arm announced it.
  const shm::Event* stop = nullptr;
  std::vector<std::string> announced;
  for (const shm::Event& e : rec.events) {
    if (stop == nullptr && e.code == shm::kEventSafetyStop &&
        e.arm == static_cast<std::uint32_t>(shm::ArmId::kAvatarRight))
      stop = &e;
    if (e.code == shm::kEventFlightRecord) announced.emplace_back(e.text);
    EXPECT_NE(e.code, shm::kEventFlightRecordFailed) << e.text;
  }
  ASSERT_NE(stop, nullptr) << "no safety stop";
  std::printf("safety stop at %.3f s\n", static_cast<double>(stop->stamp_ns) * 1e-9);
  ASSERT_GT(stop->stamp_ns, 4'500'000'000ull + daemon::kMergeNs) << "the stop must not merge with the dump";

  ASSERT_EQ(announced.size(), 2u);
  std::string stop_file, dump_file;
  for (const std::string& text : announced) {
    std::printf("event flight_record: %s\n", text.c_str());
    const std::string name = text.substr(0, text.find(" ("));
    EXPECT_EQ(name.rfind("flight-" + cfg.instance.substr(0, 24) + "-", 0), 0u) << name;
    EXPECT_TRUE(fs::exists(dir / name)) << name << " announced but not in " << dir;
    if (text.find(" (stop") != std::string::npos) stop_file = (dir / name).string();
    if (text.find(" (dump)") != std::string::npos) dump_file = (dir / name).string();
  }
  ASSERT_FALSE(stop_file.empty());
  ASSERT_FALSE(dump_file.empty());
  EXPECT_NE(stop_file.find("-stop.mcap"), std::string::npos);
  EXPECT_NE(dump_file.find("-dump.mcap"), std::string::npos);
  EXPECT_EQ(daemon::flight_files(dir.string(), cfg.instance).size(), 2u);

  check_window(stop_file, stop->stamp_ns, ring_dir);

  // The dump: its end is the newest sample when it was taken.
  std::uint64_t messages = 0;
  const auto dump = summarize(dump_file, messages);
  const auto it = dump.find("/telemand/sample/avatar_right");
  ASSERT_NE(it, dump.end());
  const std::uint64_t t_dump = it->second.last;
  EXPECT_GE(t_dump, 4'500'000'000ull);
  EXPECT_LE(t_dump, 4'700'000'000ull);
  check_window(dump_file, t_dump, ring_dir);

  std::error_code ec;
  fs::remove_all(dir, ec);
}
