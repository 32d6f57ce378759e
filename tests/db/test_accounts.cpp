// Users, cohorts, the audit log and override reasons (schema version 5, accounts.cpp), on both
// engines; migration 5 keeping a version-4 database's rows, migration 6 (rescores audited)
// keeping a version-5 database's audit log, and migration 8 (login sessions) keeping a version-7
// database's rows; sessions stored by hash, expired and cleaned.
#include <gtest/gtest.h>

#include <chrono>
#include <memory>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/schema.hpp"
#include "lapknot/db/sqlite.hpp"

namespace lapknot::db {
namespace {

using testing::kTestCurriculum;
using testing::make_attempt;

constexpr const char* kHash = "$argon2id$v=19$m=8,t=1,p=1$c2FsdHNhbHQ$aGFzaGhhc2hoYXNoaGFzaA";

// Raw SQL for an older schema: trainee 1, curriculum h1 and attempt 1 (61.5, passed, rubric-1).
const std::string kOneAttempt =
    "INSERT INTO trainees (display_name, cohort, created_at) VALUES ('Ada', 'c1', '2026-01-05T08:00:00.000Z');"
    "INSERT INTO curricula (name, version, content_hash, path, loaded_at) "
    "  VALUES ('fls', '1', 'h1', 'c.json', '2026-01-05T08:00:00.000Z');"
    "INSERT INTO attempts (trainee_id, exercise_id, curriculum_hash, started_at, ended_at, recording_path, "
    "  recording_checksum, metrics_json, score, passed, rubric_version, score_breakdown_json, knot_type, "
    "  throw_sequence_json) VALUES (1, 'square-knot', 'h1', '2026-01-05T09:00:00.000Z', "
    "  '2026-01-05T09:01:00.000Z', 'r.lkrec', 'fnv1a64:1', '{}', 61.5, 1, 'rubric-1', '{}', 'square', '[]');";

class AccountsTest : public testing::BackendTest {
 protected:
  // A database at an older schema version holding kOneAttempt and `rows`, written with raw SQL.
  std::unique_ptr<Connection> older_database(int version, const std::string& rows) {
    auto c = raw_connection();
    apply_migrations(*c, 0, version);
    c->execute_script(kOneAttempt + rows);
    return c;
  }
  // An instructor (Dr. Halsted) with a user (halsted) of cohort 2026, and an attempt of a trainee
  // there (make_attempt's number n).
  struct Reviewable {
    Instructor instructor;
    User user;
    Id attempt = 0;
  };
  static Reviewable instructor_and_attempt(Database& db, int n) {
    db.register_curriculum(kTestCurriculum);
    const auto ada = db.add_trainee({"Ada", "2026", std::nullopt});
    const auto halsted = db.add_instructor("Dr. Halsted");
    const auto user = db.add_user({"halsted", kHash, Role::kInstructor, std::nullopt, halsted.id, {"2026"}});
    return {halsted, user, db.insert_attempt(make_attempt(ada.id, "square-knot", n), {})};
  }
  static int count(Connection& c, const std::string& sql) {
    auto s = c.prepare(sql);
    s.step();
    return static_cast<int>(s.column_int(0));
  }
};

void expect_refused_field(const std::function<void()>& body, const std::string& field, const std::string& words) {
  try {
    body();
    ADD_FAILURE() << "accepted; expected a refusal of " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST_P(AccountsTest, AVersion4DatabaseIsMigratedKeepingItsRows) {
  {
    older_database(4,
                   "INSERT INTO instructors (name, created_at) VALUES ('Dr. Halsted', '2026-01-05T08:00:00.000Z');"
                   "INSERT INTO reviews (attempt_id, instructor_id, comment, created_at, override_score, "
                   "  override_instructor_id, override_at) "
                   "  VALUES (1, 1, 'fine', '2026-01-05T10:00:00.000Z', 70, 1, '2026-01-05T10:00:00.000Z');");
  }
  {
    auto db = Database::open(target_);
    EXPECT_EQ(db.schema_version(), kSchemaVersion);
    ASSERT_EQ(db.list_trainees().size(), 1u);
    const auto attempt = db.get_attempt(1);
    ASSERT_TRUE(attempt);
    EXPECT_DOUBLE_EQ(attempt->record.score, 61.5);
    EXPECT_EQ(attempt->override_score, 70.0);
    const auto reviews = db.reviews_for_attempt(1);
    ASSERT_EQ(reviews.size(), 1u);
    EXPECT_EQ(reviews[0].comment, "fine");
    EXPECT_EQ(reviews[0].override_reason, "") << "an override stored before version 5 has no reason";
    EXPECT_TRUE(db.list_users().empty());
    EXPECT_TRUE(db.list_audit().empty());
  }
  if (!postgres()) {
    SqliteConnection backup(target_ + ".v4.bak", SqliteConnection::Mode::kReadOnly);
    EXPECT_EQ(read_user_version(backup), 4) << "the backup is the version-4 file";
  }
}

TEST_P(AccountsTest, UsersRoundTripWithTheirLinksAndCohorts) {
  auto db = Database::open(target_);
  const auto ada = db.add_trainee({"Ada", "2026", std::nullopt});
  const auto halsted = db.add_instructor("Dr. Halsted");
  const auto trainee = db.add_user({"ada", kHash, Role::kTrainee, ada.id, std::nullopt, {}});
  const auto instructor = db.add_user({"halsted", kHash, Role::kInstructor, std::nullopt, halsted.id, {"2026", "2025"}});
  const auto director = db.add_user({"dir", kHash, Role::kDirector, std::nullopt, std::nullopt, {}});
  EXPECT_EQ(trainee.trainee_id, ada.id);
  EXPECT_EQ(instructor.instructor_id, halsted.id);
  EXPECT_EQ(instructor.cohorts, (std::vector<std::string>{"2025", "2026"}));
  EXPECT_EQ(director.role, Role::kDirector);
  const auto found = db.find_user_by_name("halsted");
  ASSERT_TRUE(found);
  EXPECT_EQ(found->id, instructor.id);
  EXPECT_EQ(found->password_hash, kHash);
  EXPECT_FALSE(db.find_user_by_name("nobody"));
  EXPECT_EQ(db.list_users().size(), 3u);
  const auto audit = db.list_audit();
  ASSERT_EQ(audit.size(), 3u);
  EXPECT_EQ(audit[0].action, AuditAction::kUserAdd);
  EXPECT_EQ(audit[0].user_name, "dir") << "newest first";
}

TEST_P(AccountsTest, BadUsersAreRefusedNamingTheFieldAndStoreNothing) {
  auto db = Database::open(target_);
  const auto ada = db.add_trainee({"Ada", "2026", std::nullopt});
  db.add_user({"ada", kHash, Role::kTrainee, ada.id, std::nullopt, {}});
  expect_refused_field([&] { db.add_user({"ada", kHash, Role::kDirector, std::nullopt, std::nullopt, {}}); },
                       "users.name", "exists already");
  expect_refused_field([&] { db.add_user({"", kHash, Role::kDirector, std::nullopt, std::nullopt, {}}); }, "name",
                       "must not be empty");
  expect_refused_field([&] { db.add_user({"x", "secret", Role::kDirector, std::nullopt, std::nullopt, {}}); },
                       "password_hash", "Argon2id");
  expect_refused_field([&] { db.add_user({"x", kHash, Role::kTrainee, std::nullopt, std::nullopt, {}}); }, "trainee",
                       "needs the trainee");
  expect_refused_field([&] { db.add_user({"x", kHash, Role::kTrainee, ada.id + 5, std::nullopt, {}}); }, "trainee",
                       "no trainee");
  expect_refused_field([&] { db.add_user({"x", kHash, Role::kInstructor, std::nullopt, std::nullopt, {}}); },
                       "instructor", "needs the instructor");
  expect_refused_field([&] { db.add_user({"x", kHash, Role::kDirector, std::nullopt, std::nullopt, {"2026"}}); },
                       "cohort", "only an instructor has cohorts");
  expect_refused_field([&] { db.add_user({"x", kHash, Role::kAdmin, ada.id, std::nullopt, {}}); }, "trainee",
                       "only a trainee user");
  EXPECT_EQ(db.list_users().size(), 1u);
  EXPECT_EQ(db.list_audit().size(), 1u);
  expect_refused_field([] { parse_role("owner", "command line", "--role"); }, "--role",
                       "allowed: trainee, instructor, director, admin");
}

TEST_P(AccountsTest, AReviewAndItsAuditEntryAreOneTransaction) {
  auto db = Database::open(target_);
  const auto [halsted, user, attempt] = instructor_and_attempt(db, 1);
  const auto review = db.add_review({attempt, halsted.id, std::nullopt, "", 55.0, "knot slipped on the video"},
                                    AuditEvent{user.id, AuditAction::kReview, std::nullopt, "override 55"});
  EXPECT_EQ(review.override_reason, "knot slipped on the video");
  const auto audit = db.list_audit(attempt);
  ASSERT_EQ(audit.size(), 1u);
  EXPECT_EQ(audit[0].action, AuditAction::kReview);
  EXPECT_EQ(audit[0].attempt_id, attempt) << "the entry names the reviewed attempt";
  EXPECT_EQ(audit[0].user_name, "halsted");

  // A refused review writes no audit entry either.
  expect_refused_field([&] { db.add_review({attempt, halsted.id, std::nullopt, "", std::nullopt, "because"},
                                           AuditEvent{user.id, AuditAction::kReview, std::nullopt, "x"}); },
                       "override_reason", "without an override");
  EXPECT_THROW(db.add_review({attempt + 9, halsted.id, std::nullopt, "c", std::nullopt, ""},
                             AuditEvent{user.id, AuditAction::kReview, std::nullopt, "x"}),
               InputError);
  EXPECT_EQ(db.list_audit().size(), 2u) << "user_add and the one review";
  EXPECT_EQ(db.reviews_for_attempt(attempt).size(), 1u);
}

// Migration 6 rebuilds (SQLite) or re-constrains (PostgreSQL) audit_log so that its action takes
// 'rescore': a version-5 log keeps every row, its ids and order, and its index.
TEST_P(AccountsTest, AVersion5AuditLogIsKeptAndThenTakesRescores) {
  {
    auto c = older_database(
        5, "INSERT INTO users (name, password_hash, role, created_at) "
           "  VALUES ('dir', '$argon2id$x', 'director', '2026-01-05T08:00:00.000Z');"
           "INSERT INTO audit_log (at, user_id, action, attempt_id, detail) VALUES "
           "  ('2026-01-05T08:00:00.000Z', 1, 'user_add', NULL, 'role director'),"
           "  ('2026-01-05T08:01:00.000Z', NULL, 'login_refused', NULL, 'user ''eve'' from 10.0.0.9'),"
           "  ('2026-01-05T08:02:00.000Z', 1, 'login', NULL, 'from 10.0.0.1'),"
           "  ('2026-01-05T10:00:00.000Z', NULL, 'review', 1, 'command line (account root) as Dr. Osler: comment ok');");
    EXPECT_THROW(c->execute_script("INSERT INTO audit_log (at, action) VALUES ('2026-01-05T11:00:00.000Z', 'rescore')"),
                 DatabaseError)
        << "version 5 has no rescore action";
  }
  auto db = Database::open(target_);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  const auto audit = db.list_audit();
  ASSERT_EQ(audit.size(), 4u);
  const std::vector<std::pair<AuditAction, std::string>> expected = {
      {AuditAction::kReview, "command line (account root) as Dr. Osler: comment ok"},
      {AuditAction::kLogin, "from 10.0.0.1"},
      {AuditAction::kLoginRefused, "user 'eve' from 10.0.0.9"},
      {AuditAction::kUserAdd, "role director"}};
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(audit[i].id, static_cast<Id>(4 - i)) << "ids kept, newest first";
    EXPECT_EQ(audit[i].action, expected[i].first);
    EXPECT_EQ(audit[i].detail, expected[i].second);
  }
  EXPECT_EQ(audit[0].attempt_id, 1);
  EXPECT_FALSE(audit[0].user_id);
  EXPECT_EQ(audit[1].user_name, "dir");
  EXPECT_EQ(audit[0].at, parse_timestamp("2026-01-05T10:00:00.000Z", "test", "at"));
  EXPECT_EQ(db.list_audit(1).size(), 1u);
  if (!postgres()) {
    EXPECT_EQ(count(db.connection(), "SELECT count(*) FROM sqlite_master WHERE type = 'index' AND name = 'audit_log_by_attempt'"), 1)
        << "the index is made again";
    SqliteConnection backup(target_ + ".v5.bak", SqliteConnection::Mode::kReadOnly);
    EXPECT_EQ(read_user_version(backup), 5) << "the backup is the version-5 file";
  }
  // The rebuilt table keeps its other rules: an unknown action and a missing user are refused.
  EXPECT_THROW(db.connection().execute_script("INSERT INTO audit_log (at, action) VALUES ('2026-01-05T11:00:00.000Z', 'delete')"),
               DatabaseError);
  EXPECT_THROW(db.connection().execute_script(
                   "INSERT INTO audit_log (at, user_id, action) VALUES ('2026-01-05T11:00:00.000Z', 99, 'login')"),
               DatabaseError);
  db.add_rescore(1, {"rubric-2", 40.0, false, nlohmann::json::object(), {}}, {1, "web"});
  const auto after = db.list_audit(1);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].action, AuditAction::kRescore);
  EXPECT_GT(after[0].id, 4) << "after the kept rows (PostgreSQL's sequence also counts refused inserts)";
  EXPECT_EQ(after[0].detail, "web: rubric rubric-1 -> rubric-2, score 61.5 -> 40.0, passed -> failed");
}

TEST_P(AccountsTest, ARescoreAndItsAuditEntryAreOneTransaction) {
  auto db = Database::open(target_);
  const auto [halsted, user, attempt] = instructor_and_attempt(db, 2);  // 74, passed, rubric-1
  db.add_rescore(attempt, {"rubric-2", 48.25, false, nlohmann::json::object(), {}}, {user.id, "from 127.0.0.1"});
  auto audit = db.list_audit(attempt);
  ASSERT_EQ(audit.size(), 1u);
  EXPECT_EQ(audit[0].action, AuditAction::kRescore);
  EXPECT_EQ(audit[0].user_name, "halsted");
  EXPECT_EQ(audit[0].detail, "from 127.0.0.1: rubric rubric-1 -> rubric-2, score 74.0 -> 48.2, passed -> failed");

  // From the latest rescore on, without a user; an override is named, since it still decides the score shown.
  db.add_review({attempt, halsted.id, std::nullopt, "", 55.0, "slipped"});
  db.add_rescore(attempt, {"rubric-3", 90.0, true, nlohmann::json::object(), {}}, {std::nullopt, "command line (account root)"});
  audit = db.list_audit(attempt);
  ASSERT_EQ(audit.size(), 2u);
  EXPECT_FALSE(audit[0].user_id);
  EXPECT_EQ(audit[0].detail, "command line (account root): rubric rubric-2 -> rubric-3, score 48.2 -> 90.0, failed -> "
                             "passed; the override 55.0 still applies");

  // A refused rescore (a version it has, an attempt that is not there) writes no entry.
  EXPECT_THROW(db.add_rescore(attempt, {"rubric-3", 10.0, false, {}, {}}, {user.id, "x"}), InputError);
  EXPECT_THROW(db.add_rescore(attempt + 9, {"rubric-9", 10.0, false, {}, {}}, {user.id, "x"}), InputError);
  EXPECT_EQ(db.list_audit().size(), 3u) << "user_add and the two rescores";
  EXPECT_EQ(db.get_attempt(attempt)->rescores.size(), 2u);
}

// Migration 8 adds the sessions table and touches nothing else: a version-7 database's users,
// cohorts, audit log, reviews, rescores and attempt status are all there afterwards, unchanged.
TEST_P(AccountsTest, AVersion7DatabaseIsMigratedKeepingItsRowsAndThenTakesSessions) {
  {
    auto c = older_database(
        7, "UPDATE attempts SET status = 'incomplete', status_reason = 'SIGINT at 3.2 s' WHERE id = 1;"
           "INSERT INTO instructors (name, created_at) VALUES ('Dr. Halsted', '2026-01-05T08:00:00.000Z');"
           "INSERT INTO users (name, password_hash, role, instructor_id, created_at) "
           "  VALUES ('halsted', '$argon2id$x', 'instructor', 1, '2026-01-05T08:00:00.000Z');"
           "INSERT INTO user_cohorts (user_id, cohort) VALUES (1, 'c1');"
           "INSERT INTO reviews (attempt_id, instructor_id, comment, created_at, override_score, "
           "  override_instructor_id, override_at, override_reason) "
           "  VALUES (1, 1, 'fine', '2026-01-05T10:00:00.000Z', 70, 1, '2026-01-05T10:00:00.000Z', 'video');"
           "INSERT INTO attempt_scores (attempt_id, rubric_version, score, passed, score_breakdown_json, scored_at) "
           "  VALUES (1, 'rubric-2', 40, 0, '{}', '2026-01-05T11:00:00.000Z');"
           "INSERT INTO audit_log (at, user_id, action, attempt_id, detail) VALUES "
           "  ('2026-01-05T08:00:00.000Z', 1, 'user_add', NULL, 'role instructor'),"
           "  ('2026-01-05T11:00:00.000Z', 1, 'rescore', 1, 'from 10.0.0.1: rubric rubric-1 -> rubric-2');");
    EXPECT_THROW(c->execute_script("SELECT count(*) FROM sessions"), DatabaseError) << "version 7 has no sessions";
  }
  auto db = Database::open(target_);
  EXPECT_EQ(db.schema_version(), kSchemaVersion);
  const auto attempt = db.get_attempt(1);
  ASSERT_TRUE(attempt);
  EXPECT_DOUBLE_EQ(attempt->record.score, 61.5);
  EXPECT_EQ(attempt->record.status, AttemptStatus::kIncomplete);
  EXPECT_EQ(attempt->record.status_reason, "SIGINT at 3.2 s");
  ASSERT_EQ(attempt->rescores.size(), 1u);
  EXPECT_DOUBLE_EQ(attempt->rescores[0].score, 40.0);
  EXPECT_EQ(attempt->override_score, 70.0);
  const auto reviews = db.reviews_for_attempt(1);
  ASSERT_EQ(reviews.size(), 1u);
  EXPECT_EQ(reviews[0].override_reason, "video");
  const auto user = db.find_user_by_name("halsted");
  ASSERT_TRUE(user);
  EXPECT_EQ(user->cohorts, std::vector<std::string>{"c1"});
  const auto audit = db.list_audit();
  ASSERT_EQ(audit.size(), 2u);
  EXPECT_EQ(audit[0].id, 2);
  EXPECT_EQ(audit[0].action, AuditAction::kRescore);
  EXPECT_EQ(audit[1].detail, "role instructor");
  EXPECT_EQ(count(db.connection(), "SELECT count(*) FROM sessions"), 0);
  if (!postgres()) {
    SqliteConnection backup(target_ + ".v7.bak", SqliteConnection::Mode::kReadOnly);
    EXPECT_EQ(read_user_version(backup), 7) << "the backup is the version-7 file";
  }
  const TimePoint now = std::chrono::floor<std::chrono::milliseconds>(std::chrono::system_clock::now());  // as stored
  db.open_session({std::string(64, 'a'), user->id, "csrf-1", now, now, now + std::chrono::hours(8)});
  const auto session = db.find_session(std::string(64, 'a'), now);
  ASSERT_TRUE(session);
  EXPECT_EQ(session->user_id, user->id);
  EXPECT_EQ(session->csrf, "csrf-1");
  EXPECT_EQ(session->expires_at, now + std::chrono::hours(8));
}

// A session is found until it expires, by its hash only; log out deletes it; expired rows are
// deleted when another session opens, or on demand; bad sessions are refused naming the field.
TEST_P(AccountsTest, SessionsAreFoundByHashUntilTheyExpireAndAreCleanedAway) {
  auto db = Database::open(target_);
  const auto [halsted, user, attempt] = instructor_and_attempt(db, 1);
  const auto t0 = parse_timestamp("2026-06-01T08:00:00.000Z", "test", "t0");
  const std::string a(64, 'a'), b(64, 'b'), c(64, 'c');
  db.open_session({a, user.id, "csrf-a", t0, t0, t0 + std::chrono::hours(1)});
  db.open_session({b, user.id, "csrf-b", t0, t0, t0 + std::chrono::hours(8)});
  EXPECT_TRUE(db.find_session(a, t0 + std::chrono::minutes(59)));
  EXPECT_FALSE(db.find_session(a, t0 + std::chrono::hours(1))) << "expired at expires_at";
  EXPECT_FALSE(db.find_session(std::string(64, 'd'), t0)) << "no such hash";
  db.touch_session(b, t0 + std::chrono::hours(2));
  EXPECT_EQ(db.find_session(b, t0 + std::chrono::hours(2))->last_seen_at, t0 + std::chrono::hours(2));
  EXPECT_EQ(count(db.connection(), "SELECT count(*) FROM sessions"), 2) << "an expired row waits for a clean-up";
  db.open_session({c, user.id, "csrf-c", t0 + std::chrono::hours(2), t0 + std::chrono::hours(2),
                   t0 + std::chrono::hours(10)});
  EXPECT_EQ(count(db.connection(), "SELECT count(*) FROM sessions"), 2) << "opening one deleted the expired one";
  EXPECT_TRUE(db.close_session(b));
  EXPECT_FALSE(db.close_session(b)) << "logged out already";
  EXPECT_FALSE(db.find_session(b, t0 + std::chrono::hours(2)));
  EXPECT_EQ(db.delete_expired_sessions(t0 + std::chrono::hours(9)), 0);
  EXPECT_EQ(db.delete_expired_sessions(t0 + std::chrono::hours(10)), 1);
  EXPECT_EQ(count(db.connection(), "SELECT count(*) FROM sessions"), 0);

  expect_refused_field([&] { db.open_session({"abc", user.id, "x", t0, t0, t0 + std::chrono::hours(1)}); },
                       "token_hash", "64 lowercase hex digits");
  expect_refused_field([&] { db.open_session({std::string(64, 'A'), user.id, "x", t0, t0, t0 + std::chrono::hours(1)}); },
                       "token_hash", "never the token");
  expect_refused_field([&] { db.open_session({a, user.id, "", t0, t0, t0 + std::chrono::hours(1)}); }, "csrf",
                       "must not be empty");
  expect_refused_field([&] { db.open_session({a, user.id, "x", t0, t0, t0}); }, "expires_at", "after created_at");
  expect_refused_field([&] { db.open_session({a, user.id + 9, "x", t0, t0, t0 + std::chrono::hours(1)}); },
                       "sessions.user_id", "no user");
  EXPECT_EQ(count(db.connection(), "SELECT count(*) FROM sessions"), 0);
  EXPECT_THROW(db.connection().execute_script("INSERT INTO sessions (token_hash, user_id, csrf, created_at, last_seen_at, "
                                              "expires_at) VALUES ('short', 1, 'x', 'a', 'a', 'b')"),
               DatabaseError)
      << "the table's CHECK holds for writers other than lapknot";
}

// A rescore's progress rows are written in its transaction (the web server's one short write).
TEST_P(AccountsTest, ARescoreWritesTheProgressItsCallbackComputesInItsTransaction) {
  auto db = Database::open(target_);
  const auto [halsted, user, attempt] = instructor_and_attempt(db, 2);
  const Id trainee = db.get_attempt(attempt)->record.trainee_id;
  int calls = 0;
  db.add_rescore(attempt, {"rubric-2", 30.0, false, nlohmann::json::object(), {}}, {user.id, "web"},
                 [&](Database& stored, Id id) {
                   ++calls;
                   EXPECT_EQ(id, attempt);
                   EXPECT_EQ(stored.get_attempt(id)->rescores.size(), 1u) << "the callback sees the new score";
                   ProgressRecord row;
                   row.trainee_id = trainee;
                   row.exercise_id = "square-knot";
                   row.status = ProgressStatus::kOpen;
                   row.attempts = 1;
                   return std::vector<ProgressRecord>{row};
                 });
  EXPECT_GE(calls, 1);
  const auto progress = db.get_progress(trainee, "square-knot");
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->status, ProgressStatus::kOpen);
  // Refused (the version is there): neither the score nor the progress callback's rows are written.
  calls = 0;
  EXPECT_THROW(db.add_rescore(attempt, {"rubric-2", 99.0, true, {}, {}}, {user.id, "web"},
                              [&](Database&, Id) {
                                ++calls;
                                return std::vector<ProgressRecord>{};
                              }),
               InputError);
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(db.get_attempt(attempt)->rescores.size(), 1u);
}

LAPKNOT_ON_BOTH_BACKENDS(AccountsTest);

}  // namespace
}  // namespace lapknot::db
