// lapknot: entry point and command dispatch. Commands register themselves (command.hpp).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>

#include "command.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::cli {

namespace {
std::vector<Command>& registry() {
  static std::vector<Command> all;
  return all;
}

void print_overview() {
  std::cout << "lapknot " << LAPKNOT_VERSION
            << ": laparoscopic knot-tying simulation, assessment and curriculum\n\n"
               "usage: lapknot COMMAND [ARGS]   (lapknot COMMAND --help for details)\n\ncommands:\n";
  auto sorted = registry();
  std::sort(sorted.begin(), sorted.end(), [](const Command& a, const Command& b) { return a.name < b.name; });
  for (const auto& c : sorted) {
    std::printf("  %-12s %s\n", c.name.c_str(), c.summary.c_str());
  }
}
}  // namespace

Registrar::Registrar(Command command) { registry().push_back(std::move(command)); }

const std::vector<Command>& commands() { return registry(); }

bool wants_help(const Args& args) {
  return std::any_of(args.begin(), args.end(), [](const std::string& a) { return a == "--help" || a == "-h"; });
}

std::string take_option(Args& args, std::string_view name, std::string fallback) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == name) {
      if (i + 1 >= args.size() || args[i + 1].rfind("--", 0) == 0) {
        throw InputError("command line", std::string(name), "expects a value");
      }
      std::string value = args[i + 1];
      args.erase(args.begin() + static_cast<long>(i), args.begin() + static_cast<long>(i) + 2);
      return value;
    }
  }
  return fallback;
}

std::uint64_t parse_seed_option(const std::string& text, std::string_view name) {
  if (text.empty()) return 1;
  std::size_t used = 0;
  unsigned long long value = 0;
  try {
    value = std::stoull(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used != text.size() || text[0] == '-' || text[0] == '+' || text[0] == ' ') {
    throw InputError("command line", std::string(name), "must be a whole number in [0, 18446744073709551615], got '" + text + "'");
  }
  return value;
}

bool take_flag(Args& args, std::string_view name) {
  auto it = std::find(args.begin(), args.end(), name);
  if (it == args.end()) return false;
  args.erase(it);
  return true;
}

void expect_positionals(const Args& args, std::size_t count, std::string_view what) {
  for (const auto& a : args) {
    if (a.rfind("--", 0) == 0) throw InputError("command line", a, "unknown option");
  }
  if (args.size() != count) {
    throw InputError("command line", "", "expected " + std::string(what) + ", got " +
                                             std::to_string(args.size()) + " argument(s)");
  }
}

}  // namespace lapknot::cli

int main(int argc, char** argv) {
  using namespace lapknot::cli;
  if (argc < 2 || std::string_view(argv[1]) == "--help" || std::string_view(argv[1]) == "-h") {
    print_overview();
    return argc < 2 ? kUsage : kOk;
  }
  if (std::string_view(argv[1]) == "--version") {
    std::cout << "lapknot " << LAPKNOT_VERSION << "\n";
    return kOk;
  }
  const std::string name = argv[1];
  const auto& all = commands();
  auto it = std::find_if(all.begin(), all.end(), [&](const Command& c) { return c.name == name; });
  if (it == all.end()) {
    std::cerr << "lapknot: unknown command '" << name << "' (see lapknot --help)\n";
    return kUsage;
  }
  Args args(argv + 2, argv + argc);
  if (wants_help(args) && (args.size() == 1)) {
    std::cout << it->usage << "\n";
    return kOk;
  }
  try {
    return it->run(args);
  } catch (const lapknot::InputError& e) {
    std::cerr << "lapknot " << name << ": " << e.what() << "\n";
    return e.source() == "command line" ? kUsage : kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "lapknot " << name << ": internal error: " << e.what() << "\n";
    return kInternal;
  }
}
