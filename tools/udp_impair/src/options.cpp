// udp_impair's command line (options.hpp).
#include "telemand/udp_impair/options.hpp"

#include <cstdlib>
#include <sstream>

namespace telemand::udp_impair {

std::string option_name(const std::string& key) {
  std::string o = "--" + key;
  for (char& c : o) {
    if (c == '.' || c == '_') c = '-';
  }
  return o;
}

namespace {

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

const char* usage_text() noexcept {
  return "usage: udp_impair {--map|--relay} LISTEN_IP:PORT=DEST_IP:PORT [...]\n"
         "         [--delay-ms D] [--jitter-ms J] [--loss P] [--reorder P] [--reorder-ms R] [--duplicate P]\n"
         "         [--burst-mean-ms M --burst-fraction F] [--burst-loss P] [--record-interval-ms T]\n"
         "         [--outliers-probability P] [--outliers-min-ms A] [--outliers-max-ms B]\n"
         "         [--seed N] [--cut-at S --cut-for S] [--rt-priority N] [--quiet]\n";
}

Options parse_options(const std::vector<std::string>& args) {
  Options o;
  rt::LinkParams& p = o.params;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto next = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + ": missing value");
      return args[++i];
    };
    auto num = [&]() {
      const std::string& v = next();
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(d >= 0)) {
        throw UsageError(a + ": expected a non-negative number, found \"" + v + "\"");
      }
      return d;
    };
    if (a == "--map" || a == "--relay") {
      const std::string& v = next();
      const auto eq = v.find('=');
      if (eq == std::string::npos) throw UsageError(a + ": expected LISTEN_IP:PORT=DEST_IP:PORT, found \"" + v + "\"");
      o.flows.push_back(FlowSpec{a == "--relay", v.substr(0, eq), v.substr(eq + 1)});
    } else if (a == "--delay-ms") {
      p.delay_ms = num();
    } else if (a == "--jitter-ms") {
      p.jitter_ms = num();
    } else if (a == "--loss") {
      p.loss = num();
    } else if (a == "--reorder") {
      p.reorder = num();
    } else if (a == "--reorder-ms") {
      p.reorder_ms = num();
    } else if (a == "--duplicate") {
      p.duplicate = num();
    } else if (a == "--burst-mean-ms") {
      p.burst_mean_ms = num();
    } else if (a == "--burst-fraction") {
      p.burst_fraction = num();
    } else if (a == "--burst-loss") {
      p.burst_loss = num();
    } else if (a == "--record-interval-ms") {
      p.record_interval_ms = num();
    } else if (a == "--outliers-probability") {
      p.outlier_probability = num();
    } else if (a == "--outliers-min-ms") {
      p.outlier_min_ms = num();
    } else if (a == "--outliers-max-ms") {
      p.outlier_max_ms = num();
    } else if (a == "--seed") {
      o.seed = static_cast<std::uint64_t>(num());
    } else if (a == "--cut-at") {
      o.cut_at_s = num();
    } else if (a == "--cut-for") {
      o.cut_for_s = num();
    } else if (a == "--rt-priority") {
      const double v = num();
      if (v < 1 || v > 99) throw UsageError("--rt-priority: expected 1..99, found " + args[i]);
      o.rt_priority = static_cast<int>(v);
    } else if (a == "--quiet") {
      o.quiet = true;
    } else {
      throw UsageError("unknown argument \"" + a + "\"");
    }
  }
  if (o.flows.empty()) throw UsageError("no --map or --relay given");
  const rt::LinkParams::Problem bad = p.check();
  if (bad.key != nullptr) {
    throw UsageError(option_name(bad.key) + ": expected " + bad.expected + ", found " + number_text(bad.found));
  }
  if ((p.burst_mean_ms > 0) != (p.burst_fraction > 0)) {
    throw UsageError("--burst-mean-ms and --burst-fraction: expected both above 0 (bursts on) or both 0 (off)");
  }
  return o;
}

}  // namespace telemand::udp_impair
