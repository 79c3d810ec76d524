// telemandctl metrics: evaluation metrics (docs/metrics.md, library telemand_eval) of a recorded
// CSV of arm samples (telemandctl record --rings sample.*). No daemon needed. Per side with both
// arms recorded, over the avatar's longest run of consecutive tracking cycles: the temporal-shift
// latency between the operator hand (the command) and the avatar hand, and the largest 2-30 Hz
// sinusoid per axis of the avatar's wrist force and of the force fed back to the operator.
#include <array>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "common.hpp"
#include "telemand/eval/metrics.hpp"

namespace telemandctl {

namespace {

namespace ev = telemand::eval;

struct ArmRows {
  std::map<long long, std::size_t> by_cycle;  // cycle -> row index
  std::vector<double> stamp_ns;
  std::vector<ev::Vec3> p, F, F_fb;
  std::vector<bool> tracking;
};

// Sample rows have no quoted cells (numbers and names); other rings' rows are skipped unread.
std::vector<std::string> split_plain(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (const char c : line) {
    if (c == ',') {
      cells.push_back(cell);
      cell.clear();
    } else if (c != '\r') {
      cell += c;
    }
  }
  cells.push_back(cell);
  return cells;
}

double cell_number(const std::vector<std::string>& cells, std::size_t i, const std::string& where) {
  const std::string text = i < cells.size() ? cells[i] : std::string();
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto res = std::from_chars(text.data(), end, v);
  if (text.empty() || res.ec != std::errc() || res.ptr != end) {
    throw CtlError(kExitUsage, "metrics: " + where + ": column " + std::to_string(i + 1) +
                                   ": expected a number, found '" + text + "'");
  }
  return v;
}

void print_band(const char* what, const std::vector<ev::Vec3>& F, std::size_t begin, std::size_t n, double dt_s) {
  std::printf("  %s, largest 2-30 Hz sinusoid:", what);
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> x(n);
    for (std::size_t i = 0; i < n; ++i) x[i] = F[begin + i][static_cast<std::size_t>(axis)];
    const ev::BandPeak b = ev::band_amplitude(x, dt_s, 2.0, 30.0);
    std::printf(" %c %.3f N at %.2f Hz%s", "xyz"[axis], b.amplitude, b.frequency_hz, axis < 2 ? "," : "\n");
  }
}

}  // namespace

int cmd_metrics(const Options& opt) {
  ArgCursor args("metrics", opt.args);
  std::string file;
  double max_shift_s = 0.2;
  while (!args.done()) {
    if (auto m = args.option("--max-shift-ms")) {
      max_shift_s = static_cast<double>(parse_long("metrics", "--max-shift-ms", *m, 0, 10000)) * 1e-3;
    } else if (!args.peek().empty() && args.peek()[0] != '-' && file.empty()) {
      file = args.positional();
    } else {
      args.unexpected();
    }
  }
  if (file.empty()) throw CtlError(kExitUsage, "metrics: which CSV file? (telemandctl metrics FILE.csv)");
  std::ifstream in(file);
  if (!in) throw CtlError(kExitFailure, "metrics: cannot open " + file);
  std::string line;
  if (!std::getline(in, line)) throw CtlError(kExitUsage, "metrics: " + file + ": empty file");
  const std::vector<std::string> header = split_plain(line);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col.emplace(header[i], i);
  for (const char* n :
       {"ring", "stamp_ns", "cycle", "state", "p_common_hand_x", "p_common_hand_y", "p_common_hand_z", "F_hand_fx",
        "F_hand_fy", "F_hand_fz", "F_feedback_hand_fx", "F_feedback_hand_fy", "F_feedback_hand_fz"}) {
    if (col.count(n) == 0) {
      throw CtlError(kExitUsage, "metrics: " + file +
                                     ":1: expected the ArmSample columns of telemandctl record --rings sample.* "
                                     "(docs/telemandctl.md \"CSV columns\"), found no column '" +
                                     n + "'");
    }
  }
  std::map<std::string, ArmRows> arms;  // ring name -> rows
  long line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.rfind("sample.", 0) != 0) continue;
    const std::vector<std::string> cells = split_plain(line);
    const std::string where = file + ":" + std::to_string(line_no);
    ArmRows& a = arms[cells[col.at("ring")]];
    const auto cycle = static_cast<long long>(cell_number(cells, col.at("cycle"), where));
    if (a.by_cycle.count(cycle) != 0) continue;
    a.by_cycle.emplace(cycle, a.p.size());
    auto v3 = [&](const char* x, const char* y, const char* z) {
      return ev::Vec3{cell_number(cells, col.at(x), where), cell_number(cells, col.at(y), where),
                      cell_number(cells, col.at(z), where)};
    };
    a.stamp_ns.push_back(cell_number(cells, col.at("stamp_ns"), where));
    a.p.push_back(v3("p_common_hand_x", "p_common_hand_y", "p_common_hand_z"));
    a.F.push_back(v3("F_hand_fx", "F_hand_fy", "F_hand_fz"));
    a.F_fb.push_back(v3("F_feedback_hand_fx", "F_feedback_hand_fy", "F_feedback_hand_fz"));
    a.tracking.push_back(cells[col.at("state")] == "tracking");
  }
  int sides = 0;
  for (const char* side : {"left", "right"}) {
    const auto op_it = arms.find(std::string("sample.operator_") + side);
    const auto av_it = arms.find(std::string("sample.avatar_") + side);
    if (op_it == arms.end() || av_it == arms.end()) continue;
    const ArmRows& op = op_it->second;
    const ArmRows& av = av_it->second;
    // The avatar's longest run of consecutive cycles in tracking that the operator's rows cover.
    long long best_first = 0, best_n = 0, first = 0, n = 0, prev = -2;
    for (const auto& [cycle, i] : av.by_cycle) {
      const bool ok = av.tracking[i] && op.by_cycle.count(cycle) != 0;
      if (ok && cycle == prev + 1 && n > 0) {
        ++n;
      } else if (ok) {
        first = cycle;
        n = 1;
      } else {
        n = 0;
      }
      prev = cycle;
      if (n > best_n) {
        best_n = n;
        best_first = first;
      }
    }
    ++sides;
    std::printf("%s: %zu avatar cycles, longest tracking run: %lld cycles from cycle %lld\n", side, av.p.size(), best_n,
                best_first);
    if (best_n < 2) continue;
    const std::size_t a0 = av.by_cycle.at(best_first);
    const double dt_s = (av.stamp_ns[a0 + static_cast<std::size_t>(best_n) - 1] - av.stamp_ns[a0]) * 1e-9 /
                        static_cast<double>(best_n - 1);
    std::vector<ev::Vec3> command, hand;
    for (long long c = best_first; c < best_first + best_n; ++c) {
      command.push_back(op.p[op.by_cycle.at(c)]);
      hand.push_back(av.p[av.by_cycle.at(c)]);
    }
    try {
      const ev::ShiftCurve s = ev::temporal_shift_latency(command, hand, dt_s, max_shift_s);
      std::printf(
          "  temporal-shift latency: %.1f ms (mean error %.2f mm there, %.2f mm unshifted; shifts 0..%.0f ms, "
          "%zu samples, period %.3f ms)\n",
          s.latency_s * 1e3, s.min_error_m * 1e3, s.unshifted_error_m * 1e3, max_shift_s * 1e3, s.samples, dt_s * 1e3);
      std::vector<ev::Vec3> fb;
      for (long long c = best_first; c < best_first + best_n; ++c) fb.push_back(op.F_fb[op.by_cycle.at(c)]);
      print_band("avatar wrist force (F_hand)", av.F, a0, static_cast<std::size_t>(best_n), dt_s);
      print_band("force fed back to the operator (F_feedback_hand)", fb, 0, fb.size(), dt_s);
    } catch (const std::invalid_argument& e) {
      std::printf("  (no metrics: %s)\n", e.what());
    }
  }
  if (sides == 0) {
    throw CtlError(kExitUsage, "metrics: " + file +
                                   ": no side with both arms recorded (expected rows of sample.operator_<side> and "
                                   "sample.avatar_<side>)");
  }
  return kExitOk;
}

}  // namespace telemandctl
