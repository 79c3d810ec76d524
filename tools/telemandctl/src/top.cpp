// telemandctl top: a live per-arm view redrawn in place at 5 Hz (plain ANSI, no ncurses).
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "common.hpp"
#include "fields.hpp"
#include "format.hpp"
#include "link_view.hpp"
#include "telemand/shm/json_writer.hpp"
#include "visitors.hpp"

namespace telemandctl {

namespace shm = telemand::shm;

namespace {

constexpr double kFramePeriodS = 0.2;
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

/// Timing histogram since top started: counts per bucket of upper bounds kHistBoundsUs (the last
/// bucket is everything above the last bound).
constexpr std::uint64_t kHistBoundsUs[] = {5, 10, 20, 50, 100, 200, 500, 1000};
constexpr std::size_t kHistBuckets = std::size(kHistBoundsUs) + 1;
struct Histogram {
  std::uint64_t counts[kHistBuckets] = {};
  void add(std::uint64_t ns) {
    std::size_t b = 0;
    while (b < std::size(kHistBoundsUs) && ns >= kHistBoundsUs[b] * 1000) ++b;
    ++counts[b];
  }
  std::string text() const {
    std::string out;
    for (std::size_t b = 0; b < kHistBuckets; ++b) {
      out += b < std::size(kHistBoundsUs) ? strf(" <%llu:%llu", static_cast<unsigned long long>(kHistBoundsUs[b]),
                                                 static_cast<unsigned long long>(counts[b]))
                                          : strf(" >=%llu:%llu", static_cast<unsigned long long>(kHistBoundsUs[b - 1]),
                                                 static_cast<unsigned long long>(counts[b]));
    }
    return out;
  }
  void json(JsonWriter& w, const char* name) const {
    w.key(name);
    w.begin_object();
    w.key("bounds_us");
    w.begin_array();
    for (std::uint64_t b : kHistBoundsUs) w.value(b);
    w.end_array();
    w.key("counts");
    w.begin_array();
    for (std::uint64_t c : counts) w.value(c);
    w.end_array();
    w.end_object();
  }
};

/// Text lines for the ArmSample fields of the layout table that top has no place for (fields
/// the record gained, e.g. predicted avatar joints, observer amplitudes): arrays one line each
/// (joint arrays cut to n_joints, radians shown in degrees), scalars together on one line.
struct ExtrasText {
  std::uint32_t n_joints = shm::kMaxJoints;
  std::vector<std::string> lines;
  std::string scalars;
  template <class I>
  void integer(std::string_view name, I v) {
    scalars += strf("  %.*s %lld", static_cast<int>(name.size()), name.data(), static_cast<long long>(v));
  }
  void real(std::string_view name, double v) {
    scalars += strf("  %.*s %.4g", static_cast<int>(name.size()), name.data(), v);
  }
  void reals(std::string_view name, const double* p, std::size_t n, const char* const* suffixes) {
    const bool joints = n == shm::kMaxJoints;
    const bool rad = name.size() > 4 && name.substr(name.size() - 4) == "_rad";
    std::string label(name);
    if (rad) label = label.substr(0, label.size() - 4) + " deg";
    std::string line = strf("  %-13s", label.c_str());
    const std::size_t count = joints ? std::min<std::size_t>(n, n_joints) : n;
    for (std::size_t i = 0; i < count; ++i) {
      if (suffixes != nullptr) line += strf(" %s", suffixes[i]);
      line += strf(" %8.3f", rad ? p[i] * kRadToDeg : p[i]);
    }
    lines.push_back(line);
  }
  void label(std::string_view name, std::string_view v) { text(name, v); }
  void text(std::string_view name, std::string_view v) {
    scalars += strf("  %.*s %.*s", static_cast<int>(name.size()), name.data(), static_cast<int>(v.size()), v.data());
  }
};

double norm_over(const double* v, std::uint32_t n) {
  double s = 0.0;
  for (std::uint32_t j = 0; j < n; ++j) s += v[j] * v[j];
  return std::sqrt(s);
}

std::string wrench_text(const double* F) {
  return strf("fx %7.2f fy %7.2f fz %7.2f N  tx %7.3f ty %7.3f tz %7.3f Nm   |f| %.2f N", F[0], F[1], F[2], F[3], F[4],
              F[5], force_norm(F));
}

/// Raw keyboard input and the alternate screen while top runs; restores both on destruction.
class TerminalGuard {
 public:
  explicit TerminalGuard(bool screen) {
    if (::isatty(STDIN_FILENO) == 1 && ::tcgetattr(STDIN_FILENO, &saved_) == 0) {
      termios raw = saved_;
      // Keys arrive one by one without echo; ISIG stays on so Ctrl-C still raises SIGINT.
      raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
      raw.c_cc[VMIN] = 0;
      raw.c_cc[VTIME] = 0;
      raw_input_ = ::tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
    }
    screen_ = screen;
    if (screen_) {
      std::fputs("\x1b[?1049h\x1b[?25l", stdout);  // alternate screen, hide cursor
      std::fflush(stdout);
    }
  }
  ~TerminalGuard() {
    if (screen_) {
      std::fputs("\x1b[?25h\x1b[?1049l", stdout);  // show cursor, leave alternate screen
      std::fflush(stdout);
    }
    if (raw_input_) ::tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  TerminalGuard(const TerminalGuard&) = delete;
  TerminalGuard& operator=(const TerminalGuard&) = delete;

  bool raw_input() const { return raw_input_; }
  bool screen() const { return screen_; }

  /// Waits up to timeout_s for input; true when 'q' was pressed. 't' toggles `terms`.
  bool wait_for_quit(double timeout_s, bool& terms) const {
    if (!raw_input_) {
      sleep_s(timeout_s);
      return false;
    }
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int n = ::poll(&p, 1, static_cast<int>(timeout_s * 1000.0));
    if (n <= 0 || (p.revents & POLLIN) == 0) return false;
    char buf[32];
    const ssize_t got = ::read(STDIN_FILENO, buf, sizeof buf);
    for (ssize_t i = 0; i < got; ++i) {
      if (buf[i] == 'q' || buf[i] == 'Q') return true;
      if (buf[i] == 't' || buf[i] == 'T') terms = !terms;
    }
    return false;
  }

 private:
  termios saved_{};
  bool raw_input_ = false;
  bool screen_ = false;
};

struct ArmTrack {
  std::uint32_t arm = 0;
  std::optional<shm::RingReader<shm::ArmSample>> reader;
  std::optional<shm::ArmSample> latest;
  // Figures of the cycles read since the previous frame.
  std::size_t frame_cycles = 0;
  std::uint64_t wake_max_ns = 0, compute_max_ns = 0;
  Histogram wake_hist, compute_hist;  // every cycle read since top started
  std::optional<double> rate_hz;
  std::optional<std::uint64_t> prev_cycle;
  std::uint64_t prev_ns = 0;
};

class Top {
 public:
  explicit Top(const Attached& a) : a_(a) {
    const auto dir = a.segment.directory();
    if (const auto* e = find_entry(dir, shm::kStatusRing); e != nullptr && carries<shm::DaemonStatus>(*e)) {
      status_reader_.emplace(a.segment.ring(shm::kStatusRing));
    }
    for (std::uint32_t i = 0; i < shm::kNumArms; ++i) {
      const auto* e = find_entry(dir, sample_ring_name(i));
      if (e == nullptr || !carries<shm::ArmSample>(*e)) continue;
      ArmTrack t;
      t.arm = i;
      t.reader.emplace(a.segment.ring(sample_ring_name(i)));
      shm::ArmSample s{};
      if (t.reader->read_latest(s)) {
        t.latest = s;
        t.prev_cycle = s.cycle;
        t.prev_ns = monotonic_ns();
      }
      arms_.push_back(t);
    }
    link_reader_ = open_link_ring(a);
    start_ns_ = monotonic_ns();
  }

  /// Reads everything published since the previous frame.
  void update() {
    if (status_reader_) {
      shm::DaemonStatus d{};
      if (status_reader_->read_latest(d)) status_ = d;
    }
    if (link_reader_) {
      LinkQuality q{};
      if (link_reader_->read_latest(q)) link_ = q;
    }
    const std::uint64_t now = monotonic_ns();
    for (ArmTrack& t : arms_) {
      t.frame_cycles = 0;
      t.wake_max_ns = t.compute_max_ns = 0;
      shm::ArmSample s{};
      while (t.reader->try_read(s) == shm::RingReader<shm::ArmSample>::Result::kOk) {
        ++t.frame_cycles;
        t.wake_max_ns = std::max(t.wake_max_ns, s.wake_latency_ns);
        t.compute_max_ns = std::max(t.compute_max_ns, s.compute_ns);
        t.wake_hist.add(s.wake_latency_ns);
        t.compute_hist.add(s.compute_ns);
        t.latest = s;
      }
      // A rate over less than half a frame (the first, immediate frame) would be mostly jitter.
      const double dt_s = static_cast<double>(now - t.prev_ns) * 1e-9;
      if (t.latest && (!t.prev_cycle || dt_s >= 0.5 * kFramePeriodS)) {
        if (t.prev_cycle && t.latest->cycle >= *t.prev_cycle) {
          t.rate_hz = static_cast<double>(t.latest->cycle - *t.prev_cycle) / dt_s;
        }
        t.prev_cycle = t.latest->cycle;
        t.prev_ns = now;
      }
    }
    liveness_ = liveness(a_);
  }

  bool daemon_gone() const { return telemandctl::daemon_gone(liveness_); }

  std::vector<std::string> text_frame(bool interactive, bool terms) const {
    std::vector<std::string> lines;
    const shm::SegmentHeader& h = a_.segment.header();
    std::string head =
        strf("telemand '%s'  pid %d %s, %s  heartbeat %s", a_.instance.c_str(), h.owner_pid,
             liveness_.owner_alive ? "alive" : "NOT RUNNING", segment_state_name(liveness_.state),
             liveness_.heartbeat_age_s ? strf("%.0f ms", *liveness_.heartbeat_age_s * 1e3).c_str() : "never");
    if (status_) {
      head += strf("  %s  t %.1f s  rtf %.2f", clock_mode_label(status_->clock_mode),
                   static_cast<double>(status_->sim_time_ns) * 1e-9, status_->real_time_factor);
    }
    if (interactive) head += "   [q quits, t torque terms]";
    lines.push_back(head);
    if (link_) {
      lines.push_back("link  " + link_summary_text(*link_));
      for (auto& l : link_direction_lines(*link_, "  ")) lines.push_back(std::move(l));
    } else if (link_reader_) {
      lines.push_back("link  no link record yet");
    }
    if (arms_.empty()) lines.push_back("no sample rings in this segment");
    for (const ArmTrack& t : arms_) {
      lines.emplace_back();
      if (!t.latest) {
        lines.push_back(strf("%-16s no samples yet", arm_label(t.arm).c_str()));
        continue;
      }
      const shm::ArmSample& s = *t.latest;
      const std::uint32_t n = std::min(s.n_joints, shm::kMaxJoints);
      std::string head_line = strf("%-16s %-13s cycle %-10llu %s  overruns %llu", arm_label(t.arm).c_str(),
                                   state_label(s.state).c_str(), static_cast<unsigned long long>(s.cycle),
                                   t.rate_hz ? strf("%7.1f Hz", *t.rate_hz).c_str() : "      - Hz",
                                   static_cast<unsigned long long>(s.overruns));
      // Avatar: |p_common_goal - p_common_hand|, the distance to the operator's hand pose.
      if (is_avatar(t.arm)) head_line += strf("   tracking error %.2f mm", tracking_error_mm(s));
      lines.push_back(head_line);
      std::string q = "  q deg        ", tau = "  tau Nm       ", alpha = "  alpha        ";
      double alpha_min = n > 0 ? s.alpha[0] : 1.0;
      for (std::uint32_t j = 0; j < n; ++j) {
        q += strf(" %8.2f", s.q_rad[j] * kRadToDeg);
        tau += strf(" %8.3f", s.tau_Nm[j]);
        alpha += strf(" %8.3f", s.alpha[j]);
        alpha_min = std::min(alpha_min, s.alpha[j]);
      }
      lines.push_back(q);
      lines.push_back(tau);
      if (terms) {
        // One row per torque term, per joint (docs/control.md: each term of tau_o / tau_a).
        for (std::uint32_t k = 0; k < shm::kNumTorqueTerms; ++k) {
          std::string row = strf("  %-13s", fields::kTorqueTermNames[k]);
          for (std::uint32_t j = 0; j < n; ++j) row += strf(" %8.3f", s.tau_terms_Nm[k][j]);
          lines.push_back(row);
        }
      } else {
        std::string norms = "  terms Nm     ";
        for (std::uint32_t k = 0; k < shm::kNumTorqueTerms; ++k) {
          norms += strf(" %s %.3f", fields::kTorqueTermNames[k] + 4, norm_over(s.tau_terms_Nm[k], n));
        }
        lines.push_back(norms + "   (|term| over the joints; t: per joint)");
      }
      lines.push_back(alpha + strf("   min %.3f  beta %.3f", alpha_min, s.beta));
      lines.push_back("  F_hand        " + wrench_text(s.F_hand));
      lines.push_back("  F_feedback    " + wrench_text(s.F_feedback_hand));
      ExtrasText extras;
      extras.n_joints = n;
      fields::visit_extras(&s, fields::arm_sample_extras(), extras);
      for (auto& l : extras.lines) lines.push_back(std::move(l));
      if (!extras.scalars.empty()) lines.push_back(" " + extras.scalars);
      lines.push_back(strf("  wake us       last %s max %s   compute us  last %s max %s   (%zu cycles, lost %llu)",
                           us(s.wake_latency_ns).c_str(), t.frame_cycles ? us(t.wake_max_ns).c_str() : "-",
                           us(s.compute_ns).c_str(), t.frame_cycles ? us(t.compute_max_ns).c_str() : "-",
                           t.frame_cycles, static_cast<unsigned long long>(t.reader->lost())));
      lines.push_back("  hist wake us " + t.wake_hist.text());
      lines.push_back("  hist comp us " + t.compute_hist.text());
      if (status_ && (status_->arm_mask & (1u << t.arm)) != 0) {
        // Where the cycles' time went, from the status record (since start; docs/telemandctl.md "top").
        const shm::ArmThreadStatus& a = status_->arms[t.arm];
        std::string head = "  stages us    ", p99 = "    p99        ", mx = "    max        ";
        for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
          head += strf(" %9s", shm::kCycleStageNames[k]);
          p99 += strf(" %9s", us(a.stage_p99_ns[k]).c_str());
          mx += strf(" %9s", us(a.stage_max_ns[k]).c_str());
        }
        lines.push_back(head + "   deadline misses");
        lines.push_back(p99 + strf("   %llu", static_cast<unsigned long long>(a.deadline_misses)));
        lines.push_back(mx);
      }
    }
    return lines;
  }

  std::string json_frame() const {
    std::string out;
    JsonWriter w(out);
    w.begin_object();
    w.field("instance", a_.instance);
    w.field("pid", a_.segment.header().owner_pid);
    w.field("alive", liveness_.owner_alive);
    w.field("state", segment_state_name(liveness_.state));
    w.field("t_s", static_cast<double>(monotonic_ns() - start_ns_) * 1e-9);
    if (status_) {
      w.field("clock_mode", clock_mode_label(status_->clock_mode));
      w.field("sim_time_ns", status_->sim_time_ns);
      w.field("real_time_factor", status_->real_time_factor);
    }
    link_json(w, link_reader_.has_value(), link_);
    w.key("arms");
    w.begin_array();
    for (const ArmTrack& t : arms_) {
      w.begin_object();
      w.field("name", arm_label(t.arm));
      if (t.latest) {
        const shm::ArmSample& s = *t.latest;
        const std::uint32_t n = std::min(s.n_joints, shm::kMaxJoints);
        double q_deg[shm::kMaxJoints];
        double alpha_min = n > 0 ? s.alpha[0] : 1.0;
        for (std::uint32_t j = 0; j < n; ++j) {
          q_deg[j] = s.q_rad[j] * kRadToDeg;
          alpha_min = std::min(alpha_min, s.alpha[j]);
        }
        w.field("state", state_label(s.state));
        w.field("cycle", s.cycle);
        if (t.rate_hz) {
          w.field("rate_hz", *t.rate_hz);
        } else {
          w.null_field("rate_hz");
        }
        w.field("overruns", s.overruns);
        w.array_field("q_deg", q_deg, n);
        w.array_field("tau_Nm", s.tau_Nm, n);
        w.key("tau_terms_Nm");
        w.begin_object();
        for (std::uint32_t k = 0; k < shm::kNumTorqueTerms; ++k)
          w.array_field(fields::kTorqueTermNames[k], s.tau_terms_Nm[k], n);
        w.end_object();
        w.array_field("alpha", s.alpha, n);
        w.field("alpha_min", alpha_min);
        w.field("beta", s.beta);
        w.array_field("F_hand", s.F_hand, 6);
        w.array_field("F_feedback_hand", s.F_feedback_hand, 6);
        w.field("F_hand_N", force_norm(s.F_hand));
        w.field("F_feedback_N", force_norm(s.F_feedback_hand));
        if (is_avatar(t.arm)) w.field("tracking_error_mm", tracking_error_mm(s));
        w.field("wake_last_ns", s.wake_latency_ns);
        w.field("compute_last_ns", s.compute_ns);
        w.field("frame_cycles", t.frame_cycles);
        w.field("wake_max_ns", t.wake_max_ns);
        w.field("compute_max_ns", t.compute_max_ns);
        w.field("lost", t.reader->lost());
        t.wake_hist.json(w, "wake_hist");
        t.compute_hist.json(w, "compute_hist");
        if (status_ && (status_->arm_mask & (1u << t.arm)) != 0) {
          const shm::ArmThreadStatus& a = status_->arms[t.arm];
          w.field("deadline_misses", a.deadline_misses);
          w.key("stages");
          w.begin_object();
          for (std::size_t k = 0; k < shm::kNumCycleStages; ++k) {
            w.key(shm::kCycleStageNames[k]);
            w.begin_object();
            w.field("p50_ns", a.stage_p50_ns[k]);
            w.field("p99_ns", a.stage_p99_ns[k]);
            w.field("max_ns", a.stage_max_ns[k]);
            w.end_object();
          }
          w.end_object();
        }
        // Fields of a newer record layout, under their layout names.
        JsonVisitor extras{w};
        fields::visit_extras(&s, fields::arm_sample_extras(), extras);
      } else {
        w.null_field("state");
      }
      w.end_object();
    }
    w.end_array();
    w.end_object();
    out += '\n';
    return out;
  }

 private:
  const Attached& a_;
  std::optional<shm::RingReader<shm::DaemonStatus>> status_reader_;
  std::optional<shm::DaemonStatus> status_;
  std::optional<shm::RingReader<LinkQuality>> link_reader_;
  std::optional<LinkQuality> link_;
  std::vector<ArmTrack> arms_;
  Liveness liveness_;
  std::uint64_t start_ns_ = 0;
};

void print_plain(const Top& top, bool json, bool terms) {
  std::string out;
  if (json) {
    out = top.json_frame();
  } else {
    for (const auto& l : top.text_frame(false, terms)) out += l + '\n';
  }
  write_stdout(out, "top");
}

}  // namespace

int cmd_top(const Options& opt) {
  std::optional<double> duration_s;
  bool once = false;
  bool terms_start = false;  // per-joint torque-term table from the start ('t' toggles it)
  ArgCursor args("top", opt.args);
  while (!args.done()) {
    if (auto v = args.option("--duration")) {
      duration_s = parse_seconds("top", "--duration", *v);
    } else if (args.flag("--once")) {
      once = true;
    } else if (args.flag("--terms")) {
      terms_start = true;
    } else {
      args.unexpected();
    }
  }
  const Attached a = attach_daemon(opt.instance, true);
  Top top(a);
  install_stop_signals();

  if (once) {
    // One frame period, so the frame has rates and per-cycle maxima like every live frame.
    sleep_s(kFramePeriodS);
    top.update();
    print_plain(top, opt.json, terms_start);
    return kExitOk;
  }

  const std::uint64_t start_ns = monotonic_ns();
  const std::uint64_t end_ns = duration_s ? start_ns + static_cast<std::uint64_t>(*duration_s * 1e9) : UINT64_MAX;
  std::string farewell;
  {
    // Redraw in place only on a terminal; JSON and pipes get one frame after the other. Keys are
    // read whenever stdin is a terminal.
    const bool interactive = !opt.json && ::isatty(STDOUT_FILENO) == 1;
    const TerminalGuard guard(interactive);
    bool terms = terms_start;
    for (;;) {
      top.update();
      if (interactive) {
        std::string out = "\x1b[H";
        for (const auto& l : top.text_frame(guard.raw_input(), terms)) out += l + "\x1b[K\n";
        out += "\x1b[J";
        write_stdout(out, "top");
      } else {
        print_plain(top, opt.json, terms);
        if (!opt.json) write_stdout("\n", "top");
      }
      if (top.daemon_gone()) {
        farewell =
            strf("top: daemon pid %d of instance '%s' went away", a.segment.header().owner_pid, a.instance.c_str());
        break;
      }
      const bool quit = guard.wait_for_quit(kFramePeriodS, terms);
      if (quit || stop_requested() || monotonic_ns() >= end_ns) break;
    }
  }
  if (!farewell.empty()) std::fprintf(stderr, "telemandctl: %s\n", farewell.c_str());
  return kExitOk;
}

}  // namespace telemandctl
