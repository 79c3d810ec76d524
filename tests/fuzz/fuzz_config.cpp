// libFuzzer target: any byte string as configuration file. The loader must either accept it
// (then the arm models load and the per-joint checks run too) or throw ConfigError whose message
// names the position, the key and what was wrong: "<file>:<line>:<col>: <key>: expected ...",
// "...: unknown key..." (keys come from the input, so they may hold any character). Any other exception, crash,
// sanitizer report, leak or hang is a finding. Built and run by tests/fuzz/CMakeLists.txt.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <regex>
#include <string>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/yaml_reader.hpp"

namespace {

const std::string kFile = TELEMAND_FUZZ_FILE;

bool well_formed(const std::string& msg) {
  static const std::regex re("^" + std::regex_replace(kFile, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)") +
                             R"(:\d+:\d+: .+: (expected |unknown key|YAML error))");
  return std::regex_search(msg, re);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace telemand::daemon;
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const DaemonConfig cfg = load_config_text(text, kFile);
    for (std::uint32_t i = 0; i < telemand::shm::kNumArms; ++i) {
      if (!arm_selected(cfg, i)) continue;
      const auto model = load_arm_model(cfg, cfg.arms[i]);
      check_arm_against_model(cfg, cfg.arms[i], *model);
    }
  } catch (const ConfigError& e) {
    // One line of valid UTF-8 (ConfigError guarantees it) in the documented shape.
    if (telemand::daemon::one_line(e.what()) != e.what() || !well_formed(e.what())) {
      std::fprintf(stderr, "ConfigError without file:line:col: key: \"%s\"\n", e.what());
      std::abort();
    }
  }
  return 0;
}
