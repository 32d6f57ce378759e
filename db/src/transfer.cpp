// Copying a history between databases (see transfer.hpp). Reads go through the source's public
// API (so an older SQLite file, migrated in memory by a read-only open, reads like a current one);
// writes are plain SQL on the destination, since they keep the source's timestamps.
#include "lapknot/db/transfer.hpp"

#include <map>

#include "rows.hpp"

namespace lapknot::db {

namespace {

struct SourceHistory {
  struct CurriculumRow {
    std::string name, version, content_hash, path, loaded_at;
  };
  std::vector<CurriculumRow> curricula;
  std::vector<Trainee> trainees;
  std::vector<Instructor> instructors;
  std::vector<Attempt> attempts;
  std::map<Id, std::vector<Review>> reviews;  // by source attempt id
  std::vector<ProgressRecord> progress;
};

SourceHistory read_history(Database& source) {
  SourceHistory h;
  source.read_snapshot([&] {
    auto curricula = source.connection().prepare("SELECT name, version, content_hash, path, loaded_at FROM curricula ORDER BY id");
    while (curricula.step()) {
      h.curricula.push_back({curricula.column_text(0), curricula.column_text(1), curricula.column_text(2),
                             curricula.column_text(3), curricula.column_text(4)});
    }
    h.trainees = source.list_trainees();
    auto instructors = source.connection().prepare("SELECT id FROM instructors ORDER BY id");
    while (instructors.step()) h.instructors.push_back(*source.find_instructor(instructors.column_int(0)));
    h.attempts = source.list_attempts();
    for (const auto& a : h.attempts) h.reviews[a.id] = source.reviews_for_attempt(a.id);
    for (const auto& t : h.trainees) {
      for (auto& p : source.list_progress(t.id)) h.progress.push_back(std::move(p));
    }
  });
  return h;
}

// The row `find` selects (its first column an id), else the row `insert()` makes (returning its id).
template <typename Insert>
Id find_or_insert(Statement& find, Insert&& insert, TransferCount& count) {
  if (find.step()) {
    ++count.already_there;
    return find.column_int(0);
  }
  ++count.copied;
  return insert();
}

// An INSERT ... ON CONFLICT DO NOTHING RETURNING 1: a row comes back only when one was added.
void insert_unless_there(Statement& insert, TransferCount& count) {
  if (insert.step()) {
    ++count.copied;
  } else {
    ++count.already_there;
  }
}

class HistoryWriter {
 public:
  explicit HistoryWriter(Connection& c) : c_(c) {}

  TransferSummary write(const SourceHistory& h) {
    summary_ = {};
    trainee_ids_.clear();
    instructor_ids_.clear();
    for (const auto& row : h.curricula) curriculum(row);
    for (const auto& t : h.trainees) trainee(t);
    for (const auto& i : h.instructors) instructor(i);
    for (const auto& a : h.attempts) {
      const Id attempt_id = attempt(a);
      for (const auto& score : a.rescores) rescore(attempt_id, score);
      for (const auto& review_row : h.reviews.at(a.id)) review(attempt_id, review_row);
    }
    for (const auto& p : h.progress) progress(p);
    return summary_;
  }

 private:
  void curriculum(const SourceHistory::CurriculumRow& row) {
    insert_unless_there(c_.prepare("INSERT INTO curricula (name, version, content_hash, path, loaded_at) "
                                   "VALUES (?1, ?2, ?3, ?4, ?5) ON CONFLICT (content_hash) DO NOTHING RETURNING 1")
                            .bind(1, row.name)
                            .bind(2, row.version)
                            .bind(3, row.content_hash)
                            .bind(4, row.path)
                            .bind(5, row.loaded_at),
                        summary_.curricula);
  }

  void trainee(const Trainee& t) {
    auto find = t.external_id
                    ? std::move(c_.prepare("SELECT id FROM trainees WHERE external_id = ?1").bind(1, *t.external_id))
                    : std::move(c_.prepare("SELECT id FROM trainees WHERE external_id IS NULL AND display_name = ?1 "
                                           "AND cohort = ?2 AND created_at = ?3")
                                    .bind(1, t.display_name)
                                    .bind(2, t.cohort)
                                    .bind(3, format_timestamp(t.created_at)));
    trainee_ids_[t.id] = find_or_insert(
        find,
        [&] {
          auto insert = c_.prepare(
              "INSERT INTO trainees (external_id, display_name, cohort, created_at) VALUES (?1, ?2, ?3, ?4) RETURNING id");
          insert.bind(1, t.external_id).bind(2, t.display_name).bind(3, t.cohort).bind(4, format_timestamp(t.created_at));
          return rows::returned_id(insert);
        },
        summary_.trainees);
  }

  void instructor(const Instructor& i) {
    instructor_ids_[i.id] = find_or_insert(
        c_.prepare("SELECT id FROM instructors WHERE name = ?1").bind(1, i.name),
        [&] {
          auto insert = c_.prepare("INSERT INTO instructors (name, created_at) VALUES (?1, ?2) RETURNING id");
          insert.bind(1, i.name).bind(2, format_timestamp(i.created_at));
          return rows::returned_id(insert);
        },
        summary_.instructors);
  }

  Id attempt(const Attempt& a) {
    AttemptRecord r = a.record;
    r.trainee_id = trainee_ids_.at(a.record.trainee_id);
    auto find = c_.prepare("SELECT id FROM attempts WHERE trainee_id = ?1 AND exercise_id = ?2 AND started_at = ?3 "
                           "AND ended_at = ?4 AND recording_checksum = ?5");
    find.bind(1, r.trainee_id)
        .bind(2, r.exercise_id)
        .bind(3, format_timestamp(r.started_at))
        .bind(4, format_timestamp(r.ended_at))
        .bind(5, r.recording_checksum);
    return find_or_insert(find, [&] { return rows::insert_attempt(c_, r); }, summary_.attempts);
  }

  void rescore(Id attempt_id, const ScoreVersion& s) {
    auto& count = summary_.rescores;
    ++(rows::insert_rescore(c_, attempt_id, s, s.scored_at) ? count.copied : count.already_there);
  }

  void review(Id attempt_id, const Review& r) {
    const Id instructor_id = instructor_ids_.at(r.instructor_id);
    const std::string created = format_timestamp(r.created_at);
    auto find = c_.prepare("SELECT id FROM reviews WHERE attempt_id = ?1 AND instructor_id = ?2 AND created_at = ?3 "
                           "AND comment = ?4");
    find.bind(1, attempt_id).bind(2, instructor_id).bind(3, created).bind(4, r.comment);
    const rows::ReviewRow row{attempt_id, instructor_id, r.osats, r.comment, created, r.override_score,
                              r.override_at ? std::optional<std::string>(format_timestamp(*r.override_at)) : std::nullopt,
                              r.override_reason.empty() ? std::nullopt : std::optional<std::string>(r.override_reason)};
    find_or_insert(find, [&] { return rows::insert_review(c_, row); }, summary_.reviews);
  }

  void progress(const ProgressRecord& p) {
    ProgressRecord row = p;
    row.trainee_id = trainee_ids_.at(p.trainee_id);
    auto insert = c_.prepare(
        "INSERT INTO progress (trainee_id, exercise_id, status, consecutive_passes, total_passes, attempts, "
        "attempts_to_proficiency, updated_at) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8) "
        "ON CONFLICT (trainee_id, exercise_id) DO NOTHING RETURNING 1");
    rows::bind_progress(insert, row, p.updated_at);
    insert_unless_there(insert, summary_.progress);
  }

  Connection& c_;
  TransferSummary summary_;
  std::map<Id, Id> trainee_ids_;     // source id -> destination id
  std::map<Id, Id> instructor_ids_;  // source id -> destination id
};

}  // namespace

std::string TransferSummary::text() const {
  std::string out;
  for (const auto& [table, count] : {std::pair{"curricula", curricula}, std::pair{"trainees", trainees},
                                     std::pair{"instructors", instructors}, std::pair{"attempts", attempts},
                                     std::pair{"rescores", rescores}, std::pair{"reviews", reviews},
                                     std::pair{"progress", progress}}) {
    out += std::string(table) + ": " + std::to_string(count.copied) + " copied, " + std::to_string(count.already_there) +
           " already there\n";
  }
  return out;
}

TransferSummary copy_history(Database& source, Database& destination) {
  const SourceHistory history = read_history(source);
  HistoryWriter writer(destination.connection());
  return run_write_transaction(destination.connection(), [&] { return writer.write(history); });
}

}  // namespace lapknot::db
