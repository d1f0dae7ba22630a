#pragma once

// A child process for integration tests: fork + execv with stdout and stderr
// to files under build/test-output/<dir>; killed (SIGKILL) on destruction.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace stamo::testing {

/// One child process of a test; not copyable.
class TestProcess {
 public:
  /// Starts argv[0] with `argv`; stderr to `log`, stdout to `log`.out.
  TestProcess(std::vector<std::string> argv, std::filesystem::path log) : log_(std::move(log)) {
    pid_ = fork();
    if (pid_ == 0) {
      const int err = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int out = open((log_.string() + ".out").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(out, 1);
      dup2(err, 2);
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  ~TestProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  TestProcess(const TestProcess&) = delete;
  TestProcess& operator=(const TestProcess&) = delete;

  /// Sends `sig` to the process.
  void signal(int sig) const { ::kill(pid_, sig); }
  /// Exit code, or -signal, or -1000 on timeout (the process keeps running).
  int wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return -1000;
  }
  /// What it printed on stdout so far.
  std::string output() const { return slurp(log_.string() + ".out"); }
  /// What it printed on stderr so far.
  std::string log() const { return slurp(log_.string()); }

 private:
  static std::string slurp(const std::string& f) {
    std::ifstream in(f);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::filesystem::path log_;
  pid_t pid_ = -1;
  bool exited_ = false;
};

}  // namespace stamo::testing
