#pragma once
// Schema migrations, versioned with PRAGMA user_version in SQLite and the one row of lapknot_schema
// in PostgreSQL. Both engines have the same versions, tables and columns, each in its own DDL.
//
// Migration N takes a database from version N-1 to N and runs inside one transaction together with
// the version bump, so a crash mid-migration leaves the old version intact (PostgreSQL's DDL is
// transactional too; there the transaction holds an advisory lock, so concurrent openers queue).
// Migrations are append-only: once released, a migration's SQL never changes (old files depend on it).
//   1: trainees, instructors, curricula, attempts, reviews (OSATS), progress.
//   2: attempt devices (left/right), review score overrides (who, when), attempt_scores (rescores).
//   3: progress rebuilt with CHECKs that its counts agree (issue 28.8).
//   4: recordings and recording_parts: recordings kept in the database (issue 24.3).
//   5: users, user_cohorts, audit_log and reviews.override_reason: logins for lapknot serve (issue 25).
//   6: audit_log rebuilt so that its action takes 'rescore' (issue 25).
//   7: attempts.status and status_reason (issue 22.5).
//   8: sessions: lapknot serve's logins, by a hash of their token (issue 25).
//   9: attempts.knot_type in one spelling: "none" (and "") become "unknot" (issue 27).
#include <string>

#include "lapknot/db/sqlite.hpp"

namespace lapknot::db {

constexpr int kSchemaVersion = 9;
// PRAGMA application_id marks a file as a lapknot database ("LKNT"), so that opening somebody
// else's SQLite file gives a clear refusal instead of a confusing missing-table error.
constexpr int kApplicationId = 0x4C4B4E54;

int read_user_version(Connection& connection);

// Applies migrations from+1 .. to, each in its own transaction. Precondition: from < to <= kSchemaVersion.
void apply_migrations(Connection& connection, int from_version, int to_version);

// Throws lapknot::InputError naming the database and the first table or column that migrations
// 1..version create (as SQLite builds them) and the database lacks (a table dropped or rebuilt by
// another tool). Extra tables and columns are allowed. Precondition: 1 <= version <= kSchemaVersion.
void check_schema(Connection& connection, int version);

}  // namespace lapknot::db
