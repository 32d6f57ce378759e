// `lapknot knot classify FILE`: which knot a thread holds (the last frame of a RESULT.json, or a
// bare {"points": ...}), and, for a recorded attempt, the throws that built it.
#include <iostream>

#include "command.hpp"
#include "lapknot/assess/knot_io.hpp"
#include "lapknot/common/error.hpp"

namespace {

using lapknot::cli::Args;

const char* const kUsage =
    "usage: lapknot knot classify FILE\n"
    "  FILE: {\"points\": [[x, y, z], ...]} or a simulate RESULT.json (its last frame is classified;\n"
    "  with several frames the throw sequence is reported too). Prints one JSON object with type\n"
    "  (unknot, overhand, square, granny, double-overhand, surgeon, surgeon-granny, figure-eight,\n"
    "  fls-intracorporeal, other, too-complex), factors (3_1, 3_1*, ...), chirality, crossings,\n"
    "  jones, writhe, determinant; see docs/knots.md.";

int run_knot(const Args& arguments) {
  Args args = arguments;
  if (lapknot::cli::wants_help(args)) {
    std::cout << kUsage << "\n";
    return lapknot::cli::kOk;
  }
  if (args.empty()) throw lapknot::InputError("command line", "", "expected a subcommand: classify FILE");
  const std::string sub = args.front();
  args.erase(args.begin());
  if (sub != "classify") throw lapknot::InputError("command line", sub, "unknown subcommand (allowed: classify)");
  lapknot::cli::expect_positionals(args, 1, "one thread file (JSON)");
  const auto frames = lapknot::assess::load_thread_frames(args[0]);
  std::cout << lapknot::assess::knot_classification_json(frames) << "\n";
  return lapknot::cli::kOk;
}

const lapknot::cli::Registrar registrar({"knot", "knot topology of a thread: type, factors, Jones polynomial, throws",
                                         kUsage, run_knot});

}  // namespace
