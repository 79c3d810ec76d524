// The telemand executable as a user runs it: exit codes for bad arguments and configurations,
// --check-config, a second instance refused while the first lives, and SIGTERM/SIGINT during
// motion bringing every arm to its safe hold before a clean exit (report: state "holding").
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace {

const std::string kExe = TELEMAND_EXE;
const std::string kConfig = std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml";

struct Result {
  int code;
  std::string output;
};

Result run(const std::string& args) {
  const std::string cmd = kExe + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), p)) out += buf;
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stderr);
    (void)f;
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(kExe.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(kExe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST(DaemonProcess, BadArgumentsExitWith2) {
  EXPECT_EQ(run("").code, 2);
  EXPECT_EQ(run("--config " + kConfig + " --clock sometimes").code, 2);
  EXPECT_EQ(run("--config " + kConfig + " --duration -1").code, 2);
  EXPECT_EQ(run("--config " + kConfig + " --frobnicate").code, 2);
  const Result missing = run("--config /nonexistent/telemand.yaml");
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.output.find("/nonexistent/telemand.yaml: cannot open"), std::string::npos) << missing.output;
}

TEST(DaemonProcess, CheckConfig) {
  const Result ok = run("--config " + kConfig + " --check-config");
  EXPECT_EQ(ok.code, 0) << ok.output;
  // A copy of the shipped file with one unknown key, beside links to its urdf/ and scenarios/.
  const std::string dir = "/tmp/telemand_test_proc_" + std::to_string(getpid());
  mkdir(dir.c_str(), 0755);
  (void)!symlink((std::string(TELEMAND_SOURCE_DIR) + "/config/urdf").c_str(), (dir + "/urdf").c_str());
  (void)!symlink((std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios").c_str(), (dir + "/scenarios").c_str());
  const std::string bad = dir + "/bad.yaml";
  std::ofstream(bad) << slurp(kConfig) << "\nbogus_key: 1\n";
  const Result r = run("--config " + bad + " --check-config");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("bogus_key: unknown key"), std::string::npos) << r.output;
  // The short form the issue names: `telemand --check-config FILE`.
  const Result ok_short = run("--check-config " + kConfig);
  EXPECT_EQ(ok_short.code, 0) << ok_short.output;
  EXPECT_NE(ok_short.output.find("telemand: ok: " + kConfig + " is valid"), std::string::npos) << ok_short.output;
  const Result bad_short = run("--check-config " + bad);
  EXPECT_EQ(bad_short.code, 2) << bad_short.output;
  EXPECT_NE(bad_short.output.find(bad + ":"), std::string::npos) << bad_short.output;
  EXPECT_NE(bad_short.output.find(": bogus_key: unknown key"), std::string::npos) << bad_short.output;
  std::remove(bad.c_str());
  std::remove((dir + "/urdf").c_str());
  std::remove((dir + "/scenarios").c_str());
  rmdir(dir.c_str());
}

TEST(DaemonProcess, SecondInstanceRefusedAndSigtermHoldsThenExits) {
  const std::string instance = "test_proc_" + std::to_string(getpid());
  const std::string report = "/tmp/" + instance + ".json";
  const std::string log = "/tmp/" + instance + ".log";
  const pid_t pid = spawn({"--config", kConfig, "--instance", instance, "--report", report}, log);
  // Wait until it runs (the status line appears in its log).
  for (int i = 0; i < 100 && slurp(log).find("attach the inspector") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_NE(slurp(log).find("attach the inspector"), std::string::npos) << slurp(log);
  const Result second = run("--config " + kConfig + " --instance " + instance + " --duration 1");
  EXPECT_EQ(second.code, 2);
  EXPECT_NE(second.output.find("is already running (pid " + std::to_string(pid) + ")"), std::string::npos)
      << second.output;

  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the virtual operator is moving
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(wait_exit(pid), 0) << slurp(log);
  const std::string r = slurp(report);
  EXPECT_NE(r.find("\"stop_reason\": \"signal\""), std::string::npos) << r;
  for (const char* arm : {"operator_left", "operator_right", "avatar_left", "avatar_right"}) {
    EXPECT_NE(r.find(std::string("\"") + arm + "\": {\"state\": \"holding\""), std::string::npos) << arm << "\n" << r;
  }
  // The segment is gone after a clean exit.
  EXPECT_NE(access(("/dev/shm/telemand." + instance).c_str(), F_OK), 0);
  std::remove(report.c_str());
  std::remove(log.c_str());
}
