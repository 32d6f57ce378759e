// The progress database (see database.hpp for the design). Every write is one write transaction
// (run_write_transaction); every query is a prepared statement with bound parameters.
#include "lapknot/db/database.hpp"

#include <sqlite3.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>

#include "lapknot/common/error.hpp"
#include "lapknot/common/utf8.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/schema.hpp"
#include "lapknot/db/sqlite.hpp"
#include "rows.hpp"

namespace lapknot::db {

namespace {

constexpr const char* kStatusValues = "locked, open, proficient";

std::string quoted(const std::string& text) { return "'" + text + "'"; }

std::string backup_path_for(const std::string& path, int version) {
  std::string candidate = path + ".v" + std::to_string(version) + ".bak";
  // Never overwrite an earlier backup: it may be the only copy of data a failed upgrade touched.
  for (int n = 1; std::filesystem::exists(candidate); ++n) {
    candidate = path + ".v" + std::to_string(version) + ".bak." + std::to_string(n);
  }
  return candidate;
}

int count_schema_objects(Connection& connection) {
  auto statement = connection.prepare("SELECT count(*) FROM sqlite_master");
  statement.step();
  return static_cast<int>(statement.column_int(0));
}

int read_application_id(Connection& connection) {
  auto statement = connection.prepare("PRAGMA application_id");
  statement.step();
  return static_cast<int>(statement.column_int(0));
}

// What to do about a stored value that is out of its range.
constexpr const char* kVersionRemedy =
    "restore the file from a copy (a migration leaves PATH.v<N>.bak), or set PRAGMA user_version to the version of its "
    "tables with the sqlite3 shell";
constexpr const char* kContentRemedy =
    "correct the row with the sqlite3 shell or restore the file from a copy (a migration leaves PATH.v<N>.bak)";

// One rule a stored column must satisfy. CHECK constraints stop most bad values, but a file written
// by another tool, with PRAGMA ignore_check_constraints, or before a constraint existed can hold
// them, and readers rely on these columns holding only what the rule allows (a review overriding
// with 500 would show in every report). The SQL is built from the constants below only, never from
// user text.
struct ContentRule {
  int since_version;    // the schema version that has the column
  std::string table;
  std::string column;   // named in the error as table.column
  std::string row;      // SQL naming the row, e.g. 'review ' || id
  std::string ok;       // SQL true for a good value (NULL counts as bad)
  std::string value;    // SQL showing the bad value
  std::string allowed;  // for the message
};

// SQL true when knot_type is one of the spellings (SQLite adds no CHECK to an existing column, and
// rebuilding attempts, which other tables refer to, is not worth it: the rule is checked on open).
std::string knot_type_in() {
  std::string in = "knot_type IN (";
  for (const KnotType type : kKnotTypes) in += (in.back() == '(' ? "'" : ", '") + std::string(to_string(type)) + "'";
  return in + ")";
}

const std::vector<ContentRule>& content_rules() {
  static const std::vector<ContentRule> rules = [] {
    const std::string progress_row = "'row (trainee ' || trainee_id || ', exercise ' || quote(exercise_id) || ')'";
    const std::string rescore_row = "'rescore of attempt ' || attempt_id || ' under ' || quote(rubric_version)";
    const std::string not_json = "'text that is not JSON'";
    std::vector<ContentRule> r = {
        {1, "progress", "status", progress_row, "status IN ('locked', 'open', 'proficient')", "quote(status)",
         kStatusValues},
        {1, "progress", "consecutive_passes", progress_row,
         "typeof(consecutive_passes) = 'integer' AND consecutive_passes >= 0", "quote(consecutive_passes)",
         "a whole number from 0"},
        {1, "progress", "attempts", progress_row, "typeof(attempts) = 'integer' AND attempts >= 0",
         "quote(attempts)", "a whole number from 0"},
        {1, "progress", "total_passes", progress_row,
         "typeof(total_passes) = 'integer' AND total_passes BETWEEN consecutive_passes AND attempts",
         "quote(total_passes) || ' with consecutive_passes ' || consecutive_passes || ' and attempts ' || attempts",
         "a whole number from the row's consecutive_passes to its attempts"},
        {1, "progress", "attempts_to_proficiency", progress_row,
         "attempts_to_proficiency IS NULL OR (typeof(attempts_to_proficiency) = 'integer' "
         "AND attempts_to_proficiency BETWEEN 1 AND attempts)",
         "quote(attempts_to_proficiency) || ' with attempts ' || attempts",
         "none, or a whole number from 1 to the row's attempts"},
        {1, "attempts", "score", "'attempt ' || id", "typeof(score) IN ('real', 'integer') AND score BETWEEN 0 AND 100",
         "quote(score)", "a number from 0 to 100"},
        {1, "attempts", "passed", "'attempt ' || id", "typeof(passed) = 'integer' AND passed IN (0, 1)",
         "quote(passed)", "0 or 1"},
        {2, "attempt_scores", "score", rescore_row, "typeof(score) IN ('real', 'integer') AND score BETWEEN 0 AND 100",
         "quote(score)", "a number from 0 to 100"},
        {2, "attempt_scores", "passed", rescore_row, "typeof(passed) = 'integer' AND passed IN (0, 1)",
         "quote(passed)", "0 or 1"},
        {2, "attempt_scores", "score_breakdown_json", rescore_row, "json_valid(score_breakdown_json)", not_json,
         "valid JSON text"},
        // Version 1 allowed some OSATS items without the others; migration 2 refuses such a file.
        {2, "reviews", "osats_1..osats_7", "'review ' || id",
         "(osats_1 IS NULL) + (osats_2 IS NULL) + (osats_3 IS NULL) + (osats_4 IS NULL) + (osats_5 IS NULL) "
         "+ (osats_6 IS NULL) + (osats_7 IS NULL) IN (0, 7)",
         "(7 - (osats_1 IS NULL) - (osats_2 IS NULL) - (osats_3 IS NULL) - (osats_4 IS NULL) - (osats_5 IS NULL) "
         "- (osats_6 IS NULL) - (osats_7 IS NULL)) || ' of 7 items'",
         "all seven items or none"},
        {2, "reviews", "override_score", "'review ' || id",
         "override_score IS NULL OR (typeof(override_score) IN ('real', 'integer') AND override_score BETWEEN 0 AND 100)",
         "quote(override_score)", "a number from 0 to 100, or none"},
        {2, "reviews", "override_instructor_id", "'review ' || id",
         "(override_score IS NULL) = (override_instructor_id IS NULL) AND (override_score IS NULL) = (override_at IS NULL)",
         "'override_score ' || quote(override_score) || ', override_instructor_id ' || quote(override_instructor_id) "
         "|| ', override_at ' || quote(override_at)",
         "an override with who and when (override_instructor_id, override_at), or none of the three"},
    };
    r.push_back({5, "users", "role", "'user ' || id", "role IN ('trainee', 'instructor', 'director', 'admin')",
                 "quote(role)", "trainee, instructor, director, admin"});
    r.push_back({5, "users", "trainee_id", "'user ' || id",
                 "(role = 'trainee') = (trainee_id IS NOT NULL) AND (role = 'instructor') = (instructor_id IS NOT NULL)",
                 "'role ' || quote(role) || ', trainee_id ' || quote(trainee_id) || ', instructor_id ' || quote(instructor_id)",
                 "a trainee_id for (only for) a trainee and an instructor_id for (only for) an instructor"});
    r.push_back({7, "attempts", "status", "'attempt ' || id", "status IN ('complete', 'incomplete', 'invalid')",
                 "quote(status)", kAttemptStatusValues});
    r.push_back({9, "attempts", "knot_type", "'attempt ' || id", knot_type_in(), "quote(knot_type)", spellings(kKnotTypes)});
    r.push_back({5, "reviews", "override_reason", "'review ' || id",
                 "override_reason IS NULL OR override_score IS NOT NULL", "quote(override_reason)",
                 "a reason only with an override_score"});
    for (const char* json_column : {"metrics_json", "score_breakdown_json", "throw_sequence_json"}) {
      r.push_back({1, "attempts", json_column, "'attempt ' || id", std::string("json_valid(") + json_column + ")",
                   not_json, "valid JSON text"});
    }
    for (int item = 1; item <= kOsatsItems; ++item) {
      const std::string column = "osats_" + std::to_string(item);
      r.push_back({1, "reviews", column, "'review ' || id",
                   column + " IS NULL OR (typeof(" + column + ") = 'integer' AND " + column + " BETWEEN 1 AND 5)",
                   "quote(" + column + ")", "a whole number from 1 to 5, or none"});
    }
    return r;
  }();
  return rules;
}

// Every rule of the file's schema version over every row, then the foreign keys; the first bad
// value is an InputError naming the file, table.column, the row, the value and what is allowed.
void check_content(Connection& connection, int version) {
  const std::string& path = connection.path();
  for (const ContentRule& rule : content_rules()) {
    if (rule.since_version > version) continue;
    auto bad = connection.prepare("SELECT " + rule.row + ", " + rule.value + " FROM " + rule.table + " WHERE (" +
                                  rule.ok + ") IS NOT 1 LIMIT 1");
    if (bad.step()) {
      throw InputError(path, rule.table + "." + rule.column,
                       bad.column_text(0) + " has " + bad.column_text(1) + "; allowed: " + rule.allowed + "; " +
                           kContentRemedy);
    }
  }
  auto orphan = connection.prepare("PRAGMA foreign_key_check");
  if (orphan.step()) {
    throw InputError(path, orphan.column_text(0),
                     "row " + std::to_string(orphan.column_int(1)) + " refers to a missing row of " +
                         orphan.column_text(2) + " (foreign key check failed); " + kContentRemedy);
  }
}

// A writer never adds to a damaged file: a new attempt written next to a broken index page could
// be lost with it, or hide the damage until the file no longer opens. quick_check also reports
// rows that fail a CHECK constraint; those are returned (the first one), for check_content to name
// the row and column first.
std::string run_quick_check(Connection& connection) {
  const std::string remedy =
      "; the file is damaged and lapknot writes nothing into it: restore it from a copy (a migration leaves "
      "PATH.v<N>.bak); commands that only read (review list, report) may still show what is readable";
  std::string failed_check;
  try {
    auto check = connection.prepare("PRAGMA quick_check");
    while (check.step()) {
      const std::string line = check.column_text(0);
      if (line == "ok") continue;
      if (line.rfind("CHECK constraint failed", 0) == 0) {
        if (failed_check.empty()) failed_check = line;
        continue;
      }
      throw InputError(connection.path(), "PRAGMA quick_check", "reports \"" + line + "\"" + remedy);
    }
  } catch (const SqliteError& e) {
    const int code = e.code() & 0xff;
    if (code != SQLITE_CORRUPT && code != SQLITE_NOTADB) throw;
    throw InputError(connection.path(), "PRAGMA quick_check", std::string("fails: ") + e.what() + remedy);
  }
  return failed_check;
}

void validate_metrics(const nlohmann::json& metrics) {
  if (!metrics.is_object()) throw InputError("attempt", "metrics", "must be a JSON object name -> {value, unit}");
  for (const auto& [name, metric] : metrics.items()) {
    if (!metric.is_object() || !metric.contains("value") ||
        !(metric["value"].is_number() || metric["value"].is_null()) || !metric.contains("unit") ||
        !metric["unit"].is_string()) {
      throw InputError("attempt", "metrics." + name,
                       "must be {\"value\": number or null (not measured), \"unit\": text}");
    }
    // A NaN double would be written as null by the JSON text anyway; null is the one spelling.
    if (metric["value"].is_number() && !std::isfinite(metric["value"].get<double>())) {
      throw InputError("attempt", "metrics." + name + ".value", "must be finite, or null when not measured");
    }
  }
}

void validate_score(double score, const std::string& source, const std::string& field) {
  if (!(score >= 0.0 && score <= 100.0)) {
    throw InputError(source, field, "must be from 0 to 100, got " + std::to_string(score));
  }
}

nlohmann::json parse_json_column(const Statement& row, int column, const std::string& path, const std::string& field) {
  auto parsed = nlohmann::json::parse(row.column_text(column), nullptr, /*allow_exceptions=*/false);
  if (parsed.is_discarded()) throw InputError(path, field, "is not valid JSON");
  return parsed;
}

// Values read back are checked again against their rules (check_content ran at open; another tool
// may have written since): a report never shows a score of 500.
std::string stored_text(const Statement& row, int column) {
  switch (row.column_type(column)) {
    case ValueType::kNull: return "NULL";
    case ValueType::kInteger: return std::to_string(row.column_int(column));
    case ValueType::kReal: {
      char text[32];
      std::snprintf(text, sizeof text, "%g", row.column_double(column));
      return text;
    }
    default: return quoted(row.column_text(column));
  }
}

[[noreturn]] void bad_stored_value(const Statement& row, int column, const std::string& path, const std::string& field,
                                   const std::string& which_row, const std::string& allowed) {
  throw InputError(path, field,
                   which_row + " has " + stored_text(row, column) + "; allowed: " + allowed + "; " + kContentRemedy);
}

double stored_number(const Statement& row, int column, double min, double max, const std::string& path,
                     const std::string& field, const std::string& which_row) {
  const ValueType type = row.column_type(column);
  const double value = row.column_double(column);
  if ((type != ValueType::kReal && type != ValueType::kInteger) || !(value >= min && value <= max)) {
    char allowed[64];
    std::snprintf(allowed, sizeof allowed, "a number from %g to %g", min, max);
    bad_stored_value(row, column, path, field, which_row, allowed);
  }
  return value;
}

std::int64_t stored_whole_number(const Statement& row, int column, std::int64_t min, std::int64_t max,
                                 const std::string& path, const std::string& field, const std::string& which_row) {
  const std::int64_t value = row.column_int(column);
  if (row.column_type(column) != ValueType::kInteger || value < min || value > max) {
    bad_stored_value(row, column, path, field, which_row,
                     "a whole number from " + std::to_string(min) + " to " + std::to_string(max));
  }
  return value;
}

constexpr const char* kTraineeColumns = "id, external_id, display_name, cohort, created_at";

Trainee read_trainee(const Statement& row, const std::string& path) {
  Trainee trainee;
  trainee.id = row.column_int(0);
  trainee.external_id = row.column_optional_text(1);
  trainee.display_name = row.column_text(2);
  trainee.cohort = row.column_text(3);
  trainee.created_at = parse_timestamp(row.column_text(4), path, "trainees.created_at");
  return trainee;
}

Instructor read_instructor(const Statement& row, const std::string& path) {
  return Instructor{row.column_int(0), row.column_text(1), parse_timestamp(row.column_text(2), path, "instructors.created_at")};
}

constexpr const char* kAttemptColumns =
    "a.id, a.trainee_id, a.exercise_id, a.curriculum_hash, a.started_at, a.ended_at, a.device_left, "
    "a.device_right, a.recording_path, a.recording_checksum, a.metrics_json, a.score, a.passed, "
    "a.rubric_version, a.score_breakdown_json, a.knot_type, a.throw_sequence_json, a.status, a.status_reason";

Attempt read_attempt_row(const Statement& row, const std::string& path) {
  Attempt attempt;
  attempt.id = row.column_int(0);
  AttemptRecord& r = attempt.record;
  r.trainee_id = row.column_int(1);
  r.exercise_id = row.column_text(2);
  r.curriculum_hash = row.column_text(3);
  r.started_at = parse_timestamp(row.column_text(4), path, "attempts.started_at");
  r.ended_at = parse_timestamp(row.column_text(5), path, "attempts.ended_at");
  r.device_left = row.column_text(6);
  r.device_right = row.column_text(7);
  r.recording_path = row.column_text(8);
  r.recording_checksum = row.column_text(9);
  r.metrics = parse_json_column(row, 10, path, "attempts.metrics_json");
  const std::string which = "attempt " + std::to_string(attempt.id);
  r.score = stored_number(row, 11, 0.0, 100.0, path, "attempts.score", which);
  r.passed = stored_whole_number(row, 12, 0, 1, path, "attempts.passed", which) != 0;
  r.rubric_version = row.column_text(13);
  r.score_breakdown = parse_json_column(row, 14, path, "attempts.score_breakdown_json");
  const std::optional<KnotType> knot_type = find_knot_type(row.column_text(15));
  if (!knot_type) bad_stored_value(row, 15, path, "attempts.knot_type", which, spellings(kKnotTypes));
  r.knot_type = *knot_type;
  r.throw_sequence = parse_json_column(row, 16, path, "attempts.throw_sequence_json");
  const std::string status = row.column_text(17);
  if (status != "complete" && status != "incomplete" && status != "invalid") {
    bad_stored_value(row, 17, path, "attempts.status", which, kAttemptStatusValues);
  }
  r.status = parse_attempt_status(status, path, "attempts.status");
  r.status_reason = row.column_text(18);
  return attempt;
}

// Rescores and the latest review of one attempt. The two statements are prepared once per listing.
// The attempts a filter selects (absent filters bind NULL and match everything; the casts give
// PostgreSQL the type of a parameter that is NULL, which it cannot infer from IS NULL), with their
// rescores and latest reviews: four queries however many attempts (a cohort report over a network
// would otherwise pay three round trips an attempt). Rescores stored in the same millisecond keep
// their insertion order: SQLite's rowid, PostgreSQL's seq column (schema.cpp).
class AttemptQuery {
 public:
  AttemptQuery(Connection& connection, const AttemptFilter& filter, std::optional<Id> attempt_id)
      : connection_(connection), filter_(filter), attempt_id_(attempt_id) {}

  std::vector<Attempt> run() {
    std::vector<Attempt> attempts;
    std::map<Id, std::size_t> index;
    const std::string& path = connection_.path();
    auto row = query(std::string("SELECT ") + kAttemptColumns, "ORDER BY a.trainee_id, a.exercise_id, a.ended_at, a.id");
    while (row.step()) {
      attempts.push_back(read_attempt_row(row, path));
      index[attempts.back().id] = attempts.size() - 1;
    }
    if (attempts.empty()) return attempts;
    const char* order = connection_.backend() == Backend::kPostgres ? "s.seq" : "s.rowid";
    auto rescores = query(
        "SELECT s.attempt_id, s.rubric_version, s.score, s.passed, s.score_breakdown_json, s.scored_at",
        std::string("ORDER BY s.attempt_id, s.scored_at, ") + order, "JOIN attempt_scores s ON s.attempt_id = a.id");
    while (rescores.step()) {
      const auto found = index.find(rescores.column_int(0));
      if (found == index.end()) continue;  // an attempt stored after the first query
      Attempt& attempt = attempts[found->second];
      const std::string which = "rescore of attempt " + std::to_string(attempt.id);
      attempt.rescores.push_back(ScoreVersion{rescores.column_text(1),
                                              stored_number(rescores, 2, 0.0, 100.0, path, "attempt_scores.score", which),
                                              stored_whole_number(rescores, 3, 0, 1, path, "attempt_scores.passed", which) != 0,
                                              parse_json_column(rescores, 4, path, "attempt_scores.score_breakdown_json"),
                                              parse_timestamp(rescores.column_text(5), path, "attempt_scores.scored_at")});
    }
    // Oldest first, so that the last row of an attempt is its latest review (and override).
    auto reviews = query("SELECT r.attempt_id, r.instructor_id",
                         "ORDER BY r.attempt_id, r.created_at, r.id", "JOIN reviews r ON r.attempt_id = a.id");
    while (reviews.step()) {
      const auto found = index.find(reviews.column_int(0));
      if (found != index.end()) attempts[found->second].reviewing_instructor_id = reviews.column_int(1);
    }
    auto overrides = query("SELECT r.attempt_id, r.override_score, r.override_instructor_id",
                           "AND r.override_score IS NOT NULL ORDER BY r.attempt_id, r.override_at, r.id",
                           "JOIN reviews r ON r.attempt_id = a.id");
    while (overrides.step()) {
      const auto found = index.find(overrides.column_int(0));
      if (found == index.end()) continue;
      Attempt& attempt = attempts[found->second];
      attempt.override_score = stored_number(overrides, 1, 0.0, 100.0, path, "reviews.override_score",
                                             "a review of attempt " + std::to_string(attempt.id));
      attempt.override_instructor_id = overrides.column_int(2);
    }
    return attempts;
  }

 private:
  // SELECT ... FROM the filtered attempts [JOIN ...] WHERE filter [tail]: one filter for all four.
  Statement query(const std::string& select, const std::string& tail, const std::string& join = "") {
    auto statement = connection_.prepare(select + " FROM attempts a JOIN trainees t ON t.id = a.trainee_id " + join +
                                         " WHERE (CAST(?1 AS BIGINT) IS NULL OR a.trainee_id = ?1) "
                                         "AND (CAST(?2 AS TEXT) IS NULL OR t.cohort = ?2) "
                                         "AND (CAST(?3 AS TEXT) IS NULL OR a.exercise_id = ?3) "
                                         "AND (CAST(?4 AS BIGINT) IS NULL OR a.id = ?4) " + tail);
    statement.bind(1, filter_.trainee_id).bind(2, filter_.cohort).bind(3, filter_.exercise_id).bind(4, attempt_id_);
    return statement;
  }

  Connection& connection_;
  const AttemptFilter& filter_;
  std::optional<Id> attempt_id_;
};

ProgressRecord read_progress(const Statement& row, const std::string& path) {
  ProgressRecord record;
  record.trainee_id = row.column_int(0);
  record.exercise_id = row.column_text(1);
  record.status = parse_progress_status(row.column_text(2), path, "progress.status");
  const std::string which =
      "row (trainee " + std::to_string(record.trainee_id) + ", exercise '" + record.exercise_id + "')";
  constexpr std::int64_t kMaxCount = std::numeric_limits<int>::max();
  record.attempts = static_cast<int>(stored_whole_number(row, 5, 0, kMaxCount, path, "progress.attempts", which));
  record.total_passes =
      static_cast<int>(stored_whole_number(row, 4, 0, record.attempts, path, "progress.total_passes", which));
  record.consecutive_passes = static_cast<int>(
      stored_whole_number(row, 3, 0, record.total_passes, path, "progress.consecutive_passes", which));
  if (!row.is_null(6)) {
    record.attempts_to_proficiency = static_cast<int>(
        stored_whole_number(row, 6, 1, record.attempts, path, "progress.attempts_to_proficiency", which));
  }
  record.updated_at = parse_timestamp(row.column_text(7), path, "progress.updated_at");
  return record;
}

constexpr const char* kProgressColumns =
    "trainee_id, exercise_id, status, consecutive_passes, total_passes, attempts, attempts_to_proficiency, updated_at";

}  // namespace

// ---- recordings ------------------------------------------------------------------------------

bool Database::store_recording(const std::string& checksum, std::string_view bytes) {
  if (checksum.empty()) throw InputError("recording", "checksum", "must not be empty");
  require_utf8("recording", "checksum", checksum);
  const std::size_t parts = (bytes.size() + kRecordingPartBytes - 1) / kRecordingPartBytes;
  return run_write_transaction(*connection_, [&] {
    const bool added = connection_
                           ->prepare("INSERT INTO recordings (checksum, size, parts, stored_at) VALUES (?1, ?2, ?3, ?4) "
                                     "ON CONFLICT (checksum) DO NOTHING RETURNING 1")
                           .bind(1, checksum)
                           .bind(2, static_cast<std::int64_t>(bytes.size()))
                           .bind(3, static_cast<std::int64_t>(parts))
                           .bind(4, format_timestamp(std::chrono::system_clock::now()))
                           .step();
    if (!added) {
      // The checksum is training's 64-bit content hash, not a cryptographic one: bytes of another
      // length under it are two recordings with one checksum, refused rather than taken as stored.
      auto stored = connection_->prepare("SELECT size FROM recordings WHERE checksum = ?1");
      stored.bind(1, checksum);
      if (stored.step() && stored.column_int(0) != static_cast<std::int64_t>(bytes.size())) {
        throw InputError(path(), "recordings.checksum",
                         "holds a recording of " + std::to_string(stored.column_int(0)) + " bytes under " +
                             quoted(checksum) + ", not this one of " + std::to_string(bytes.size()) +
                             " bytes: two recordings with one checksum; keep this one's file where its attempt says");
      }
      return false;
    }
    auto insert = connection_->prepare("INSERT INTO recording_parts (checksum, part, bytes) VALUES (?1, ?2, ?3)");
    for (std::size_t part = 0; part < parts; ++part) {
      insert.reset();
      insert.bind(1, checksum)
          .bind(2, static_cast<std::int64_t>(part))
          .bind_blob(3, bytes.substr(part * kRecordingPartBytes, kRecordingPartBytes))
          .run();
    }
    return true;
  });
}

bool Database::has_recording(const std::string& checksum) {
  auto row = connection_->prepare("SELECT 1 FROM recordings WHERE checksum = ?1");
  row.bind(1, checksum);
  return row.step();
}

bool Database::load_recording(const std::string& checksum, const std::function<void(std::string_view)>& sink) {
  bool found = false;
  read_snapshot([&] {
    auto head = connection_->prepare("SELECT size, parts FROM recordings WHERE checksum = ?1");
    head.bind(1, checksum);
    if (!head.step()) return;
    found = true;
    const std::int64_t size = head.column_int(0), parts = head.column_int(1);
    // One part per query: a reader holds one part in memory, not the whole recording.
    auto part = connection_->prepare("SELECT bytes FROM recording_parts WHERE checksum = ?1 AND part = ?2");
    std::int64_t total = 0;
    for (std::int64_t k = 0; k < parts; ++k) {
      part.reset();
      part.bind(1, checksum).bind(2, k);
      if (!part.step()) break;
      const std::string bytes = part.column_blob(0);
      total += static_cast<std::int64_t>(bytes.size());
      sink(bytes);
    }
    if (total != size) {
      throw InputError(path(), "recording_parts", "the recording " + quoted(checksum) + " has " + std::to_string(total) +
                                                      " of its " + std::to_string(size) + " bytes; " + kContentRemedy);
    }
  });
  return found;
}

// ---- rows shared with transfer.cpp (rows.hpp) -----------------------------------------------

Id rows::returned_id(Statement& insert) {
  if (!insert.step()) throw DatabaseError("database", "an INSERT ... RETURNING id returned no row");
  return insert.column_int(0);
}

Id rows::insert_attempt(Connection& connection, const AttemptRecord& a) {
  return rows::returned_id(
      connection
          .prepare(
              "INSERT INTO attempts (trainee_id, exercise_id, curriculum_hash, started_at, ended_at, device_left, "
              "device_right, recording_path, recording_checksum, metrics_json, score, passed, rubric_version, "
              "score_breakdown_json, knot_type, throw_sequence_json, status, status_reason) "
              "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18) RETURNING id")
          .bind(1, a.trainee_id)
          .bind(2, a.exercise_id)
          .bind(3, a.curriculum_hash)
          .bind(4, format_timestamp(a.started_at))
          .bind(5, format_timestamp(a.ended_at))
          .bind(6, a.device_left)
          .bind(7, a.device_right)
          .bind(8, a.recording_path)
          .bind(9, a.recording_checksum)
          .bind(10, a.metrics.dump())
          .bind(11, a.score)
          .bind(12, a.passed ? 1 : 0)
          .bind(13, a.rubric_version)
          .bind(14, a.score_breakdown.dump())
          .bind(15, to_string(a.knot_type))
          .bind(16, a.throw_sequence.dump())
          .bind(17, to_string(a.status))
          .bind(18, a.status_reason));
}

void rows::bind_progress(Statement& statement, const ProgressRecord& r, TimePoint updated_at) {
  statement.bind(1, r.trainee_id)
      .bind(2, r.exercise_id)
      .bind(3, to_string(r.status))
      .bind(4, r.consecutive_passes)
      .bind(5, r.total_passes)
      .bind(6, r.attempts)
      .bind(7, r.attempts_to_proficiency ? std::optional<std::int64_t>(*r.attempts_to_proficiency) : std::nullopt)
      .bind(8, format_timestamp(updated_at));
}

bool rows::insert_rescore(Connection& connection, Id attempt_id, const ScoreVersion& s, TimePoint scored_at) {
  return connection
      .prepare(
          "INSERT INTO attempt_scores (attempt_id, rubric_version, score, passed, score_breakdown_json, scored_at) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6) ON CONFLICT (attempt_id, rubric_version) DO NOTHING RETURNING 1")
      .bind(1, attempt_id)
      .bind(2, s.rubric_version)
      .bind(3, s.score)
      .bind(4, s.passed ? 1 : 0)
      .bind(5, s.score_breakdown.dump())
      .bind(6, format_timestamp(scored_at))
      .step();
}

Id rows::insert_review(Connection& connection, const ReviewRow& r) {
  auto insert = connection.prepare(
      "INSERT INTO reviews (attempt_id, instructor_id, osats_1, osats_2, osats_3, osats_4, osats_5, osats_6, osats_7, "
      "comment, created_at, override_score, override_instructor_id, override_at, override_reason) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15) RETURNING id");
  insert.bind(1, r.attempt_id).bind(2, r.instructor_id);
  for (int i = 0; i < kOsatsItems; ++i) {
    if (r.osats) {
      insert.bind(3 + i, (*r.osats)[static_cast<std::size_t>(i)]);
    } else {
      insert.bind_null(3 + i);
    }
  }
  insert.bind(10, r.comment).bind(11, r.created_at).bind(12, r.override_score);
  if (r.override_score) {
    insert.bind(13, r.instructor_id).bind(14, r.override_at);
  } else {
    insert.bind_null(13).bind_null(14);
  }
  insert.bind(15, r.override_score ? r.override_reason : std::nullopt);
  return rows::returned_id(insert);
}

// ---- enums and time --------------------------------------------------------------------------

const char* to_string(ProgressStatus status) {
  switch (status) {
    case ProgressStatus::kLocked: return "locked";
    case ProgressStatus::kOpen: return "open";
    case ProgressStatus::kProficient: return "proficient";
  }
  return "?";
}

const char* to_string(AttemptStatus status) {
  switch (status) {
    case AttemptStatus::kComplete: return "complete";
    case AttemptStatus::kIncomplete: return "incomplete";
    case AttemptStatus::kInvalid: return "invalid";
  }
  return "?";
}

AttemptStatus parse_attempt_status(const std::string& text, const std::string& source, const std::string& field) {
  if (text == "complete") return AttemptStatus::kComplete;
  if (text == "incomplete") return AttemptStatus::kIncomplete;
  if (text == "invalid") return AttemptStatus::kInvalid;
  throw InputError(source, field, "is " + quoted(text) + "; allowed: " + kAttemptStatusValues);
}

ProgressStatus parse_progress_status(const std::string& text, const std::string& source, const std::string& field) {
  if (text == "locked") return ProgressStatus::kLocked;
  if (text == "open") return ProgressStatus::kOpen;
  if (text == "proficient") return ProgressStatus::kProficient;
  throw InputError(source, field, "is " + quoted(text) + "; allowed: " + kStatusValues);
}

double metric_value(const nlohmann::json& metrics, const std::string& name) {
  const auto it = metrics.is_object() ? metrics.find(name) : metrics.end();
  if (it == metrics.end() || !it->is_object()) return std::numeric_limits<double>::quiet_NaN();
  const auto value = it->find("value");
  return value != it->end() && value->is_number() ? value->get<double>() : std::numeric_limits<double>::quiet_NaN();
}

std::string metric_value_text(const nlohmann::json& metric, int decimals) {
  const auto value = metric.is_object() ? metric.find("value") : metric.end();
  if (value == metric.end() || value->is_null()) return kNotMeasuredText;
  if (!value->is_number()) return value->dump();  // only in a database edited by hand
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value->get<double>());
  return text;
}

std::string format_timestamp(TimePoint time) {
  using namespace std::chrono;
  const auto millis = floor<milliseconds>(time);
  const auto day = floor<days>(millis);
  const year_month_day date{day};
  const hh_mm_ss clock{millis - day};
  char text[32];
  std::snprintf(text, sizeof text, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ", static_cast<int>(date.year()),
                static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()),
                static_cast<int>(clock.hours().count()), static_cast<int>(clock.minutes().count()),
                static_cast<int>(clock.seconds().count()), static_cast<int>(clock.subseconds().count()));
  return text;
}

TimePoint parse_timestamp(const std::string& text, const std::string& source, const std::string& field) {
  using namespace std::chrono;
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, s = 0, consumed = 0;
  const auto fail = [&]() -> TimePoint {
    throw InputError(source, field, "is " + quoted(text) + "; expected ISO 8601 UTC like 2026-12-12T07:30:17.123Z");
  };
  if (std::sscanf(text.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d%n", &y, &mo, &d, &h, &mi, &s, &consumed) != 6 ||
      consumed != 19) {
    return fail();
  }
  std::size_t pos = 19;
  int millis = 0;
  if (pos < text.size() && text[pos] == '.') {
    ++pos;
    int digits = 0;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9') {
      if (digits < 3) millis = millis * 10 + (text[pos] - '0');
      ++digits;
      ++pos;
    }
    if (digits == 0) return fail();
    for (int i = digits; i < 3; ++i) millis *= 10;
  }
  if (pos + 1 != text.size() || text[pos] != 'Z') return fail();
  const year_month_day date{year{y}, month{static_cast<unsigned>(mo)}, day{static_cast<unsigned>(d)}};
  if (!date.ok() || h > 23 || mi > 59 || s > 59) return fail();
  return sys_days{date} + hours{h} + minutes{mi} + seconds{s} + milliseconds{millis};
}

// ---- Attempt / Review ------------------------------------------------------------------------

double Attempt::effective_score() const {
  if (override_score) return *override_score;
  if (!rescores.empty()) return rescores.back().score;
  return record.score;
}

bool Attempt::effective_passed() const { return rescores.empty() ? record.passed : rescores.back().passed; }

const std::string& Attempt::effective_rubric_version() const {
  return rescores.empty() ? record.rubric_version : rescores.back().rubric_version;
}

int Review::osats_total() const {
  if (!osats) return 0;
  int total = 0;
  for (int item : *osats) total += item;
  return total;
}

// ---- Database: open --------------------------------------------------------------------------

constexpr const char* kNoDatabase = "no lapknot database here; create one with `lapknot trainee add` or `lapknot demo`, "
                                   "or pass --db PATH";

Database Database::open(const std::string& path, const OpenOptions& options) {
  return is_postgres_target(path) ? open_postgres(path, options) : open_sqlite(path, options);
}

namespace {

// The file opened as the options ask: read-only, read-write, or created when missing.
std::unique_ptr<SqliteConnection> open_sqlite_file(const std::string& path, const OpenOptions& options) {
  const bool exists = path == ":memory:" || std::filesystem::exists(path);
  if (!exists && (options.read_only || !options.create_if_missing)) throw InputError(path, "", kNoDatabase);
  using Mode = SqliteConnection::Mode;
  Mode mode = Mode::kReadOnly;
  if (!options.read_only) mode = options.create_if_missing ? Mode::kReadWriteCreate : Mode::kReadWrite;
  auto connection = std::make_unique<SqliteConnection>(path, mode);
  connection->set_busy_timeout(options.busy_timeout_ms);
  return connection;
}

// The file's schema version (0: empty), once it is known to be a SQLite database that is a
// lapknot one (or empty) of a version this build reads.
int read_sqlite_version(SqliteConnection& connection, const std::string& path) {
  int version = 0;
  int application_id = 0;
  int objects = 0;
  try {
    connection.execute_script("PRAGMA foreign_keys = ON");
    version = read_user_version(connection);
    application_id = read_application_id(connection);
    objects = count_schema_objects(connection);
  } catch (const SqliteError& e) {
    if ((e.code() & 0xff) == SQLITE_NOTADB) throw InputError(path, "", "is not a SQLite database");
    throw;
  }
  if (objects > 0 && application_id != kApplicationId) {
    throw InputError(path, "PRAGMA application_id",
                     "is a SQLite database but not a lapknot one (application_id " + std::to_string(application_id) +
                         "); pass another --db");
  }
  if (version > kSchemaVersion) {
    throw InputError(path, "PRAGMA user_version",
                     "schema version " + std::to_string(version) + " is newer than this lapknot supports (" +
                         std::to_string(kSchemaVersion) + "); use a newer lapknot or another --db");
  }
  if (version < 0) {
    throw InputError(path, "PRAGMA user_version",
                     "is " + std::to_string(version) + ", not a lapknot schema version (0 to " + std::to_string(kSchemaVersion) +
                         "); " + kVersionRemedy);
  }
  return version;
}

// Everything is checked before anything is written: a writer never builds on a damaged file, and
// a bad stored value is named here rather than failing a migration's CHECK later.
void check_sqlite_file(SqliteConnection& connection, const std::string& path, int version, const OpenOptions& options) {
  // An empty file (0 bytes, or SQLite's header only) becomes a database only by a command that adds.
  if (options.read_only && version == 0) throw InputError(path, "", std::string("is empty: ") + kNoDatabase);
  const std::string failed_check = !options.read_only && options.quick_check ? run_quick_check(connection) : "";
  if (version > 0) {
    check_schema(connection, version);
    check_content(connection, version);
  }
  if (!failed_check.empty()) {  // a CHECK that check_content has no rule for
    throw InputError(path, "PRAGMA quick_check", "reports \"" + failed_check + "\"; " + kContentRemedy);
  }
}

// A migration that fails on a file whose tables are not those of its user_version (the pragma
// set by hand, or a copy from another program) is the file's fault, not lapknot's.
void migrate_sqlite_file(Connection& target, const std::string& path, int version, const std::string& backup) {
  try {
    apply_migrations(target, version, kSchemaVersion);
  } catch (const SqliteError& e) {
    // Each migration is one transaction: the file is left at the last version that completed.
    throw InputError(path, "PRAGMA user_version",
                     "migration from schema version " + std::to_string(version) + " to " +
                         std::to_string(kSchemaVersion) + " failed (" + e.what() +
                         "): its tables are not those of schema version " + std::to_string(version) + "; " + kVersionRemedy +
                         (backup.empty() ? std::string() : "; a copy of the original is at " + backup));
  }
}

// WAL: readers (an instructor's `review list`) never block the writer, nor it them.
void switch_sqlite_to_wal(SqliteConnection& connection, const std::string& path) {
  auto journal_mode = connection.prepare("PRAGMA journal_mode = WAL");
  journal_mode.step();
  const std::string journal = journal_mode.column_text(0);
  if (journal != "wal" && journal != "memory") {
    throw InputError(path, "PRAGMA journal_mode", "cannot switch to WAL (got " + journal + ")");
  }
}

}  // namespace

Database Database::open_sqlite(const std::string& path, const OpenOptions& options) {
  auto connection = open_sqlite_file(path, options);
  const int version = read_sqlite_version(*connection, path);
  check_sqlite_file(*connection, path, version, options);
  if (options.read_only) {
    // A reader changes no file: an older file is migrated in a copy in memory, which refuses writes.
    if (version < kSchemaVersion) {
      connection = connection->copy_to_memory();
      migrate_sqlite_file(*connection, path, version, "");
      connection->execute_script("PRAGMA foreign_keys = ON; PRAGMA query_only = ON");
    }
    return Database(std::move(connection));
  }
  // The backup comes first, so that it is the file exactly as the older lapknot left it (switching
  // to WAL already rewrites two header bytes).
  std::string backup;
  if (version > 0 && version < kSchemaVersion) {
    backup = backup_path_for(path, version);
    connection->backup_to(backup);
  }
  switch_sqlite_to_wal(*connection, path);
  if (version < kSchemaVersion) migrate_sqlite_file(*connection, path, version, backup);
  return Database(std::move(connection));
}

// PostgreSQL enforces every CHECK and foreign key at all times (no setting turns them off for a
// session), so the content rules that SQLite files need re-checked hold here by construction, and
// there is no file to quick_check or back up: a migration is one transaction, and a failed one
// leaves the database as it was (take a pg_dump before upgrading lapknot all the same).
Database Database::open_postgres(const std::string& target, const OpenOptions& options) {
  auto connection = std::make_unique<PgConnection>(target, options.read_only);
  int version = read_user_version(*connection);
  if (version == 0) {
    // Under the migrations' lock: another opener creates lapknot_schema and the tables in one
    // transaction, so "tables but no lapknot_schema" is never a half-made lapknot database.
    Transaction transaction(*connection, TransactionKind::kSchema);
    version = read_user_version(*connection);
    if (version == 0) {
      auto tables = connection->prepare(
          "SELECT count(*) FROM information_schema.tables WHERE table_schema = current_schema()");
      tables.step();
      if (tables.column_int(0) > 0) {
        throw InputError(target, "lapknot_schema",
                         "the database's schema holds tables but not lapknot's (no lapknot_schema table); pass another "
                         "--db, or a dedicated database or schema (options=-csearch_path=SCHEMA)");
      }
      if (options.read_only || !options.create_if_missing) {
        throw InputError(target, "", std::string("is empty: ") + kNoDatabase);
      }
    }
    transaction.commit();
  }
  if (version > kSchemaVersion) {
    throw InputError(target, "lapknot_schema.version",
                     "schema version " + std::to_string(version) + " is newer than this lapknot supports (" +
                         std::to_string(kSchemaVersion) + "); use a newer lapknot or another --db");
  }
  if (version > 0) check_schema(*connection, version);
  if (version < kSchemaVersion) {
    if (options.read_only) {
      throw InputError(target, "lapknot_schema.version",
                       "schema version " + std::to_string(version) + " is older than this lapknot's (" +
                           std::to_string(kSchemaVersion) + ") and a reader does not migrate a shared database; "
                           "run a command that writes (e.g. `lapknot db migrate`) first");
    }
    try {
      apply_migrations(*connection, version, kSchemaVersion);
    } catch (const DatabaseError& e) {
      throw InputError(target, "lapknot_schema.version",
                       "migration from schema version " + std::to_string(version) + " to " +
                           std::to_string(kSchemaVersion) + " failed and was rolled back (" + e.what() + ")");
    }
  }
  return Database(std::move(connection));
}

int Database::schema_version() { return read_user_version(*connection_); }

void Database::read_snapshot(const std::function<void()>& body) {
  if (snapshot_depth_ > 0) return body();
  Transaction transaction(*connection_, TransactionKind::kRead);
  ++snapshot_depth_;
  try {
    body();
  } catch (...) {
    --snapshot_depth_;
    throw;
  }
  --snapshot_depth_;
  transaction.commit();
}

// ---- trainees and instructors ----------------------------------------------------------------

Trainee Database::add_trainee(const TraineeDef& def) {
  if (def.display_name.empty()) throw InputError("trainee", "name", "must not be empty");
  if (def.cohort.empty()) throw InputError("trainee", "cohort", "must not be empty");
  if (def.external_id && def.external_id->empty()) throw InputError("trainee", "id", "must not be empty when given");
  require_utf8("trainee", "name", def.display_name);
  require_utf8("trainee", "cohort", def.cohort);
  if (def.external_id) require_utf8("trainee", "id", *def.external_id);
  const Id id = run_write_transaction(*connection_, [&] {
    if (def.external_id && find_trainee_by_external_id(*def.external_id)) {
      throw InputError(path(), "trainees.external_id", "a trainee with id " + quoted(*def.external_id) + " already exists");
    }
    return rows::returned_id(
        connection_
            ->prepare("INSERT INTO trainees (external_id, display_name, cohort, created_at) VALUES (?1, ?2, ?3, ?4) "
                      "RETURNING id")
            .bind(1, def.external_id)
            .bind(2, def.display_name)
            .bind(3, def.cohort)
            .bind(4, format_timestamp(std::chrono::system_clock::now())));
  });
  return *find_trainee(id);
}

std::optional<Trainee> Database::find_trainee(Id id) {
  auto row = connection_->prepare(std::string("SELECT ") + kTraineeColumns + " FROM trainees WHERE id = ?1");
  row.bind(1, id);
  if (!row.step()) return std::nullopt;
  return read_trainee(row, path());
}

std::optional<Trainee> Database::find_trainee_by_external_id(const std::string& external_id) {
  auto row = connection_->prepare(std::string("SELECT ") + kTraineeColumns + " FROM trainees WHERE external_id = ?1");
  row.bind(1, external_id);
  if (!row.step()) return std::nullopt;
  return read_trainee(row, path());
}

std::vector<Trainee> Database::list_trainees(const std::optional<std::string>& cohort) {
  auto row = connection_->prepare(std::string("SELECT ") + kTraineeColumns +
                                  " FROM trainees WHERE CAST(?1 AS TEXT) IS NULL OR cohort = ?1 ORDER BY cohort, id");
  row.bind(1, cohort);
  std::vector<Trainee> trainees;
  while (row.step()) trainees.push_back(read_trainee(row, path()));
  return trainees;
}

namespace {
void check_instructor_name(const std::string& name) {
  if (name.empty()) throw InputError("instructor", "name", "must not be empty");
  require_utf8("instructor", "name", name);
}
}  // namespace

Instructor Database::add_instructor(const std::string& name) {
  check_instructor_name(name);
  return run_write_transaction(*connection_, [&] {
    if (find_instructor_by_name(name)) {
      throw InputError(path(), "instructors.name", "an instructor named " + quoted(name) + " already exists");
    }
    return insert_instructor(name);
  });
}

Instructor Database::insert_instructor(const std::string& name) {
  const Id id = rows::returned_id(connection_->prepare("INSERT INTO instructors (name, created_at) VALUES (?1, ?2) RETURNING id")
                                .bind(1, name)
                                .bind(2, format_timestamp(std::chrono::system_clock::now())));
  return *find_instructor(id);
}

std::optional<Instructor> Database::find_instructor(Id id) {
  auto row = connection_->prepare("SELECT id, name, created_at FROM instructors WHERE id = ?1");
  row.bind(1, id);
  if (!row.step()) return std::nullopt;
  return read_instructor(row, path());
}

std::optional<Instructor> Database::find_instructor_by_name(const std::string& name) {
  auto row = connection_->prepare("SELECT id, name, created_at FROM instructors WHERE name = ?1");
  row.bind(1, name);
  if (!row.step()) return std::nullopt;
  return read_instructor(row, path());
}

// One transaction: two instructors annotating at once from two machines both find the one row.
Instructor Database::find_or_add_instructor(const std::string& name) {
  check_instructor_name(name);
  return run_write_transaction(*connection_, [&] {
    if (auto found = find_instructor_by_name(name)) return *found;
    return insert_instructor(name);
  });
}

// ---- curricula -------------------------------------------------------------------------------

Curriculum Database::register_curriculum(const CurriculumDef& def) {
  if (def.content_hash.empty()) throw InputError("curriculum", "content_hash", "must not be empty");
  require_utf8("curriculum", "name", def.name);
  require_utf8("curriculum", "version", def.version);
  require_utf8("curriculum", "path", def.path);
  return run_write_transaction(*connection_, [&] {
    if (auto existing = find_curriculum(def.content_hash)) return *existing;  // commits nothing
    connection_
        ->prepare("INSERT INTO curricula (name, version, content_hash, path, loaded_at) VALUES (?1, ?2, ?3, ?4, ?5)")
        .bind(1, def.name)
        .bind(2, def.version)
        .bind(3, def.content_hash)
        .bind(4, def.path)
        .bind(5, format_timestamp(std::chrono::system_clock::now()))
        .run();
    return *find_curriculum(def.content_hash);
  });
}

std::optional<Curriculum> Database::find_curriculum(const std::string& content_hash) {
  auto row = connection_->prepare(
      "SELECT id, name, version, content_hash, path, loaded_at FROM curricula WHERE content_hash = ?1");
  row.bind(1, content_hash);
  if (!row.step()) return std::nullopt;
  return Curriculum{row.column_int(0),  row.column_text(1), row.column_text(2), row.column_text(3),
                    row.column_text(4), parse_timestamp(row.column_text(5), path(), "curricula.loaded_at")};
}

// ---- attempts --------------------------------------------------------------------------------

Id Database::insert_attempt(const AttemptRecord& a, const std::vector<ProgressRecord>& progress_updates) {
  return insert_attempt_with_progress(a, [&](Database&, Id) { return progress_updates; });
}

Id Database::insert_attempt_with_progress(const AttemptRecord& a, const ProgressFromStored& progress_from_stored) {
  validate_metrics(a.metrics);
  validate_score(a.score, "attempt", "score");
  if (a.exercise_id.empty()) throw InputError("attempt", "exercise_id", "must not be empty");
  if (a.ended_at < a.started_at) throw InputError("attempt", "ended_at", "is before started_at");
  require_utf8("attempt", "exercise_id", a.exercise_id);
  require_utf8("attempt", "device_left", a.device_left);
  require_utf8("attempt", "device_right", a.device_right);
  require_utf8("attempt", "recording_path", a.recording_path);
  require_utf8("attempt", "status_reason", a.status_reason);
  return run_write_transaction(*connection_, [&] {
    if (!find_trainee(a.trainee_id)) {
      throw InputError(path(), "attempt.trainee_id", "no trainee " + std::to_string(a.trainee_id));
    }
    if (!find_curriculum(a.curriculum_hash)) {
      throw InputError(path(), "attempt.curriculum_hash",
                       "curriculum " + quoted(a.curriculum_hash) + " is not registered");
    }
    const Id id = rows::insert_attempt(*connection_, a);
    for (const auto& record : progress_from_stored(*this, id)) write_progress(record);
    return id;
  });
}

std::optional<Attempt> Database::get_attempt(Id id) {
  auto attempts = AttemptQuery(*connection_, {}, id).run();
  if (attempts.empty()) return std::nullopt;
  return std::move(attempts.front());
}

std::vector<Attempt> Database::list_attempts(const AttemptFilter& filter) {
  return AttemptQuery(*connection_, filter, std::nullopt).run();
}

namespace {
// "rubric 1 -> 2, score 96.3 -> 80.0, passed -> failed": the computed scores (an override is the
// reviewer's, and stays; it is named when there is one).
std::string rescore_audit_detail(const Attempt& before, const ScoreVersion& after, const std::string& who) {
  const double old_score = before.rescores.empty() ? before.record.score : before.rescores.back().score;
  const auto pass_text = [](bool passed) { return passed ? "passed" : "failed"; };
  char scores[160];
  std::snprintf(scores, sizeof scores, ", score %.1f -> %.1f, %s -> %s", old_score, after.score,
                pass_text(before.effective_passed()), pass_text(after.passed));
  std::string detail = who.empty() ? std::string() : who + ": ";
  detail.append("rubric ").append(before.effective_rubric_version()).append(" -> ").append(after.rubric_version).append(scores);
  if (before.override_score) {
    std::snprintf(scores, sizeof scores, "; the override %.1f still applies", *before.override_score);
    detail.append(scores);
  }
  return detail;
}
}  // namespace

void Database::add_rescore(Id attempt_id, const ScoreVersion& score, const AuditActor& actor,
                           const ProgressFromStored& progress) {
  validate_score(score.score, "rescore", "score");
  if (score.rubric_version.empty()) throw InputError("rescore", "rubric_version", "must not be empty");
  run_write_transaction(*connection_, [&] {
    auto attempt = get_attempt(attempt_id);
    if (!attempt) throw InputError(path(), "attempt", "no attempt " + std::to_string(attempt_id));
    bool known = attempt->record.rubric_version == score.rubric_version;
    for (const auto& existing : attempt->rescores) known = known || existing.rubric_version == score.rubric_version;
    if (known) {
      throw InputError(path(), "attempt_scores.rubric_version",
                       "attempt " + std::to_string(attempt_id) + " already has a score under rubric " +
                           quoted(score.rubric_version));
    }
    const TimePoint scored_at = score.scored_at == TimePoint{} ? std::chrono::system_clock::now() : score.scored_at;
    rows::insert_rescore(*connection_, attempt_id, score, scored_at);
    write_audit({actor.user_id, AuditAction::kRescore, attempt_id, rescore_audit_detail(*attempt, score, actor.description)});
    if (progress) {
      for (const auto& record : progress(*this, attempt_id)) write_progress(record);
    }
  });
}

// ---- reviews ---------------------------------------------------------------------------------

Review Database::add_review(const ReviewDef& def, const std::optional<AuditEvent>& audit) {
  if (def.osats) {
    for (int i = 0; i < kOsatsItems; ++i) {
      const int item = (*def.osats)[static_cast<std::size_t>(i)];
      if (item < 1 || item > 5) {
        throw InputError("review", "osats[" + std::to_string(i + 1) + "]",
                         "must be from 1 to 5, got " + std::to_string(item));
      }
    }
  }
  if (def.override_score) validate_score(*def.override_score, "review", "override");
  require_utf8("review", "comment", def.comment);
  require_utf8("review", "override_reason", def.override_reason);
  if (!def.override_score && !def.override_reason.empty()) {
    throw InputError("review", "override_reason", "is given without an override score");
  }
  const Id id = run_write_transaction(*connection_, [&] {
    if (!get_attempt(def.attempt_id)) {
      throw InputError(path(), "attempt", "no attempt " + std::to_string(def.attempt_id));
    }
    if (!find_instructor(def.instructor_id)) {
      throw InputError(path(), "instructor", "no instructor " + std::to_string(def.instructor_id));
    }
    const std::string now = format_timestamp(std::chrono::system_clock::now());
    const Id review_id = rows::insert_review(*connection_, {def.attempt_id, def.instructor_id, def.osats, def.comment, now,
                                              def.override_score,
                                              def.override_score ? std::optional<std::string>(now) : std::nullopt,
                                              def.override_reason.empty() ? std::nullopt
                                                                          : std::optional<std::string>(def.override_reason)});
    if (audit) {
      AuditEvent event = *audit;
      event.attempt_id = def.attempt_id;
      write_audit(event);
    }
    return review_id;
  });
  for (auto& review : reviews_for_attempt(def.attempt_id)) {
    if (review.id == id) return review;
  }
  throw DatabaseError(path(), "review " + std::to_string(id) + " vanished after insert");
}

std::vector<Review> Database::reviews_for_attempt(Id attempt_id) {
  auto row = connection_->prepare(
      "SELECT r.id, r.attempt_id, r.instructor_id, i.name, r.osats_1, r.osats_2, r.osats_3, r.osats_4, r.osats_5, "
      "r.osats_6, r.osats_7, r.comment, r.override_score, r.override_at, r.created_at, r.override_reason "
      "FROM reviews r JOIN instructors i ON i.id = r.instructor_id WHERE r.attempt_id = ?1 ORDER BY r.created_at, r.id");
  row.bind(1, attempt_id);
  std::vector<Review> reviews;
  while (row.step()) {
    Review review;
    review.id = row.column_int(0);
    review.attempt_id = row.column_int(1);
    review.instructor_id = row.column_int(2);
    review.instructor_name = row.column_text(3);
    const std::string which = "review " + std::to_string(review.id);
    if (!row.is_null(4)) {
      std::array<int, kOsatsItems> items{};
      for (int i = 0; i < kOsatsItems; ++i) {
        items[static_cast<std::size_t>(i)] = static_cast<int>(
            stored_whole_number(row, 4 + i, 1, 5, path(), "reviews.osats_" + std::to_string(i + 1), which));
      }
      review.osats = items;
    }
    review.comment = row.column_text(11);
    if (!row.is_null(12)) review.override_score = stored_number(row, 12, 0.0, 100.0, path(), "reviews.override_score", which);
    if (auto at = row.column_optional_text(13)) review.override_at = parse_timestamp(*at, path(), "reviews.override_at");
    review.created_at = parse_timestamp(row.column_text(14), path(), "reviews.created_at");
    review.override_reason = row.column_optional_text(15).value_or("");
    reviews.push_back(std::move(review));
  }
  return reviews;
}

// ---- progress --------------------------------------------------------------------------------

std::optional<ProgressRecord> Database::get_progress(Id trainee_id, const std::string& exercise_id) {
  auto row = connection_->prepare(std::string("SELECT ") + kProgressColumns +
                                  " FROM progress WHERE trainee_id = ?1 AND exercise_id = ?2");
  row.bind(1, trainee_id).bind(2, exercise_id);
  if (!row.step()) return std::nullopt;
  return read_progress(row, path());
}

std::vector<ProgressRecord> Database::list_progress(Id trainee_id) {
  auto row = connection_->prepare(std::string("SELECT ") + kProgressColumns +
                                  " FROM progress WHERE trainee_id = ?1 ORDER BY exercise_id");
  row.bind(1, trainee_id);
  std::vector<ProgressRecord> records;
  while (row.step()) records.push_back(read_progress(row, path()));
  return records;
}

void Database::set_progress(const std::vector<ProgressRecord>& records) {
  run_write_transaction(*connection_, [&] {
    for (const auto& record : records) write_progress(record);
  });
}

void Database::write_progress(const ProgressRecord& r) {
  if (r.consecutive_passes < 0 || r.total_passes < 0 || r.attempts < 0 || r.total_passes > r.attempts ||
      r.consecutive_passes > r.total_passes) {
    throw InputError("progress", r.exercise_id,
                     "counts must satisfy 0 <= consecutive passes <= total passes <= attempts");
  }
  if (r.attempts_to_proficiency && (*r.attempts_to_proficiency < 1 || *r.attempts_to_proficiency > r.attempts)) {
    throw InputError("progress", r.exercise_id, "attempts to proficiency must be from 1 to the attempts");
  }
  if (r.status == ProgressStatus::kProficient && r.attempts == 0) {
    throw InputError("progress", r.exercise_id, "a proficient exercise has at least one attempt");
  }
  const TimePoint updated = r.updated_at == TimePoint{} ? std::chrono::system_clock::now() : r.updated_at;
  // attempts_to_proficiency: the caller's value if given; else kept from the first time the status
  // became proficient; cleared if the status is no longer proficient (e.g. after a rescore).
  auto upsert = connection_->prepare(
      "INSERT INTO progress (trainee_id, exercise_id, status, consecutive_passes, total_passes, attempts, "
      "attempts_to_proficiency, updated_at) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, COALESCE(?7, CASE WHEN ?3 = 'proficient' THEN ?6 END), ?8) "
      "ON CONFLICT (trainee_id, exercise_id) DO UPDATE SET status = excluded.status, "
      "consecutive_passes = excluded.consecutive_passes, total_passes = excluded.total_passes, "
      "attempts = excluded.attempts, updated_at = excluded.updated_at, "
      "attempts_to_proficiency = CASE WHEN excluded.status <> 'proficient' THEN NULL "
      "WHEN ?7 IS NOT NULL THEN ?7 "
      "ELSE COALESCE(progress.attempts_to_proficiency, excluded.attempts_to_proficiency) END");
  rows::bind_progress(upsert, r, updated);
  upsert.run();
}

}  // namespace lapknot::db
