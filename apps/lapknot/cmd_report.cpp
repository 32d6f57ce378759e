// `lapknot report cohort`: the program director's export (CSV, JSON, self-contained HTML, xAPI).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/db/xapi.hpp"

namespace lapknot::cli::report_command {
namespace {

const std::string kHelp =
    std::string(
        "usage: lapknot report cohort --cohort COHORT --format csv|json|html|xapi [--out FILE]\n"
        "                             [--activity-base IRI] [--db PATH]\n\n"
        "Per trainee: proficiency status per exercise, attempts to proficiency, best and latest\n"
        "scores and learning curves (effective scores, 0-100).\n"
        "  csv   one row per trainee and exercise\n"
        "  json  the same data, nested, with every attempt of each learning curve\n"
        "  html  one self-contained file with tables and plots (learning curves, cohort\n"
        "        distribution per exercise); open it in any browser\n"
        "  xapi  a JSON array of xAPI 1.0.3 statements, one per attempt, for a learning record store\n\n"
        "options:\n"
        "  --out FILE           write there instead of standard output (replaced atomically)\n"
        "  --activity-base IRI  prefix of xAPI activity ids (default https://lapknot.example.org/xapi)\n") +
    kDbOptionHelp;

// Writes to FILE.tmp and renames, so an interrupted export never leaves half a report in FILE.
void write_file_atomically(const std::string& path, const std::string& content) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << content;
    out.flush();
    if (!out) throw InputError(path, "--out", "cannot write the report here (check the folder exists and is writable)");
  }
  std::error_code error;
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::filesystem::remove(temporary, error);
    throw InputError(path, "--out", "cannot replace the file: " + error.message());
  }
}

int cohort_report(Args args) {
  const std::string path = take_database_path(args);
  const std::string cohort = take_option(args, "--cohort");
  const std::string format = take_option(args, "--format");
  const std::string out_path = take_option(args, "--out");
  db::XapiOptions xapi;
  xapi.activity_base = take_option(args, "--activity-base", xapi.activity_base);
  expect_positionals(args, 0, "no positional arguments after `cohort`");
  if (cohort.empty()) throw InputError("command line", "--cohort", "is required; see `lapknot trainee list`");
  if (format != "csv" && format != "json" && format != "html" && format != "xapi") {
    throw InputError("command line", "--format", "expects csv, json, html or xapi");
  }
  if (xapi.activity_base.rfind("http://", 0) != 0 && xapi.activity_base.rfind("https://", 0) != 0) {
    throw InputError("command line", "--activity-base", "expects an http(s) IRI, e.g. https://lms.example.org/xapi");
  }
  while (!xapi.activity_base.empty() && xapi.activity_base.back() == '/') xapi.activity_base.pop_back();

  auto database = open_database(path, DatabaseUse::kRead);
  std::ostringstream text;
  std::size_t items = 0;
  if (format == "xapi") {
    const auto statements = db::xapi_statements(database, cohort, xapi);
    items = statements.size();
    text << db::export_json_text(statements) << "\n";
  } else {
    const auto report = db::build_cohort_report(database, cohort);
    items = report.trainees.size();
    if (format == "csv") db::write_csv(report, text);
    if (format == "json") text << db::export_json_text(db::to_json(report)) << "\n";
    if (format == "html") db::write_html(report, text);
  }
  if (out_path.empty()) {
    std::cout << text.str();
  } else {
    write_file_atomically(out_path, text.str());
    std::cout << "wrote " << out_path << " (" << format << ", " << items
              << (format == "xapi" ? " statements" : " trainees") << ", cohort " << cohort << ")\n";
  }
  return kOk;
}

int run(const Args& all) { return run_subcommand(all, kHelp, {{"cohort", cohort_report}}); }

}  // namespace

static Registrar report_command({"report", "cohort reports: csv, json, html, xapi (program directors)", kHelp, run});

}  // namespace lapknot::cli::report_command
