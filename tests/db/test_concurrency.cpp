// Issue 24.2 on both engines: a programme's day at once. Eight writer processes store attempts the
// way `lapknot train` does (progress computed inside the write transaction from the attempts
// stored), two per trainee; two instructors annotate meanwhile, both under one name; a director
// exports the cohort report over and over. Afterwards no attempt is lost or doubled, every progress
// row counts exactly the stored attempts, proficiency was reached at the right attempt, and every
// export was consistent in itself (each exercise's attempts and its progress row agree).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <set>

#include "db_test_support.hpp"
#include "lapknot/db/report.hpp"

namespace lapknot::db {
namespace {

using testing::expect_attempt_matches;
using testing::kTestCurriculum;
using testing::make_attempt;
using testing::progress_row;

constexpr int kTrainees = 4;
constexpr int kWriters = 8;  // writer w trains trainee w % kTrainees
constexpr int kAttemptsEach = 15;
constexpr int kAnnotators = 2;
constexpr int kReviewsEach = 10;
constexpr int kPassesToProficiency = 5;
constexpr const char* kExercise = "square-knot";
constexpr const char* kCohort = "2026-central";

// Progress from the attempts as stored, including the one being written: proficient from the fifth
// pass (the database fixes attempts_to_proficiency at the first proficient write).
std::vector<ProgressRecord> progress_from_stored(Database& db, Id trainee) {
  int attempts = 0, passes = 0, consecutive = 0;
  for (const auto& a : db.list_attempts({trainee, std::nullopt, kExercise})) {
    ++attempts;
    passes += a.record.passed ? 1 : 0;
    consecutive = a.record.passed ? consecutive + 1 : 0;
  }
  const auto status = passes >= kPassesToProficiency ? ProgressStatus::kProficient : ProgressStatus::kOpen;
  return {progress_row(trainee, kExercise, status, consecutive, passes, attempts)};
}

// Runs body in a child process; the child exits 0 when body returns, 1 when it throws.
template <typename Body>
pid_t spawn(const char* role, int index, Body body) {
  const pid_t child = fork();
  if (child != 0) return child;
  int code = 0;
  try {
    body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s %d: %s\n", role, index, e.what());
    code = 1;
  }
  _exit(code);
}

class ConcurrencyTest : public testing::BackendTest {};
LAPKNOT_ON_BOTH_BACKENDS(ConcurrencyTest);

TEST_P(ConcurrencyTest, WritersAnnotatorsAndAnExporterAtOnceLoseNothingAndCountRight) {
  std::vector<Id> trainees;
  {
    auto db = Database::open(target_);
    for (int t = 0; t < kTrainees; ++t) trainees.push_back(db.add_trainee({"T" + std::to_string(t), kCohort, std::nullopt}).id);
    db.register_curriculum(kTestCurriculum);
    // One attempt before the annotators start, so that they always have something to review.
    db.insert_attempt_with_progress(make_attempt(trainees[0], kExercise, 99999),
                                    [&](Database& stored, Id) { return progress_from_stored(stored, trainees[0]); });
  }
  const std::string done_flag = file("writers-done");
  std::vector<pid_t> workers;
  for (int w = 0; w < kWriters; ++w) {
    workers.push_back(spawn("writer", w, [&] {
      auto db = Database::open(target_, OpenOptions{.create_if_missing = false});
      const Id trainee = trainees[static_cast<std::size_t>(w % kTrainees)];
      for (int k = 0; k < kAttemptsEach; ++k) {
        db.insert_attempt_with_progress(make_attempt(trainee, kExercise, 1000 * w + k),
                                        [&](Database& stored, Id) { return progress_from_stored(stored, trainee); });
      }
    }));
  }
  for (int a = 0; a < kAnnotators; ++a) {
    workers.push_back(spawn("annotator", a, [&] {
      auto db = Database::open(target_, OpenOptions{.create_if_missing = false});
      for (int k = 0; k < kReviewsEach; ++k) {
        const auto attempts = db.list_attempts();
        const Id attempt = attempts[static_cast<std::size_t>(k * 7 + a) % attempts.size()].id;
        const Instructor instructor = db.find_or_add_instructor("Dr. Shared");
        db.add_review({attempt, instructor.id, std::array<int, kOsatsItems>{4, 4, 3, 5, 4, 4, 3},
                       "annotator " + std::to_string(a) + " review " + std::to_string(k), std::nullopt, ""});
      }
    }));
  }
  const pid_t exporter = spawn("exporter", 0, [&] {
    auto db = Database::open(target_, OpenOptions{.read_only = true});
    int exports = 0;
    bool writers_done = false;
    do {
      writers_done = std::filesystem::exists(done_flag);  // read before: the last export sees everything
      db.read_snapshot([&] {
        const CohortReport report = build_cohort_report(db, kCohort);
        for (const auto& trainee : report.trainees) {
          for (const auto& exercise : trainee.exercises) {
            const auto progress = db.get_progress(trainee.trainee.id, exercise.exercise_id);
            const int counted = progress ? progress->attempts : 0;
            const int passes = progress ? progress->total_passes : 0;
            if (counted != exercise.attempts || passes != exercise.passes) {
              throw std::runtime_error("export " + std::to_string(exports) + ": trainee " +
                                       std::to_string(trainee.trainee.id) + " shows " + std::to_string(exercise.attempts) +
                                       " attempts and " + std::to_string(exercise.passes) + " passes, its progress " +
                                       std::to_string(counted) + " and " + std::to_string(passes));
            }
          }
        }
        to_json(report).dump();
      });
      ++exports;
    } while (!writers_done);
    if (exports < 2) throw std::runtime_error("the exporter ran only " + std::to_string(exports) + " exports");
  });

  for (const pid_t child : workers) {
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "a writer or annotator failed (see stderr): " << status;
  }
  { std::ofstream(done_flag) << "done\n"; }
  int status = 0;
  ASSERT_EQ(waitpid(exporter, &status, 0), exporter);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the exporter failed or saw an inconsistent export";

  auto db = Database::open(target_, OpenOptions{.read_only = true});
  const auto attempts = db.list_attempts();
  ASSERT_EQ(attempts.size(), static_cast<std::size_t>(kWriters * kAttemptsEach + 1)) << "an attempt was lost or doubled";
  std::set<std::string> recordings;
  std::map<Id, std::vector<const Attempt*>> by_trainee;
  for (const auto& a : attempts) {
    expect_attempt_matches(a.record);
    recordings.insert(a.record.recording_path);
    by_trainee[a.record.trainee_id].push_back(&a);
  }
  EXPECT_EQ(recordings.size(), attempts.size()) << "the same attempt was stored twice";
  for (const Id trainee : trainees) {
    auto& stored = by_trainee[trainee];
    // Attempts of one trainee commit one after another (the writers' transactions conflict), so
    // their ids are in commit order: proficiency came with the fifth pass in that order.
    std::sort(stored.begin(), stored.end(), [](const Attempt* x, const Attempt* y) { return x->id < y->id; });
    int passes = 0;
    std::optional<int> fifth_pass_at;
    for (std::size_t i = 0; i < stored.size(); ++i) {
      passes += stored[i]->record.passed ? 1 : 0;
      if (passes == kPassesToProficiency && !fifth_pass_at && stored[i]->record.passed) fifth_pass_at = static_cast<int>(i + 1);
    }
    const auto progress = db.get_progress(trainee, kExercise);
    ASSERT_TRUE(progress) << "trainee " << trainee;
    EXPECT_EQ(progress->attempts, static_cast<int>(stored.size())) << "trainee " << trainee;
    EXPECT_EQ(progress->total_passes, passes) << "trainee " << trainee;
    EXPECT_EQ(progress->status, fifth_pass_at ? ProgressStatus::kProficient : ProgressStatus::kOpen) << "trainee " << trainee;
    EXPECT_EQ(progress->attempts_to_proficiency, fifth_pass_at) << "trainee " << trainee;
  }
  int reviews = 0;
  for (const auto& a : attempts) reviews += static_cast<int>(db.reviews_for_attempt(a.id).size());
  EXPECT_EQ(reviews, kAnnotators * kReviewsEach);
  auto instructors = db.connection().prepare("SELECT count(*) FROM instructors");
  ASSERT_TRUE(instructors.step());
  EXPECT_EQ(instructors.column_int(0), 1) << "two annotators under one name made two instructors";
}

}  // namespace
}  // namespace lapknot::db
