#pragma once
// Shared fixtures for the db tests: a scratch directory per test, a fresh database of either engine
// per test, and deterministic attempts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "lapknot/db/database.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/sqlite.hpp"

namespace lapknot::db::testing {

// A fresh directory under the system temp dir, removed with everything in it afterwards.
class ScratchDir : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "lapknot-db-XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

// The throwaway PostgreSQL cluster that ctest starts for the tests that need it (the fixture
// "postgres": tests/db/pg_cluster.sh, run by the test db_postgres_cluster_start). Its state file,
// named by LAPKNOT_TEST_PG_STATE, holds the directory with the server's socket. Returns the libpq
// connection string of its test database, or an explanation starting "no PostgreSQL test cluster".
inline std::string postgres_test_server(std::string* why_not) {
  const char* state = std::getenv("LAPKNOT_TEST_PG_STATE");
  const std::string how = "; run the tests through ctest, which starts the cluster (test db_postgres_cluster_start), "
                          "or `bash tests/db/pg_cluster.sh start STATE` and set LAPKNOT_TEST_PG_STATE=STATE";
  if (!state || !*state) {
    *why_not = "no PostgreSQL test cluster: LAPKNOT_TEST_PG_STATE is not set" + how;
    return {};
  }
  std::ifstream in(state);
  std::string socket_dir;
  if (!std::getline(in, socket_dir) || socket_dir.empty()) {
    *why_not = std::string("no PostgreSQL test cluster: cannot read ") + state +
               " (did db_postgres_cluster_start fail? see its output)" + how;
    return {};
  }
  return "host=" + socket_dir + " dbname=lapknot_test user=lapknot";
}

// A fresh, empty database per test on the engine of the test's parameter: a file in the scratch
// directory (SQLite), or a new schema in the test cluster's database, dropped afterwards
// (PostgreSQL; the target's search_path names it). If the cluster cannot be reached the test fails,
// saying why: a CI machine without PostgreSQL must not pass by skipping.
class BackendTest : public ScratchDir, public ::testing::WithParamInterface<Backend> {
 protected:
  void SetUp() override {
    ScratchDir::SetUp();
    if (GetParam() == Backend::kSqlite) {
      target_ = file("lapknot.db");
      return;
    }
    std::string why_not;
    server_ = postgres_test_server(&why_not);
    ASSERT_FALSE(server_.empty()) << why_not;
    static std::atomic<int> counter{0};
    schema_ = "lapknot_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
    try {
      PgConnection admin(server_, false);
      admin.execute_script("DROP SCHEMA IF EXISTS " + schema_ + " CASCADE; CREATE SCHEMA " + schema_);
    } catch (const std::exception& e) {
      FAIL() << "cannot prepare a schema in the PostgreSQL test cluster: " << e.what();
    }
    target_ = postgres_target(schema_);
  }
  void TearDown() override {
    if (!schema_.empty()) {
      try {
        PgConnection admin(server_, false);
        admin.execute_script("DROP SCHEMA IF EXISTS " + schema_ + " CASCADE");
      } catch (const std::exception& e) {
        ADD_FAILURE() << "cannot drop the test schema: " << e.what();
      }
    }
    ScratchDir::TearDown();
  }
  bool postgres() const { return GetParam() == Backend::kPostgres; }
  // A connection to the test's database past lapknot's Database (raw SQL, e.g. an older schema).
  std::unique_ptr<Connection> raw_connection() {
    if (postgres()) return std::make_unique<PgConnection>(target_, false);
    return std::make_unique<SqliteConnection>(target_, SqliteConnection::Mode::kReadWriteCreate);
  }
  // The cluster's test database with another schema (e.g. the second database of a migration).
  std::string postgres_target(const std::string& schema) const { return server_ + " options='-csearch_path=" + schema + "'"; }

  std::string target_;  // what --db would name: a file, or a libpq connection string
  std::string server_;  // PostgreSQL: the test database without a schema
  std::string schema_;
};

}  // namespace lapknot::db::testing

namespace lapknot::db {
// How GoogleTest shows the parameter (instead of its bytes).
inline void PrintTo(Backend backend, std::ostream* out) { *out << (backend == Backend::kSqlite ? "SQLite" : "PostgreSQL"); }
}  // namespace lapknot::db

namespace lapknot::db::testing {

inline std::string backend_name(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "sqlite" : "postgres";
}

// Instantiates a TEST_P suite on both engines; the PostgreSQL half is named .../postgres, which is
// how tests/db/CMakeLists.txt gives those tests the cluster fixture.
#define LAPKNOT_ON_BOTH_BACKENDS(suite)                                                                   \
  INSTANTIATE_TEST_SUITE_P(Backends, suite, ::testing::Values(::lapknot::db::Backend::kSqlite,           \
                                                              ::lapknot::db::Backend::kPostgres),        \
                           ::lapknot::db::testing::backend_name)

// Trainee 1 (Ada, cohort c1) and curriculum h1 in raw SQL, for the rows of an older schema.
inline const std::string kTraineeAndCurriculumSql =
    "INSERT INTO trainees (display_name, cohort, created_at) VALUES ('Ada', 'c1', '2026-01-05T08:00:00.000Z');"
    "INSERT INTO curricula (name, version, content_hash, path, loaded_at) "
    "  VALUES ('fls', '1', 'h1', 'c.json', '2026-01-05T08:00:00.000Z');";

// Attempt n (1-9) of trainee 1 as an older lapknot wrote it, in raw SQL with the columns every schema
// version has: ended at 09:0n:30 under the curriculum with this hash, with this "score, passed",
// score breakdown (JSON text) and knot_type.
inline std::string attempt_row_sql(int n, const std::string& exercise, const std::string& curriculum_hash,
                                   const std::string& score_and_passed, const std::string& breakdown,
                                   const std::string& knot_type) {
  const std::string k = std::to_string(n);
  return "INSERT INTO attempts (trainee_id, exercise_id, curriculum_hash, started_at, ended_at, recording_path, "
         "  recording_checksum, metrics_json, score, passed, rubric_version, score_breakdown_json, knot_type, "
         "  throw_sequence_json) VALUES (1, '" + exercise + "', '" + curriculum_hash + "', '2026-01-05T09:0" + k +
         ":00.000Z', '2026-01-05T09:0" + k + ":30.000Z', 'r" + k + ".lkrec', 'fnv1a64:" + k + "', '{}', " +
         score_and_passed + ", '1', '" + breakdown + "', '" + knot_type + "', '[]');";
}

inline const CurriculumDef kTestCurriculum{"fls-knot-tying", "1.0", "sha256:test-curriculum", "data/curricula/test.json"};

// Attempt number `n` of a trainee: every field is a function of n, so a reader can tell whether a
// stored attempt is complete and unaltered (see expect_attempt_matches).
inline AttemptRecord make_attempt(Id trainee_id, const std::string& exercise, int n) {
  AttemptRecord a;
  a.trainee_id = trainee_id;
  a.exercise_id = exercise;
  a.curriculum_hash = kTestCurriculum.content_hash;
  a.started_at = TimePoint{} + std::chrono::hours(24 * 365 * 57) + std::chrono::minutes(10 * n);
  a.ended_at = a.started_at + std::chrono::milliseconds(60000 + 1000 * (n % 90));
  a.device_left = "scripted:left";
  a.device_right = "scripted:right";
  a.recording_path = "recordings/attempt-" + std::to_string(n) + ".lkrec";
  a.recording_checksum = "crc:" + std::to_string(static_cast<long long>(n) * 7919);
  a.metrics = {{"time", {{"value", 60.0 + n % 90}, {"unit", "s"}}},
               {"path_length_left", {{"value", 1000.0 + n}, {"unit", "mm"}}}};
  a.score = static_cast<double>((n * 37) % 101);
  a.passed = a.score >= 50.0;
  a.rubric_version = "rubric-1";
  a.score_breakdown = {{"cutoff_s", 600}, {"time_s", 60 + n % 90}, {"penalty", n % 5}};
  a.knot_type = n % 2 ? KnotType::kSquare : KnotType::kSurgeon;
  a.throw_sequence = nlohmann::json::array({"double", n % 2 ? "single-left" : "single-right"});
  return a;
}

// The number n that make_attempt encoded in the recording path, or -1.
inline int attempt_number(const AttemptRecord& a) {
  const std::string prefix = "recordings/attempt-";
  if (a.recording_path.rfind(prefix, 0) != 0) return -1;
  return std::atoi(a.recording_path.c_str() + prefix.size());
}

inline void expect_attempt_matches(const AttemptRecord& stored) {
  const int n = attempt_number(stored);
  ASSERT_GE(n, 0) << stored.recording_path;
  const AttemptRecord expected = make_attempt(stored.trainee_id, stored.exercise_id, n);
  EXPECT_EQ(stored.curriculum_hash, expected.curriculum_hash);
  EXPECT_EQ(stored.started_at, expected.started_at);
  EXPECT_EQ(stored.ended_at, expected.ended_at);
  EXPECT_EQ(stored.device_left, expected.device_left);
  EXPECT_EQ(stored.device_right, expected.device_right);
  EXPECT_EQ(stored.recording_checksum, expected.recording_checksum);
  EXPECT_EQ(stored.metrics, expected.metrics);
  EXPECT_EQ(stored.score, expected.score);
  EXPECT_EQ(stored.passed, expected.passed);
  EXPECT_EQ(stored.rubric_version, expected.rubric_version);
  EXPECT_EQ(stored.score_breakdown, expected.score_breakdown);
  EXPECT_EQ(stored.knot_type, expected.knot_type);
  EXPECT_EQ(stored.throw_sequence, expected.throw_sequence);
}

inline ProgressRecord progress_row(Id trainee_id, const std::string& exercise, ProgressStatus status,
                                   int consecutive_passes = 0, int total_passes = 0, int attempts = 0,
                                   std::optional<int> attempts_to_proficiency = std::nullopt) {
  ProgressRecord p;
  p.trainee_id = trainee_id;
  p.exercise_id = exercise;
  p.status = status;
  p.consecutive_passes = consecutive_passes;
  p.total_passes = total_passes;
  p.attempts = attempts;
  p.attempts_to_proficiency = attempts_to_proficiency;
  return p;
}

// Progress after one more attempt, computed the way a caller would (here: a simple rule, proficient
// after 3 passes in a row, which is all the database needs to store faithfully).
inline ProgressRecord next_progress(const std::optional<ProgressRecord>& previous, Id trainee_id,
                                    const std::string& exercise, bool passed) {
  ProgressRecord p = previous.value_or(progress_row(trainee_id, exercise, ProgressStatus::kOpen));
  p.attempts += 1;
  p.total_passes += passed ? 1 : 0;
  p.consecutive_passes = passed ? p.consecutive_passes + 1 : 0;
  if (p.consecutive_passes >= 3) p.status = ProgressStatus::kProficient;
  p.attempts_to_proficiency.reset();
  p.updated_at = {};
  return p;
}

// A small cohort for the report tests: three trainees in "2026-spring" (one with a name full of
// HTML), one elsewhere; two exercises; one attempt rescored, one overridden by a reviewer.
struct SampleCohort {
  std::vector<Trainee> spring;
  Trainee elsewhere;
  Id rescored_attempt = 0;
  Id overridden_attempt = 0;
  Instructor reviewer;
};

inline SampleCohort populate_sample_cohort(Database& db) {
  SampleCohort c;
  c.spring.push_back(db.add_trainee({"Ada Lovelace", "2026-spring", "S-001"}));
  c.spring.push_back(db.add_trainee({"<script>alert('x')</script> & \"Co\"", "2026-spring", std::nullopt}));
  c.spring.push_back(db.add_trainee({"=HYPERLINK(\"http://evil\")", "2026-spring", std::nullopt}));
  c.elsewhere = db.add_trainee({"Bob", "2026-autumn", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  int n = 0;
  for (const auto& t : c.spring) {
    for (const std::string exercise : {"single-throw", "square-knot"}) {
      std::optional<ProgressRecord> progress;
      const int count = 2 + static_cast<int>(t.id % 3) + (exercise == "square-knot" ? 2 : 0);
      for (int i = 0; i < count; ++i, ++n) {
        const auto attempt = make_attempt(t.id, exercise, n);
        progress = next_progress(progress, t.id, exercise, attempt.passed);
        const Id id = db.insert_attempt(attempt, {*progress});
        if (n == 3) c.rescored_attempt = id;
        if (n == 5) c.overridden_attempt = id;
      }
    }
  }
  db.insert_attempt(make_attempt(c.elsewhere.id, "single-throw", 99), {});
  ScoreVersion rescore;
  rescore.rubric_version = "rubric-2";
  rescore.score = 97.5;
  rescore.passed = true;
  db.add_rescore(c.rescored_attempt, rescore);
  c.reviewer = db.add_instructor("Dr. O'Halsted");
  db.add_review({c.overridden_attempt, c.reviewer.id, std::array<int, kOsatsItems>{3, 3, 4, 4, 2, 3, 3}, "thread frayed", 1.25, ""});
  return c;
}

}  // namespace lapknot::db::testing
