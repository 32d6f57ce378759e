#pragma once
// The error tiers, as in the style guide (and Drake's DRAKE_ASSERT / DRAKE_DEMAND / exception):
//
// 1. A bug in lapknot, caught in a debug build: LAPKNOT_ASSERT(cond, message). For invariants of
//    the code itself, checked where a check would cost in Release (inner loops, the step); compiled
//    out under NDEBUG (the condition is still compiled, never evaluated).
// 2. A bug in the caller, caught always: LAPKNOT_DEMAND(cond, message), at the preconditions of a
//    public function (an index in range, sizes that must match) where breaking them today would
//    silently give a wrong answer or undefined behaviour. It throws BugError.
// 3. Bad input at a boundary (JSON files, CLI arguments, device data, database content): an
//    InputError naming the source (a file or "command line"), the field (a JSON path or option)
//    and what is allowed. Input is checked at the boundary, so it never reaches a DEMAND.
// Trouble inside the real-time loop is none of these: it is a status, a counter and zero force.
//
// Why DEMAND throws instead of aborting: a caller that breaks a precondition is a bug, but the
// processes that meet one are long-lived and serve people (lapknot serve, a trainee's session at a
// haptic device). A throw unwinds through destructors, so a recording is closed, a database
// transaction rolled back and the device released, and the top level reports "internal error:
// <file>:<line>: ..." and exits with its internal-error code (or the web server answers 500 to one
// request and goes on serving the others). BugError derives from std::logic_error, so no
// `catch (const InputError&)` takes a bug for bad input. ASSERT aborts, as assert() does: it is for
// developers in a debug build, who want the debugger stopped at the line.
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <utility>

namespace lapknot {

class InputError : public std::runtime_error {
 public:
  // source: file path or "command line"; field: JSON path like "thread.diameter" or an option.
  InputError(std::string source, std::string field, const std::string& message)
      : std::runtime_error(compose(source, field, message)),
        source_(std::move(source)),
        field_(std::move(field)) {}

  const std::string& source() const { return source_; }
  const std::string& field() const { return field_; }

 private:
  static std::string compose(const std::string& source, const std::string& field, const std::string& message) {
    std::string text = source.empty() ? std::string("input") : source;
    if (!field.empty()) text += ": " + field;
    return text + ": " + message;
  }
  std::string source_;
  std::string field_;
};

// A precondition of a public function was broken (LAPKNOT_DEMAND): a bug in the caller.
class BugError : public std::logic_error {
 public:
  BugError(const char* file, int line, const char* condition, const std::string& message)
      : std::logic_error(compose(file, line, condition, message)), file_(file), line_(line), condition_(condition) {}

  const char* file() const { return file_; }
  int line() const { return line_; }
  const char* condition() const { return condition_; }

  // "<file>:<line>: <message> (failed: <condition>)": the one spelling of a bug report.
  static std::string compose(const char* file, int line, const char* condition, const std::string& message) {
    std::string text = file;
    text += ':';
    text += std::to_string(line);
    text += ": ";
    text += message;
    text += " (failed: ";
    text += condition;
    text += ')';
    return text;
  }

 private:
  const char* file_;
  int line_;
  const char* condition_;
};

namespace detail {
// Out of line of the macros' callers (cold, noinline): the check left in the caller is one branch.
[[noreturn]] [[gnu::cold]] [[gnu::noinline]] inline void demand_failed(const char* file, int line,
                                                                       const char* condition,
                                                                       const std::string& message) {
  throw BugError(file, line, condition, message);
}
[[noreturn]] [[gnu::cold]] [[gnu::noinline]] inline void assert_failed(const char* file, int line,
                                                                       const char* condition,
                                                                       const std::string& message) {
  std::fprintf(stderr, "lapknot: bug: %s\n", BugError::compose(file, line, condition, message).c_str());
  std::fflush(stderr);
  std::abort();
}
}  // namespace detail

}  // namespace lapknot

// The message is any expression convertible to std::string; it is built only when the check fails.
#define LAPKNOT_DEMAND(cond, message)                                         \
  do {                                                                        \
    if (!(cond)) [[unlikely]]                                                 \
      ::lapknot::detail::demand_failed(__FILE__, __LINE__, #cond, (message)); \
  } while (false)

// LAPKNOT_ENABLE_ASSERTS=1 turns the asserts on in a Release build (=0 off in a debug build).
#ifndef LAPKNOT_ENABLE_ASSERTS
#ifdef NDEBUG
#define LAPKNOT_ENABLE_ASSERTS 0
#else
#define LAPKNOT_ENABLE_ASSERTS 1
#endif
#endif

#if LAPKNOT_ENABLE_ASSERTS
#define LAPKNOT_ASSERT(cond, message)                                         \
  do {                                                                        \
    if (!(cond)) [[unlikely]]                                                 \
      ::lapknot::detail::assert_failed(__FILE__, __LINE__, #cond, (message)); \
  } while (false)
#else
// sizeof keeps the condition compiled (names it uses stay used, typos still fail) but unevaluated.
#define LAPKNOT_ASSERT(cond, message) \
  do {                                \
    (void)sizeof(!(cond));            \
  } while (false)
#endif
