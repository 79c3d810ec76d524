// The corpus of malformed and invalid configurations (tests/data/config_bad/NAME.yaml, each with
// NAME.expect: a fragment the error message must contain) plus two generated inputs (over the
// size cap, nesting far beyond yaml-cpp's own guard). Each is rejected at start - by load_config
// and the model checks, and by `telemand --check-config` with exit code 2 - with its expected
// message, which always begins "<file>:<line>:<col>: <key>: ". The same files on reload, while a
// lockstep daemon keeps running: tests/daemon/test_reload_corpus.cpp.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "telemand/daemon/config.hpp"
#include "telemand/daemon/runtime.hpp"

using namespace telemand::daemon;
namespace fs = std::filesystem;

namespace {

const std::string kCorpus = std::string(TELEMAND_SOURCE_DIR) + "/tests/data/config_bad";

struct Case {
  std::string name, path, expect;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<Case> corpus() {
  std::vector<Case> out;
  for (const auto& e : fs::directory_iterator(kCorpus)) {
    if (e.path().extension() != ".yaml") continue;
    Case c;
    c.name = e.path().stem().string();
    c.path = e.path().string();
    std::string expect = slurp(fs::path(c.path).replace_extension(".expect").string());
    while (!expect.empty() && (expect.back() == '\n' || expect.back() == '\r')) expect.pop_back();
    c.expect = expect;
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(), [](const Case& a, const Case& b) { return a.name < b.name; });
  return out;
}

// The start path: the file, then the models, the scenario and the plugin (as --check-config).
std::string start_error(const std::string& path) {
  try {
    const DaemonConfig cfg = load_config(path);
    check_config(cfg);
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("NOT A ConfigError: ") + e.what();
  }
  return "";
}

// "<file>:<line>:<col>: <key>: " at the start of the message.
bool names_position_and_key(const std::string& msg, const std::string& file) {
  if (msg.rfind(file + ":", 0) != 0) return false;
  static const std::regex re(R"(^:\d+:\d+: (\(top level\)|\S+): \S)");
  return std::regex_search(msg.substr(file.size()), re);
}

struct ProcessResult {
  int code = -1;
  std::string output;
};

ProcessResult run_check_config(const std::string& path) {
  const std::string cmd = std::string(TELEMAND_EXE) + " --check-config --config '" + path + "' 2>&1";
  ProcessResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string temp_dir() {
  const std::string d = "/tmp/telemand_test_corpus_" + std::to_string(getpid());
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(ConfigCorpus, HasAtLeastFortyCasesEachWithAnExpectation) {
  const auto cases = corpus();
  EXPECT_GE(cases.size(), 40u);
  for (const auto& c : cases) EXPECT_FALSE(c.expect.empty()) << c.name << ": empty .expect";
}

TEST(ConfigCorpus, EveryCaseRejectedAtStartWithItsMessage) {
  for (const auto& c : corpus()) {
    const std::string e = start_error(c.path);
    EXPECT_NE(e, "") << c.name << ": accepted";
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << "\n expected: " << c.expect << "\n got:      " << e;
    EXPECT_TRUE(names_position_and_key(e, c.path)) << c.name << ": no file:line:col: key: in\n " << e;
  }
}

TEST(ConfigCorpus, CheckConfigExitsTwoWithTheMessage) {
  for (const auto& c : corpus()) {
    const ProcessResult r = run_check_config(c.path);
    EXPECT_EQ(r.code, 2) << c.name << "\n" << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.name << "\n expected: " << c.expect << "\n got: " << r.output;
  }
}

TEST(ConfigCorpus, InputOverTheCapRefusedBeforeParsing) {
  // 2 MiB of unclosed flow lists: parsing it would hit yaml-cpp's recursion; the cap comes first.
  const std::string path = temp_dir() + "/huge.yaml";
  std::ofstream(path) << "backend:\n  options:\n    x: " << std::string(2 << 20, '[');
  const std::string e = start_error(path);
  EXPECT_NE(e.find(path + ":1:1: (file): expected at most 1048576 bytes, found more"), std::string::npos) << e;
  EXPECT_NE(e.find("refusing to parse it"), std::string::npos) << e;
  const ProcessResult r = run_check_config(path);
  EXPECT_EQ(r.code, 2) << r.output;
  fs::remove(path);
}

TEST(ConfigCorpus, NestingFarBeyondTheCapStopsAtTheCap) {
  // 500 000 levels (1 MB, inside the size cap): the pre-pass stops at level 33, before yaml-cpp
  // builds a node or recurses deeper.
  const std::string path = temp_dir() + "/deep.yaml";
  std::ofstream(path) << "x: " << std::string(500000, '[') << std::string(500000, ']') << "\n";
  const std::string e = start_error(path);
  EXPECT_NE(e.find(path + ":1:"), std::string::npos) << e;
  EXPECT_NE(e.find("expected at most 32 levels of nested maps and lists, found deeper nesting"), std::string::npos) << e;
  fs::remove(path);
}

TEST(ConfigCorpus, ShippedFileChecksOk) {
  const std::string shipped = std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml";
  const ProcessResult r = run_check_config(shipped);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("ok: " + shipped), std::string::npos) << r.output;
}
