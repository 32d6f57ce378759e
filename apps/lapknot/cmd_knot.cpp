// `lapknot knot classify FILE`: which knot a thread holds (the last frame of a RESULT.json, or a
// bare {"points": ...}), and, for a recorded attempt, the throws that built it.
// `lapknot knot track FILE`: the crossing tracker's throw events over a RESULT.json or a recording.
#include <cctype>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "lapknot/topology/knot_io.hpp"
#include "lapknot/topology/knot_track_io.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/training/session.hpp"

namespace {

using lapknot::cli::Args;

const char* const kUsage =
    "usage: lapknot knot classify FILE\n"
    "       lapknot knot track RESULT.json|RECORDING [--scene SCENE]\n"
    "  FILE: {\"points\": [[x, y, z], ...]} or a simulate RESULT.json (its last frame is classified;\n"
    "  with several frames the throw sequence is reported too). Prints one JSON object with type\n"
    "  (unknot, overhand, square, granny, double-overhand, surgeon, surgeon-granny, figure-eight,\n"
    "  fls-intracorporeal, other, too-complex), factors (3_1, 3_1*, ...), chirality, crossings,\n"
    "  jones, writhe, determinant; see docs/knots.md.\n"
    "  track: the crossing tracker over a simulate RESULT.json's frames (with their contact pairs), or\n"
    "  over every tick of a session recording (replayed, as lapknot assess does; --scene overrides the\n"
    "  recorded scene). Prints {\"events\": [{\"time\", \"event\" (formed, wrapped, laid-down, slipped,\n"
    "  air-knot, undone), \"throw\", \"knot\", \"gauss\", \"tight_crossings\"}, ...], ...}.";

// A session recording is binary; a RESULT.json starts with '{' (after white space).
bool is_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw lapknot::InputError(path, "", "cannot be opened");
  char c = 0;
  while (in.get(c) && std::isspace(static_cast<unsigned char>(c))) {
  }
  return in && (c == '{' || c == '[');
}

int run_track(Args args) {
  const std::string scene = lapknot::cli::take_option(args, "--scene");
  lapknot::cli::expect_positionals(args, 1, "one RESULT.json or session recording");
  const std::string& path = args[0];
  if (is_json_file(path)) {
    if (!scene.empty()) throw lapknot::InputError("command line", "--scene", "applies to a recording, not to a RESULT.json");
    std::cout << lapknot::topology::knot_track_json(lapknot::topology::load_thread_frames(path), path) << "\n";
    return lapknot::cli::kOk;
  }
  const auto info = lapknot::training::recording_info(path);
  const lapknot::training::SessionResult session = lapknot::training::run_session(lapknot::training::replay_spec(path, scene));
  const lapknot::training::KnotOutcome& knot = session.knot;
  std::cout << "{\"recording\": " << nlohmann::json(path).dump() << ", \"complete\": " << (info.complete ? "true" : "false")
            << ", \"checks\": " << knot.tracker_checks << ", \"disagreements\": " << knot.tracker_disagreements
            << ", \"notes\": " << nlohmann::json(knot.tracker_notes).dump()
            << ", \"events\": " << lapknot::topology::throw_events_json(knot.tracked_events, -1) << "}\n";
  return lapknot::cli::kOk;
}

int run_knot(const Args& arguments) {
  Args args = arguments;
  if (lapknot::cli::wants_help(args)) {
    std::cout << kUsage << "\n";
    return lapknot::cli::kOk;
  }
  if (args.empty()) throw lapknot::InputError("command line", "", "expected a subcommand: classify FILE or track FILE");
  const std::string sub = args.front();
  args.erase(args.begin());
  if (sub == "track") return run_track(args);
  if (sub != "classify") throw lapknot::InputError("command line", sub, "unknown subcommand (allowed: classify, track)");
  lapknot::cli::expect_positionals(args, 1, "one thread file (JSON)");
  const auto frames = lapknot::topology::load_thread_frames(args[0]);
  std::cout << lapknot::topology::knot_classification_json(frames) << "\n";
  return lapknot::cli::kOk;
}

const lapknot::cli::Registrar registrar({"knot", "knot topology of a thread: type, factors, Jones polynomial, throws",
                                         kUsage, run_knot});

}  // namespace
