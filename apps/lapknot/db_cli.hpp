#pragma once
// Glue between the command line and lapknot::db shared by the trainee, progress, review and report
// commands (and `train`, `rescore`, `demo`): the --db option, trainee and attempt references, and
// number parsing with errors that say what to do next.
#include <pwd.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "command.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/db/database.hpp"

namespace lapknot::cli {

inline constexpr const char* kDefaultDatabase = "lapknot.db";
inline constexpr const char* kDbOptionHelp =
    "  --db PATH     the progress database (default lapknot.db in the current directory), or a central\n"
    "                PostgreSQL: postgresql://USER@HOST[:PORT]/DBNAME or \"host=HOST dbname=DBNAME ...\"\n"
    "                (the password from PGPASSWORD or ~/.pgpass, never the command line)\n";

// Removes --db PATH from args (take it before expect_positionals).
inline std::string take_database_path(Args& args) { return take_option(args, "--db", kDefaultDatabase); }

// How a command uses the database. Commands that only read open it read-only: a typo in the path
// is reported instead of creating an empty database, and no file is created, migrated or changed.
// Writers check the file with PRAGMA quick_check first. Open after the arguments are checked, so a
// usage error never leaves a new file behind.
enum class DatabaseUse { kRead, kWrite, kCreate };

inline db::Database open_database(const std::string& path, DatabaseUse use) {
  db::OpenOptions options;
  options.read_only = use == DatabaseUse::kRead;
  options.create_if_missing = use == DatabaseUse::kCreate;
  return db::Database::open(path, options);
}

// Who changes the database from the command line, for the audit log: nobody is logged in, so no
// user, but the machine's account and the name given (e.g. --instructor, --as), as
// "command line (account root) as Dr. Osler". The account is the process's own (its effective
// uid), not $USER, which the caller sets; $USER only when the uid has no name (a container's).
inline std::string command_line_actor(const std::string& name_given) {
  const passwd* entry = getpwuid(geteuid());
  const char* user = std::getenv("USER");
  std::string actor = "command line (account ";
  if (entry && entry->pw_name && *entry->pw_name) {
    actor.append(entry->pw_name);
  } else if (user && *user) {
    actor.append(user);
  } else {
    actor.append("uid ").append(std::to_string(geteuid()));
  }
  actor.append(")");
  if (!name_given.empty()) actor.append(" as ").append(name_given);
  return actor;
}

// A whole non-negative decimal number, or nullopt.
inline std::optional<std::int64_t> parse_whole_number(std::string_view text) {
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || value < 0) return std::nullopt;
  return value;
}

inline double parse_number(const std::string& text, const std::string& option, double min, double max) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(value) || value < min || value > max) {
    char range[64];
    std::snprintf(range, sizeof range, "expects a number from %g to %g, got '", min, max);
    throw InputError("command line", option, range + text + "'");
  }
  return value;
}

// A trainee by external id (as given to `trainee add --id`) or, failing that, by database id.
inline db::Trainee resolve_trainee(db::Database& database, const std::string& reference) {
  if (reference.empty()) throw InputError("command line", "--trainee", "expects a trainee id; see `lapknot trainee list`");
  if (auto by_external = database.find_trainee_by_external_id(reference)) return *by_external;
  if (auto id = parse_whole_number(reference)) {
    if (auto by_id = database.find_trainee(*id)) return *by_id;
  }
  throw InputError("command line", "--trainee",
                   "no trainee " + reference + " in " + database.path() + "; see `lapknot trainee list`");
}

inline db::Attempt resolve_attempt(db::Database& database, const std::string& reference) {
  const auto id = parse_whole_number(reference);
  if (!id) throw InputError("command line", "ATTEMPT", "expects an attempt number, got '" + reference + "'");
  auto attempt = database.get_attempt(*id);
  if (!attempt) {
    throw InputError("command line", "ATTEMPT",
                     "no attempt " + reference + " in " + database.path() + "; see `lapknot review list`");
  }
  return *attempt;
}

// "1:52.3" style, for tables; rounds to tenths first so 59.96 s reads 1:00.0.
inline std::string minutes_seconds(double seconds) {
  const long long tenths = std::llround(seconds * 10.0);
  char text[32];
  std::snprintf(text, sizeof text, "%lld:%02lld.%lld", tenths / 600, (tenths % 600) / 10, tenths % 10);
  return text;
}

inline double attempt_seconds(const db::AttemptRecord& attempt) {
  return std::chrono::duration<double>(attempt.ended_at - attempt.started_at).count();
}

// Runs a command body, turning database trouble the user can fix (busy, read-only, disk full, damaged
// file, server down, wrong password) into an InputError with the remedy; anything else stays an internal error.
template <typename Body>
int run_with_database_errors(Body&& body) {
  try {
    return body();
  } catch (const db::DatabaseError& e) {
    const std::string remedy = e.remedy();
    if (remedy.empty()) throw;
    throw InputError("database", "", std::string(e.what()) + "; " + remedy);
  }
}

struct Subcommand {
  const char* name;
  int (*run)(Args args);
};

// `lapknot COMMAND SUB ...`: prints help for --help (anywhere) or no arguments, else runs SUB with
// the remaining arguments.
inline int run_subcommand(const Args& all, const std::string& help, const std::vector<Subcommand>& subcommands) {
  if (all.empty() || wants_help(all)) {
    std::cout << help << "\n";
    return all.empty() ? kUsage : kOk;
  }
  std::string names;
  for (const auto& sub : subcommands) {
    if (all[0] == sub.name) return run_with_database_errors([&] { return sub.run(Args(all.begin() + 1, all.end())); });
    names += (names.empty() ? "" : ", ") + std::string(sub.name);
  }
  throw InputError("command line", all[0], "unknown subcommand; expected one of: " + names);
}

}  // namespace lapknot::cli
