// Users, cohorts, the audit log and override reasons (schema version 5, accounts.cpp), on both
// engines; and migration 5 keeping a version-4 database's rows.
#include <gtest/gtest.h>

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

class AccountsTest : public testing::BackendTest {
 protected:
  std::unique_ptr<Connection> raw_connection() {
    if (postgres()) return std::make_unique<PgConnection>(target_, false);
    return std::make_unique<SqliteConnection>(target_, SqliteConnection::Mode::kReadWriteCreate);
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
    auto c = raw_connection();
    apply_migrations(*c, 0, 4);
    c->execute_script(
        "INSERT INTO trainees (display_name, cohort, created_at) VALUES ('Ada', 'c1', '2026-01-05T08:00:00.000Z');"
        "INSERT INTO instructors (name, created_at) VALUES ('Dr. Halsted', '2026-01-05T08:00:00.000Z');"
        "INSERT INTO curricula (name, version, content_hash, path, loaded_at) "
        "  VALUES ('fls', '1', 'h1', 'c.json', '2026-01-05T08:00:00.000Z');"
        "INSERT INTO attempts (trainee_id, exercise_id, curriculum_hash, started_at, ended_at, recording_path, "
        "  recording_checksum, metrics_json, score, passed, rubric_version, score_breakdown_json, knot_type, "
        "  throw_sequence_json) VALUES (1, 'square-knot', 'h1', '2026-01-05T09:00:00.000Z', "
        "  '2026-01-05T09:01:00.000Z', 'r.lkrec', 'fnv1a64:1', '{}', 61.5, 1, 'rubric-1', '{}', 'square', '[]');"
        "INSERT INTO reviews (attempt_id, instructor_id, comment, created_at, override_score, override_instructor_id, "
        "  override_at) VALUES (1, 1, 'fine', '2026-01-05T10:00:00.000Z', 70, 1, '2026-01-05T10:00:00.000Z');");
  }
  {
    auto db = Database::open(target_);
    EXPECT_EQ(db.schema_version(), 5);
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
  db.register_curriculum(kTestCurriculum);
  const auto ada = db.add_trainee({"Ada", "2026", std::nullopt});
  const auto halsted = db.add_instructor("Dr. Halsted");
  const auto user = db.add_user({"halsted", kHash, Role::kInstructor, std::nullopt, halsted.id, {"2026"}});
  const Id attempt = db.insert_attempt(make_attempt(ada.id, "square-knot", 1), {});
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

LAPKNOT_ON_BOTH_BACKENDS(AccountsTest);

}  // namespace
}  // namespace lapknot::db
