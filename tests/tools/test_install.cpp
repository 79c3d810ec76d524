// `cmake --install` into a temporary prefix, then the installed programs used from there, as an
// administrator would: the file layout (docs/service.md "Install"), the systemd unit with the
// prefix's paths (and accepted by systemd-analyze when it is present), the installed telemand
// validating the installed configuration while loading the plugin from the prefix (LD_DEBUG
// shows which file the dynamic loader opened), a short lockstep run, and the installed
// telemandctl. The committed config/telemand.service is the template rendered for /usr/local.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#ifndef TELEMAND_CMAKE_COMMAND
#error "TELEMAND_CMAKE_COMMAND must name cmake (tests/tools/CMakeLists.txt)"
#endif

namespace {

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

bool executable(const std::string& path) {
  return ::access(path.c_str(), X_OK) == 0;
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

struct Outcome {
  int code = -1;
  std::string output;
};

/// Runs a shell command from `/` (so nothing relies on the build tree as working directory).
Outcome run(const std::string& command) {
  const std::string cmd = "cd / && " + command + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  Outcome r;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) r.output += buf;
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// @VAR@ substitution, as configure_file(@ONLY) does.
std::string render(std::string text, const std::string& bindir, const std::string& datadir, const std::string& docdir) {
  auto replace = [&text](const std::string& key, const std::string& value) {
    for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + value.size())) {
      text.replace(at, key.size(), value);
    }
  };
  replace("@TELEMAND_UNIT_BINDIR@", bindir);
  replace("@TELEMAND_UNIT_DATADIR@", datadir);
  replace("@TELEMAND_UNIT_DOCDIR@", docdir);
  return text;
}

class Install : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    char tmpl[] = "/tmp/telemand_install_XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    prefix_ = tmpl;
    install_ = run(std::string(TELEMAND_CMAKE_COMMAND) + " --install '" + TELEMAND_BINARY_DIR + "' --prefix '" +
                   prefix_ + "' --component telemand");
  }
  static void TearDownTestSuite() { (void)std::system(("rm -rf '" + prefix_ + "'").c_str()); }
  void SetUp() override { ASSERT_EQ(install_.code, 0) << install_.output; }

  static std::string prefix_;
  static Outcome install_;
};
std::string Install::prefix_;
Outcome Install::install_;

}  // namespace

TEST_F(Install, PutsEveryFileInItsUsualPlace) {
  EXPECT_TRUE(executable(prefix_ + "/bin/telemand"));
  EXPECT_TRUE(executable(prefix_ + "/bin/telemandctl"));
  EXPECT_TRUE(exists(prefix_ + "/lib/telemand/plugins/libtelemand_sim_ode.so"));
  EXPECT_TRUE(exists(prefix_ + "/share/telemand/telemand.yaml"));
  for (const char* f :
       {"urdf/avatar.urdf", "urdf/operator_station.urdf", "scenarios/demo.yaml", "scenarios/reach_press.yaml"}) {
    EXPECT_TRUE(exists(prefix_ + "/share/telemand/" + f)) << f;
  }
  EXPECT_TRUE(exists(prefix_ + "/share/doc/telemand/service.md"));
  EXPECT_TRUE(exists(prefix_ + "/share/doc/telemand/telemandctl.md"));
  EXPECT_TRUE(exists(prefix_ + "/lib/systemd/system/telemand.service"));
  // The installed configuration is the shipped one.
  EXPECT_EQ(slurp(prefix_ + "/share/telemand/telemand.yaml"),
            slurp(std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml"));
}

TEST_F(Install, UnitNamesThePrefixAndIsAcceptedBySystemd) {
  const std::string unit = slurp(prefix_ + "/lib/systemd/system/telemand.service");
  EXPECT_FALSE(contains(unit, "@")) << "unsubstituted variable\n" << unit;
  for (const std::string& line : std::vector<std::string>{
           "Type=notify", "NotifyAccess=main", "WatchdogSec=2s", "Restart=on-failure", "LimitRTPRIO=99",
           "LimitMEMLOCK=infinity", "ExecReload=/bin/kill -HUP $MAINPID",
           "ExecStart=" + prefix_ + "/bin/telemand --config ${TELEMAND_CONFIG} $TELEMAND_ARGS",
           "Environment=TELEMAND_CONFIG=" + prefix_ + "/share/telemand/telemand.yaml",
           "Documentation=file://" + prefix_ + "/share/doc/telemand/service.md man:systemd.service(5)"}) {
    EXPECT_TRUE(contains(unit, "\n" + line + "\n")) << line << "\n" << unit;
  }
  if (run("command -v systemd-analyze").code != 0) GTEST_SKIP() << "systemd-analyze not installed";
  const Outcome verify = run("systemd-analyze verify '" + prefix_ + "/lib/systemd/system/telemand.service'");
  EXPECT_EQ(verify.code, 0) << verify.output;
  EXPECT_FALSE(contains(verify.output, "Unknown")) << verify.output;
  EXPECT_FALSE(contains(verify.output, "ignoring")) << verify.output;
}

TEST_F(Install, InstalledDaemonChecksAndRunsTheInstalledConfigWithTheInstalledPlugin) {
  const std::string exe = prefix_ + "/bin/telemand";
  const std::string config = prefix_ + "/share/telemand/telemand.yaml";
  // The dynamic loader's trace shows which plugin file the installed daemon opened.
  const Outcome check =
      run("env -u TELEMAND_PLUGIN_PATH LD_DEBUG=files '" + exe + "' --config '" + config + "' --check-config");
  EXPECT_EQ(check.code, 0) << check.output;
  EXPECT_TRUE(contains(check.output, "file=" + prefix_ + "/lib/telemand/plugins/libtelemand_sim_ode.so"))
      << check.output;
  EXPECT_FALSE(contains(check.output, "file=" + std::string(TELEMAND_PLUGIN_DIR) + "/libtelemand_sim_ode.so"))
      << check.output;

  const std::string instance = "test_install_" + std::to_string(::getpid());
  const std::string report = prefix_ + "/report.json";
  const Outcome lockstep = run("env -u TELEMAND_PLUGIN_PATH '" + exe + "' --config '" + config + "' --instance " +
                               instance + " --clock lockstep --duration 0.5 --report '" + report + "'");
  EXPECT_EQ(lockstep.code, 0) << lockstep.output;
  EXPECT_TRUE(contains(lockstep.output, "telemand: stopped after 0.800 s (exit code 0)")) << lockstep.output;
  const std::string r = slurp(report);
  EXPECT_TRUE(contains(r, "\"config\": \"" + config + "\"")) << r;
  EXPECT_TRUE(contains(r, "\"backend\": \"sim_ode\"")) << r;
  EXPECT_TRUE(contains(r, "\"clock\": \"lockstep\"")) << r;

  const Outcome ctl = run("'" + prefix_ + "/bin/telemandctl' --instance " + instance + " status");
  EXPECT_EQ(ctl.code, 3) << ctl.output;  // the run is over: no daemon
  EXPECT_TRUE(contains(ctl.output, "no telemand instance '" + instance + "' is running")) << ctl.output;
}

TEST(UnitTemplate, CommittedUnitIsTheTemplateRenderedForUsrLocal) {
  const std::string dir = std::string(TELEMAND_SOURCE_DIR) + "/config/";
  const std::string tmpl = slurp(dir + "telemand.service.in");
  ASSERT_FALSE(tmpl.empty());
  EXPECT_EQ(slurp(dir + "telemand.service"),
            render(tmpl, "/usr/local/bin", "/usr/local/share/telemand", "/usr/local/share/doc/telemand"))
      << "regenerate config/telemand.service from config/telemand.service.in (docs/service.md)";
}
