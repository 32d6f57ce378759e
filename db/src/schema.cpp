// Schema migrations (see schema.hpp). Enumerated text columns carry CHECK constraints and JSON
// columns json_valid() checks, so even a writer that bypasses this library cannot store values the
// readers would misinterpret; Database::open re-checks them for files written with checks disabled.
#include "lapknot/db/schema.hpp"

#include <algorithm>
#include <array>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "lapknot/common/error.hpp"
#include "lapknot/db/database.hpp"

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

// Version 4 (issue 24.3): recordings kept in the database, for a central database that machines
// other than the recording one read (rescore, review). Content-addressed by the attempts'
// recording_checksum, so an attempt finds its bytes and two attempts never store the same bytes
// twice; in parts of at most kRecordingPartBytes (database.cpp), because PostgreSQL holds at most
// 1 GB in one value and a recording may have 2 GiB, and so that no statement carries a whole one.
constexpr const char* kMigration4 = R"sql(
CREATE TABLE recordings (
  checksum  TEXT PRIMARY KEY CHECK (length(checksum) > 0),
  size      INTEGER NOT NULL CHECK (size >= 0),
  parts     INTEGER NOT NULL CHECK (parts >= 0),
  stored_at TEXT NOT NULL
);
CREATE TABLE recording_parts (
  checksum TEXT NOT NULL REFERENCES recordings (checksum),
  part     INTEGER NOT NULL CHECK (part >= 0),
  bytes    BLOB NOT NULL,
  PRIMARY KEY (checksum, part)
);
)sql";

// Version 5 (issue 25): the people who log in to `lapknot serve`, what each may see, and what each
// changed. A user has one role; a trainee user is one trainee, an instructor user one instructor
// (whose name signs the reviews); user_cohorts are the cohorts an instructor reviews. password_hash
// is libsodium's Argon2id string (algorithm, parameters, salt and hash in one text), never a
// password. audit_log keeps every change made through the server and every login, with who and
// when; its rows are never updated or deleted by lapknot. An override now says why
// (override_reason); overrides stored before version 5 have none.
constexpr const char* kMigration5 = R"sql(
CREATE TABLE users (
  id            INTEGER PRIMARY KEY,
  name          TEXT NOT NULL UNIQUE CHECK (length(name) > 0),
  password_hash TEXT NOT NULL CHECK (length(password_hash) > 0),
  role          TEXT NOT NULL CHECK (role IN ('trainee', 'instructor', 'director', 'admin')),
  trainee_id    INTEGER REFERENCES trainees (id),
  instructor_id INTEGER REFERENCES instructors (id),
  created_at    TEXT NOT NULL,
  CHECK ((role = 'trainee') = (trainee_id IS NOT NULL)),
  CHECK ((role = 'instructor') = (instructor_id IS NOT NULL))
);
CREATE TABLE user_cohorts (
  user_id INTEGER NOT NULL REFERENCES users (id),
  cohort  TEXT NOT NULL CHECK (length(cohort) > 0),
  PRIMARY KEY (user_id, cohort)
);
CREATE TABLE audit_log (
  id         INTEGER PRIMARY KEY,
  at         TEXT NOT NULL,
  user_id    INTEGER REFERENCES users (id),
  action     TEXT NOT NULL CHECK (action IN ('login', 'login_refused', 'logout', 'review', 'user_add')),
  attempt_id INTEGER REFERENCES attempts (id),
  detail     TEXT NOT NULL DEFAULT ''
);
CREATE INDEX audit_log_by_attempt ON audit_log (attempt_id);
ALTER TABLE reviews ADD COLUMN override_reason TEXT CHECK (override_reason IS NULL OR override_score IS NOT NULL);
)sql";

// Version 6 (issue 25): a rescore is audited like a review, so audit_log's action takes 'rescore'.
// SQLite cannot alter a CHECK: the table is rebuilt, keeping every row with its id (the log's order),
// and its index made again (DROP TABLE drops it). No table refers to audit_log, so dropping it
// under foreign_keys = ON deletes nothing elsewhere.
constexpr const char* kMigration6 = R"sql(
CREATE TABLE audit_log_v6 (
  id         INTEGER PRIMARY KEY,
  at         TEXT NOT NULL,
  user_id    INTEGER REFERENCES users (id),
  action     TEXT NOT NULL CHECK (action IN ('login', 'login_refused', 'logout', 'review', 'rescore', 'user_add')),
  attempt_id INTEGER REFERENCES attempts (id),
  detail     TEXT NOT NULL DEFAULT ''
);
INSERT INTO audit_log_v6 (id, at, user_id, action, attempt_id, detail)
  SELECT id, at, user_id, action, attempt_id, detail FROM audit_log;
DROP TABLE audit_log;
ALTER TABLE audit_log_v6 RENAME TO audit_log;
CREATE INDEX audit_log_by_attempt ON audit_log (attempt_id);
)sql";

// Version 7 (issue 22.5): every attempt says how it ended. complete: it ran to its own end;
// incomplete: the trainee ended it early (a key, a signal), counted as not passed; invalid: a
// simulator fault stopped it (the physics fault limit, a recording that could not be written),
// counted neither for nor against proficiency. status_reason says why (empty for complete). Rows
// stored before are given their status from what they hold: train put "<why>: the attempt is
// incomplete" first among an ended-early attempt's score reasons, so such a row is incomplete with
// <why> as its reason (only reasons in an array count, on both engines); no stored row recorded a
// fault as such, so every other row is complete.
constexpr const char* kMigration7 = R"sql(
ALTER TABLE attempts ADD COLUMN status TEXT NOT NULL DEFAULT 'complete'
  CHECK (status IN ('complete', 'incomplete', 'invalid'));
ALTER TABLE attempts ADD COLUMN status_reason TEXT NOT NULL DEFAULT '';
UPDATE attempts SET status = 'incomplete',
  status_reason = (SELECT substr(r.value, 1, length(r.value) - length(': the attempt is incomplete'))
                   FROM json_each(attempts.score_breakdown_json, '$.reasons') AS r
                   WHERE r.type = 'text' AND r.value LIKE '%: the attempt is incomplete' LIMIT 1)
  WHERE json_type(attempts.score_breakdown_json, '$.reasons') = 'array'
    AND EXISTS (SELECT 1 FROM json_each(attempts.score_breakdown_json, '$.reasons') AS r
                WHERE r.type = 'text' AND r.value LIKE '%: the attempt is incomplete');
)sql";

// Version 8 (issue 25): the login sessions of `lapknot serve`, in the database so that a restart
// logs nobody out and two servers on one database share them. A row holds the SHA-256 of the
// session's token (hex), never the token: a copy of the database (a backup, a .bak left by a
// migration) lets nobody log in as anyone. The CSRF token is stored as it is: it only works
// together with the session cookie. Times are the usual ISO text, which sorts as time does, so
// "expired" is a text comparison that the index on expires_at answers. A session belongs to its
// user: no user is ever deleted by lapknot, so the reference never dangles.
constexpr const char* kMigration8 = R"sql(
CREATE TABLE sessions (
  token_hash   TEXT PRIMARY KEY CHECK (length(token_hash) = 64),
  user_id      INTEGER NOT NULL REFERENCES users (id),
  csrf         TEXT NOT NULL CHECK (length(csrf) > 0),
  created_at   TEXT NOT NULL,
  last_seen_at TEXT NOT NULL,
  expires_at   TEXT NOT NULL CHECK (expires_at > created_at)
);
CREATE INDEX sessions_by_expiry ON sessions (expires_at);
CREATE INDEX sessions_by_user ON sessions (user_id);
)sql";

// Version 9 (issue 27): one spelling of a knot type, the classifier's (common/knot_type.hpp).
// Attempts stored before said "none" for no knot (and a writer that followed database.hpp's old
// comment may have written "" or "surgeons"): those rows now say "unknot" and "surgeon". SQLite
// cannot add a CHECK to an existing column without rebuilding attempts, which other tables refer to,
// so there Database::open checks the column (database.cpp's content rules); PostgreSQL adds the
// CHECK (kPgAfter9).
constexpr const char* kMigration9 = R"sql(
UPDATE attempts SET knot_type = CASE knot_type WHEN 'surgeons' THEN 'surgeon' ELSE 'unknot' END
  WHERE knot_type IN ('none', '', 'surgeons');
)sql";

constexpr std::array<const char*, kSchemaVersion> kMigrations = {kMigration1, kMigration2, kMigration3,
                                                                 kMigration4, kMigration5, kMigration6,
                                                                 kMigration7, kMigration8, kMigration9};

// PostgreSQL has the same versions, tables and columns (check_schema compares them with SQLite's).
// Migrations 1, 2, 4, 5 and 8 are SQLite's text with PostgreSQL's spelling of a few types (postgres_ddl): an
// INTEGER PRIMARY KEY becomes an identity column, REAL (PostgreSQL's is 24-bit) DOUBLE PRECISION,
// json_valid(x) a cast to json, BLOB BYTEA, and a count of missing OSATS items adds integers, not booleans.
// Before them comes lapknot_schema, whose one row is the version and which marks the database as
// lapknot's (SQLite's application_id); attempt_scores gets a seq column, since PostgreSQL has no rowid
// to order rescores stored in the same millisecond. Migration 3 adds the progress CHECKs in place,
// which PostgreSQL can do without SQLite's table rebuild; so does migration 6 with audit_log's action
// CHECK, which PostgreSQL named audit_log_action_check when migration 5 made the column; migration 9 is SQLite's
// UPDATE, then the CHECK on knot_type that SQLite cannot add (its list is the spellings of KnotType as
// of version 9; a new knot type needs a migration of its own).
constexpr const char* kPgBefore1 = R"sql(
CREATE TABLE lapknot_schema (version INTEGER NOT NULL);
INSERT INTO lapknot_schema (version) VALUES (0);
)sql";

constexpr const char* kPgAfter2 = R"sql(
ALTER TABLE attempt_scores ADD COLUMN seq BIGINT GENERATED ALWAYS AS IDENTITY;
)sql";

constexpr const char* kPgMigration3 = R"sql(
ALTER TABLE progress ADD CONSTRAINT progress_counts_agree
  CHECK (0 <= consecutive_passes AND consecutive_passes <= total_passes AND total_passes <= attempts);
ALTER TABLE progress ADD CONSTRAINT progress_attempts_to_proficiency_in_range
  CHECK (attempts_to_proficiency IS NULL OR attempts_to_proficiency BETWEEN 1 AND attempts);
)sql";

constexpr const char* kPgMigration6 = R"sql(
ALTER TABLE audit_log DROP CONSTRAINT audit_log_action_check;
ALTER TABLE audit_log ADD CONSTRAINT audit_log_action_check
  CHECK (action IN ('login', 'login_refused', 'logout', 'review', 'rescore', 'user_add'));
)sql";

// The same rule with PostgreSQL's JSON functions (json_each is SQLite's). A breakdown whose
// "reasons" is not an array has no reasons: the CASE gives json_array_elements_text, which fails
// on anything else, an empty array (PostgreSQL does not promise to evaluate a WHERE's AND in order).
constexpr const char* kPgMigration7 = R"sql(
ALTER TABLE attempts ADD COLUMN status TEXT NOT NULL DEFAULT 'complete'
  CHECK (status IN ('complete', 'incomplete', 'invalid'));
ALTER TABLE attempts ADD COLUMN status_reason TEXT NOT NULL DEFAULT '';
UPDATE attempts SET status = 'incomplete', status_reason = e.reason
  FROM (SELECT a.id, min(left(r, length(r) - length(': the attempt is incomplete'))) AS reason
        FROM attempts AS a,
             json_array_elements_text(CASE WHEN json_typeof(a.score_breakdown_json::json -> 'reasons') = 'array'
                                           THEN a.score_breakdown_json::json -> 'reasons' ELSE '[]'::json END) AS r
        WHERE r LIKE '%: the attempt is incomplete'
        GROUP BY a.id) AS e
  WHERE attempts.id = e.id;
)sql";

constexpr const char* kPgAfter9 = R"sql(
ALTER TABLE attempts ADD CONSTRAINT attempts_knot_type_check
  CHECK (knot_type IN ('unknot', 'overhand', 'square', 'granny', 'double-overhand', 'surgeon', 'surgeon-granny',
                       'figure-eight', 'fls-intracorporeal', 'other', 'too-complex'));
)sql";

void replace_all(std::string& text, const std::string& from, const std::string& to) {
  for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) text.replace(at, from.size(), to);
}

// Plain text replacement, not std::regex: the rules are few and exact, and GCC 12 warns inside
// <regex> (-Wmaybe-uninitialized) in the sanitizer build.
std::string postgres_ddl(const char* sqlite_ddl) {
  std::string ddl = sqlite_ddl;
  replace_all(ddl, "INTEGER PRIMARY KEY", "BIGINT GENERATED BY DEFAULT AS IDENTITY PRIMARY KEY");
  replace_all(ddl, " REAL ", " DOUBLE PRECISION ");
  replace_all(ddl, " BLOB ", " BYTEA ");
  for (int item = 1; item <= kOsatsItems; ++item) {
    const std::string missing = "(osats_" + std::to_string(item) + " IS NULL)";
    replace_all(ddl, missing, missing + "::int");
  }
  const std::string json_valid = "json_valid(";
  for (auto at = ddl.find(json_valid); at != std::string::npos; at = ddl.find(json_valid, at)) {
    const auto end = ddl.find(')', at);
    const std::string column = ddl.substr(at + json_valid.size(), end - at - json_valid.size());
    ddl.replace(at, end + 1 - at, "(" + column + "::json IS NOT NULL)");
  }
  return ddl;
}

std::string postgres_migration(int version) {
  switch (version) {
    case 1: return kPgBefore1 + postgres_ddl(kMigration1);
    case 2: return postgres_ddl(kMigration2) + kPgAfter2;
    case 3: return kPgMigration3;
    case 4: return postgres_ddl(kMigration4);
    case 5: return postgres_ddl(kMigration5);
    case 6: return kPgMigration6;
    case 7: return kPgMigration7;
    case 8: return postgres_ddl(kMigration8);
    case 9: return std::string(kMigration9) + kPgAfter9;
  }
  throw std::logic_error("schema version " + std::to_string(version) + " has no PostgreSQL migration");
}

// Table -> column names, as sqlite_master and PRAGMA table_info report them.
using Columns = std::map<std::string, std::vector<std::string>>;

Columns read_columns(Connection& connection) {
  Columns columns;
  if (connection.backend() == Backend::kPostgres) {
    auto info = connection.prepare(
        "SELECT table_name, column_name FROM information_schema.columns WHERE table_schema = current_schema() "
        "ORDER BY table_name, ordinal_position");
    while (info.step()) columns[info.column_text(0)].push_back(info.column_text(1));
    return columns;
  }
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
  if (connection.backend() == Backend::kPostgres) {
    // A scan of the catalog, not to_regclass: the name cache of a connection that looked before
    // another one created the table would still answer "absent".
    auto exists = connection.prepare(
        "SELECT count(*) FROM pg_catalog.pg_tables WHERE schemaname = current_schema() AND tablename = 'lapknot_schema'");
    exists.step();
    if (exists.column_int(0) == 0) return 0;
    auto version = connection.prepare("SELECT version FROM lapknot_schema");
    return version.step() ? static_cast<int>(version.column_int(0)) : 0;
  }
  auto statement = connection.prepare("PRAGMA user_version");
  statement.step();
  return static_cast<int>(statement.column_int(0));
}

void apply_migrations(Connection& connection, int from_version, int to_version) {
  LAPKNOT_DEMAND(from_version >= 0 && from_version < to_version && to_version <= kSchemaVersion,
                 "apply_migrations: versions must satisfy 0 <= from < to <= kSchemaVersion");
  const bool postgres = connection.backend() == Backend::kPostgres;
  for (int version = from_version + 1; version <= to_version; ++version) {
    Transaction transaction(connection, TransactionKind::kSchema);
    // Another process may have migrated while we waited for the write lock: re-read under it.
    if (read_user_version(connection) != version - 1) continue;
    const auto index = static_cast<std::size_t>(version - 1);
    connection.execute_script(postgres ? postgres_migration(version) : std::string(kMigrations[index]));
    // The values are compile-time integers, not user text (PRAGMA takes no bound parameters).
    if (postgres) {
      connection.prepare("UPDATE lapknot_schema SET version = ?1").bind(1, version).run();
    } else {
      const std::string pragmas = "PRAGMA user_version = " + std::to_string(version) +
                                  "; PRAGMA application_id = " + std::to_string(kApplicationId) + ";";
      connection.execute_script(pragmas.c_str());
    }
    transaction.commit();
  }
}

void check_schema(Connection& connection, int version) {
  LAPKNOT_DEMAND(version >= 1 && version <= kSchemaVersion, "check_schema: version must be in [1, kSchemaVersion]");
  // The tables and columns migrations 1..version make, built afresh: one definition of the schema.
  // PostgreSQL is compared with the SQLite schema too: both engines hold the same tables and columns.
  SqliteConnection expected_database(":memory:", SqliteConnection::Mode::kReadWriteCreate);
  apply_migrations(expected_database, 0, version);
  const Columns expected = read_columns(expected_database);
  const Columns actual = read_columns(connection);
  const std::string remedy = "the database is not as lapknot (schema version " + std::to_string(version) +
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
