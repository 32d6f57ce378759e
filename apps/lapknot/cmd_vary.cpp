// lapknot vary: the bundled expert runs (data/experts.json) played by seeded varied hands
// (hw/variation.hpp), one session per exercise and seed, printed as Markdown tables: one row per
// run, then per exercise the rate of clean runs and of knots tied. A measurement: it exits 0
// whatever the rates are.
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "db_cli.hpp"
#include "parallel.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/training/varied.hpp"

namespace lapknot::cli::vary_command {
namespace {

struct Job {
  const training::ExpertRun* expert;
  std::uint64_t seed;
};

std::string mm(double metres) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f mm", metres * 1e3);
  return text;
}

std::string variation_text(const training::VariedRun& r) {
  return "left: " + r.hands[0].describe() + "; right offset " + mm(r.hands[1].tip_offset_m.norm());
}

std::string knot_text(const training::ExpertRun& expert, const training::VariedRun& r) {
  const std::string tied(to_string(r.knot_type));
  if (!expert.knot) return r.knot_type == KnotType::kUnknot ? "-" : tied;
  return tied + (r.knot_tied ? " (tied)" : " (not " + std::string(to_string(*expert.knot)) + ")");
}

void print_run(const Job& job, const training::VariedRun& r) {
  std::printf("| %s | %llu | %s | %llu | %s | %s | %s | %.1f |\n", job.expert->exercise.c_str(),
              static_cast<unsigned long long>(r.seed), variation_text(r).c_str(),
              static_cast<unsigned long long>(r.physics_faults), r.breakage ? "yes" : "no", r.stopped_because.c_str(),
              knot_text(*job.expert, r).c_str(), r.wall_s);
  std::fflush(stdout);
}

void print_summary(const std::vector<const training::ExpertRun*>& chosen, const std::vector<Job>& jobs,
                   const std::vector<training::VariedRun>& results) {
  std::printf("\n| exercise | runs | clean | knot tied |\n|---|---|---|---|\n");
  for (const training::ExpertRun* expert : chosen) {
    int runs = 0, clean = 0, tied = 0;
    for (std::size_t k = 0; k < jobs.size(); ++k) {
      if (jobs[k].expert != expert) continue;
      ++runs;
      clean += results[k].clean();
      tied += results[k].knot_tied;
    }
    const std::string tied_text =
        !expert->knot ? "-" : std::to_string(tied) + "/" + std::to_string(runs) + " " + std::string(to_string(*expert->knot));
    std::printf("| %s | %d | %d/%d | %s |\n", expert->exercise.c_str(), runs, clean, runs, tied_text.c_str());
  }
}

std::vector<training::VariedRun> run_jobs(const std::vector<Job>& jobs, int threads, bool coupled) {
  return run_in_order<training::VariedRun>(
      jobs.size(), threads, [&](std::size_t k) { return training::run_varied(*jobs[k].expert, jobs[k].seed, {}, coupled); },
      [&](std::size_t k, const training::VariedRun& r) { print_run(jobs[k], r); });
}

std::vector<const training::ExpertRun*> choose(const std::vector<training::ExpertRun>& experts, const Args& names,
                                               const std::string& file) {
  std::vector<const training::ExpertRun*> chosen;
  if (names.empty()) {
    for (const auto& e : experts) chosen.push_back(&e);
    return chosen;
  }
  for (const std::string& name : names) {
    const training::ExpertRun* found = nullptr;
    for (const auto& e : experts) found = e.exercise == name ? &e : found;
    if (!found) {
      std::string allowed;
      for (const auto& e : experts) allowed += (allowed.empty() ? "" : ", ") + e.exercise;
      throw InputError("command line", "EXERCISE", "no expert run '" + name + "' in " + file + " (there are: " + allowed + ")");
    }
    chosen.push_back(found);
  }
  return chosen;
}

int vary(const Args& input) {
  Args args = input;
  const int count = static_cast<int>(parse_number(take_option(args, "--count", "12"), "--count", 1, 100000));
  const std::uint64_t seed = parse_seed_option(take_option(args, "--seed", "1"));
  const std::string file = take_option(args, "--experts", std::string(LAPKNOT_SOURCE_DIR) + "/data/experts.json");
  const int threads = static_cast<int>(parse_number(take_option(args, "--jobs", "1"), "--jobs", 1, 256));
  const bool coupled = take_flag(args, "--coupled");
  for (const auto& a : args) {
    if (a.rfind("--", 0) == 0) throw InputError("command line", a, "unknown option");
  }
  const std::vector<training::ExpertRun> experts = training::load_experts(file);
  const std::vector<const training::ExpertRun*> chosen = choose(experts, args, file);
  std::vector<Job> jobs;
  for (const training::ExpertRun* expert : chosen) {
    for (int k = 0; k < count; ++k) jobs.push_back({expert, seed + static_cast<std::uint64_t>(k)});
  }
  std::printf("| exercise | seed | variation | physics faults | breakage | stopped | knot | wall s |\n"
              "|---|---|---|---|---|---|---|---|\n");
  const auto results = run_jobs(jobs, threads, coupled);
  print_summary(chosen, jobs, results);
  return kOk;
}

const Registrar registrar({"vary", "the expert runs played by seeded varied hands: faults, breakage, knots tied",
                           "usage: lapknot vary [EXERCISE ...] [--count N] [--seed S] [--experts FILE] [--jobs J] [--coupled]\n\n"
                           "Plays each expert run of FILE (default data/experts.json; all of them when no EXERCISE is\n"
                           "given) N times (default 12), by the people of seeds S, S+1, ... (default S = 1): each\n"
                           "person's tempo, delay and pause are shared by both hands, the tip offset and tremor phase\n"
                           "are each hand's own (docs/devices.md, \"Varied hands\"). Prints a Markdown row per run and a\n"
                           "table per exercise: runs, clean (no physics fault, no breakage, not stopped by the fault\n"
                           "limit) and knots tied. --jobs runs J sessions at once. --coupled uses the coupled\n"
                           "instrument model (docs/robustness.md). Exit 0: it is a measurement.",
                           vary});

}  // namespace
}  // namespace lapknot::cli::vary_command
