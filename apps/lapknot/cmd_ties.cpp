// lapknot ties: the virtual trainee (training/tying.hpp) ties a plan on a scene for a run of seeds,
// printed as Markdown: one row per seed, then the rate of knots tied as planned and what went
// wrong, counted by kind. A measurement: it exits 0 whatever the rates are.
#include <cstdio>
#include <map>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/training/tying.hpp"
#include "parallel.hpp"

namespace lapknot::cli::ties_command {
namespace {

struct Row {
  std::uint64_t seed = 0;
  std::string knot;  // its spelling: the table sorts by it
  bool as_planned = false, breakage = false;
  std::uint64_t faults = 0;
  double seconds = 0, wall = 0;
  training::PolicyLog log;
};

Row run_one(const std::string& scene, const training::ThrowPlan& plan, const training::SkillProfile& skill, std::uint64_t seed) {
  const training::TieResult r = training::run_tie(scene, plan, skill, seed);
  Row row;
  row.seed = seed;
  row.knot = to_string(r.session.knot.final.type);
  row.as_planned = r.as_planned;
  for (const auto& e : r.session.events) row.breakage = row.breakage || e.kind == hw::EventKind::breakage;
  row.faults = r.session.stats.physics_faults;
  row.seconds = static_cast<double>(r.session.stats.ticks) * 1e-3;
  row.wall = r.session.stats.wall_seconds;
  row.log = r.log;
  return row;
}

int ties(const Args& input) {
  Args args = input;
  const std::string plan_text = take_option(args, "--tie");
  const std::string skill_name = take_option(args, "--skill", "expert");
  const int count = static_cast<int>(parse_number(take_option(args, "--count", "40"), "--count", 1, 100000));
  const std::uint64_t first = parse_seed_option(take_option(args, "--seed", "1"));
  const int threads = static_cast<int>(parse_number(take_option(args, "--jobs", "1"), "--jobs", 1, 256));
  expect_positionals(args, 1, "one scene file");
  if (plan_text.empty()) throw InputError("command line", "--tie", "is required: a knot (single, square, ...) or throws (2R,1L,1R)");
  const training::ThrowPlan plan = training::parse_throw_plan(plan_text);
  const training::SkillProfile skill = training::skill_profile(skill_name);
  const std::string scene = args[0];
  std::printf("| seed | knot | as planned | breakage | faults | simulated s | wall s | errors made |\n"
              "|---|---|---|---|---|---|---|---|\n");
  const auto rows = run_in_order<Row>(
      static_cast<std::size_t>(count), threads,
      [&](std::size_t k) { return run_one(scene, plan, skill, first + k); },
      [](std::size_t, const Row& r) {
        std::printf("| %llu | %s | %s | %s | %llu | %.1f | %.1f | %s |\n", static_cast<unsigned long long>(r.seed), r.knot.c_str(),
                    r.as_planned ? "yes" : "no", r.breakage ? "yes" : "no", static_cast<unsigned long long>(r.faults), r.seconds,
                    r.wall, r.log.describe().c_str());
        std::fflush(stdout);
      });
  int tied = 0, torn = 0, faulted = 0;
  std::map<std::string, int> knots;
  int missed = 0, dropped = 0, wrong = 0, loose = 0, hard = 0, gave_up = 0;
  for (const Row& r : rows) {
    tied += r.as_planned;
    torn += r.breakage;
    faulted += r.faults > 0;
    ++knots[r.knot];
    missed += r.log.missed_grasps > 0, dropped += r.log.dropped_tail, wrong += r.log.wrong_sense;
    loose += r.log.air_knot, hard += r.log.tear_pull, gave_up += r.log.gave_up;
  }
  std::printf("\n%s, %s on %s: %d/%d tied as planned (%s); %d torn, %d with a physics fault\nknots:", skill.name.c_str(),
              plan.text.c_str(), scene.c_str(), tied, count, std::string(to_string(plan.knot)).c_str(), torn, faulted);
  for (const auto& [k, n] : knots) std::printf(" %s %d", k.c_str(), n);
  std::printf("\nerrors made (seeds): missed grasp %d, dropped tail %d, wrong sense %d, left loose %d, pulled to tearing %d, gave up %d\n",
              missed, dropped, wrong, loose, hard, gave_up);
  return kOk;
}

const Registrar registrar({"ties", "the virtual trainee ties a knot over a run of seeds (rates, not one run)",
                           "usage: lapknot ties SCENE.json --tie PLAN [--skill PROFILE] [--count N] [--seed S] [--jobs J]\n\n"
                           "PLAN: single, square, granny, surgeon, fls, or throws such as 2R,1L,1R. PROFILE: expert,\n"
                           "intermediate, novice or a JSON file (docs/ties.md, \"The virtual trainee\"). Seeds S .. S+N-1\n"
                           "(default 1 .. 40), J sessions at once. Prints one Markdown row per seed, then the rate tied as\n"
                           "planned (no breakage, no physics fault) and the errors the profile made.",
                           ties});

}  // namespace
}  // namespace lapknot::cli::ties_command
