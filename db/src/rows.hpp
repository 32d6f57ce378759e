#pragma once
// The INSERTs that Database's writes and copy_history (transfer.cpp) share, so that each row is
// spelt once. Callers have validated the values and hold the write transaction.
#include <array>
#include <optional>
#include <string>

#include "lapknot/db/database.hpp"

namespace lapknot::db::rows {

// The id of the row an INSERT ... RETURNING id just made (both engines: SQLite since 3.35).
Id returned_id(Statement& insert);

// The attempt as given (trainee_id must name a trainee of this database); returns its new id.
Id insert_attempt(Connection& connection, const AttemptRecord& attempt);

// A progress row's columns as ?1..?8: trainee_id, exercise_id, status, consecutive_passes,
// total_passes, attempts, attempts_to_proficiency, updated_at.
void bind_progress(Statement& statement, const ProgressRecord& record, TimePoint updated_at);

// A rescore, unless the attempt already has one under its rubric version; true when it was added.
bool insert_rescore(Connection& connection, Id attempt_id, const ScoreVersion& score, TimePoint scored_at);

struct ReviewRow {
  Id attempt_id = 0;
  Id instructor_id = 0;  // also the override's instructor when there is an override
  std::optional<std::array<int, kOsatsItems>> osats;
  std::string comment;
  std::string created_at;
  std::optional<double> override_score;
  std::optional<std::string> override_at;  // present with override_score
  std::optional<std::string> override_reason;  // only with override_score
};
Id insert_review(Connection& connection, const ReviewRow& review);

}  // namespace lapknot::db::rows
