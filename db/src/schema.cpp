// Schema migrations (see schema.hpp). Enumerated text columns carry CHECK constraints and JSON
// columns json_valid() checks, so even a writer that bypasses this library cannot store values the
// readers would misinterpret; Database::open re-checks them for files written with checks disabled.
#include "lapknot/db/schema.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <map>
#include <string>
#include <vector>

#include "lapknot/common/error.hpp"

namespace lapknot::db {

namespace {

constexpr const char* kMigration1 = R"sql(
CREATE TABLE trainees (
  id           INTEGER PRIMARY KEY,
  external_id  TEXT UNIQUE,
  display_name TEXT NOT NULL CHECK (length(display_name) > 0),
  cohort       TEXT NOT NULL CHECK (length(cohort) > 0),
  created_at   TEXT NOT NULL
);
CREATE INDEX trainees_by_cohort ON trainees (cohort);

CREATE TABLE instructors (
  id         INTEGER PRIMARY KEY,
  name       TEXT NOT NULL UNIQUE CHECK (length(name) > 0),
  created_at TEXT NOT NULL
);

CREATE TABLE curricula (
  id           INTEGER PRIMARY KEY,
  name         TEXT NOT NULL,
  version      TEXT NOT NULL,
  content_hash TEXT NOT NULL UNIQUE,
  path         TEXT NOT NULL,
  loaded_at    TEXT NOT NULL
);

CREATE TABLE attempts (
  id                   INTEGER PRIMARY KEY,
  trainee_id           INTEGER NOT NULL REFERENCES trainees (id),
  exercise_id          TEXT NOT NULL,
  curriculum_hash      TEXT NOT NULL REFERENCES curricula (content_hash),
  started_at           TEXT NOT NULL,
  ended_at             TEXT NOT NULL,
  recording_path       TEXT NOT NULL,
  recording_checksum   TEXT NOT NULL,
  metrics_json         TEXT NOT NULL CHECK (json_valid(metrics_json)),
  score                REAL NOT NULL CHECK (score BETWEEN 0 AND 100),
  passed               INTEGER NOT NULL CHECK (passed IN (0, 1)),
  rubric_version       TEXT NOT NULL,
  score_breakdown_json TEXT NOT NULL CHECK (json_valid(score_breakdown_json)),
  knot_type            TEXT NOT NULL,
  throw_sequence_json  TEXT NOT NULL CHECK (json_valid(throw_sequence_json))
);
CREATE INDEX attempts_by_trainee ON attempts (trainee_id, exercise_id, ended_at);

CREATE TABLE reviews (
  id            INTEGER PRIMARY KEY,
  attempt_id    INTEGER NOT NULL REFERENCES attempts (id),
  instructor_id INTEGER NOT NULL REFERENCES instructors (id),
  osats_1 INTEGER CHECK (osats_1 BETWEEN 1 AND 5),
  osats_2 INTEGER CHECK (osats_2 BETWEEN 1 AND 5),
  osats_3 INTEGER CHECK (osats_3 BETWEEN 1 AND 5),
  osats_4 INTEGER CHECK (osats_4 BETWEEN 1 AND 5),
  osats_5 INTEGER CHECK (osats_5 BETWEEN 1 AND 5),
  osats_6 INTEGER CHECK (osats_6 BETWEEN 1 AND 5),
  osats_7 INTEGER CHECK (osats_7 BETWEEN 1 AND 5),
  comment       TEXT NOT NULL DEFAULT '',
  created_at    TEXT NOT NULL
);
CREATE INDEX reviews_by_attempt ON reviews (attempt_id);

CREATE TABLE progress (
  trainee_id              INTEGER NOT NULL REFERENCES trainees (id),
  exercise_id             TEXT NOT NULL,
  status                  TEXT NOT NULL CHECK (status IN ('locked', 'open', 'proficient')),
  consecutive_passes      INTEGER NOT NULL CHECK (consecutive_passes >= 0),
  total_passes            INTEGER NOT NULL CHECK (total_passes >= 0),
  attempts                INTEGER NOT NULL CHECK (attempts >= 0),
  attempts_to_proficiency INTEGER,
  updated_at              TEXT NOT NULL,
  PRIMARY KEY (trainee_id, exercise_id)
);
)sql";

// Version 2. SQLite accepts a column CHECK that reads other columns of the row, and (since 3.37)
// verifies added CHECKs against existing rows, so the constraints come in with the new columns.
constexpr const char* kMigration2 = R"sql(
ALTER TABLE attempts ADD COLUMN device_left  TEXT NOT NULL DEFAULT '';
ALTER TABLE attempts ADD COLUMN device_right TEXT NOT NULL DEFAULT '';

ALTER TABLE reviews ADD COLUMN override_score REAL CHECK (override_score BETWEEN 0 AND 100);
ALTER TABLE reviews ADD COLUMN override_instructor_id INTEGER REFERENCES instructors (id);
-- an override always says who and when, and OSATS items come all seven or none
ALTER TABLE reviews ADD COLUMN override_at TEXT CHECK (
  (override_score IS NULL) = (override_instructor_id IS NULL)
  AND (override_score IS NULL) = (override_at IS NULL)
  AND (osats_1 IS NULL) + (osats_2 IS NULL) + (osats_3 IS NULL) + (osats_4 IS NULL)
      + (osats_5 IS NULL) + (osats_6 IS NULL) + (osats_7 IS NULL) IN (0, 7));

CREATE TABLE attempt_scores (
  attempt_id           INTEGER NOT NULL REFERENCES attempts (id),
  rubric_version       TEXT NOT NULL,
  score                REAL NOT NULL CHECK (score BETWEEN 0 AND 100),
  passed               INTEGER NOT NULL CHECK (passed IN (0, 1)),
  score_breakdown_json TEXT NOT NULL CHECK (json_valid(score_breakdown_json)),
  scored_at            TEXT NOT NULL,
  PRIMARY KEY (attempt_id, rubric_version)
);
)sql";

// Version 3 (issue 28.8). A progress row's counts are consistent (consecutive passes <= total passes
// <= attempts, whole numbers) and attempts_to_proficiency is 1..attempts: a table CHECK, which SQLite
// can only add by rebuilding the table. Database::open checks the stored rows before migrating, so
// a row that would fail here is reported by name instead of as a failed migration.
constexpr const char* kMigration3 = R"sql(
CREATE TABLE progress_v3 (
  trainee_id              INTEGER NOT NULL REFERENCES trainees (id),
  exercise_id             TEXT NOT NULL,
  status                  TEXT NOT NULL CHECK (status IN ('locked', 'open', 'proficient')),
  consecutive_passes      INTEGER NOT NULL,
  total_passes            INTEGER NOT NULL,
  attempts                INTEGER NOT NULL,
  attempts_to_proficiency INTEGER,
  updated_at              TEXT NOT NULL,
  PRIMARY KEY (trainee_id, exercise_id),
  CHECK (typeof(consecutive_passes) = 'integer' AND typeof(total_passes) = 'integer'
         AND typeof(attempts) = 'integer'
         AND 0 <= consecutive_passes AND consecutive_passes <= total_passes AND total_passes <= attempts),
  CHECK (attempts_to_proficiency IS NULL
         OR (typeof(attempts_to_proficiency) = 'integer' AND attempts_to_proficiency BETWEEN 1 AND attempts))
);
INSERT INTO progress_v3 (trainee_id, exercise_id, status, consecutive_passes, total_passes, attempts,
                         attempts_to_proficiency, updated_at)
  SELECT trainee_id, exercise_id, status, consecutive_passes, total_passes, attempts, attempts_to_proficiency,
         updated_at FROM progress;
DROP TABLE progress;
ALTER TABLE progress_v3 RENAME TO progress;
)sql";

constexpr std::array<const char*, kSchemaVersion> kMigrations = {kMigration1, kMigration2, kMigration3};

// Table -> column names, as sqlite_master and PRAGMA table_info report them.
using Columns = std::map<std::string, std::vector<std::string>>;

Columns read_columns(Connection& connection) {
  Columns columns;
  auto tables = connection.prepare(
      "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY name");
  while (tables.step()) {
    const std::string table = tables.column_text(0);
    auto info = connection.prepare("SELECT name FROM pragma_table_info(?1) ORDER BY cid");
    info.bind(1, table);
    auto& names = columns[table];
    while (info.step()) names.push_back(info.column_text(0));
  }
  return columns;
}

}  // namespace

int read_user_version(Connection& connection) {
  auto statement = connection.prepare("PRAGMA user_version");
  statement.step();
  return static_cast<int>(statement.column_int(0));
}

void apply_migrations(Connection& connection, int from_version, int to_version) {
  assert(from_version >= 0 && from_version < to_version && to_version <= kSchemaVersion);
  for (int version = from_version + 1; version <= to_version; ++version) {
    Transaction transaction(connection);
    // Another process may have migrated while we waited for the write lock: re-read under it.
    if (read_user_version(connection) != version - 1) continue;
    connection.execute_script(kMigrations[static_cast<std::size_t>(version - 1)]);
    // PRAGMA takes no bound parameters; the values are compile-time integers, not user text.
    const std::string pragmas = "PRAGMA user_version = " + std::to_string(version) +
                                "; PRAGMA application_id = " + std::to_string(kApplicationId) + ";";
    connection.execute_script(pragmas.c_str());
    transaction.commit();
  }
}

void check_schema(Connection& connection, int version) {
  assert(version >= 1 && version <= kSchemaVersion);
  // The tables and columns migrations 1..version make, built afresh: one definition of the schema.
  Connection expected_database(":memory:", Connection::Mode::kReadWriteCreate);
  apply_migrations(expected_database, 0, version);
  const Columns expected = read_columns(expected_database);
  const Columns actual = read_columns(connection);
  const std::string remedy = "the file is not as lapknot (schema version " + std::to_string(version) +
                             ") wrote it; restore it from a copy (a migration leaves PATH.v<N>.bak) or pass another --db";
  for (const auto& [table, columns] : expected) {
    const auto found = actual.find(table);
    if (found == actual.end()) throw InputError(connection.path(), "table " + table, "is missing; " + remedy);
    for (const auto& column : columns) {
      if (std::find(found->second.begin(), found->second.end(), column) == found->second.end()) {
        throw InputError(connection.path(), table + "." + column, "column is missing; " + remedy);
      }
    }
  }
}

}  // namespace lapknot::db
