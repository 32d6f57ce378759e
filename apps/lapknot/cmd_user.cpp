// `lapknot user add|list`: the people who log in to `lapknot serve`. The password is read from
// standard input (echo off on a terminal), never from the command line, where every user of the
// machine can read it from the process list.
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/web/password.hpp"

namespace lapknot::cli::user_command {
namespace {

const std::string kHelp = std::string(
                               "usage: lapknot user add --name LOGIN --role trainee|instructor|director|admin\n"
                               "                        [--trainee ID] [--instructor NAME] [--cohorts C1,C2] [--db PATH]\n"
                               "       lapknot user list [--db PATH]\n\n"
                               "add   adds a user of `lapknot serve`. The password is read from standard input\n"
                               "      (a terminal asks twice, without echo; a pipe gives its first line), and only\n"
                               "      its Argon2id hash is stored. A trainee user is one trainee (--trainee, the\n"
                               "      number or external id); an instructor user signs reviews with the name\n"
                               "      --instructor (default LOGIN) and reviews the --cohorts given; a director\n"
                               "      sees every cohort; an admin also the audit log.\n"
                               "list  lists the users, their roles and cohorts (never a hash).\n\n"
                               "options:\n") +
                           kDbOptionHelp;

std::string read_line_without_echo(const char* prompt) {
  termios saved{};
  const bool terminal = isatty(STDIN_FILENO) && tcgetattr(STDIN_FILENO, &saved) == 0;
  if (terminal) {
    std::cerr << prompt << std::flush;
    termios quiet = saved;
    quiet.c_lflag &= ~static_cast<tcflag_t>(ECHO);
    tcsetattr(STDIN_FILENO, TCSANOW, &quiet);
  }
  std::string line;
  const bool got = static_cast<bool>(std::getline(std::cin, line));
  if (terminal) {
    tcsetattr(STDIN_FILENO, TCSANOW, &saved);
    std::cerr << "\n";
  }
  if (!got) throw InputError("standard input", "password", "none given (give it on standard input, one line)");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

std::string read_password() {
  const std::string password = read_line_without_echo("password: ");
  if (isatty(STDIN_FILENO) && read_line_without_echo("again: ") != password) {
    throw InputError("standard input", "password", "the two entries differ");
  }
  if (password.size() < 8) throw InputError("standard input", "password", "must have at least 8 characters");
  return password;
}

std::vector<std::string> split_cohorts(const std::string& text) {
  std::vector<std::string> cohorts;
  std::stringstream stream(text);
  for (std::string cohort; std::getline(stream, cohort, ',');) {
    if (cohort.empty()) throw InputError("command line", "--cohorts", "has an empty cohort in '" + text + "'");
    cohorts.push_back(cohort);
  }
  return cohorts;
}

int add(Args args) {
  const std::string path = take_database_path(args);
  db::UserDef def;
  def.name = take_option(args, "--name");
  const std::string role = take_option(args, "--role");
  const std::string trainee = take_option(args, "--trainee");
  std::string instructor = take_option(args, "--instructor");
  def.cohorts = split_cohorts(take_option(args, "--cohorts"));
  expect_positionals(args, 0, "no positional arguments");
  if (def.name.empty()) throw InputError("command line", "--name", "is required (the login name)");
  if (role.empty()) throw InputError("command line", "--role", "is required: trainee, instructor, director or admin");
  def.role = db::parse_role(role, "command line", "--role");
  if (def.role == db::Role::kTrainee && trainee.empty()) {
    throw InputError("command line", "--trainee", "is required for a trainee user (the trainee's number or id)");
  }
  if (def.role != db::Role::kTrainee && !trainee.empty()) {
    throw InputError("command line", "--trainee", "is only for a trainee user");
  }
  if (def.role != db::Role::kInstructor && !instructor.empty()) {
    throw InputError("command line", "--instructor", "is only for an instructor user");
  }
  if (def.role != db::Role::kInstructor && !def.cohorts.empty()) {
    throw InputError("command line", "--cohorts", "is only for an instructor user");
  }
  const std::string password = read_password();
  def.password_hash = web::hash_password(password);
  auto database = open_database(path, DatabaseUse::kWrite);
  if (def.role == db::Role::kTrainee) def.trainee_id = resolve_trainee(database, trainee).id;
  if (def.role == db::Role::kInstructor) {
    def.instructor_id = database.find_or_add_instructor(instructor.empty() ? def.name : instructor).id;
  }
  const auto user = database.add_user(def);
  std::cout << "added user " << user.id << ": " << user.name << " (" << db::to_string(user.role) << ") to "
            << database.path() << "\n";
  return kOk;
}

int list(Args args) {
  const std::string path = take_database_path(args);
  expect_positionals(args, 0, "no positional arguments");
  auto database = open_database(path, DatabaseUse::kRead);
  const auto users = database.list_users();
  if (users.empty()) {
    std::cout << "no users in " << database.path() << "; add one with `lapknot user add --name LOGIN --role ROLE`\n";
    return kOk;
  }
  std::printf("%6s  %-20s %-10s %s\n", "number", "login", "role", "trainee / cohorts");
  for (const auto& u : users) {
    std::string scope = u.trainee_id ? "trainee " + std::to_string(*u.trainee_id) : "";
    for (const auto& cohort : u.cohorts) scope += (scope.empty() ? "" : ", ") + cohort;
    std::printf("%6lld  %-20s %-10s %s\n", static_cast<long long>(u.id), u.name.c_str(), db::to_string(u.role),
                scope.empty() ? "-" : scope.c_str());
  }
  return kOk;
}

int run(const Args& all) { return run_subcommand(all, kHelp, {{"add", add}, {"list", list}}); }

}  // namespace

static Registrar user_command({"user", "add or list the users of lapknot serve", kHelp, run});

}  // namespace lapknot::cli::user_command
