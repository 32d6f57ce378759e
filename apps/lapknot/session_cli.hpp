#pragma once
// What `run` and `train` share about a session with a person (issue 26.1): its --duration, the
// refusal of a live device the loop would read unpaced, and SIGINT/SIGTERM ending it cleanly.
#include <signal.h>

#include <array>
#include <atomic>
#include <string>

#include "lapknot/common/error.hpp"

namespace lapknot::cli {

// --duration S: seconds of session time, in (0, 7200]. A two-instrument recording grows by about
// 12 MB a minute, and a recording may have 2 GiB (docs/scenes.md, "Limits"): two hours keep every
// session's recording readable.
inline double parse_session_duration(const std::string& text) {
  double seconds = 0;
  try {
    seconds = std::stod(text);
  } catch (...) {
    throw InputError("command line", "--duration", "must be a number of seconds, got '" + text + "'");
  }
  constexpr double kMaxDuration = 7200;
  if (!(seconds > 0) || seconds > kMaxDuration) {
    throw InputError("command line", "--duration",
                     "must be in (0, 7200] s (a longer recording would pass the 2 GiB a recording may have), got '" + text +
                         "'");
  }
  return seconds;
}

// A live device (a person's hand: igtl:, xitact:) read by an unpaced loop is read as fast as the
// loop runs: seconds of session pass in a fraction of the time, and the hand never reaches the
// thread. Such a session is refused, naming the option that fixes it.
inline bool is_live_device(const std::string& spec) {
  return spec.rfind("igtl:", 0) == 0 || spec.rfind("igtl-listen:", 0) == 0 || spec.rfind("xitact:", 0) == 0;
}

inline void refuse_unpaced_live_devices(const std::array<std::string, 2>& devices, bool paced) {
  if (paced) return;
  const std::array<const char*, 2> options = {"--left", "--right"};
  for (std::size_t i = 0; i < devices.size(); ++i) {
    const std::string& spec = devices[i];
    if (is_live_device(spec)) {
      throw InputError("command line", options[i],
                       "'" + spec + "' is a live device: add --realtime, so that the session runs at the pace of the hand "
                                    "(unpaced, the loop would read it as fast as it runs)");
    }
  }
}

// --end-on-goal yes|no: whether the session ends when the exercise's goal is met (the knot tied and
// released, the needle handed over). Unset: yes with a live device (a person, who should not have
// to reach for a key), no otherwise (a scripted run ends as its script does, its results unchanged).
inline bool parse_end_on_goal(const std::string& text, const std::array<std::string, 2>& devices) {
  if (text.empty()) return is_live_device(devices[0]) || is_live_device(devices[1]);
  if (text == "yes") return true;
  if (text == "no") return false;
  throw InputError("command line", "--end-on-goal", "must be yes or no, got '" + text + "'");
}

// The signal that ends the running session, 0 while none has come. A lock-free atomic with a
// constant initialiser: storing to it is all a signal handler may safely do.
inline std::atomic<int> g_session_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

inline void store_session_signal(int signal) { g_session_signal.store(signal); }

// For the lifetime of a session: SIGINT and SIGTERM set g_session_signal (the session polls it at
// each tick boundary, ramps the force to zero and closes its recording). SA_RESETHAND puts the
// default back after the first, so a second Ctrl-C ends a program that does not end by itself. A
// signal that was ignored when the program started (a background job of a shell without job
// control) stays ignored, as programs should leave it.
class SessionSignals {
 public:
  SessionSignals() {
    g_session_signal.store(0);
    struct sigaction action {};
    action.sa_handler = store_session_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    for (std::size_t i = 0; i < kSignals.size(); ++i) {
      sigaction(kSignals[i], nullptr, &previous_[i]);
      if (previous_[i].sa_handler != SIG_IGN) sigaction(kSignals[i], &action, nullptr);
    }
  }
  ~SessionSignals() {
    for (std::size_t i = 0; i < kSignals.size(); ++i) sigaction(kSignals[i], &previous_[i], nullptr);
  }
  SessionSignals(const SessionSignals&) = delete;
  SessionSignals& operator=(const SessionSignals&) = delete;

  const std::atomic<int>* flag() const { return &g_session_signal; }

 private:
  static constexpr std::array<int, 2> kSignals = {SIGINT, SIGTERM};
  std::array<struct sigaction, 2> previous_{};
};

}  // namespace lapknot::cli
