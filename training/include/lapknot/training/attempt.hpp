#pragma once
// One attempt at an exercise: assess a session (metrics, knot security, score under the exercise's
// rubric), and train: run the trainee's next open exercise, store the attempt and the progress
// it makes in the database, all in one transaction.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapknot/assess/attempt_metrics.hpp"
#include "lapknot/assess/score.hpp"
#include "lapknot/curriculum/curriculum.hpp"
#include "lapknot/curriculum/proficiency.hpp"
#include "lapknot/db/database.hpp"
#include "lapknot/hw/recording_key.hpp"
#include "lapknot/training/security.hpp"
#include "lapknot/training/session.hpp"
#include "lapknot/training/tying.hpp"

namespace lapknot::training {

struct Assessment {
  assess::MetricSet metrics;
  assess::ScoreResult score;
  std::optional<SecurityResult> security;  // when the exercise asks for a knot and one was tied
  // How the attempt ended (db::AttemptStatus): incomplete when the trainee ended it early, invalid
  // when a simulator fault stopped it (attempt_status); the reason is "" when complete.
  db::AttemptStatus status = db::AttemptStatus::kComplete;
  std::string status_reason;
};

// How a session ended, as stored with its attempt: invalid when the simulator stopped it (the
// loop's stopped_because is "fault limit" or "recording failed"; the reason names it and the last
// fault), else incomplete when the trainee ended it early (SessionResult::ended_early), else complete.
std::pair<db::AttemptStatus, std::string> attempt_status(const SessionResult& session);

// Metrics and score of a session under an exercise. The knot-security pull is run when the
// exercise requires a knot and the session tied one. expert: a reference session for the
// economy-of-motion ratios (optional). A session the trainee ended early (SessionResult::
// ended_early) is incomplete: score 0, not passed, the reason first; one a simulator fault stopped
// is invalid: score 0, not passed, "invalid: <reason>" first, and left out of proficiency.
Assessment assess_session(SessionResult& session, const curriculum::Exercise& exercise,
                          const assess::AttemptTrace* expert = nullptr);

// {"exercise", "knot": {type, throws, summary}, "metrics": {name: {value, unit}}, "score": {...}}
nlohmann::json assessment_json(const Assessment& assessment, const SessionResult& session,
                               const curriculum::Exercise& exercise);

// Each exercise's pass/fail history of a trainee, oldest first (effective pass: after rescores).
// Guided attempts (guidance level > 0) are left out: only unguided passes count towards
// proficiency, and a guided fail does not break a run. Invalid attempts (a simulator fault stopped
// them) are left out too: no pass, no fail, no reset of the consecutive passes.
std::map<std::string, std::vector<bool>> pass_history(db::Database& database, db::Id trainee_id,
                                                      const curriculum::Curriculum& curriculum);

// The virtual trainee in place of devices (issue 21; training/tying.hpp).
struct VirtualTrainee {
  std::string plan;                           // a throw plan; "" = the exercise's required knot
  SkillProfile skill;
  std::uint64_t seed = 1;
};

// How an attempt is guided (lapknot train --guidance): off (never), stage (the exercise's fading
// stage for this trainee, the default) or full (level 1, an instructor's override). An exercise
// without guidance accepts off and stage only.
enum class GuidanceChoice { off, stage, full };
// "off", "stage", "full"; anything else: InputError("command line", field, ...) naming them.
GuidanceChoice parse_guidance_choice(const std::string& text, const std::string& field = "--guidance");

struct TrainOptions {
  std::array<std::string, 2> devices;         // device specs; required unless `virtual_trainee`
  std::optional<VirtualTrainee> virtual_trainee;
  std::filesystem::path recordings_dir;       // where the attempt's recording is kept
  std::string exercise_id;                    // "" = the next open exercise
  const assess::AttemptTrace* expert = nullptr;
  bool paced = false;
  double max_duration = 0;                    // s; 0: 600 s (the virtual trainee: the exercise's cutoff)
  const std::atomic<int>* stop_signal = nullptr;  // SessionSpec::stop_signal
  // A session a signal ended is not stored and its recording is removed (else it is stored as an
  // incomplete attempt).
  bool discard_if_ended_early = false;
  bool end_on_goal = false;                   // the session ends when the exercise's goal is met (SessionSpec::goal)
  // Passed on to the session (SessionSpec): e.g. a test checking every physics step of the attempt.
  std::function<void(const engine::RealtimeLoop&)> on_tick;
  std::function<void(const physics::ThreadState&)> on_substep;
  GuidanceChoice guidance = GuidanceChoice::stage;
  // "planned" (lapknot train --guidance-reference planned): guide along the virtual trainee's path
  // for the exercise's knot instead of the exercise's own reference; "": the exercise's.
  std::string guidance_reference;
  // Signs the attempt's recording (lapknot train: the installation's key, recording_key_path), and
  // train() then checks the signature of the bytes it stores the checksum of; nullptr: unsigned.
  const hw::RecordingKey* recording_key = nullptr;
};

struct TrainResult {
  db::Id attempt_id = 0;
  std::string exercise_id;
  Assessment assessment;
  std::string recording_path;
  std::vector<std::string> unlocked;          // exercises newly opened by this attempt
  curriculum::ExerciseStatus status = curriculum::ExerciseStatus::open;
  KnotType knot_type = KnotType::kUnknot;
  double guidance_level = 0;                  // the level the attempt ran at (0: unguided)
  std::optional<curriculum::GuidanceProgress> guidance_stage;  // before the attempt, when the exercise fades guidance
  std::string ended_early;                    // SessionResult::ended_early
  bool discarded = false;                     // ended early and not stored (attempt_id 0, no recording)
  SessionResult session;                      // the attempt as run: its trace (e.g. the expert reference of a later
                                              // attempt), knot, events and final state
};

// Throws InputError when nothing is open or the exercise is locked; the attempt is stored only
// when its session ended (a crash mid-attempt leaves the recording and no row); one a signal ended
// is stored as incomplete, or discarded with its recording (discard_if_ended_early).
TrainResult train(db::Database& database, const curriculum::Curriculum& curriculum, const db::Trainee& trainee,
                  const TrainOptions& options);

// The trainee's progress rows as the stored attempts give them (reads only: for a write
// transaction's progress callback, e.g. Database::add_rescore's).
std::vector<db::ProgressRecord> progress_rows(db::Database& database, const curriculum::Curriculum& curriculum,
                                              db::Id trainee_id);
// Recomputes and stores a trainee's progress on every exercise from the attempts' effective
// pass/fail (after rescores), e.g. when a rescore changed a pass.
void refresh_progress(db::Database& database, const curriculum::Curriculum& curriculum, db::Id trainee_id);

// The checksum stored with an attempt (attempts.recording_checksum): the content hash of the
// recording's bytes. Throws InputError when the file cannot be read.
std::string recording_checksum(const std::string& recording_path);

// Where the installation's recording key is (docs/recording.md, "Signatures"): $LAPKNOT_KEY when
// set; else beside a SQLite database (lapknot.db -> lapknot.db.key); else, for a PostgreSQL target,
// $XDG_DATA_HOME/lapknot/recording.key (default ~/.local/share/lapknot/recording.key).
std::string recording_key_path(const std::string& db_target);

// Checks a recording's signature against the key at key_path (read only when the recording is
// signed). True: signed with that key and unchanged since. False: unsigned (format version 1, or
// written without a key; the caller warns or refuses). Throws InputError naming the file when the
// signature does not verify (changed after it was written, or another installation's key), when
// the file is damaged, and when the recording is signed but the key cannot be read.
bool verify_recording_signature(const std::string& recording_path, const std::string& key_path);

// The database's curriculum row for a loaded curriculum (registered on first use).
db::Curriculum register_curriculum(db::Database& database, const curriculum::Curriculum& curriculum);

}  // namespace lapknot::training
