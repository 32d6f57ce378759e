// `lapknot db migrate`: a site's history into the programme's central database (db/transfer.hpp).
#include <chrono>
#include <filesystem>
#include <iostream>
#include <set>

#include "command.hpp"
#include "db_cli.hpp"
#include "lapknot/db/transfer.hpp"
#include "recordings_cli.hpp"
#include "training_cli.hpp"

namespace lapknot::cli::db_command {
namespace {

const std::string kHelp =
    "usage: lapknot db migrate --from SOURCE --to DESTINATION\n"
    "       lapknot db recordings [--db TARGET]\n"
    "       lapknot db orphans [--db PATH] [--remove] [--older-than MINUTES]\n\n"
    "migrate  copies every curriculum, trainee, instructor, attempt, rescore, review and progress row\n"
    "         of SOURCE into DESTINATION, usually a site's SQLite file into the programme's central\n"
    "         PostgreSQL: lapknot db migrate --from lapknot.db --to postgresql://USER@HOST/DBNAME\n"
    "         Rows already in DESTINATION (matched by content hash, external id or name, times and\n"
    "         checksums, never by number) are left alone, so running it twice copies nothing twice.\n"
    "         One transaction: if it fails, DESTINATION is unchanged. SOURCE is only read. Either may\n"
    "         be a SQLite file or a PostgreSQL target (postgresql://USER@HOST[:PORT]/DBNAME or a libpq\n"
    "         connection string; the password from PGPASSWORD or ~/.pgpass, never the command line).\n"
    "         The attempts keep their recording paths; a PostgreSQL DESTINATION also gets a copy of\n"
    "         each recording found at its path from here (run it where the recordings are).\n"
    "recordings  stores in a PostgreSQL database the recordings of its attempts that it lacks and\n"
    "         this machine has (e.g. after a train was interrupted between the attempt and its copy),\n"
    "         so that rescore and review show --pictures work from any machine.\n"
    "orphans  lists the recordings in the database's recordings folder (PATH.recordings/, or\n"
    "         ./lapknot-recordings/ for PostgreSQL) that no stored attempt names: sessions killed\n"
    "         before their attempt was stored. --remove deletes those last written more than\n"
    "         --older-than minutes ago (default 60, 1-525600), so that a session still being\n"
    "         recorded is never touched; newer ones are listed as possibly in progress.\n";

void print_upload(const RecordingUpload& upload) {
  std::cout << "recordings: " << upload.stored << " stored, " << upload.already_there << " already there, "
            << upload.not_here << " not on this machine (or changed since)\n";
}

int migrate(Args args) {
  const std::string from = take_option(args, "--from");
  const std::string to = take_option(args, "--to");
  expect_positionals(args, 0, "no positional arguments");
  if (from.empty()) throw InputError("command line", "--from", "is required (the database to copy, e.g. lapknot.db)");
  if (to.empty()) throw InputError("command line", "--to", "is required (e.g. postgresql://USER@HOST/DBNAME)");
  if (from == to) throw InputError("command line", "--to", "is the same database as --from");
  auto source = open_database(from, DatabaseUse::kRead);
  auto destination = open_database(to, DatabaseUse::kCreate);
  const db::TransferSummary summary = db::copy_history(source, destination);
  std::cout << "migrated " << source.path() << " into " << destination.path() << "\n" << summary.text();
  if (destination.backend() == db::Backend::kPostgres) print_upload(upload_recordings(destination, records_of(source.list_attempts())));
  return kOk;
}

int recordings(Args args) {
  const std::string path = take_database_path(args);
  expect_positionals(args, 0, "no positional arguments");
  auto database = open_database(path, DatabaseUse::kWrite);
  if (database.backend() != db::Backend::kPostgres) {
    throw InputError("command line", "--db", "a SQLite file keeps its recordings beside it; give the PostgreSQL target");
  }
  print_upload(upload_recordings(database, records_of(database.list_attempts())));
  return kOk;
}

int orphans(Args args) {
  namespace fs = std::filesystem;
  const std::string path = take_database_path(args);
  const bool remove = take_flag(args, "--remove");
  const std::string older_text = take_option(args, "--older-than", "60");
  expect_positionals(args, 0, "no positional arguments");
  const auto older_than_min = parse_whole_number(older_text);
  if (!older_than_min || *older_than_min < 1 || *older_than_min > 525600) {
    throw InputError("command line", "--older-than", "expects a whole number of minutes from 1 to 525600, got '" + older_text + "'");
  }
  auto database = open_database(path, remove ? DatabaseUse::kWrite : DatabaseUse::kRead);
  const fs::path folder = recordings_dir(path);
  std::set<fs::path> named;
  std::error_code ec;
  for (const auto& a : database.list_attempts()) named.insert(fs::weakly_canonical(a.record.recording_path, ec));
  long listed = 0, removed = 0, recent = 0;
  if (fs::is_directory(folder)) {
    const auto now = fs::file_time_type::clock::now();
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (!entry.is_regular_file() || entry.path().extension() != ".lkrec") continue;
      if (named.count(fs::weakly_canonical(entry.path(), ec))) continue;
      ++listed;
      const bool old_enough = now - entry.last_write_time() > std::chrono::minutes(*older_than_min);
      if (!old_enough) ++recent;
      std::cout << entry.path().string() << (old_enough ? "" : "  (written in the last " + older_text + " min: in progress?)");
      if (remove && old_enough) {
        fs::remove(entry.path());
        ++removed;
        std::cout << "  removed";
      }
      std::cout << "\n";
    }
  }
  std::cout << "orphan recordings in " << folder.string() << ": " << listed << " (" << recent << " recent)";
  if (remove) std::cout << ", " << removed << " removed";
  std::cout << "\n";
  return kOk;
}

int run(const Args& all) {
  return run_subcommand(all, kHelp, {{"migrate", migrate}, {"recordings", recordings}, {"orphans", orphans}});
}

}  // namespace

const Registrar registrar({"db", "database tools: a site's history and recordings into the central database", kHelp, run});

}  // namespace lapknot::cli::db_command
