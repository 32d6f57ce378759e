// Migrations: a version-1 file (made with migration 1 only) is backed up and upgraded on open with
// its data kept; newer, foreign and damaged files are refused with messages naming the file.
#include "lapknot/db/schema.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::db {
namespace {

using SchemaTest = testing::ScratchDir;

// A database exactly as lapknot 1 would have left it: migration 1 only, rows written with raw SQL.
void make_version_1_database(const std::string& path, bool partial_osats = false) {
  Connection c(path, Connection::Mode::kReadWriteCreate);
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
    EXPECT_EQ(db.schema_version(), 2);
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
    auto review = db.add_review({1, 1, std::nullopt, "re-rated", 80.0});
    EXPECT_EQ(review.override_score, 80.0);
    EXPECT_EQ(db.get_attempt(1)->effective_score(), 80.0);
    EXPECT_EQ(db.get_attempt(1)->record.score, 71.5) << "the computed score is never replaced";
  }
  // The backup is the untouched version-1 file.
  const std::string backup = path + ".v1.bak";
  ASSERT_TRUE(std::filesystem::exists(backup));
  Connection copy(backup, Connection::Mode::kReadWrite);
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
  Connection c(path, Connection::Mode::kReadWrite);
  EXPECT_EQ(read_user_version(c), 1) << "migration 2 must roll back as a whole";
}

TEST_F(SchemaTest, NewerVersionIsRefusedNamingFileAndVersions) {
  const std::string path = file("future.db");
  { Database::open(path); }
  {
    Connection c(path, Connection::Mode::kReadWrite);
    c.execute_script("PRAGMA user_version = 9");
  }
  try {
    Database::open(path);
    FAIL() << "a newer schema was accepted";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find("version 9"), std::string::npos) << message;
    EXPECT_NE(message.find("(" + std::to_string(kSchemaVersion) + ")"), std::string::npos) << message;
  }
}

TEST_F(SchemaTest, ForeignSqliteFileAndNonDatabaseAreRefused) {
  const std::string foreign = file("other.db");
  {
    Connection c(foreign, Connection::Mode::kReadWriteCreate);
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
    Connection c(path, Connection::Mode::kReadWrite);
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

}  // namespace
}  // namespace lapknot::db
