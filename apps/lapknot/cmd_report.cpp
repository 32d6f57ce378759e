// `lapknot report cohort`: the program director's export (CSV, JSON, self-contained HTML, xAPI).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/db/xapi.hpp"
#include "lapknot/web/lrs.hpp"

namespace lapknot::cli::report_command {
namespace {

const std::string kHelp =
    std::string(
        "usage: lapknot report cohort --cohort COHORT --format csv|json|html|xapi [--out FILE]\n"
        "                             [--activity-base IRI] [--account-home-page URL] [--db PATH]\n"
        "       lapknot report xapi --cohort COHORT --lrs URL [--activity-base IRI] [--account-home-page URL]\n"
        "                           [--db PATH]\n\n"
        "Per trainee: proficiency status per exercise, attempts to proficiency, best and latest\n"
        "scores and learning curves (effective scores, 0-100).\n"
        "  csv   one row per trainee and exercise\n"
        "  json  the same data, nested, with every attempt of each learning curve\n"
        "  html  one self-contained file with tables and plots (learning curves, cohort\n"
        "        distribution per exercise); open it in any browser\n"
        "  xapi  a JSON array of xAPI 1.0.3 statements, one per attempt, for a learning record store\n"
        "`report xapi` sends the cohort's statements to the LRS whose xAPI endpoint is URL (POST\n"
        "URL/statements, batches of 50, retried; idempotent by statement id), with a voiding\n"
        "statement for each earlier result an override or rescore superseded. Credentials come from\n"
        "LAPKNOT_LRS_AUTH=KEY:SECRET (HTTP Basic), never the command line.\n\n"
        "options:\n"
        "  --out FILE           write there instead of standard output (replaced atomically)\n"
        "  --activity-base IRI  prefix of xAPI activity ids (default https://lapknot.example.org/xapi)\n"
        "  --account-home-page URL  the system that knows trainees' ids, actor.account.homePage\n"
        "                       (default https://lapknot.example.org)\n") +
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

// --activity-base and --account-home-page: http(s) IRIs, without a trailing slash.
db::XapiOptions take_xapi_options(Args& args) {
  db::XapiOptions xapi;
  xapi.activity_base = take_option(args, "--activity-base", xapi.activity_base);
  xapi.account_home_page = take_option(args, "--account-home-page", xapi.account_home_page);
  for (auto [option, value] : {std::pair{"--activity-base", &xapi.activity_base},
                               std::pair{"--account-home-page", &xapi.account_home_page}}) {
    if (value->rfind("http://", 0) != 0 && value->rfind("https://", 0) != 0) {
      throw InputError("command line", option, "expects an http(s) IRI, e.g. https://lms.example.org/xapi");
    }
    while (!value->empty() && value->back() == '/') value->pop_back();
  }
  return xapi;
}

int xapi_to_lrs(Args args) {
  const std::string path = take_database_path(args);
  const std::string cohort = take_option(args, "--cohort");
  web::LrsOptions lrs;
  lrs.endpoint = take_option(args, "--lrs");
  if (!take_option(args, "--auth").empty()) {
    throw InputError("command line", "--auth",
                     "credentials never go on the command line (every user of the machine can read it); set "
                     "LAPKNOT_LRS_AUTH=KEY:SECRET");
  }
  const db::XapiOptions xapi = take_xapi_options(args);
  expect_positionals(args, 0, "no positional arguments after `xapi`");
  if (cohort.empty()) throw InputError("command line", "--cohort", "is required; see `lapknot trainee list`");
  if (lrs.endpoint.empty()) throw InputError("command line", "--lrs", "is required: the LRS's xAPI endpoint URL");
  if (const char* auth = std::getenv("LAPKNOT_LRS_AUTH")) lrs.basic_auth = auth;
  auto database = open_database(path, DatabaseUse::kRead);
  nlohmann::json statements;
  std::size_t voiding = 0;
  database.read_snapshot([&] {
    statements = db::xapi_statements(database, cohort, xapi);
    const auto voids = db::xapi_voiding_statements(database, cohort, xapi);
    voiding = voids.size();
    for (const auto& v : voids) statements.push_back(v);
  });
  const auto summary = web::send_statements(statements, lrs);
  std::cout << "sent " << summary.sent << " statements to " << lrs.endpoint << " (" << summary.already_there
            << " already there; " << voiding << " of the " << statements.size() << " void superseded results; "
            << summary.requests << " requests), cohort " << cohort << "\n";
  return kOk;
}

int cohort_report(Args args) {
  const std::string path = take_database_path(args);
  const std::string cohort = take_option(args, "--cohort");
  const std::string format = take_option(args, "--format");
  const std::string out_path = take_option(args, "--out");
  const db::XapiOptions xapi = take_xapi_options(args);
  expect_positionals(args, 0, "no positional arguments after `cohort`");
  if (cohort.empty()) throw InputError("command line", "--cohort", "is required; see `lapknot trainee list`");
  if (format != "csv" && format != "json" && format != "html" && format != "xapi") {
    throw InputError("command line", "--format", "expects csv, json, html or xapi");
  }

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

int run(const Args& all) { return run_subcommand(all, kHelp, {{"cohort", cohort_report}, {"xapi", xapi_to_lrs}}); }

}  // namespace

static Registrar report_command({"report", "cohort reports: csv, json, html, xapi (program directors)", kHelp, run});

}  // namespace lapknot::cli::report_command
