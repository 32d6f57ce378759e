#pragma once
// The lapknot command line: every subcommand is a function registered from its own cmd_*.cpp, so
// that adding a command touches one file. Exit codes are shared by all commands.
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace lapknot::cli {

enum ExitCode : int {
  kOk = 0,
  kFailed = 1,      // the command ran but its outcome is negative (e.g. a numerical fault stopped a run)
  kUsage = 2,       // bad command-line arguments
  kBadInput = 3,    // a file or database that cannot be used as given
  kInternal = 4,    // a bug: please report
};

using Args = std::vector<std::string>;

struct Command {
  std::string name;     // first word after `lapknot`
  std::string summary;  // one line for `lapknot --help`
  std::string usage;    // full help text for `lapknot NAME --help`
  std::function<int(const Args& args)> run;
};

// Registers a command at static-initialisation time; see LAPKNOT_COMMAND.
struct Registrar {
  explicit Registrar(Command command);
};

const std::vector<Command>& commands();

// Small argument helpers: throw lapknot::InputError("command line", option, ...) on misuse.
bool wants_help(const Args& args);
// Removes `--name VALUE` from args and returns VALUE, or fallback when absent.
std::string take_option(Args& args, std::string_view name, std::string fallback = {});
bool take_flag(Args& args, std::string_view name);
// A --seed value: a whole number in [0, 2^64 - 1]; 1 when empty.
std::uint64_t parse_seed_option(const std::string& text, std::string_view name = "--seed");
// After options are taken: exactly `count` positional arguments remain, none starting with "--".
void expect_positionals(const Args& args, std::size_t count, std::string_view what);

}  // namespace lapknot::cli
