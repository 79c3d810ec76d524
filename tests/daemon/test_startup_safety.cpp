// Starting the telemand executable where the machine works against it: an instance name another
// user squats in /dev/shm (docs/shm.md "Ownership"), a memory lock the limits refuse
// (realtime.lock_memory, docs/config.md), and a split role without DDS Security (link.allow_insecure,
// docs/link.md "Security"). Giving objects to another user and dropping CAP_IPC_LOCK need root;
// those tests skip otherwise.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <linux/capability.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "telemand/shm/events.hpp"
#include "telemand/shm/segment.hpp"

namespace {

namespace fs = std::filesystem;
using namespace telemand;

const std::string kExe = TELEMAND_EXE;
const std::string kConfig = std::string(TELEMAND_SOURCE_DIR) + "/config/telemand.yaml";

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Result {
  int code;
  std::string output;
};

Result run(const std::string& args) {
  FILE* p = popen((kExe + " " + args + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), p)) out += buf;
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// Runs telemand with stderr in `log`; `limit_memory_lock`: without CAP_IPC_LOCK (dropped from the
// bounding set, so not regained by exec) and with RLIMIT_MEMLOCK 0, as an unprivileged service
// without LimitMEMLOCK runs.
pid_t spawn(const std::vector<std::string>& args, const std::string& log, bool limit_memory_lock) {
  std::vector<std::string> argv_s = {kExe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) _exit(126);
    dup2(fd, 2);
    if (limit_memory_lock) {
      const rlimit none{0, 0};
      if (prctl(PR_CAPBSET_DROP, CAP_IPC_LOCK, 0, 0, 0) != 0 || setrlimit(RLIMIT_MEMLOCK, &none) != 0) _exit(125);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A copy of the shipped configuration with `edit` applied, beside links to its urdf/ and scenarios/.
class ConfigCopy {
 public:
  ConfigCopy(const std::string& tag, const std::string& from, const std::string& to, const std::string& extra = "") {
    dir_ = "/tmp/telemand_test_startup_" + std::to_string(getpid()) + "_" + tag;
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/urdf", dir_ + "/urdf");
    fs::create_directory_symlink(std::string(TELEMAND_SOURCE_DIR) + "/config/scenarios", dir_ + "/scenarios");
    std::string text = slurp(kConfig);
    if (!from.empty()) {
      const auto at = text.find(from);
      EXPECT_NE(at, std::string::npos) << from;
      if (at != std::string::npos) text.replace(at, from.size(), to);
    }
    std::ofstream(path()) << text << extra;
  }
  ~ConfigCopy() { fs::remove_all(dir_); }
  std::string path() const { return dir_ + "/telemand.yaml"; }
  std::string dir() const { return dir_; }

 private:
  std::string dir_;
};

// True once the child has exited (not reaped: wait_exit still gets its status).
bool exited(pid_t pid) {
  siginfo_t info{};
  return waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid;
}

// The daemon's events from the oldest, read while it runs (and what its mapping still holds
// after it exited), until `code` shows up. Returns the text of that event, or nullopt.
std::optional<std::string> wait_for_event(const std::string& instance, pid_t pid, std::uint32_t code) {
  std::optional<shm::Segment> seg;
  std::optional<shm::RingReader<shm::Event>> events;
  for (int i = 0; i < 1200; ++i) {  // up to 60 s (a loaded machine starts slowly)
    const bool gone = exited(pid);
    if (!seg) {
      try {
        seg.emplace(shm::Segment::attach(instance));
        events.emplace(seg->ring(shm::kEventsRing, shm::record_fingerprint<shm::Event>()), true);
      } catch (const shm::ShmError&) {
        seg.reset();
      }
    }
    if (events) {
      shm::Event e{};
      while (events->try_read(e) == shm::RingReader<shm::Event>::Result::kOk) {
        if (e.code == code) return std::string(e.text);
      }
    }
    if (gone) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return std::nullopt;
}

std::string unique_instance(const char* tag) { return std::string("tstart_") + tag + "_" + std::to_string(getpid()); }

}  // namespace

// A squatter (another user, here nobody) pre-creates the instance's object with a header naming
// pid 1 and holds a lock on it: a daemon that believed the header would say "already running
// (pid 1)".
TEST(StartupSafety, SquattedInstanceIsRefusedNamingTheObjectsOwner) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to give an object to another user";
  const std::string instance = unique_instance("squat");
  const std::string object = "/telemand." + instance;
  const int fd = shm_open(object.c_str(), O_RDWR | O_CREAT | O_EXCL, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(ftruncate(fd, 4096), 0);
  unsigned char header[64] = {};
  std::memcpy(header, "TELEMAND", 8);
  const std::int32_t init_pid = 1;
  std::memcpy(header + 32, &init_pid, 4);  // SegmentHeader.owner_pid (docs/shm.md)
  ASSERT_EQ(pwrite(fd, header, sizeof header, 0), static_cast<ssize_t>(sizeof header));
  ASSERT_EQ(fchown(fd, 65534, 65534), 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);

  const Result r = run("--config " + kConfig + " --instance " + instance + " --clock lockstep --duration 0.1");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_EQ(r.output.find("already running"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("/dev/shm/telemand." + instance + " belongs to user "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("uid 65534), not to this daemon's user root (uid 0)"), std::string::npos) << r.output;
  struct stat st {};
  ASSERT_EQ(fstat(fd, &st), 0);
  EXPECT_EQ(st.st_uid, 65534u);  // the object is left as it was
  close(fd);
  shm_unlink(object.c_str());
}

// RLIMIT_MEMLOCK 0 without CAP_IPC_LOCK: mlockall fails. The daemon runs (realtime clock, the lock
// is taken before the arm threads start) and says so in its log and with event memory_lock (16).
TEST(StartupSafety, RefusedMemoryLockIsAWarningAndAnEvent) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to drop CAP_IPC_LOCK from the bounding set";
  const std::string instance = unique_instance("memlock");
  const std::string log = "/tmp/" + instance + ".log";
  const pid_t pid = spawn({"--config", kConfig, "--instance", instance, "--duration", "4"}, log, true);
  const auto text = wait_for_event(instance, pid, shm::kEventMemoryLock);
  const int code = wait_exit(pid);
  const std::string out = slurp(log);
  ASSERT_NE(code, 125) << "could not drop CAP_IPC_LOCK / set RLIMIT_MEMLOCK";
  EXPECT_EQ(code, 0) << out;
  ASSERT_TRUE(text.has_value()) << "no memory_lock event\n" << out;
  EXPECT_EQ(text->rfind("mlockall refused (", 0), 0u) << *text;
  EXPECT_NE(out.find("warning: mlockall(MCL_CURRENT|MCL_FUTURE) failed ("), std::string::npos) << out;
  EXPECT_NE(out.find("Raise RLIMIT_MEMLOCK (LimitMEMLOCK=infinity in systemd) or grant CAP_IPC_LOCK."),
            std::string::npos)
      << out;
  EXPECT_STREQ(shm::event_code_name(shm::kEventMemoryLock), "memory_lock");
  std::remove(log.c_str());
}

TEST(StartupSafety, RefusedMemoryLockIsFatalWithRequireRt) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to drop CAP_IPC_LOCK from the bounding set";
  const ConfigCopy config("require_rt", "require_rt: false", "require_rt: true");
  const std::string instance = unique_instance("memlock_rt");
  const std::string log = "/tmp/" + instance + ".log";
  const pid_t pid = spawn({"--config", config.path(), "--instance", instance, "--duration", "2"}, log, true);
  const int code = wait_exit(pid);
  const std::string out = slurp(log);
  ASSERT_NE(code, 125) << "could not drop CAP_IPC_LOCK / set RLIMIT_MEMLOCK";
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("cannot start: realtime.require_rt is set: mlockall(MCL_CURRENT|MCL_FUTURE) failed ("),
            std::string::npos)
      << out;
  EXPECT_EQ(out.find("attach the inspector"), std::string::npos) << "a refused start must not look like a start\n"
                                                                   << out;
  std::remove(log.c_str());
}

// `telemand --role avatar` with the shipped configuration (no link section): refused before
// anything starts, naming the keys to set; --check-config says the same.
TEST(StartupSafety, SplitRoleWithoutSecurityIsRefused) {
  for (const char* role : {"avatar", "operator"}) {
    const std::string instance = unique_instance(role);
    const Result r = run("--config " + kConfig + " --role " + role + " --instance " + instance + " --duration 1");
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("telemand: configuration error: " + kConfig + ":"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(": link.security.enabled: role '" + std::string(role) +
                            "' (--role) links to its peer over DDS domain 0: expected link.security.enabled: true"),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("or link.allow_insecure: true"), std::string::npos) << r.output;
    EXPECT_NE(access(("/dev/shm/telemand." + instance).c_str(), F_OK), 0) << "nothing was started";
    const Result check = run("--check-config " + kConfig + " --role " + role);
    EXPECT_EQ(check.code, 2) << check.output;
    EXPECT_NE(check.output.find("link.allow_insecure: true"), std::string::npos) << check.output;
  }
  // The default role needs no link: the shipped file is valid as it is (make run).
  const Result both = run("--check-config " + kConfig);
  EXPECT_EQ(both.code, 0) << both.output;
}

// Explicitly allowed: the avatar runs, and says what it means in the log and the events ring
// (telemandctl's INSECURE line: tests/link/test_link_daemon.cpp, LinkCtl).
TEST(StartupSafety, AllowedInsecureSplitRoleWarnsInTheLogAndAnEvent) {
  const int domain = 100 + static_cast<int>(getpid() % 100);  // away from other tests' traffic
  const ConfigCopy config("insecure", "", "",
                          "\nlink:\n  allow_insecure: true\n  domain_id: " + std::to_string(domain) + "\n");
  const std::string instance = unique_instance("insecure");
  const std::string log = "/tmp/" + instance + ".log";
  const pid_t pid =
      spawn({"--config", config.path(), "--role", "avatar", "--instance", instance, "--duration", "2"}, log, false);
  const auto text = wait_for_event(instance, pid, shm::kEventLinkInsecure);
  const int code = wait_exit(pid);
  const std::string out = slurp(log);
  EXPECT_EQ(code, 0) << out;
  ASSERT_TRUE(text.has_value()) << "no link_insecure event\n" << out;
  EXPECT_EQ(*text, "link WITHOUT DDS Security (link.allow_insecure): domain " + std::to_string(domain) +
                       " is open to anyone");
  EXPECT_NE(out.find("warning: role 'avatar' (--role): the link runs WITHOUT DDS Security (link.allow_insecure: "
                     "true): no authentication, no encryption; anyone reaching DDS domain " +
                     std::to_string(domain) + " can command this daemon's arms"),
            std::string::npos)
      << out;
  std::remove(log.c_str());
}
