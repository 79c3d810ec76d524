// Helpers for the systemd service tests: a fake notify socket (what systemd listens on for a
// Type=notify service), a spawned telemand with its environment, and a temporary configuration
// directory beside the shipped URDFs and scenarios.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace svctest {

inline std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

using Clock = std::chrono::steady_clock;

/// A temporary directory, removed (with its files and symlinks, not their targets) at the end.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    std::string tmpl = "/tmp/telemand_" + tag + "_XXXXXX";
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

/// One datagram received on the notify socket.
struct Notification {
  Clock::time_point at;
  std::string text;
  bool has(const std::string& assignment) const {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (line == assignment) return true;
    }
    return false;
  }
  std::optional<std::string> value(const std::string& key) const {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind(key + "=", 0) == 0) return line.substr(key.size() + 1);
    }
    return std::nullopt;
  }
};

/// AF_UNIX datagram socket bound in a temporary directory: the $NOTIFY_SOCKET of a fake systemd.
class NotifySocket {
 public:
  explicit NotifySocket(const TempDir& dir) : path_(dir.file("notify.sock")) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) throw std::runtime_error("socket failed");
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path_.size() >= sizeof addr.sun_path) throw std::runtime_error("socket path too long");
    std::memcpy(addr.sun_path, path_.c_str(), path_.size() + 1);
    if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      throw std::runtime_error("bind " + path_ + ": " + std::strerror(errno));
    }
  }
  ~NotifySocket() { ::close(fd_); }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;
  const std::string& path() const { return path_; }

  /// Receives everything that arrives within timeout_s (returns early when `until` matches).
  template <class Pred>
  std::optional<Notification> wait_for(double timeout_s, Pred until) {
    const auto end =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    for (;;) {
      const auto now = Clock::now();
      if (now >= end) return std::nullopt;
      const int ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count()) + 1;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, ms) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) continue;
      Notification note{Clock::now(), std::string(buf, static_cast<std::size_t>(n))};
      all_.push_back(note);
      if (until(note)) return note;
    }
  }
  /// Everything already queued, without waiting (a local datagram is queued when sendmsg returns).
  std::vector<Notification> drain() {
    std::vector<Notification> got;
    char buf[4096];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
      if (n <= 0) break;
      got.push_back({Clock::now(), std::string(buf, static_cast<std::size_t>(n))});
      all_.push_back(got.back());
    }
    return got;
  }
  /// Collects for `seconds`.
  void collect(double seconds) {
    (void)wait_for(seconds, [](const Notification&) { return false; });
  }
  const std::vector<Notification>& all() const { return all_; }
  std::size_t count(const std::string& assignment) const {
    std::size_t n = 0;
    for (const auto& m : all_) n += m.has(assignment) ? 1 : 0;
    return n;
  }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<Notification> all_;
};

/// A telemand process with extra environment variables; stderr+stdout go to a log file.
class Daemon {
 public:
  Daemon(const std::string& exe, const std::vector<std::string>& args, const std::vector<std::string>& env,
         const std::string& log)
      : log_(log) {
    std::vector<std::string> argv_s = {exe};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    // The child's environment: ours without any systemd variables, plus `env`.
    std::vector<std::string> env_s;
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string kv = *e;
      bool drop = false;
      for (const char* k : {"NOTIFY_SOCKET=", "WATCHDOG_USEC=", "WATCHDOG_PID=", "JOURNAL_STREAM="}) {
        drop = drop || kv.rfind(k, 0) == 0;
      }
      if (!drop) env_s.push_back(kv);
    }
    env_s.insert(env_s.end(), env.begin(), env.end());
    std::vector<char*> argv, envp;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      const int out = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      const int in = ::open("/dev/null", O_RDONLY);
      if (out < 0 || in < 0) ::_exit(127);
      ::dup2(in, 0);
      ::dup2(out, 1);
      ::dup2(out, 2);
      ::execve(argv[0], argv.data(), envp.data());
      ::_exit(127);
    }
  }
  ~Daemon() {
    if (!exited_) {
      ::kill(pid_, SIGKILL);
      (void)wait(30.0);
    }
  }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  pid_t pid() const { return pid_; }
  void signal(int sig) const { ::kill(pid_, sig); }
  std::string log() const { return slurp(log_); }

  /// Exit code (128 + signal when killed), or nullopt when it has not exited within timeout_s.
  std::optional<int> wait(double timeout_s) {
    if (exited_) return code_;
    const auto end =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    for (;;) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return code_;
      }
      if (Clock::now() >= end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  /// Waits until the log contains `text` (or the process exits / timeout_s passes).
  bool wait_for_log(const std::string& text, double timeout_s) {
    const auto end =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
    while (Clock::now() < end) {
      if (contains(log(), text)) return true;
      int status = 0;
      if (!exited_ && ::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (exited_) return contains(log(), text);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

 private:
  std::string log_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int code_ = -1;
};

/// The shipped configuration, copied into `dir` beside links to its urdf/ and scenarios/, with the
/// `backend:` section replaced by `backend_yaml` when that is not empty.
inline std::string write_config(const TempDir& dir, const std::string& backend_yaml,
                                const std::string& name = "telemand.yaml") {
  const std::string src = std::string(TELEMAND_SOURCE_DIR) + "/config";
  (void)::symlink((src + "/urdf").c_str(), dir.file("urdf").c_str());
  (void)::symlink((src + "/scenarios").c_str(), dir.file("scenarios").c_str());
  std::string text = slurp(src + "/telemand.yaml");
  if (!backend_yaml.empty()) {
    // The section runs from "backend:" at column 0 to the next line that starts in column 0
    // with a key or comment.
    const std::regex section(R"((^|\n)backend:[^\n]*\n(([ \t][^\n]*|)\n)*)");
    std::smatch m;
    if (!std::regex_search(text, m, section)) throw std::runtime_error("no backend: section in telemand.yaml");
    text = text.substr(0, static_cast<std::size_t>(m.position(0))) + m[1].str() + backend_yaml +
           text.substr(static_cast<std::size_t>(m.position(0) + m.length(0)));
  }
  const std::string path = dir.file(name);
  std::ofstream(path) << text;
  return path;
}

}  // namespace svctest
