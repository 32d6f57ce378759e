// The progress database on both engines (issue 24): attempts stored per second, by one writer and
// by eight at once (threads, each with its own connection, like eight simulators), and the cohort
// report for 200 trainees x 20 attempts (build, and build plus the HTML page).
//
// SQLite runs in a fresh file under the system temp directory. PostgreSQL needs a server: set
// LAPKNOT_BENCH_PG to a libpq target, e.g. the throwaway cluster of the tests started with fsync on
// (`bash tests/db/pg_cluster.sh start /tmp/pg.state --durable`, then
// LAPKNOT_BENCH_PG="host=$(cat /tmp/pg.state) dbname=lapknot_test user=lapknot"); each run works in
// a schema of its own. Without it the PostgreSQL benchmarks report an error and measure nothing.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>

#include "lapknot/db/postgres.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/db/transfer.hpp"

namespace {

using namespace lapknot::db;

constexpr const char* kCurriculumHash = "sha256:bench-curriculum";

AttemptRecord bench_attempt(Id trainee, int n) {
  AttemptRecord a;
  a.trainee_id = trainee;
  a.exercise_id = n % 2 ? "square-knot" : "single-throw";
  a.curriculum_hash = kCurriculumHash;
  a.started_at = TimePoint{} + std::chrono::hours(24 * 365 * 57) + std::chrono::minutes(10 * n);
  a.ended_at = a.started_at + std::chrono::seconds(60 + n % 90);
  a.device_left = "scripted:left";
  a.device_right = "scripted:right";
  a.recording_path = "/var/lib/lapknot/recordings/trainee-" + std::to_string(trainee) + "-" + std::to_string(n) + ".lkrec";
  a.recording_checksum = "sha256:" + std::to_string(n * 7919);
  a.metrics = {{"time", {{"value", 60.0 + n % 90}, {"unit", "s"}}},
               {"path_length_left", {{"value", 1000.0 + n}, {"unit", "mm"}}},
               {"path_length_right", {{"value", 900.0 + n}, {"unit", "mm"}}},
               {"thread.max_tension", {{"value", 2.5}, {"unit", "N"}}}};
  a.score = static_cast<double>((n * 37) % 101);
  a.passed = a.score >= 50.0;
  a.rubric_version = "3";
  a.score_breakdown = {{"cutoff_s", 600}, {"time_s", 60 + n % 90}, {"penalty", n % 5}};
  a.knot_type = lapknot::KnotType::kSquare;
  a.throw_sequence = nlohmann::json::array({"double", "single-left", "single-right"});
  return a;
}

// Progress as `lapknot train` stores it: computed inside the write transaction from the attempts stored.
std::vector<ProgressRecord> progress_from_stored(Database& db, Id trainee, const std::string& exercise) {
  ProgressRecord p;
  p.trainee_id = trainee;
  p.exercise_id = exercise;
  for (const auto& a : db.list_attempts({trainee, std::nullopt, exercise})) {
    ++p.attempts;
    p.total_passes += a.record.passed ? 1 : 0;
    p.consecutive_passes = a.record.passed ? p.consecutive_passes + 1 : 0;
  }
  p.status = p.consecutive_passes >= 3 ? ProgressStatus::kProficient : ProgressStatus::kOpen;
  return {p};
}

// A fresh, empty database per benchmark: a new SQLite file, or a new schema on LAPKNOT_BENCH_PG.
class BenchDatabase {
 public:
  BenchDatabase(Backend backend, const std::string& name) {
    static std::atomic<int> counter{0};
    const std::string unique = name + "_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
    if (backend == Backend::kSqlite) {
      target_ = (std::filesystem::temp_directory_path() / ("lapknot-bench-" + unique + ".db")).string();
      return;
    }
    const char* server = std::getenv("LAPKNOT_BENCH_PG");
    if (!server || !*server) {
      error_ = "set LAPKNOT_BENCH_PG to a PostgreSQL target (see bench_db.cpp)";
      return;
    }
    server_ = server;
    schema_ = "bench_" + unique;
    PgConnection(server_, false).execute_script("CREATE SCHEMA " + schema_);
    target_ = server_ + " options='-csearch_path=" + schema_ + "'";
  }
  ~BenchDatabase() {
    if (!schema_.empty()) {
      PgConnection(server_, false).execute_script("DROP SCHEMA " + schema_ + " CASCADE");
    } else if (!target_.empty()) {
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(target_ + suffix);
    }
  }
  const std::string& target() const { return target_; }
  const std::string& error() const { return error_; }

 private:
  std::string target_, server_, schema_, error_;
};

// prefix + n, built by append: GCC 12 warns (-Wrestrict, a false positive) on "literal" + to_string.
std::string numbered(const char* prefix, int n) { return std::string(prefix).append(std::to_string(n)); }

Backend backend_of(const benchmark::State& state) { return state.range(0) == 0 ? Backend::kSqlite : Backend::kPostgres; }

// Every thread stores attempts for its own trainee, through its own connection.
void BM_StoreAttempt(benchmark::State& state) {
  static std::unique_ptr<BenchDatabase> shared;
  if (state.thread_index() == 0) {
    shared = std::make_unique<BenchDatabase>(backend_of(state), "store");
    if (shared->error().empty()) {
      auto db = Database::open(shared->target());
      for (int t = 0; t < state.threads(); ++t) db.add_trainee({numbered("T", t), "bench", std::nullopt});
      db.register_curriculum({"bench", "1", kCurriculumHash, "bench.json"});
    }
  }
  // Google Benchmark starts the timed loop of every thread together, after thread 0's set-up.
  std::optional<Database> db;
  for (auto _ : state) {
    if (!shared->error().empty()) {
      state.SkipWithError(shared->error().c_str());
      break;
    }
    if (!db) {
      state.PauseTiming();
      db.emplace(Database::open(shared->target(), OpenOptions{.create_if_missing = false}));
      state.ResumeTiming();
    }
    const Id trainee = state.thread_index() + 1;
    const int n = static_cast<int>(state.iterations());
    const AttemptRecord attempt = bench_attempt(trainee, n);
    db->insert_attempt_with_progress(attempt, [&](Database& stored, Id) {
      return progress_from_stored(stored, trainee, attempt.exercise_id);
    });
  }
  state.SetItemsProcessed(state.iterations());
  db.reset();
  if (state.thread_index() == 0) shared.reset();
}
BENCHMARK(BM_StoreAttempt)->ArgName("postgres")->Arg(0)->Arg(1)->Threads(1)->Threads(8)->UseRealTime()->Iterations(100);

constexpr int kCohortTrainees = 200;
constexpr int kAttemptsEach = 20;

// 200 trainees x 20 attempts with progress, written once into a SQLite file and copied (one
// transaction) into the PostgreSQL schema, so that both hold the same rows.
const std::string& cohort_sqlite() {
  static BenchDatabase file(Backend::kSqlite, "cohort");
  static bool filled = [] {
    auto db = Database::open(file.target());
    db.register_curriculum({"bench", "1", kCurriculumHash, "bench.json"});
    for (int t = 0; t < kCohortTrainees; ++t) {
      const Id trainee = db.add_trainee({numbered("Trainee ", t), "2026", numbered("R-", t)}).id;
      for (int k = 0; k < kAttemptsEach; ++k) {
        const AttemptRecord attempt = bench_attempt(trainee, k);
        db.insert_attempt_with_progress(attempt, [&](Database& stored, Id) {
          return progress_from_stored(stored, trainee, attempt.exercise_id);
        });
      }
    }
    return true;
  }();
  (void)filled;
  return file.target();
}

void BM_CohortReport(benchmark::State& state) {
  const Backend backend = backend_of(state);
  const bool html = state.range(1) != 0;
  std::unique_ptr<BenchDatabase> central;
  std::string target = cohort_sqlite();
  if (backend == Backend::kPostgres) {
    central = std::make_unique<BenchDatabase>(backend, "cohort");
    if (!central->error().empty()) {
      state.SkipWithError(central->error().c_str());
      return;
    }
    auto source = Database::open(target, OpenOptions{.read_only = true});
    auto destination = Database::open(central->target());
    copy_history(source, destination);
    target = central->target();
  }
  auto db = Database::open(target, OpenOptions{.read_only = true});
  std::size_t bytes = 0;
  for (auto _ : state) {
    const CohortReport report = build_cohort_report(db, "2026");
    if (html) {
      std::ostringstream out;
      write_html(report, out);
      bytes = out.str().size();
    }
    benchmark::DoNotOptimize(report.trainees.data());
  }
  state.counters["trainees"] = kCohortTrainees;
  state.counters["attempts"] = kCohortTrainees * kAttemptsEach;
  if (html) state.counters["html_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_CohortReport)
    ->ArgNames({"postgres", "html"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3);

}  // namespace
