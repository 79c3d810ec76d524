// udp_impair's command line (tools/udp_impair/udp_impair.cpp; docs/link.md "Testing"). The
// impairment options are the link model's parameters (rt/link_model.hpp, rt::LinkParams) under
// the names of the daemon's `emulation.<direction>` keys: the key path with '.' and '_' as '-'
// (delay_ms -> --delay-ms, burst.mean_ms -> --burst-mean-ms, outliers.max_ms -> --outliers-max-ms),
// plus --record-interval-ms (the datagram spacing the burst chain assumes; the daemon uses its
// arm period) and --seed (`emulation.seed`).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemand/rt/link_model.hpp"

namespace telemand::udp_impair {

struct FlowSpec {
  bool relay = false;  // --relay (two ways) or --map (one way)
  std::string listen, dest;
};

struct Options {
  std::vector<FlowSpec> flows;
  rt::LinkParams params;  // the same for every flow, each flow with its own generator
  std::uint64_t seed = 1;
  double cut_at_s = -1, cut_for_s = 0;
  int rt_priority = 0;
  bool quiet = false;
};

/// A bad command line: what() names the option, what was expected and what was found.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// args: the arguments after the program name. Throws UsageError.
Options parse_options(const std::vector<std::string>& args);

/// The option of an `emulation.<direction>` key: "--" and the key path with '.' and '_' as '-'
/// ("burst.mean_ms" -> "--burst-mean-ms").
std::string option_name(const std::string& key);

/// The usage text (options and their meaning).
const char* usage_text() noexcept;

}  // namespace telemand::udp_impair
