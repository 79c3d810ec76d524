// The link emulation with real-link impairments (config `emulation`, rt/link_model.hpp), whole
// daemon in lockstep time, config/scenarios/demo.yaml as shipped through the end of its table
// press (both hands pressed onto the table from about 10 s to 15 s), both directions
// 100 ms ± 20 ms (delay_ms 80 + jitter_ms 40), 5 % loss, 200 ms loss bursts (Gilbert–Elliott,
// 2 % of the time). Expected:
//   - the run completes (no crash, no fault, no safety stop) and every avatar arm is tracking or
//     initialising again at its end (after a burst longer than the 100 ms command timeout);
//   - the report's `emulation` section states the parameters and per-direction counts:
//     records arrive once per cycle per side, so arrived ≈ 2 · cycles per direction (at least
//     1.9 ·, the first cycles of a side send nothing before the arm starts); the loss fraction
//     is near 0.98 · 0.05 + 0.02 · 1 = 0.069 (bound [0.03, 0.12]: a few dozen 200 ms bursts in
//     16 s, so the bad-state share varies by about ±0.02), burst losses occur, and what was
//     neither lost nor discarded was delivered (delivered ≤ arrived − lost);
//   - determinism: two 4 s runs with the same seed give the same `emulation` section and the same
//     avatar hand trajectories sample for sample; another seed gives other counts.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "system/system_util.hpp"

using namespace telemand;

namespace {

daemon::DaemonConfig impaired(const std::string& tag, std::uint64_t seed) {
  daemon::DaemonConfig cfg = systest::load_scenario_config("demo.yaml", tag);
  cfg.emulation.seed = seed;
  for (rt::LinkParams* p : {&cfg.emulation.command, &cfg.emulation.feedback}) {
    p->delay_ms = 80;
    p->jitter_ms = 40;
    p->loss = 0.05;
    p->burst_mean_ms = 200;
    p->burst_fraction = 0.02;
  }
  return cfg;
}

// The JSON object under "key" in a report (the key is unique in it).
std::string section(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return "";
  const auto open = json.find('{', at);
  int depth = 0;
  for (std::size_t i = open; i < json.size(); ++i) {
    depth += json[i] == '{' ? 1 : json[i] == '}' ? -1 : 0;
    if (depth == 0) return json.substr(open, i + 1 - open);
  }
  return "";
}

// The number after "key": in text (the first occurrence).
double number(const std::string& text, const std::string& key) {
  const auto at = text.find("\"" + key + "\":");
  return at == std::string::npos ? -1.0 : std::strtod(text.c_str() + at + key.size() + 3, nullptr);
}

TEST(LinkEmulation, DemoPressCompletesOver100msJitterLossAndBursts) {
  constexpr std::uint64_t kCycles = 16000;
  systest::LockstepRun run(impaired("emu_press", 11));
  run.step(kCycles);
  const systest::Recording& rec = run.rec();
  for (const auto arm : {shm::ArmId::kAvatarLeft, shm::ArmId::kAvatarRight}) {
    const auto& s = rec.samples[static_cast<std::size_t>(arm)];
    ASSERT_EQ(s.size(), kCycles);
    // Tracking, or initialising again: a 200 ms burst is longer than the avatar's 100 ms command
    // timeout, so it holds and fades in again (measured: avatar_right initialising at 16 s).
    EXPECT_TRUE(s.back().state == static_cast<std::uint32_t>(shm::ArmState::kTracking) ||
                s.back().state == static_cast<std::uint32_t>(shm::ArmState::kInitialising))
        << shm::arm_name(arm) << " state " << s.back().state;
  }
  for (const shm::Event& e : rec.events) {
    EXPECT_NE(e.code, 4U) << "safety stop at " << static_cast<double>(e.stamp_ns) * 1e-9 << " s: " << e.text;
  }
  const std::string report = run.runtime().report_json();
  const std::string emu = section(report, "emulation");
  ASSERT_FALSE(emu.empty()) << report;
  EXPECT_NE(emu.find("\"active\": true"), std::string::npos) << emu;
  EXPECT_EQ(number(emu, "seed"), 11.0);
  for (const char* dir : {"command", "feedback"}) {
    const std::string d = section(emu, dir);
    EXPECT_EQ(number(d, "delay_ms"), 80.0) << dir;
    EXPECT_EQ(number(d, "jitter_ms"), 40.0) << dir;
    EXPECT_EQ(number(section(d, "burst"), "mean_ms"), 200.0) << dir;
    const std::string c = section(d, "counts");
    const double arrived = number(c, "arrived"), lost = number(c, "lost");
    std::printf("%s: %s\n", dir, c.c_str());
    EXPECT_GE(arrived, 1.9 * kCycles) << dir;
    EXPECT_LE(arrived, 2.0 * kCycles) << dir;
    EXPECT_GE(lost / arrived, 0.03) << dir;
    EXPECT_LE(lost / arrived, 0.12) << dir;
    EXPECT_GT(number(c, "burst_lost"), 0.0) << dir;
    // Jitter with the order kept releases records in bunches of which the arm takes the newest
    // (the rest superseded): measured 18 % of the records delivered.
    EXPECT_GT(number(c, "delivered"), 0.05 * arrived) << dir;
    EXPECT_LE(number(c, "delivered") + number(c, "superseded") + number(c, "stale"), arrived - lost) << dir;
    EXPECT_EQ(number(c, "queue_full"), 0.0) << dir;
  }
}

struct ShortRun {
  std::string emulation;
  std::vector<double> hand_x;  // avatar_left's palm x, every cycle
};

ShortRun short_run(const std::string& tag, std::uint64_t seed) {
  systest::LockstepRun run(impaired(tag, seed));
  run.step(4000);
  ShortRun r;
  r.emulation = section(run.runtime().report_json(), "emulation");
  for (const shm::ArmSample& s : run.rec().samples[static_cast<std::size_t>(shm::ArmId::kAvatarLeft)]) {
    r.hand_x.push_back(s.p_common_hand[0]);
  }
  return r;
}

TEST(LinkEmulation, SameSeedSameRun) {
  const ShortRun a = short_run("emu_det_a", 5), b = short_run("emu_det_b", 5), c = short_run("emu_det_c", 6);
  EXPECT_EQ(a.emulation, b.emulation);
  ASSERT_EQ(a.hand_x.size(), b.hand_x.size());
  for (std::size_t i = 0; i < a.hand_x.size(); ++i) ASSERT_EQ(a.hand_x[i], b.hand_x[i]) << "cycle " << i;
  EXPECT_NE(a.emulation, c.emulation) << "another seed, other losses";
}

}  // namespace
