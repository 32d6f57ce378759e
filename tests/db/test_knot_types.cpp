// attempts.knot_type holds one spelling per knot type (schema version 9, common/knot_type.hpp), on
// both engines: migration 9 rewrites a version-8 database's "none" and "" (and the "surgeons" the
// old header documented) and keeps every other row; every KnotType is stored as its spelling and
// read back as itself; a spelling that is no knot type is refused, naming attempts.knot_type.
#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/common/knot_type.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/schema.hpp"
#include "lapknot/db/sqlite.hpp"

namespace lapknot::db {
namespace {

using testing::kTestCurriculum;
using testing::make_attempt;

class KnotTypeColumnTest : public testing::BackendTest {
 protected:
  // Attempt n of trainee 1 (the n-th row: its id is n) with this knot_type, in raw SQL.
  static std::string attempt_sql(int n, const std::string& knot_type, const std::string& curriculum_hash = "h1") {
    return testing::attempt_row_sql(n, "square-knot", curriculum_hash, "50, 0", "{}", knot_type);
  }
  static std::string stored_spelling(Connection& c, int id) {
    auto s = c.prepare("SELECT knot_type FROM attempts WHERE id = " + std::to_string(id));
    EXPECT_TRUE(s.step()) << "attempt " << id;
    return s.column_text(0);
  }
};

TEST_P(KnotTypeColumnTest, AVersion8DatabaseIsMigratedToTheOneSpelling) {
  {
    auto c = raw_connection();
    apply_migrations(*c, 0, 8);
    c->execute_script(testing::kTraineeAndCurriculumSql + attempt_sql(1, "none") + attempt_sql(2, "") +
                      attempt_sql(3, "surgeons") + attempt_sql(4, "square") + attempt_sql(5, "too-complex"));
  }
  auto db = Database::open(target_);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  const std::pair<int, KnotType> expected[] = {{1, KnotType::kUnknot},
                                               {2, KnotType::kUnknot},
                                               {3, KnotType::kSurgeon},
                                               {4, KnotType::kSquare},
                                               {5, KnotType::kTooComplex}};
  for (const auto& [id, type] : expected) {
    const auto attempt = db.get_attempt(id);
    ASSERT_TRUE(attempt) << id;
    EXPECT_EQ(attempt->record.knot_type, type) << "attempt " << id;
    EXPECT_EQ(stored_spelling(db.connection(), id), to_string(type)) << "attempt " << id << " is rewritten in the file";
    EXPECT_DOUBLE_EQ(attempt->record.score, 50.0) << "the rest of the row is kept";
  }
  if (!postgres()) {
    SqliteConnection backup(target_ + ".v8.bak", SqliteConnection::Mode::kReadOnly);
    EXPECT_EQ(read_user_version(backup), 8);
    EXPECT_EQ(stored_spelling(backup, 1), "none") << "the backup is the version-8 file";
  }
}

TEST_P(KnotTypeColumnTest, EveryKnotTypeIsStoredAsItsSpellingAndReadBack) {
  auto db = Database::open(target_);
  db.register_curriculum(kTestCurriculum);
  const auto ada = db.add_trainee({"Ada", "2026", std::nullopt});
  int n = 0;
  for (const KnotType type : kKnotTypes) {
    AttemptRecord record = make_attempt(ada.id, "square-knot", ++n);
    record.knot_type = type;
    const Id id = db.insert_attempt(record, {});
    EXPECT_EQ(db.get_attempt(id)->record.knot_type, type) << to_string(type);
    EXPECT_EQ(stored_spelling(db.connection(), static_cast<int>(id)), to_string(type));
  }
}

// PostgreSQL refuses the old spelling with the CHECK migration 9 adds; SQLite has no CHECK on the
// column (it cannot add one without rebuilding attempts), so a row written past lapknot is refused
// when it is read and when the file is next opened, both naming attempts.knot_type and the spellings.
TEST_P(KnotTypeColumnTest, AnOldSpellingWrittenAfterTheMigrationIsRefused) {
  auto db = Database::open(target_);
  db.register_curriculum(kTestCurriculum);
  db.add_trainee({"Ada", "2026", std::nullopt});
  const std::string old_row = attempt_sql(1, "none", kTestCurriculum.content_hash);
  if (postgres()) {
    EXPECT_THROW(db.connection().execute_script(old_row), DatabaseError);
    return;
  }
  db.connection().execute_script(old_row);
  const auto expect_refused = [](const std::function<void()>& body) {
    try {
      body();
      ADD_FAILURE() << "the spelling 'none' was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "attempts.knot_type") << e.what();
      const std::string what = e.what();
      EXPECT_NE(what.find("attempt 1 has 'none'"), std::string::npos) << what;
      EXPECT_NE(what.find("allowed: unknot, overhand, square"), std::string::npos) << what;
    }
  };
  expect_refused([&] { db.get_attempt(1); });
  expect_refused([&] { Database::open(target_); });
}

LAPKNOT_ON_BOTH_BACKENDS(KnotTypeColumnTest);

}  // namespace
}  // namespace lapknot::db
