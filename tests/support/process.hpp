// Test support: child processes with bounded waits (fork/exec, no shell unless asked for).
//   Child       a process in the background; killed when it goes out of scope (SIGTERM, then
//               SIGKILL), so no test path leaves one behind
//   run_for     runs argv to the end, or kills it after a timeout
//   run         runs a shell command line (/bin/sh -c: pipes, redirections, VAR=value prefixes)
// stdout and stderr are captured separately; stdin is /dev/null.
#pragma once

#include <support/files.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace calfree::test {

// A process started with argv[0] as the program, in folder `cwd`, stdout and stderr to files.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
        const std::filesystem::path& out, const std::filesystem::path& err)
      : out_(out), err_(err) {
    // the child truncates them only once it runs: until then out() and err() must not read a
    // last run's lines as this one's
    std::filesystem::remove(out);
    std::filesystem::remove(err);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      // the child: only async-signal-safe calls until exec
      const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int n = ::open("/dev/null", O_RDONLY);
      if (o < 0 || e < 0 || n < 0 || ::dup2(n, 0) < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0 ||
          ::chdir(cwd.c_str()) != 0)
        ::_exit(127);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ~Child() { terminate(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  bool running() {
    poll();
    return pid_ > 0 && !status_;
  }
  // Exit status once exited (128 + signal when killed by one).
  std::optional<int> status() {
    poll();
    return status_;
  }
  // Waits up to `timeout_s` for the exit; nullopt if the child is still running.
  std::optional<int> wait_for(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return status();
  }
  // Sends `sig` and, for SIGKILL, reaps the child. Returns the exit status once it has exited.
  std::optional<int> kill(int sig) {
    if (running()) ::kill(pid_, sig);
    if (sig == SIGKILL)
      while (running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return status();
  }
  // SIGTERM, up to `grace_s` to exit, then SIGKILL. Returns the exit status.
  int terminate(double grace_s = 5) {
    if (!running()) return status_.value_or(-1);
    ::kill(pid_, SIGTERM);
    if (!wait_for(grace_s)) kill(SIGKILL);
    return status_.value_or(-1);
  }
  std::string out() const { return read_text(out_); }
  std::string err() const { return read_text(err_); }

 private:
  void poll() {
    if (pid_ <= 0 || status_) return;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_)
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }

  pid_t pid_ = -1;
  std::optional<int> status_;
  std::filesystem::path out_, err_;
};

struct Result {
  int status = -1;         // exit status (128 + signal when killed by one)
  bool timed_out = false;  // killed after the timeout: the command hung
  double wall_s = 0;
  std::string out, err;
};

// Runs argv to the end in folder `cwd`, or kills it after `timeout_s`.
inline Result run_for(const std::vector<std::string>& argv, const std::filesystem::path& cwd,
                      double timeout_s) {
  static int serial = 0;
  const std::string tag = std::to_string(::getpid()) + "_" + std::to_string(serial++);
  const auto tmp = std::filesystem::temp_directory_path();
  const auto out = tmp / ("calfree_run_" + tag + ".out"),
             err = tmp / ("calfree_run_" + tag + ".err");
  const auto t0 = std::chrono::steady_clock::now();
  Result r;
  {
    Child c(argv, cwd, out, err);
    const auto st = c.wait_for(timeout_s);
    r.timed_out = !st;
    r.status = st ? *st : c.terminate(1);
    r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    r.out = c.out();
    r.err = c.err();
  }
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

// Runs `command` with /bin/sh -c in the current folder, or kills it after `timeout_s`.
inline Result run(const std::string& command, double timeout_s = 300) {
  return run_for({"/bin/sh", "-c", command}, std::filesystem::current_path(), timeout_s);
}

}  // namespace calfree::test
