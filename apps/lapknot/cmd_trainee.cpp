// `lapknot trainee add|list`: the trainee roster.
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "db_cli.hpp"

namespace lapknot::cli::trainee_command {
namespace {

const std::string kHelp = std::string(
                               "usage: lapknot trainee add --name NAME --cohort COHORT [--id EXTERNAL_ID] [--db PATH]\n"
                               "       lapknot trainee list [--cohort COHORT] [--db PATH]\n\n"
                               "add   registers a trainee (creating the database if needed) and prints its number;\n"
                               "      --id is an identifier of your own (e.g. a staff number), usable wherever\n"
                               "      a command asks for --trainee.\n"
                               "list  lists trainees, all or one cohort's.\n\n"
                               "options:\n") +
                           kDbOptionHelp;

int add(Args args) {
  const std::string path = take_database_path(args);
  db::TraineeDef def;
  def.display_name = take_option(args, "--name");
  def.cohort = take_option(args, "--cohort");
  const std::string external_id = take_option(args, "--id");
  expect_positionals(args, 0, "no positional arguments");
  if (def.display_name.empty()) throw InputError("command line", "--name", "is required (the trainee's name)");
  if (def.cohort.empty()) throw InputError("command line", "--cohort", "is required (e.g. 2026-spring)");
  if (!external_id.empty()) def.external_id = external_id;
  if (parse_whole_number(external_id)) {
    // A numeric external id would shadow database ids in --trainee references.
    throw InputError("command line", "--id", "must not be a plain number (it would be confused with trainee numbers)");
  }
  auto database = open_database(path, DatabaseUse::kCreate);
  const auto trainee = database.add_trainee(def);
  std::cout << "added trainee " << trainee.id << ": " << trainee.display_name << " (cohort " << trainee.cohort
            << (trainee.external_id ? ", id " + *trainee.external_id : std::string()) << ") to " << database.path()
            << "\n";
  return kOk;
}

int list(Args args) {
  const std::string path = take_database_path(args);
  const std::string cohort = take_option(args, "--cohort");
  expect_positionals(args, 0, "no positional arguments");
  auto database = open_database(path, DatabaseUse::kRead);
  const auto trainees = database.list_trainees(cohort.empty() ? std::nullopt : std::optional<std::string>(cohort));
  if (trainees.empty()) {
    std::cout << (cohort.empty() ? std::string("no trainees") : "no trainees in cohort " + cohort) << " in "
              << database.path() << "; add one with `lapknot trainee add --name NAME --cohort COHORT`\n";
    return kOk;
  }
  std::printf("%6s  %-14s %-16s %s\n", "number", "id", "cohort", "name");
  for (const auto& t : trainees) {
    std::printf("%6lld  %-14s %-16s %s\n", static_cast<long long>(t.id), t.external_id.value_or("-").c_str(),
                t.cohort.c_str(), t.display_name.c_str());
  }
  return kOk;
}

int run(const Args& all) { return run_subcommand(all, kHelp, {{"add", add}, {"list", list}}); }

}  // namespace

static Registrar trainee_command({"trainee", "add or list trainees", kHelp, run});

}  // namespace lapknot::cli::trainee_command
