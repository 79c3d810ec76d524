// telemandctl status: daemon and per-arm thread figures, text or one JSON object.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "format.hpp"
#include "link_view.hpp"
#include "telemand/shm/json_writer.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

// Time between the two sample reads from which the cycle rate is measured.
constexpr double kRateWindowS = 0.2;

struct Timing {
  std::uint64_t wake_p50 = 0, wake_p99 = 0, wake_max = 0;
  std::uint64_t compute_p50 = 0, compute_p99 = 0, compute_max = 0;
  std::string source;      // "status" or "samples"
  std::size_t window = 0;  // samples behind the figures (source "samples")
};

struct ArmView {
  std::uint32_t arm = 0;
  bool ring_present = false;
  std::optional<shm::ArmSample> latest;
  std::optional<double> rate_hz;
  std::string state;
  std::optional<shm::ArmThreadStatus> thread;  // from the status ring
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  std::optional<Timing> timing;
  std::vector<shm::DeviceRecord> devices;  // its five slots, from the devices ring (empty: none)
};

struct StatusView {
  std::optional<shm::DaemonStatus> status;
  std::string status_note;             // why there is no status record, when there is none
  std::optional<double> rtf_estimate;  // from the sample stamps, without a status record
  std::vector<ArmView> arms;
  bool devices_ring = false;        // the "devices" ring exists and carries DeviceTable
  bool devices_table = false;       // it held a table
  bool link_ring = false;           // roles operator/avatar: the "link" ring exists
  std::optional<LinkQuality> link;  // its newest record
};

constexpr std::array<const char*, shm::kNumSlots> kSlotNames = {"arm", "ft_sensor", "hand", "glove", "tracker"};

const char* slot_name(std::uint32_t slot) {
  return slot < kSlotNames.size() ? kSlotNames[slot] : "?";
}

const char* condition_name(std::uint32_t c) {
  switch (static_cast<shm::DeviceCondition>(c)) {
    case shm::DeviceCondition::kAbsent:
      return "absent";
    case shm::DeviceCondition::kOk:
      return "ok";
    case shm::DeviceCondition::kDegraded:
      return "degraded";
    case shm::DeviceCondition::kFault:
      return "fault";
  }
  return "unknown";
}

// A device text of the table (NUL-terminated within its 32 bytes; control characters shown as '?').
std::string device_text(const char* p) {
  std::string t = bounded_string(p, shm::kDeviceText);
  for (char& c : t) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  }
  return t;
}

Timing timing_from_history(shm::RawRing ring) {
  // The ring holds the last up to `capacity` cycles (4 s at 1 kHz): percentiles over them.
  shm::RingReader<shm::ArmSample> reader(ring, true);
  std::vector<std::uint64_t> wake, compute;
  shm::ArmSample s{};
  while (reader.try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) {
    wake.push_back(s.wake_latency_ns);
    compute.push_back(s.compute_ns);
  }
  Timing t;
  t.source = "samples";
  t.window = wake.size();
  if (wake.empty()) return t;
  t.wake_p50 = percentile(wake, 50);
  t.wake_p99 = percentile(wake, 99);
  t.wake_max = wake.back();  // sorted by percentile()
  t.compute_p50 = percentile(compute, 50);
  t.compute_p99 = percentile(compute, 99);
  t.compute_max = compute.back();
  return t;
}

StatusView collect(const Attached& a) {
  StatusView v;
  const auto dir = a.segment.directory();

  std::optional<shm::RingReader<shm::DaemonStatus>> status_reader;
  if (const auto* e = find_entry(dir, shm::kStatusRing); e == nullptr) {
    v.status_note = "no status ring in this segment";
  } else if (!carries<shm::DaemonStatus>(*e)) {
    v.status_note = "the status ring carries a record type this telemandctl does not know";
  } else {
    status_reader.emplace(a.segment.ring(shm::kStatusRing));
  }

  struct Probe {
    std::optional<shm::RingReader<shm::ArmSample>> reader;
    shm::RawRing ring;
    std::optional<shm::ArmSample> first;
    std::uint64_t first_ns = 0;
  };
  Probe probes[shm::kNumArms];
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    const auto* e = find_entry(dir, sample_ring_name(i));
    if (e == nullptr || !carries<shm::ArmSample>(*e)) continue;
    probes[i].ring = a.segment.ring(sample_ring_name(i));
    probes[i].reader.emplace(probes[i].ring);
    shm::ArmSample s{};
    if (probes[i].reader->read_latest(s)) {
      probes[i].first = s;
      probes[i].first_ns = monotonic_ns();
    }
  }

  auto link_reader = open_link_ring(a);
  v.link_ring = link_reader.has_value();
  std::optional<shm::RingReader<shm::DeviceTable>> devices_reader;
  if (const auto* e = find_entry(dir, shm::kDevicesRing); e != nullptr && carries<shm::DeviceTable>(*e)) {
    devices_reader.emplace(a.segment.ring(shm::kDevicesRing));
    v.devices_ring = true;
  }

  sleep_s(kRateWindowS);

  if (link_reader) {
    LinkQuality q{};
    if (link_reader->read_latest(q)) v.link = q;
  }

  if (status_reader) {
    shm::DaemonStatus d{};
    if (status_reader->read_latest(d)) {
      v.status = d;
    } else {
      v.status_note = "the status ring holds no record yet";
    }
  }

  shm::DeviceTable table{};
  v.devices_table = devices_reader && devices_reader->read_latest(table);

  double stamp_span_s = 0.0, wall_span_s = 0.0;
  for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
    Probe& p = probes[i];
    const bool runs_here = v.status ? ((v.status->arm_mask >> i) & 1u) != 0 : p.reader.has_value();
    if (!runs_here) continue;
    ArmView arm;
    arm.arm = i;
    arm.ring_present = p.reader.has_value();
    if (p.reader) {
      shm::ArmSample s{};
      if (p.reader->read_latest(s)) {
        const std::uint64_t now = monotonic_ns();
        arm.latest = s;
        if (p.first) {
          const double dt_s = static_cast<double>(now - p.first_ns) * 1e-9;
          if (dt_s > 0.0 && s.cycle >= p.first->cycle) {
            arm.rate_hz = static_cast<double>(s.cycle - p.first->cycle) / dt_s;
          }
          if (s.stamp_ns > p.first->stamp_ns && dt_s > wall_span_s) {
            stamp_span_s = static_cast<double>(s.stamp_ns - p.first->stamp_ns) * 1e-9;
            wall_span_s = dt_s;
          }
        }
      }
    }
    if (v.status) {
      arm.thread = v.status->arms[i];
      arm.cycles = arm.thread->cycles;
      arm.overruns = arm.thread->overruns;
      Timing t;
      t.source = "status";
      t.wake_p50 = arm.thread->wake_p50_ns;
      t.wake_p99 = arm.thread->wake_p99_ns;
      t.wake_max = arm.thread->wake_max_ns;
      t.compute_p50 = arm.thread->compute_p50_ns;
      t.compute_p99 = arm.thread->compute_p99_ns;
      t.compute_max = arm.thread->compute_max_ns;
      arm.timing = t;
    } else if (arm.latest) {
      arm.cycles = arm.latest->cycle + 1;
      arm.overruns = arm.latest->overruns;
      arm.timing = timing_from_history(p.ring);
    }
    // The sample is fresher (1 kHz) than the status record (10 Hz).
    if (arm.latest) {
      arm.state = state_label(arm.latest->state);
    } else if (arm.thread) {
      arm.state = state_label(arm.thread->state);
    } else {
      arm.state = "no samples yet";
    }
    if (v.devices_table) {
      for (std::uint32_t k = 0; k < shm::kNumSlots; ++k) {
        const std::uint32_t at = i * shm::kNumSlots + k;
        if (at < table.count && at < shm::kNumArms * shm::kNumSlots) arm.devices.push_back(table.devices[at]);
      }
    }
    v.arms.push_back(arm);
  }
  if (!v.status && wall_span_s > 0.0) v.rtf_estimate = stamp_span_s / wall_span_s;
  return v;
}

// Where the cycles' time went (docs/telemandctl.md "status"): one column per stage, rows p50,
// p99, max in µs, then the deadline misses.
std::string stage_table(const shm::ArmThreadStatus& t) {
  std::string out = "  stages   ";
  for (const char* name : shm::kCycleStageNames) out += strf(" %9s", name);
  out += "\n";
  auto line = [&out](const char* label, const std::uint64_t (&ns)[shm::kNumCycleStages]) {
    out += strf("    %-6s ", label);
    for (std::uint64_t v : ns) out += strf(" %9s", us(v).c_str());
    out += "\n";
  };
  line("p50 us", t.stage_p50_ns);
  line("p99 us", t.stage_p99_ns);
  line("max us", t.stage_max_ns);
  out += strf("  deadline misses %llu\n", static_cast<unsigned long long>(t.deadline_misses));
  return out;
}

void print_text(const Attached& a, const Liveness& l, const StatusView& v) {
  const shm::SegmentHeader& h = a.segment.header();
  std::string out;
  out += strf("instance   %s (%s, layout version %u)\n", a.instance.c_str(), a.path.c_str(), h.layout_version);
  out += strf("daemon     pid %d, %s, %s, heartbeat %s\n", h.owner_pid, l.owner_alive ? "alive" : "NOT RUNNING",
              segment_state_name(l.state),
              l.heartbeat_age_s ? strf("%.1f ms ago", *l.heartbeat_age_s * 1e3).c_str() : "never");
  if (v.status) {
    const shm::DaemonStatus& d = *v.status;
    out += strf("clock      %s, role %s, sim time %.3f s, wall time %.3f s, real-time factor %.3f\n",
                clock_mode_label(d.clock_mode), role_label(d.role), static_cast<double>(d.sim_time_ns) * 1e-9,
                static_cast<double>(d.wall_time_ns) * 1e-9, d.real_time_factor);
    out += strf("config     %s\n", bounded_string(d.config_path, sizeof d.config_path).c_str());
    out += strf("scenario   %s\n", bounded_string(d.scenario, sizeof d.scenario).c_str());
  } else {
    out += strf("status     %s; figures derived from the arm samples\n", v.status_note.c_str());
    if (v.rtf_estimate)
      out += strf("clock      real-time factor %.3f (estimated from sample stamps)\n", *v.rtf_estimate);
  }
  if (v.link) {
    out += "link       " + link_summary_text(*v.link) + "\n";
    for (const auto& line : link_direction_lines(*v.link, "  ")) out += line + "\n";
  } else if (v.link_ring) {
    out += "link       no link record yet\n";
  }
  if (v.arms.empty()) out += "arms       none\n";
  // Column widths of the device tables, over every arm (one layout for the whole output).
  std::array<std::size_t, 8> width = {4, 8, 6, 6, 5, 6, 8, 9};
  auto cells = [](const shm::DeviceRecord& d) {
    const auto or_dash = [](const std::string& t) { return t.empty() ? std::string("-") : t; };
    return std::array<std::string, 8>{slot_name(d.slot),
                                      or_dash(device_text(d.instance)),
                                      or_dash(device_text(d.plugin)),
                                      or_dash(device_text(d.vendor)),
                                      or_dash(device_text(d.model)),
                                      or_dash(device_text(d.serial)),
                                      or_dash(device_text(d.firmware)),
                                      condition_name(d.condition)};
  };
  for (const ArmView& arm : v.arms) {
    for (const auto& d : arm.devices) {
      const auto c = cells(d);
      for (std::size_t j = 0; j < c.size(); ++j) width[j] = std::max(width[j], c[j].size());
    }
  }
  auto row = [&width](const std::array<std::string, 8>& c, const std::string& tail) {
    std::string line = "    ";
    for (std::size_t j = 0; j < c.size(); ++j) {
      line += c[j];
      if (j + 1 < c.size() || !tail.empty()) line += std::string(width[j] - c[j].size() + 2, ' ');
    }
    return line + tail + "\n";
  };
  for (const ArmView& arm : v.arms) {
    out += strf("\n%-16s %s\n", arm_label(arm.arm).c_str(), arm.state.c_str());
    if (arm.thread) {
      const auto& t = *arm.thread;
      out += strf("  thread    %s priority %d, cpu %s\n", t.sched_fifo != 0 ? "SCHED_FIFO" : "SCHED_OTHER", t.priority,
                  t.cpu < 0 ? "any" : std::to_string(t.cpu).c_str());
    } else {
      out += "  thread    scheduling unknown (no status record)\n";
    }
    out += strf("  cycles    %llu (%s), overruns %llu\n", static_cast<unsigned long long>(arm.cycles),
                arm.rate_hz ? strf("%.1f Hz", *arm.rate_hz).c_str() : "rate unknown",
                static_cast<unsigned long long>(arm.overruns));
    if (arm.timing) {
      const Timing& t = *arm.timing;
      const std::string where = t.source == "status" ? std::string() : strf(" (last %zu cycles)", t.window);
      out += strf("  wake-up   p50 %s us, p99 %s us, max %s us%s\n", us(t.wake_p50).c_str(), us(t.wake_p99).c_str(),
                  us(t.wake_max).c_str(), where.c_str());
      out += strf("  compute   p50 %s us, p99 %s us, max %s us%s\n", us(t.compute_p50).c_str(),
                  us(t.compute_p99).c_str(), us(t.compute_max).c_str(), where.c_str());
    }
    if (arm.thread) out += stage_table(*arm.thread);
    if (!arm.ring_present) {
      out += "  samples   no sample ring\n";
    } else if (arm.latest) {
      const auto& s = *arm.latest;
      out += strf("  hand      p_common (%.4f, %.4f, %.4f) m\n", s.p_common_hand[0], s.p_common_hand[1],
                  s.p_common_hand[2]);
      if (is_avatar(arm.arm)) out += strf("  tracking  error %.2f mm\n", tracking_error_mm(s));
    }
    if (!arm.devices.empty()) {
      out += "  devices\n";
      out +=
          row({"slot", "instance", "plugin", "vendor", "model", "serial", "firmware", "condition"}, "faults  degraded");
      for (const auto& d : arm.devices) {
        const std::string counts = d.present != 0 ? strf("%6llu  %8llu", static_cast<unsigned long long>(d.faults),
                                                         static_cast<unsigned long long>(d.degraded_cycles))
                                                  : std::string("     -         -");
        out += row(cells(d), counts);
      }
    } else if (v.devices_ring) {
      out += "  devices   no device table yet\n";
    }
  }
  write_stdout(out, "status");
}

void print_json(const Attached& a, const Liveness& l, const StatusView& v) {
  const shm::SegmentHeader& h = a.segment.header();
  std::string out;
  JsonWriter w(out);
  w.begin_object();
  w.field("instance", a.instance);
  w.field("segment", a.path);
  w.field("layout_version", h.layout_version);
  w.key("daemon");
  w.begin_object();
  w.field("pid", h.owner_pid);
  w.field("alive", l.owner_alive);
  w.field("state", segment_state_name(l.state));
  if (l.heartbeat_age_s) {
    w.field("heartbeat_age_ms", *l.heartbeat_age_s * 1e3);
  } else {
    w.null_field("heartbeat_age_ms");
  }
  w.end_object();
  w.field("status_ring", v.status.has_value());
  if (v.status) {
    const shm::DaemonStatus& d = *v.status;
    w.field("clock_mode", clock_mode_label(d.clock_mode));
    w.field("role", role_label(d.role));
    w.field("sim_time_ns", d.sim_time_ns);
    w.field("wall_time_ns", d.wall_time_ns);
    w.field("real_time_factor", d.real_time_factor);
    w.field("real_time_factor_estimated", false);
    w.field("config_path", bounded_string(d.config_path, sizeof d.config_path));
    w.field("scenario", bounded_string(d.scenario, sizeof d.scenario));
  } else {
    w.field("status_note", v.status_note);
    w.null_field("clock_mode");
    w.null_field("role");
    w.null_field("sim_time_ns");
    w.null_field("wall_time_ns");
    if (v.rtf_estimate) {
      w.field("real_time_factor", *v.rtf_estimate);
    } else {
      w.null_field("real_time_factor");
    }
    w.field("real_time_factor_estimated", true);
    w.null_field("config_path");
    w.null_field("scenario");
  }
  w.field("devices_ring", v.devices_ring);
  link_json(w, v.link_ring, v.link);
  w.key("arms");
  w.begin_array();
  for (const ArmView& arm : v.arms) {
    w.begin_object();
    w.field("name", arm_label(arm.arm));
    w.field("state", arm.state);
    if (arm.thread) {
      w.field("sched", arm.thread->sched_fifo != 0 ? "SCHED_FIFO" : "SCHED_OTHER");
      w.field("priority", arm.thread->priority);
      w.field("cpu", arm.thread->cpu);
    } else {
      w.null_field("sched");
      w.null_field("priority");
      w.null_field("cpu");
    }
    w.field("cycles", arm.cycles);
    if (arm.rate_hz) {
      w.field("rate_hz", *arm.rate_hz);
    } else {
      w.null_field("rate_hz");
    }
    w.field("overruns", arm.overruns);
    if (arm.timing) {
      const Timing& t = *arm.timing;
      w.field("timing_source", t.source);
      if (t.source != "status") w.field("timing_window_cycles", t.window);
      w.field("wake_p50_ns", t.wake_p50);
      w.field("wake_p99_ns", t.wake_p99);
      w.field("wake_max_ns", t.wake_max);
      w.field("compute_p50_ns", t.compute_p50);
      w.field("compute_p99_ns", t.compute_p99);
      w.field("compute_max_ns", t.compute_max);
    }
    if (arm.thread) {
      w.field("deadline_misses", arm.thread->deadline_misses);
      w.key("stages");
      w.begin_object();
      for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
        w.key(shm::kCycleStageNames[k]);
        w.begin_object();
        w.field("p50_ns", arm.thread->stage_p50_ns[k]);
        w.field("p99_ns", arm.thread->stage_p99_ns[k]);
        w.field("max_ns", arm.thread->stage_max_ns[k]);
        w.end_object();
      }
      w.end_object();
    } else {
      w.null_field("deadline_misses");
      w.null_field("stages");
    }
    if (arm.latest) {
      const auto& s = *arm.latest;
      w.field("sample_cycle", s.cycle);
      w.field("sample_stamp_ns", s.stamp_ns);
      w.array_field("p_common_hand_m", s.p_common_hand, 3);
      if (is_avatar(arm.arm)) {
        w.array_field("p_common_goal_m", s.p_common_goal, 3);
        w.field("tracking_error_mm", tracking_error_mm(s));
      }
    } else {
      w.null_field("sample_cycle");
    }
    if (v.devices_table) {
      w.key("devices");
      w.begin_array();
      for (const auto& d : arm.devices) {
        w.begin_object();
        w.field("slot", slot_name(d.slot));
        w.field("present", d.present != 0);
        w.field("instance", device_text(d.instance));
        w.field("plugin", device_text(d.plugin));
        w.field("vendor", device_text(d.vendor));
        w.field("model", device_text(d.model));
        w.field("serial", device_text(d.serial));
        w.field("firmware", device_text(d.firmware));
        w.field("condition", condition_name(d.condition));
        w.field("faults", d.faults);
        w.field("degraded_cycles", d.degraded_cycles);
        w.end_object();
      }
      w.end_array();
    } else {
      w.null_field("devices");
    }
    w.end_object();
  }
  w.end_array();
  w.end_object();
  out += '\n';
  write_stdout(out, "status");
}

}  // namespace

int cmd_status(const Options& opt) {
  ArgCursor args("status", opt.args);
  if (!args.done()) args.unexpected();
  const Attached a = attach_daemon(opt.instance, true);
  const StatusView v = collect(a);
  const Liveness l = liveness(a);
  if (opt.json) {
    print_json(a, l, v);
  } else {
    print_text(a, l, v);
  }
  return kExitOk;
}

}  // namespace telemandctl
