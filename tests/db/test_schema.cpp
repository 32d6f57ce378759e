// Migrations: a version-1 file (made with migration 1 only) is backed up and upgraded on open with
// its data kept; newer, foreign and damaged files are refused with messages naming the file.
#include "lapknot/db/schema.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::db {
namespace {

using SchemaTest = testing::ScratchDir;

// A database exactly as lapknot 1 would have left it: migration 1 only, rows written with raw SQL.
void make_version_1_database(const std::string& path, bool partial_osats = false) {
  SqliteConnection c(path, SqliteConnection::Mode::kReadWriteCreate);
  c.execute_script("PRAGMA foreign_keys = ON");
  apply_migrations(c, 0, 1);
  c.execute_script(R"sql(
    INSERT INTO trainees VALUES (1, 'S-001', 'Ada Lovelace', '2026-spring', '2026-01-05T08:00:00.000Z');
    INSERT INTO instructors VALUES (1, 'Dr. Halsted', '2026-01-05T08:00:00.000Z');
    INSERT INTO curricula VALUES (1, 'fls-knot-tying', '1.0', 'sha256:v1', 'c.json', '2026-01-05T08:00:00.000Z');
    INSERT INTO attempts VALUES (1, 1, 'square-knot', 'sha256:v1', '2026-01-05T09:00:00.000Z',
      '2026-01-05T09:01:52.300Z', 'rec/1.lkrec', 'crc:1', '{"time":{"value":112.3,"unit":"s"}}', 71.5, 1,
      'rubric-1', '{"cutoff_s":600}', 'square', '["double","single"]');
    INSERT INTO progress VALUES (1, 'square-knot', 'open', 1, 1, 1, NULL, '2026-01-05T09:01:52.300Z');
  )sql");
  if (partial_osats) {
    c.execute_script("INSERT INTO reviews (attempt_id, instructor_id, osats_1, comment, created_at) "
                     "VALUES (1, 1, 4, 'only one item', '2026-01-06T10:00:00.000Z')");
  } else {
    c.execute_script("INSERT INTO reviews VALUES (1, 1, 1, 4, 4, 3, 5, 4, 3, 4, 'steady hands', '2026-01-06T10:00:00.000Z')");
  }
}

TEST_F(SchemaTest, NewDatabaseIsAtTheCurrentVersion) {
  auto db = Database::open(file("new.db"));
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  EXPECT_FALSE(std::filesystem::exists(file("new.db.v0.bak"))) << "nothing to back up in a new file";
}

TEST_F(SchemaTest, Version1IsBackedUpMigratedAndKeepsItsData) {
  const std::string path = file("old.db");
  make_version_1_database(path);
  {
    auto db = Database::open(path);
    EXPECT_EQ(db.schema_version(), kSchemaVersion);
    auto trainee = db.find_trainee(1);
    ASSERT_TRUE(trainee);
    EXPECT_EQ(trainee->display_name, "Ada Lovelace");
    EXPECT_EQ(trainee->external_id, "S-001");
    auto attempt = db.get_attempt(1);
    ASSERT_TRUE(attempt);
    EXPECT_EQ(attempt->record.score, 71.5);
    EXPECT_EQ(attempt->record.metrics["time"]["value"], 112.3);
    EXPECT_EQ(attempt->record.device_left, "") << "devices were not recorded before version 2";
    EXPECT_EQ(std::chrono::duration<double>(attempt->record.ended_at - attempt->record.started_at).count(), 112.3);
    auto reviews = db.reviews_for_attempt(1);
    ASSERT_EQ(reviews.size(), 1u);
    EXPECT_EQ(reviews[0].osats_total(), 4 + 4 + 3 + 5 + 4 + 3 + 4);
    EXPECT_FALSE(reviews[0].override_score);
    auto progress = db.get_progress(1, "square-knot");
    ASSERT_TRUE(progress);
    EXPECT_EQ(progress->status, ProgressStatus::kOpen);
    // The new columns work on migrated rows: an override review on the old attempt.
    auto review = db.add_review({1, 1, std::nullopt, "re-rated", 80.0, ""});
    EXPECT_EQ(review.override_score, 80.0);
    EXPECT_EQ(db.get_attempt(1)->effective_score(), 80.0);
    EXPECT_EQ(db.get_attempt(1)->record.score, 71.5) << "the computed score is never replaced";
  }
  // The backup is the untouched version-1 file.
  const std::string backup = path + ".v1.bak";
  ASSERT_TRUE(std::filesystem::exists(backup));
  SqliteConnection copy(backup, SqliteConnection::Mode::kReadWrite);
  EXPECT_EQ(read_user_version(copy), 1);
  auto count = copy.prepare("SELECT count(*) FROM attempts");
  count.step();
  EXPECT_EQ(count.column_int(0), 1);
  // Reopening a current file migrates nothing and makes no second backup.
  Database::open(path);
  EXPECT_FALSE(std::filesystem::exists(backup + ".1"));
}

TEST_F(SchemaTest, FailedMigrationLeavesTheFileAtItsVersionWithABackup) {
  const std::string path = file("partial.db");
  make_version_1_database(path, /*partial_osats=*/true);  // legal in v1, refused by v2's CHECK
  try {
    Database::open(path);
    FAIL() << "migration should have failed";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(".v1.bak"), std::string::npos) << message;
  }
  SqliteConnection c(path, SqliteConnection::Mode::kReadWrite);
  EXPECT_EQ(read_user_version(c), 1) << "migration 2 must roll back as a whole";
}

TEST_F(SchemaTest, NewerVersionIsRefusedNamingFileAndVersions) {
  const std::string path = file("future.db");
  { Database::open(path); }
  {
    SqliteConnection c(path, SqliteConnection::Mode::kReadWrite);
    c.execute_script("PRAGMA user_version = " + std::to_string(kSchemaVersion + 1));
  }
  try {
    Database::open(path);
    FAIL() << "a newer schema was accepted";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("version " + std::to_string(kSchemaVersion + 1)), std::string::npos) << message;
    EXPECT_NE(message.find("(" + std::to_string(kSchemaVersion) + ")"), std::string::npos) << message;
  }
}

TEST_F(SchemaTest, ForeignSqliteFileAndNonDatabaseAreRefused) {
  const std::string foreign = file("other.db");
  {
    SqliteConnection c(foreign, SqliteConnection::Mode::kReadWriteCreate);
    c.execute_script("CREATE TABLE photos (id INTEGER)");
  }
  EXPECT_THROW(Database::open(foreign), InputError);
  const std::string text = file("notes.txt");
  std::ofstream(text) << "this is not a database, just some text that is long enough to have a header\n";
  try {
    Database::open(text);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a SQLite database"), std::string::npos) << e.what();
  }
}

TEST_F(SchemaTest, MissingFileIsNotCreatedWhenCreationIsOff) {
  OpenOptions options;
  options.create_if_missing = false;
  EXPECT_THROW(Database::open(file("absent.db"), options), InputError);
  EXPECT_FALSE(std::filesystem::exists(file("absent.db")));
}

TEST_F(SchemaTest, BadEnumTextWrittenBehindOurBackIsReportedOnOpen) {
  const std::string path = file("edited.db");
  {
    auto db = Database::open(path);
    auto t = db.add_trainee({"Ada", "c1", std::nullopt});
    db.set_progress({testing::progress_row(t.id, "square-knot", ProgressStatus::kOpen)});
  }
  {
    SqliteConnection c(path, SqliteConnection::Mode::kReadWrite);
    c.execute_script("PRAGMA ignore_check_constraints = ON; UPDATE progress SET status = 'mastered'");
  }
  try {
    Database::open(path);
    FAIL() << "bad status accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path);
    EXPECT_EQ(e.field(), "progress.status");
    EXPECT_NE(std::string(e.what()).find("'mastered'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("locked, open, proficient"), std::string::npos) << e.what();
  }
}

TEST_F(SchemaTest, QuickCheckPassesOnAHealthyFile) {
  const std::string path = file("ok.db");
  { Database::open(path).add_trainee({"Ada", "c1", std::nullopt}); }
  OpenOptions options;
  options.quick_check = true;
  EXPECT_NO_THROW(Database::open(path, options));
}


// ---- issue 28.8: damaged database contents ----------------------------------------------------

// A current file with a trainee, an attempt with a review (OSATS and an override) and its progress.
Id make_populated_database(const std::string& path) {
  auto db = Database::open(path);
  const auto trainee = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(testing::kTestCurriculum);
  const auto attempt = testing::make_attempt(trainee.id, "square-knot", 1);
  const Id id = db.insert_attempt(attempt, {testing::next_progress(std::nullopt, trainee.id, "square-knot", attempt.passed)});
  const auto instructor = db.add_instructor("Dr. Halsted");
  db.add_review({id, instructor.id, std::array<int, kOsatsItems>{4, 4, 3, 5, 4, 3, 4}, "steady", 80.0, ""});
  return id;
}

// Raw SQL as another tool would run it, past the CHECK constraints.
void edit_behind_our_back(const std::string& path, const char* sql) {
  SqliteConnection c(path, SqliteConnection::Mode::kReadWrite);
  c.execute_script("PRAGMA ignore_check_constraints = ON");
  c.execute_script(sql);
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

OpenOptions reader() {
  OpenOptions options;
  options.read_only = true;
  return options;
}

// Opening fails with an InputError naming the file and `field`, its message holding each fragment.
void expect_refused(const std::string& path, const OpenOptions& options, const std::string& field,
                    std::initializer_list<const char*> fragments) {
  try {
    Database::open(path, options);
    ADD_FAILURE() << path << (options.read_only ? " opened by a reader" : " opened by a writer");
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), path);
    EXPECT_EQ(e.field(), field) << e.what();
    for (const char* fragment : fragments) EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST_F(SchemaTest, MissingTableOrColumnIsNamedOnOpen) {
  // Before: SQLite's "no such table" was an internal error (exit 4) on every command.
  const std::string no_table = file("no-table.db"), no_column = file("no-column.db");
  make_populated_database(no_table);
  make_populated_database(no_column);
  edit_behind_our_back(no_table, "DROP TABLE attempt_scores");
  edit_behind_our_back(no_column, "ALTER TABLE reviews DROP COLUMN comment");
  for (const auto& options : {OpenOptions{}, reader()}) {
    expect_refused(no_table, options, "table attempt_scores", {"is missing", "restore it from a copy"});
    expect_refused(no_column, options, "reviews.comment", {"column is missing", "restore it from a copy"});
  }
}

TEST_F(SchemaTest, OutOfRangeReviewsAndInconsistentProgressAreNamedOnOpen) {
  // Before: only progress.status and the attempts were checked; a report showed a score of 500.
  struct Case {
    const char* name;
    const char* edit;
    const char* field;
    std::initializer_list<const char*> fragments;
  };
  const Case cases[] = {
      {"osats.db", "UPDATE reviews SET osats_3 = 9", "reviews.osats_3", {"review 1 has 9", "from 1 to 5"}},
      {"override.db", "UPDATE reviews SET override_score = 500", "reviews.override_score",
       {"review 1 has 500", "from 0 to 100"}},
      {"counts.db", "UPDATE progress SET total_passes = 5, attempts = 2", "progress.total_passes",
       {"row (trainee 1, exercise 'square-knot') has 5 with consecutive_passes", "and attempts 2"}},
      {"proficiency.db", "UPDATE progress SET attempts_to_proficiency = 7", "progress.attempts_to_proficiency",
       {"has 7 with attempts 1", "from 1 to the row's attempts"}},
      {"text.db", "UPDATE attempt_scores SET score = 'high'", "attempt_scores.score", {"'high'", "from 0 to 100"}},
  };
  for (const Case& c : cases) {
    const std::string path = file(c.name);
    const Id attempt = make_populated_database(path);
    if (std::string(c.name) == "text.db") {
      Database::open(path).add_rescore(attempt, {"rubric-2", 50.0, false, nlohmann::json::object(), {}});
    }
    edit_behind_our_back(path, c.edit);
    for (const auto& options : {OpenOptions{}, reader()}) {
      expect_refused(path, options, c.field, c.fragments);
      expect_refused(path, options, c.field, {"correct the row with the sqlite3 shell"});
    }
  }
}

TEST_F(SchemaTest, ValuesWrittenAfterOpenAreCheckedWhenReadBack) {
  const std::string path = file("later.db");
  const Id attempt = make_populated_database(path);
  auto db = Database::open(path);
  edit_behind_our_back(path, "UPDATE reviews SET override_score = 500; "
                             "UPDATE progress SET consecutive_passes = 3, total_passes = 3, attempts = 2");
  for (const auto& read : std::initializer_list<std::function<void()>>{
           [&] { db.get_attempt(attempt); }, [&] { db.list_attempts(); }, [&] { db.reviews_for_attempt(attempt); },
           [&] { db.get_progress(1, "square-knot"); }}) {
    try {
      read();
      ADD_FAILURE() << "a stored value out of its range was read back";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_EQ(e.source(), path);
      EXPECT_TRUE(e.field() == "reviews.override_score" || e.field() == "progress.total_passes") << message;
      EXPECT_NE(message.find("allowed: "), std::string::npos) << message;
    }
  }
}

TEST_F(SchemaTest, AWriterRefusesAFileThatQuickCheckReportsDamaged) {
  // Before: `train` stored a new attempt into a file whose index page was zeroed.
  const std::string path = file("damaged.db");
  make_populated_database(path);
  int page_size = 0, root_page = 0;
  {
    SqliteConnection c(path, SqliteConnection::Mode::kReadWrite);  // a reader would leave the WAL files behind
    auto size = c.prepare("PRAGMA page_size");
    size.step();
    page_size = static_cast<int>(size.column_int(0));
    auto root = c.prepare("SELECT rootpage FROM sqlite_master WHERE name = 'trainees_by_cohort'");
    ASSERT_TRUE(root.step());
    root_page = static_cast<int>(root.column_int(0));
  }
  ASSERT_FALSE(std::filesystem::exists(path + "-wal")) << "the last close checkpoints the WAL";
  {
    std::fstream bytes(path, std::ios::in | std::ios::out | std::ios::binary);
    bytes.seekp(static_cast<std::streamoff>(page_size) * (root_page - 1));
    const std::string zeros(static_cast<std::size_t>(page_size), '\0');
    bytes.write(zeros.data(), page_size);
  }
  const std::string before = file_bytes(path);
  expect_refused(path, OpenOptions{}, "PRAGMA quick_check", {"damaged", "lapknot writes nothing into it"});
  OpenOptions existing;
  existing.create_if_missing = false;
  expect_refused(path, existing, "PRAGMA quick_check", {"restore it from a copy"});
  EXPECT_EQ(file_bytes(path), before) << "the refusing writer changed the file";
}

TEST_F(SchemaTest, AReaderNeverTurnsAnEmptyFileIntoADatabase) {
  // Before: `lapknot review list` on a 0-byte file made it a lapknot database.
  const std::string path = file("empty.db");
  std::ofstream{path};
  expect_refused(path, reader(), "", {"is empty", "create one with `lapknot trainee add`"});
  EXPECT_EQ(std::filesystem::file_size(path), 0u);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir_), std::filesystem::directory_iterator()), 1)
      << "the reader made another file";
  expect_refused(file("absent.db"), reader(), "", {"no lapknot database here"});
  EXPECT_FALSE(std::filesystem::exists(file("absent.db")));
}

TEST_F(SchemaTest, AReaderChangesNoFileAndReadsAnOlderVersionFromACopyInMemory) {
  const std::string current = file("current.db");
  make_populated_database(current);
  const std::string current_bytes = file_bytes(current);
  {
    auto db = Database::open(current, reader());
    EXPECT_EQ(db.list_attempts().size(), 1u);
    EXPECT_THROW(db.add_trainee({"Bob", "c1", std::nullopt}), SqliteError) << "a reader wrote";
  }
  EXPECT_EQ(file_bytes(current), current_bytes);

  const std::string old = file("old.db");
  make_version_1_database(old);
  const std::string old_bytes = file_bytes(old);
  {
    auto db = Database::open(old, reader());
    EXPECT_EQ(db.schema_version(), kSchemaVersion) << "the copy is migrated";
    ASSERT_TRUE(db.get_attempt(1));
    EXPECT_EQ(db.get_attempt(1)->record.score, 71.5);
    EXPECT_EQ(db.get_progress(1, "square-knot")->attempts, 1);
    EXPECT_EQ(db.reviews_for_attempt(1).size(), 1u);
    EXPECT_THROW(db.add_trainee({"Bob", "c1", std::nullopt}), SqliteError) << "a write went into the copy";
  }
  EXPECT_EQ(file_bytes(old), old_bytes);
  EXPECT_FALSE(std::filesystem::exists(old + ".v1.bak")) << "a reader made a backup";
  SqliteConnection c(old, SqliteConnection::Mode::kReadOnly);
  EXPECT_EQ(read_user_version(c), 1);
}

// Version 3 adds the progress counts' CHECKs by rebuilding the table. A version-2 file keeps its
// rows; one whose counts disagree (legal in version 2) is refused by name before any migration.
void make_version_2_database(const std::string& path, int total_passes) {
  SqliteConnection c(path, SqliteConnection::Mode::kReadWriteCreate);
  c.execute_script("PRAGMA foreign_keys = ON");
  apply_migrations(c, 0, 2);
  c.execute_script("INSERT INTO trainees VALUES (1, NULL, 'Ada', 'c1', '2026-01-05T08:00:00.000Z')");
  const std::string row = "INSERT INTO progress VALUES (1, 'square-knot', 'proficient', 3, " +
                          std::to_string(total_passes) + ", 4, 4, '2026-01-05T09:00:00.000Z')";
  c.execute_script(row.c_str());
}

TEST_F(SchemaTest, Version2ProgressIsRebuiltWithTheCountChecks) {
  const std::string path = file("v2.db");
  make_version_2_database(path, 3);
  {
    auto db = Database::open(path);
    EXPECT_EQ(db.schema_version(), kSchemaVersion);
    const auto progress = db.get_progress(1, "square-knot");
    ASSERT_TRUE(progress);
    EXPECT_EQ(progress->total_passes, 3);
    EXPECT_EQ(progress->attempts_to_proficiency, 4);
    // The table now refuses counts that disagree, even from raw SQL.
    EXPECT_THROW(db.connection().execute_script("UPDATE progress SET total_passes = 9"), SqliteError);
    EXPECT_THROW(db.connection().execute_script("UPDATE progress SET attempts_to_proficiency = 0"), SqliteError);
    EXPECT_THROW(db.set_progress({testing::progress_row(1, "e", ProgressStatus::kOpen, 0, 0, 2, 3)}), InputError);
  }
  EXPECT_TRUE(std::filesystem::exists(path + ".v2.bak"));

  const std::string bad = file("v2-bad.db");
  make_version_2_database(bad, 5);  // 5 passes in 4 attempts
  expect_refused(bad, OpenOptions{}, "progress.total_passes", {"has 5 with consecutive_passes 3 and attempts 4"});
  SqliteConnection c(bad, SqliteConnection::Mode::kReadOnly);
  EXPECT_EQ(read_user_version(c), 2);
  EXPECT_FALSE(std::filesystem::exists(bad + ".v2.bak")) << "nothing to back up: nothing was changed";
}

}  // namespace
}  // namespace lapknot::db
