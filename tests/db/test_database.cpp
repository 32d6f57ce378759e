// The progress database on both engines (SQLite, PostgreSQL): API behaviour, atomic attempts under
// kill -9, a concurrent reader (WAL; a snapshot), and user text that looks like SQL.
#include "lapknot/db/database.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <thread>

#include "db_test_support.hpp"
#include "lapknot/common/error.hpp"

namespace lapknot::db {
namespace {

using testing::expect_attempt_matches;
using testing::kTestCurriculum;
using testing::make_attempt;
using testing::next_progress;
using testing::progress_row;

class DatabaseTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    BackendTest::SetUp();
    path_ = target_;
  }
  std::string path_;
};
LAPKNOT_ON_BOTH_BACKENDS(DatabaseTest);

std::int64_t scalar(Database& db, const char* sql) {
  auto s = db.connection().prepare(sql);
  s.step();
  return s.column_int(0);
}

// Inserts attempt n for (trainee, exercise) the way `lapknot train` would: progress computed from the
// stored row, written with the attempt, plus the next exercise unlocked.
Id record_attempt(Database& db, Id trainee, const std::string& exercise, int n) {
  const AttemptRecord attempt = make_attempt(trainee, exercise, n);
  const auto progress = next_progress(db.get_progress(trainee, exercise), trainee, exercise, attempt.passed);
  return db.insert_attempt(attempt, {progress, progress_row(trainee, exercise + "-next", ProgressStatus::kOpen)});
}

TEST_P(DatabaseTest, TraineesAreFoundByIdExternalIdAndCohort) {
  auto db = Database::open(path_);
  const auto ada = db.add_trainee({"Ada Lovelace", "2026-spring", "S-001"});
  const auto bob = db.add_trainee({"Bob", "2026-autumn", std::nullopt});
  db.add_trainee({"Cy", "2026-spring", std::nullopt});
  EXPECT_EQ(db.find_trainee(ada.id)->display_name, "Ada Lovelace");
  EXPECT_EQ(db.find_trainee_by_external_id("S-001")->id, ada.id);
  EXPECT_FALSE(db.find_trainee(999));
  EXPECT_FALSE(bob.external_id);
  EXPECT_EQ(db.list_trainees("2026-spring").size(), 2u);
  EXPECT_EQ(db.list_trainees().size(), 3u);
  EXPECT_THROW(db.add_trainee({"Ada again", "x", "S-001"}), InputError);
  EXPECT_THROW(db.add_trainee({"", "x", std::nullopt}), InputError);
  EXPECT_EQ(db.list_trainees().size(), 3u);
}

TEST_P(DatabaseTest, TraineeNamesThatLookLikeSqlAreStoredVerbatimAndHarmless) {
  auto db = Database::open(path_);
  const std::string bobby = "Robert'); DROP TABLE trainees;--";
  const std::string cohort = "x' OR '1'='1";
  const auto t = db.add_trainee({bobby, cohort, "\"; DELETE FROM attempts; --"});
  db.add_trainee({"Other", "other", std::nullopt});
  EXPECT_EQ(db.find_trainee(t.id)->display_name, bobby);
  EXPECT_EQ(db.find_trainee(t.id)->cohort, cohort);
  EXPECT_EQ(db.find_trainee_by_external_id("\"; DELETE FROM attempts; --")->id, t.id);
  EXPECT_EQ(db.list_trainees(cohort).size(), 1u) << "a quote in a filter must not widen it";
  EXPECT_EQ(db.list_trainees("' OR 1=1 --").size(), 0u);
  EXPECT_EQ(scalar(db, postgres() ? "SELECT count(*) FROM information_schema.tables WHERE table_schema = current_schema() "
                                   "AND table_name = 'trainees'"
                                 : "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'trainees'"),
            1);
  EXPECT_EQ(db.list_trainees().size(), 2u);
  auto instructor = db.add_instructor("O'Brien\"; DROP TABLE reviews;--");
  EXPECT_EQ(db.find_instructor_by_name("O'Brien\"; DROP TABLE reviews;--")->id, instructor.id);
}

// Issue 28.7: a name with a byte that is not UTF-8 was stored, then broke every JSON and xAPI
// export of its cohort. Text is refused where it is stored, naming the field and the byte.
TEST_P(DatabaseTest, TextThatIsNotUtf8IsRefusedNamingTheField) {
  auto db = Database::open(path_);
  auto expect_refused = [](const auto& write, const std::string& source, const std::string& field) {
    try {
      write();
      ADD_FAILURE() << "stored text that is not UTF-8 as " << source << " " << field;
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), source);
      EXPECT_EQ(e.field(), field);
      EXPECT_NE(std::string(e.what()).find("is not valid UTF-8 text (byte 0xFF at offset 4)"), std::string::npos) << e.what();
    }
  };
  expect_refused([&] { db.add_trainee({"Ada \xFF", "c1", std::nullopt}); }, "trainee", "name");
  expect_refused([&] { db.add_trainee({"Ada", "c-1 \xFF", std::nullopt}); }, "trainee", "cohort");
  expect_refused([&] { db.add_instructor("Dr. \xFF"); }, "instructor", "name");
  EXPECT_EQ(db.list_trainees().size(), 0u);
  // Valid UTF-8 of every length is kept; overlong forms and surrogates are not UTF-8.
  const std::string names = "Zo\xC3\xAB \xE5\xB1\xB1\xE7\x94\xB0 \xF0\x9F\xA7\xB5";
  EXPECT_EQ(db.add_trainee({names, "c1", std::nullopt}).display_name, names);
  EXPECT_THROW(db.add_trainee({"\xC0\xAF", "c1", std::nullopt}), InputError);
  EXPECT_THROW(db.add_trainee({"\xED\xA0\x80", "c1", std::nullopt}), InputError);
  EXPECT_THROW(db.add_trainee({"\xF4\x90\x80\x80", "c1", std::nullopt}), InputError);
  EXPECT_THROW(db.add_trainee({"Zo\xC3", "c1", std::nullopt}), InputError);  // cut inside a character
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  const Id attempt = db.insert_attempt(make_attempt(t.id, "e", 1), {});
  const Id reviewer = db.add_instructor("Dr. O").id;
  expect_refused([&] { db.add_review({attempt, reviewer, std::nullopt, "ok, \xFF", std::nullopt, ""}); }, "review", "comment");
  auto bad_exercise = make_attempt(t.id, "e-1\xFF", 2);
  EXPECT_THROW(db.insert_attempt(bad_exercise, {}), InputError);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM attempts"), 1);
}

TEST_P(DatabaseTest, AMetricNotMeasuredIsStoredAsNullAndReadBackAsNotMeasured) {
  // Issue 27: a NaN metric was stored as 0, so "not measured" and "zero" read the same.
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  auto a = make_attempt(t.id, "e", 1);
  a.metrics["left.sparc_per_movement"] = {{"value", nullptr}, {"unit", ""}};
  a.metrics["idle_time"] = {{"value", 0.0}, {"unit", "s"}};  // a measured zero stays a zero
  const Id id = db.insert_attempt(a, {});
  auto raw = db.connection().prepare("SELECT metrics_json FROM attempts");
  ASSERT_TRUE(raw.step());
  const std::string column = raw.column_text(0);  // the JSON text as the engine holds it
  EXPECT_TRUE(nlohmann::json::parse(column)["left.sparc_per_movement"]["value"].is_null()) << column;
  EXPECT_NE(column.find("null"), std::string::npos) << column;
  const auto back = db.get_attempt(id);
  ASSERT_TRUE(back.has_value());
  const nlohmann::json& metrics = back->record.metrics;
  EXPECT_TRUE(metrics["left.sparc_per_movement"]["value"].is_null()) << metrics.dump();
  EXPECT_TRUE(std::isnan(metric_value(metrics, "left.sparc_per_movement")));
  EXPECT_EQ(metric_value_text(metrics["left.sparc_per_movement"]), "not measured");
  EXPECT_EQ(metric_value(metrics, "idle_time"), 0.0);
  EXPECT_EQ(metric_value_text(metrics["idle_time"]), "0.000");
  EXPECT_TRUE(std::isnan(metric_value(metrics, "no.such.metric")));
  EXPECT_EQ(metric_value(metrics, "time"), 61.0);
  // A NaN double in the JSON is refused: null is the one spelling of "not measured".
  auto nan_metric = make_attempt(t.id, "e", 2);
  nan_metric.metrics["time"]["value"] = std::numeric_limits<double>::quiet_NaN();
  try {
    db.insert_attempt(nan_metric, {});
    FAIL() << "a NaN metric was stored";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "metrics.time.value");
    EXPECT_NE(std::string(e.what()).find("null when not measured"), std::string::npos) << e.what();
  }
}

TEST_P(DatabaseTest, AttemptRoundTripsEveryField) {
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  const Id id = record_attempt(db, t.id, "square-knot", 5);
  auto stored = db.get_attempt(id);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->record.trainee_id, t.id);
  EXPECT_EQ(stored->record.exercise_id, "square-knot");
  EXPECT_EQ(stored->record.recording_path, "recordings/attempt-5.lkrec");
  expect_attempt_matches(stored->record);
  EXPECT_TRUE(stored->rescores.empty());
  EXPECT_EQ(stored->effective_score(), stored->record.score);
  auto progress = db.get_progress(t.id, "square-knot");
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->attempts, 1);
  EXPECT_EQ(db.get_progress(t.id, "square-knot-next")->status, ProgressStatus::kOpen);
}

TEST_P(DatabaseTest, CurriculumRegistrationIsIdempotentOnContentHash) {
  auto db = Database::open(path_);
  const auto first = db.register_curriculum(kTestCurriculum);
  const auto again = db.register_curriculum(kTestCurriculum);
  EXPECT_EQ(first.id, again.id);
  auto changed = kTestCurriculum;
  changed.content_hash = "sha256:other";
  EXPECT_NE(db.register_curriculum(changed).id, first.id);
}

TEST_P(DatabaseTest, BadAttemptsAreRefusedAndWriteNothing) {
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  auto unknown_trainee = make_attempt(t.id + 1, "e", 1);
  EXPECT_THROW(db.insert_attempt(unknown_trainee, {}), InputError);
  auto unknown_curriculum = make_attempt(t.id, "e", 1);
  unknown_curriculum.curriculum_hash = "sha256:never-registered";
  EXPECT_THROW(db.insert_attempt(unknown_curriculum, {}), InputError);
  auto bad_metric = make_attempt(t.id, "e", 1);
  bad_metric.metrics["time"] = {{"value", "fast"}, {"unit", "s"}};
  try {
    db.insert_attempt(bad_metric, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "metrics.time");
  }
  auto bad_score = make_attempt(t.id, "e", 1);
  bad_score.score = 101;
  EXPECT_THROW(db.insert_attempt(bad_score, {}), InputError);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM attempts"), 0);
}

TEST_P(DatabaseTest, AttemptAndProgressAreOneTransaction) {
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  // The attempt row is valid; the progress row fails only after the attempt was inserted.
  const auto impossible = progress_row(t.id, "e", ProgressStatus::kOpen, 0, 5, 1);  // 5 passes in 1 attempt
  EXPECT_THROW(db.insert_attempt(make_attempt(t.id, "e", 1), {impossible}), InputError);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM attempts"), 0) << "attempt must roll back with its progress";
  EXPECT_FALSE(db.get_progress(t.id, "e"));
}

TEST_P(DatabaseTest, AttemptsToProficiencyIsFixedAtTheFirstProficientWrite) {
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.set_progress({progress_row(t.id, "e", ProgressStatus::kOpen, 1, 1, 4)});
  EXPECT_FALSE(db.get_progress(t.id, "e")->attempts_to_proficiency);
  db.set_progress({progress_row(t.id, "e", ProgressStatus::kProficient, 2, 2, 5)});
  EXPECT_EQ(db.get_progress(t.id, "e")->attempts_to_proficiency, 5);
  db.set_progress({progress_row(t.id, "e", ProgressStatus::kProficient, 3, 3, 6)});
  EXPECT_EQ(db.get_progress(t.id, "e")->attempts_to_proficiency, 5) << "kept from the first time";
  db.set_progress({progress_row(t.id, "e", ProgressStatus::kOpen, 0, 3, 6)});  // e.g. after a stricter rescore
  EXPECT_FALSE(db.get_progress(t.id, "e")->attempts_to_proficiency);
  const auto explicit_value = progress_row(t.id, "e", ProgressStatus::kProficient, 3, 3, 6, 4);
  db.set_progress({explicit_value});
  EXPECT_EQ(db.get_progress(t.id, "e")->attempts_to_proficiency, 4) << "the caller's recomputed value wins";
}

TEST_P(DatabaseTest, RescoresKeepTheRecordedScore) {
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  const Id id = record_attempt(db, t.id, "e", 3);
  const double recorded = db.get_attempt(id)->record.score;
  db.add_rescore(id, {"rubric-2", 42.0, false, {{"note", "stricter"}}});
  db.add_rescore(id, {"rubric-3", 88.0, true, {}});
  auto a = db.get_attempt(id);
  EXPECT_EQ(a->record.score, recorded);
  ASSERT_EQ(a->rescores.size(), 2u);
  EXPECT_EQ(a->rescores[0].rubric_version, "rubric-2");
  EXPECT_EQ(a->rescores[0].score_breakdown["note"], "stricter");
  EXPECT_EQ(a->effective_score(), 88.0);
  EXPECT_TRUE(a->effective_passed());
  EXPECT_EQ(a->effective_rubric_version(), "rubric-3");
  EXPECT_THROW(db.add_rescore(id, {"rubric-2", 50.0, true, {}}), InputError);
  EXPECT_THROW(db.add_rescore(id, {"rubric-1", 50.0, true, {}}), InputError) << "the recorded rubric";
  EXPECT_THROW(db.add_rescore(id + 100, {"rubric-9", 50.0, true, {}}), InputError);
}

TEST_P(DatabaseTest, ReviewsHoldOsatsAndOverridesWithoutErasingTheScore) {
  auto db = Database::open(path_);
  const auto t = db.add_trainee({"Ada", "c1", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  const Id id = record_attempt(db, t.id, "e", 2);
  const double computed = db.get_attempt(id)->record.score;
  const auto halsted = db.find_or_add_instructor("Dr. Halsted");
  EXPECT_EQ(db.find_or_add_instructor("Dr. Halsted").id, halsted.id);
  const auto first = db.add_review({id, halsted.id, std::array<int, 7>{5, 4, 4, 3, 5, 4, 2}, "good", std::nullopt, ""});
  EXPECT_EQ(first.osats_total(), 27);
  EXPECT_FALSE(first.override_at);
  EXPECT_FALSE(db.get_attempt(id)->override_score);
  EXPECT_EQ(db.get_attempt(id)->reviewing_instructor_id, halsted.id);

  const auto other = db.add_instructor("Dr. Kocher");
  const auto second = db.add_review({id, other.id, std::nullopt, "knot slipped on video", 12.5, ""});
  ASSERT_TRUE(second.override_at);
  auto a = db.get_attempt(id);
  EXPECT_EQ(a->effective_score(), 12.5);
  EXPECT_EQ(a->override_instructor_id, other.id);
  EXPECT_EQ(a->record.score, computed);
  EXPECT_EQ(db.reviews_for_attempt(id).size(), 2u);

  EXPECT_THROW(db.add_review({id, halsted.id, std::array<int, 7>{5, 4, 4, 3, 6, 4, 2}, "", std::nullopt, ""}), InputError);
  EXPECT_THROW(db.add_review({id, halsted.id, std::nullopt, "", 100.5, ""}), InputError);
  EXPECT_THROW(db.add_review({id + 1, halsted.id, std::nullopt, "", std::nullopt, ""}), InputError);
  EXPECT_THROW(db.add_review({id, 999, std::nullopt, "", std::nullopt, ""}), InputError);
  EXPECT_EQ(db.reviews_for_attempt(id).size(), 2u);
}

TEST_P(DatabaseTest, ListAttemptsFiltersByTraineeCohortAndExercise) {
  auto db = Database::open(path_);
  const auto a = db.add_trainee({"Ada", "c1", std::nullopt});
  const auto b = db.add_trainee({"Bob", "c2", std::nullopt});
  db.register_curriculum(kTestCurriculum);
  for (int n = 0; n < 3; ++n) record_attempt(db, a.id, "e1", n);
  record_attempt(db, a.id, "e2", 10);
  record_attempt(db, b.id, "e1", 20);
  EXPECT_EQ(db.list_attempts().size(), 5u);
  EXPECT_EQ(db.list_attempts({a.id, std::nullopt, std::nullopt}).size(), 4u);
  EXPECT_EQ(db.list_attempts({std::nullopt, "c2", std::nullopt}).size(), 1u);
  EXPECT_EQ(db.list_attempts({std::nullopt, std::nullopt, "e1"}).size(), 4u);
  EXPECT_EQ(db.list_attempts({a.id, std::nullopt, "e1"}).size(), 3u);
  const auto listed = db.list_attempts({a.id, std::nullopt, "e1"});
  for (std::size_t i = 1; i < listed.size(); ++i) EXPECT_LE(listed[i - 1].record.ended_at, listed[i].record.ended_at);
}

// Issue 24.3: a central database keeps the recordings, content-addressed, in parts.
TEST_P(DatabaseTest, RecordingsAreStoredOnceInPartsAndComeBackWhole) {
  auto db = Database::open(path_);
  std::string bytes(2 * Database::kRecordingPartBytes + 1234, '\0');
  std::uint32_t state = 20261221u;
  for (char& c : bytes) {
    state = state * 1664525u + 1013904223u;
    c = static_cast<char>(state >> 24);  // every byte value, NULs included
  }
  EXPECT_FALSE(db.has_recording("sha256:r1"));
  EXPECT_TRUE(db.store_recording("sha256:r1", bytes));
  EXPECT_FALSE(db.store_recording("sha256:r1", bytes)) << "the same checksum stored twice";
  EXPECT_THROW(db.store_recording("sha256:r1", "other bytes"), InputError) << "two recordings under one checksum";
  EXPECT_TRUE(db.store_recording("sha256:empty", ""));
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM recording_parts WHERE checksum = 'sha256:r1'"), 3);
  std::string back;
  int parts = 0;
  ASSERT_TRUE(db.load_recording("sha256:r1", [&](std::string_view part) {
    back += part;
    ++parts;
  }));
  EXPECT_EQ(parts, 3);
  EXPECT_TRUE(back == bytes) << "the bytes came back different (" << back.size() << " of " << bytes.size() << ")";
  back.clear();
  EXPECT_TRUE(db.load_recording("sha256:empty", [&](std::string_view part) { back += part; }));
  EXPECT_TRUE(back.empty());
  EXPECT_FALSE(db.load_recording("sha256:none", [&](std::string_view) { ADD_FAILURE() << "bytes of nothing"; }));
  db.connection().execute_script("DELETE FROM recording_parts WHERE checksum = 'sha256:r1' AND part = 1");
  try {
    db.load_recording("sha256:r1", [](std::string_view) {});
    ADD_FAILURE() << "a recording with a part missing was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("has " + std::to_string(Database::kRecordingPartBytes) + " of its " +
                                         std::to_string(bytes.size()) + " bytes"),
              std::string::npos)
        << e.what();
  }
}

TEST(Timestamps, RoundTripAtMillisecondsAndRejectOtherForms) {
  const TimePoint t = parse_timestamp("2026-12-12T07:30:17.123Z", "test", "t");
  EXPECT_EQ(format_timestamp(t), "2026-12-12T07:30:17.123Z");
  EXPECT_EQ(format_timestamp(parse_timestamp("1970-01-01T00:00:00Z", "test", "t")), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(parse_timestamp("1970-01-01T00:00:01.5Z", "test", "t").time_since_epoch(), std::chrono::milliseconds(1500));
  // 2024 is a leap year; 2026-02-29 does not exist.
  EXPECT_NO_THROW(parse_timestamp("2024-02-29T12:00:00Z", "test", "t"));
  for (const char* bad : {"2026-02-29T12:00:00Z", "2026-12-12 07:30:17Z", "2026-12-12T07:30:17", "2026-12-12T25:00:00Z",
                          "2026-12-12T07:30:17.Z", "yesterday"}) {
    EXPECT_THROW(parse_timestamp(bad, "test", "t"), InputError) << bad;
  }
}

// ---- crash safety and concurrency (child processes) -------------------------------------------

// Child body: inserts attempts forever (or `limit` of them), each with its progress rows in one
// transaction. Signals the parent through `ready_fd` after the first commit. Never returns.
[[noreturn]] void writer_child(const std::string& path, Id trainee, int first_n, int limit, int ready_fd) {
  try {
    auto db = Database::open(path);
    for (int i = 0; limit < 0 || i < limit; ++i) {
      record_attempt(db, trainee, i % 2 ? "square-knot" : "surgeons-knot", first_n + i);
      if (i == 0 && ready_fd >= 0) {
        const char byte = 1;
        if (write(ready_fd, &byte, 1) != 1) _exit(5);
      }
    }
    _exit(0);
  } catch (const std::exception& e) {
    fprintf(stderr, "writer child: %s\n", e.what());
    _exit(3);
  }
}

// Every stored attempt is complete and each progress row counts exactly the stored attempts.
void expect_consistent(Database& db, Id trainee) {
  if (db.backend() == Backend::kSqlite) {
    auto integrity = db.connection().prepare("PRAGMA integrity_check");
    ASSERT_TRUE(integrity.step());
    EXPECT_EQ(integrity.column_text(0), "ok");
  }
  std::map<std::string, std::pair<int, int>> attempts_and_passes;
  for (const auto& a : db.list_attempts({trainee, std::nullopt, std::nullopt})) {
    expect_attempt_matches(a.record);
    auto& [count, passes] = attempts_and_passes[a.record.exercise_id];
    count += 1;
    passes += a.record.passed ? 1 : 0;
  }
  for (const auto& [exercise, counts] : attempts_and_passes) {
    auto progress = db.get_progress(trainee, exercise);
    ASSERT_TRUE(progress) << exercise;
    EXPECT_EQ(progress->attempts, counts.first) << exercise;
    EXPECT_EQ(progress->total_passes, counts.second) << exercise;
    EXPECT_EQ(db.get_progress(trainee, exercise + "-next")->status, ProgressStatus::kOpen);
  }
}

TEST_P(DatabaseTest, KillNineDuringWritesLeavesOnlyCompleteAttempts) {
  Id trainee = 0;
  {
    auto db = Database::open(path_);
    trainee = db.add_trainee({"Ada", "c1", std::nullopt}).id;
    db.register_curriculum(kTestCurriculum);
  }
  std::mt19937 random(20261212);  // fixed seed: reproducible kill moments
  std::uniform_int_distribution<int> delay_us(0, 40000);
  std::int64_t stored_before = 0;
  for (int round = 0; round < 5; ++round) {
    int pipe_fds[2];
    ASSERT_EQ(pipe(pipe_fds), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(pipe_fds[0]);
      writer_child(path_, trainee, 100000 * (round + 1), -1, pipe_fds[1]);
    }
    close(pipe_fds[1]);
    char byte = 0;
    ASSERT_EQ(read(pipe_fds[0], &byte, 1), 1) << "writer child died before its first commit";
    close(pipe_fds[0]);
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(random)));
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the child stopped by itself: " << status;

    auto db = Database::open(path_, OpenOptions{.create_if_missing = false, .quick_check = true});
    expect_consistent(db, trainee);
    const std::int64_t stored = scalar(db, "SELECT count(*) FROM attempts");
    EXPECT_GT(stored, stored_before) << "the first commit of round " << round << " must survive";
    stored_before = stored;
  }
}

TEST_P(DatabaseTest, SecondProcessReadsConsistentSnapshotsWhileAWriterWrites) {
  Id trainee = 0;
  {
    auto db = Database::open(path_);
    trainee = db.add_trainee({"Ada", "c1", std::nullopt}).id;
    db.register_curriculum(kTestCurriculum);
  }
  constexpr int kAttempts = 150;
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) writer_child(path_, trainee, 0, kAttempts, -1);

  auto reader = Database::open(path_, OpenOptions{.create_if_missing = false});
  int reads = 0;
  std::int64_t last_count = 0;
  int status = 0;
  bool child_done = false;
  while (!child_done) {
    child_done = waitpid(child, &status, WNOHANG) == child;
    // One read transaction: attempts and progress come from the same snapshot.
    std::int64_t count = 0, counted = 0;
    reader.read_snapshot([&] {
      count = scalar(reader, "SELECT count(*) FROM attempts");
      counted = scalar(reader, "SELECT coalesce(sum(attempts), 0) FROM progress WHERE exercise_id "
                               "IN ('square-knot', 'surgeons-knot')");
    });
    ASSERT_EQ(count, counted) << "a reader saw an attempt without its progress";
    ASSERT_GE(count, last_count);
    last_count = count;
    ++reads;
  }
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "writer failed: " << status;
  EXPECT_GT(reads, 1);
  EXPECT_EQ(scalar(reader, "SELECT count(*) FROM attempts"), kAttempts);
  expect_consistent(reader, trainee);
}

// Issue 28.1, at the database: writer processes with their own connections store attempts for one
// trainee at once; each computes the progress row inside its write transaction from the stored
// attempts, so the row counts every attempt however the writers interleave.
TEST_P(DatabaseTest, ConcurrentWritersComputingProgressInTheTransactionCountEveryAttempt) {
  Id trainee = 0;
  {
    auto db = Database::open(path_);
    trainee = db.add_trainee({"Ada", "c1", std::nullopt}).id;
    db.register_curriculum(kTestCurriculum);
  }
  constexpr int kWriters = 4, kAttemptsEach = 25;
  std::vector<pid_t> children;
  for (int w = 0; w < kWriters; ++w) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      int code = 0;
      try {
        auto db = Database::open(path_, OpenOptions{.create_if_missing = false});
        for (int k = 0; k < kAttemptsEach; ++k) {
          db.insert_attempt_with_progress(make_attempt(trainee, "square-knot", 1000 * w + k), [&](Database& stored, Id) {
            const std::int64_t attempts = scalar(stored, "SELECT count(*) FROM attempts WHERE exercise_id = 'square-knot'");
            const std::int64_t passes = scalar(stored, "SELECT count(*) FROM attempts WHERE exercise_id = 'square-knot' AND passed = 1");
            return std::vector<ProgressRecord>{progress_row(trainee, "square-knot", ProgressStatus::kOpen, 0,
                                                            static_cast<int>(passes), static_cast<int>(attempts))};
          });
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "writer %d: %s\n", w, e.what());
        code = 1;
      }
      _exit(code);
    }
    children.push_back(child);
  }
  for (const pid_t child : children) {
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "writer failed: " << status;
  }
  auto db = Database::open(path_, OpenOptions{.create_if_missing = false});
  ASSERT_EQ(scalar(db, "SELECT count(*) FROM attempts"), kWriters * kAttemptsEach);
  const auto progress = db.get_progress(trainee, "square-knot");
  ASSERT_TRUE(progress);
  EXPECT_EQ(progress->attempts, kWriters * kAttemptsEach);
  EXPECT_EQ(progress->total_passes, scalar(db, "SELECT count(*) FROM attempts WHERE passed = 1"));
}

}  // namespace
}  // namespace lapknot::db
