#pragma once
// A display for GL tests. If DISPLAY already names a working X server it is used; otherwise an
// Xvfb is started for this test process (with -displayfd so that concurrent tests pick free
// display numbers) and stopped at exit. Returns an empty string when a display is ready, otherwise
// why not: the tests then GTEST_SKIP with that reason.
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

namespace lapknot::viewer::testing {

class XvfbProcess {
 public:
  ~XvfbProcess() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  std::string start() {
    int fds[2];
    if (pipe(fds) != 0) return "pipe() failed";
    pid_ = fork();
    if (pid_ < 0) return "fork() failed";
    if (pid_ == 0) {
      // Xvfb dies with the test process even when that one aborts (ASan) and skips destructors.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      close(fds[0]);
      const std::string fd = std::to_string(fds[1]);
      // Quiet: Xvfb's start-up chatter is not test output.
      freopen("/dev/null", "w", stderr);
      execlp("Xvfb", "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "1280x1024x24", "-nolisten", "tcp",
             "-noreset", static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    std::string number;
    char c = 0;
    while (read(fds[0], &c, 1) == 1 && c != '\n') number += c;
    close(fds[0]);
    if (number.empty()) {
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
      return "Xvfb is not installed or did not start (apt-get install xvfb)";
    }
    setenv("DISPLAY", (":" + number).c_str(), 1);
    return {};
  }

 private:
  pid_t pid_ = -1;
};

// Starts (once per process) an Xvfb unless LAPKNOT_TEST_USE_DISPLAY=1 asks for the existing one.
inline std::string ensure_display() {
  static XvfbProcess xvfb;
  static const std::string status = [] {
    const char* use_existing = std::getenv("LAPKNOT_TEST_USE_DISPLAY");
    if (use_existing && std::string(use_existing) == "1" && std::getenv("DISPLAY")) return std::string();
    return xvfb.start();
  }();
  return status;
}

}  // namespace lapknot::viewer::testing
