// Attempt status (schema version 7, issue 22.5): complete, incomplete or invalid, with the reason,
// on both engines: migration 7 gives a version-6 database's rows their status from what they
// stored, the status round-trips, a value outside the three is named on open and on read, and the
// reports and exports carry it (an invalid attempt counts neither as a pass nor as a score).
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <sstream>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/db/schema.hpp"
#include "lapknot/db/sqlite.hpp"
#include "lapknot/db/xapi.hpp"

namespace lapknot::db {
namespace {

using testing::kTestCurriculum;
using testing::make_attempt;

using AttemptStatusTest = testing::BackendTest;
LAPKNOT_ON_BOTH_BACKENDS(AttemptStatusTest);

// A version-6 attempt row with this score breakdown (raw SQL, as lapknot 6 wrote them).
std::string version_6_attempt(int n, const std::string& breakdown) {
  return testing::attempt_row_sql(n, "thread-handling", "h1", n == 1 ? "88.5, 1" : "0, 0", breakdown, "none");
}

TEST_P(AttemptStatusTest, AVersion6DatabaseGetsEachAttemptsStatusFromWhatItStored) {
  {
    auto c = raw_connection();
    apply_migrations(*c, 0, 6);
    c->execute_script(
        testing::kTraineeAndCurriculumSql +
        // 1: complete, with reasons of its own; 2: ended early by the trainee (train's reason first);
        // 3: "reasons" not an array; 4: no reasons at all; 5: the phrase not at the end of a reason.
        version_6_attempt(1, R"({"reasons": ["time 12.0 s against 600 s"]})") +
        version_6_attempt(2, R"({"reasons": ["ended by the trainee (SIGINT) at 3.214 s: the attempt is incomplete", "no knot"]})") +
        version_6_attempt(3, R"({"reasons": "ended: the attempt is incomplete"})") + version_6_attempt(4, "{}") +
        version_6_attempt(5, R"({"reasons": ["x: the attempt is incomplete, or not"]})"));
  }
  auto db = Database::open(target_);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  const std::vector<std::pair<AttemptStatus, std::string>> expected = {
      {AttemptStatus::kComplete, ""},
      {AttemptStatus::kIncomplete, "ended by the trainee (SIGINT) at 3.214 s"},
      {AttemptStatus::kComplete, ""},
      {AttemptStatus::kComplete, ""},
      {AttemptStatus::kComplete, ""}};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const auto attempt = db.get_attempt(static_cast<Id>(i + 1));
    ASSERT_TRUE(attempt);
    EXPECT_EQ(attempt->record.status, expected[i].first) << "attempt " << i + 1;
    EXPECT_EQ(attempt->record.status_reason, expected[i].second) << "attempt " << i + 1;
  }
  EXPECT_EQ(db.get_attempt(1)->record.score, 88.5) << "the rest of the row is kept";
  // The new column keeps its rule: a fourth value is refused by the engine itself.
  EXPECT_THROW(db.connection().execute_script("UPDATE attempts SET status = 'aborted' WHERE id = 1"), DatabaseError);
}

TEST_P(AttemptStatusTest, EachStatusRoundTripsWithItsReason) {
  auto db = Database::open(target_);
  db.register_curriculum(kTestCurriculum);
  const auto ada = db.add_trainee({"Ada", "c1", std::nullopt});
  AttemptRecord invalid = make_attempt(ada.id, "thread-handling", 1);
  invalid.status = AttemptStatus::kInvalid;
  invalid.status_reason = "the simulator stopped the attempt (fault limit): physics NaN at solve at 2.000 s";
  AttemptRecord incomplete = make_attempt(ada.id, "thread-handling", 2);
  incomplete.status = AttemptStatus::kIncomplete;
  incomplete.status_reason = "ended by the trainee (SIGTERM) at 1.500 s";
  const Id a = db.insert_attempt(invalid, {});
  const Id b = db.insert_attempt(incomplete, {});
  const Id c = db.insert_attempt(make_attempt(ada.id, "thread-handling", 3), {});
  EXPECT_EQ(db.get_attempt(a)->record.status, AttemptStatus::kInvalid);
  EXPECT_EQ(db.get_attempt(a)->record.status_reason, invalid.status_reason);
  EXPECT_EQ(db.get_attempt(b)->record.status, AttemptStatus::kIncomplete);
  EXPECT_EQ(db.get_attempt(b)->record.status_reason, incomplete.status_reason);
  EXPECT_EQ(db.get_attempt(c)->record.status, AttemptStatus::kComplete);
  EXPECT_EQ(db.get_attempt(c)->record.status_reason, "");
  testing::expect_attempt_matches(db.get_attempt(a)->record);
}

// A SQLite file written with its checks off: the unknown status is named on open (table, column,
// row, value and the allowed values), and again when read back after the open.
TEST_P(AttemptStatusTest, AnUnknownStatusIsNamedWithTableColumnAndAllowedValues) {
  if (postgres()) GTEST_SKIP() << "PostgreSQL enforces the CHECK at all times (the round trip above runs on it)";
  {
    auto db = Database::open(target_);
    db.register_curriculum(kTestCurriculum);
    const auto ada = db.add_trainee({"Ada", "c1", std::nullopt});
    db.insert_attempt(make_attempt(ada.id, "thread-handling", 1), {});
  }
  const auto poke = [&](const char* value) {
    SqliteConnection c(target_, SqliteConnection::Mode::kReadWriteCreate);
    c.execute_script("PRAGMA ignore_check_constraints = ON");
    c.prepare("UPDATE attempts SET status = ?1").bind(1, std::string(value)).run();
  };
  poke("aborted");
  try {
    Database::open(target_);
    FAIL() << "an unknown status must be refused";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("attempts.status"), std::string::npos) << message;
    EXPECT_NE(message.find("attempt 1 has 'aborted'"), std::string::npos) << message;
    EXPECT_NE(message.find("allowed: complete, incomplete, invalid"), std::string::npos) << message;
  }
  poke("complete");
  auto db = Database::open(target_);
  poke("Invalid");
  try {
    db.get_attempt(1);
    FAIL() << "a value written after the open must be refused when read";
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("attempts.status: attempt 1 has 'Invalid'; allowed: complete, incomplete, invalid"),
              std::string::npos)
        << message;
  }
}

TEST_P(AttemptStatusTest, ReportsAndExportsCarryTheStatusAndLeaveInvalidAttemptsUncounted) {
  auto db = Database::open(target_);
  db.register_curriculum(kTestCurriculum);
  const auto ada = db.add_trainee({"Ada", "c1", std::nullopt});
  // 1: a pass (score 37 * 2 % 101 = 74 >= 50); 2: invalid, with a "passing" score that must not count;
  // 3: incomplete.
  db.insert_attempt(make_attempt(ada.id, "thread-handling", 2), {});
  AttemptRecord invalid = make_attempt(ada.id, "thread-handling", 4);  // score 47: raised to a pass below
  invalid.score = 99;
  invalid.passed = true;
  invalid.status = AttemptStatus::kInvalid;
  invalid.status_reason = "the simulator stopped the attempt (recording failed)";
  const Id invalid_id = db.insert_attempt(invalid, {});
  AttemptRecord incomplete = make_attempt(ada.id, "thread-handling", 5);
  incomplete.score = 0;
  incomplete.passed = false;
  incomplete.status = AttemptStatus::kIncomplete;
  incomplete.status_reason = "ended by the trainee (SIGINT) at 1.000 s";
  db.insert_attempt(incomplete, {});

  const CohortReport report = build_cohort_report(db, "c1");
  ASSERT_EQ(report.trainees.size(), 1u);
  const ExerciseSummary& row = report.trainees[0].exercises.at(0);
  EXPECT_EQ(row.attempts, 3);
  EXPECT_EQ(row.invalid, 1);
  EXPECT_EQ(row.passes, 1) << "the invalid attempt's pass is not the trainee's";
  EXPECT_EQ(*row.best_score, 74.0) << "nor is its score";
  EXPECT_EQ(*row.latest_score, 0.0);

  std::ostringstream csv;
  write_csv(report, csv);
  EXPECT_NE(csv.str().find(",learning_curve,invalid_attempts\n"), std::string::npos) << csv.str();
  EXPECT_NE(csv.str().find(",74.00;invalid;0.00,1\n"), std::string::npos) << csv.str();

  const nlohmann::json json = to_json(report);
  const auto& curve = json["trainees"][0]["exercises"][0]["learning_curve"];
  ASSERT_EQ(curve.size(), 3u);
  EXPECT_EQ(curve[0]["status"], "complete");
  EXPECT_EQ(curve[1]["status"], "invalid");
  EXPECT_EQ(curve[1]["status_reason"], invalid.status_reason);
  EXPECT_EQ(curve[2]["status"], "incomplete");
  EXPECT_EQ(json["trainees"][0]["exercises"][0]["invalid_attempts"], 1);

  std::ostringstream html;
  write_html(report, html);
  EXPECT_NE(html.str().find("attempt " + std::to_string(invalid_id) + ": invalid (the simulator stopped the attempt "
                                                                       "(recording failed)), not counted"),
            std::string::npos);

  const nlohmann::json statements = xapi_statements(db, "c1", XapiOptions{});
  ASSERT_EQ(statements.size(), 3u);
  const std::string base = XapiOptions{}.activity_base;
  for (const auto& s : statements) {
    const bool is_invalid = s["verb"]["id"] == "http://adlnet.gov/expapi/verbs/terminated";
    EXPECT_EQ(s["result"]["completion"], !is_invalid);
    EXPECT_EQ(s["result"].contains("score"), !is_invalid) << s.dump();
    EXPECT_EQ(s["result"].contains("success"), !is_invalid) << s.dump();
    EXPECT_EQ(s["result"]["extensions"].contains(base + "/extensions/attempt-status"), is_invalid) << s.dump();
    if (is_invalid) {
      EXPECT_EQ(s["result"]["extensions"][base + "/extensions/attempt-status"]["reason"], invalid.status_reason);
    }
  }
  EXPECT_EQ(std::count_if(statements.begin(), statements.end(),
                          [](const nlohmann::json& s) { return s["verb"]["id"] == "http://adlnet.gov/expapi/verbs/terminated"; }),
            1);
}

}  // namespace
}  // namespace lapknot::db
