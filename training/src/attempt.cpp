#include "lapknot/training/attempt.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string_view>
#include <tuple>
#include <utility>

#include "lapknot/topology/knot_io.hpp"
#include "lapknot/common/content_hash.hpp"
#include "lapknot/common/error.hpp"
#include "lapknot/common/input_file.hpp"
#include "lapknot/db/postgres.hpp"
#include "lapknot/db/report.hpp"
#include "lapknot/hw/recording.hpp"

namespace lapknot::training {

std::pair<db::AttemptStatus, std::string> attempt_status(const SessionResult& session) {
  const std::string& stopped = session.stats.stopped_because;
  if (stopped == "fault limit" || stopped == "recording failed") {
    std::string reason = "the simulator stopped the attempt (" + stopped + ")";
    for (auto e = session.events.rbegin(); e != session.events.rend(); ++e) {
      if (e->kind != hw::EventKind::fault) continue;
      char at[32];
      std::snprintf(at, sizeof at, " at %.3f s", e->t);
      reason += ": " + e->text + at;
      break;
    }
    return {db::AttemptStatus::kInvalid, reason};
  }
  if (!session.ended_early.empty()) return {db::AttemptStatus::kIncomplete, session.ended_early};
  return {db::AttemptStatus::kComplete, ""};
}

Assessment assess_session(SessionResult& session, const curriculum::Exercise& exercise, const assess::AttemptTrace* expert) {
  Assessment a;
  assess::AttemptTrace& trace = session.trace;
  const assess::MetricOptions options = curriculum::metric_options(exercise);
  if (exercise.required_knot && trace.knot_type != KnotType::kUnknot) {
    SecurityPull pull;
    pull.slip_tolerance = options.knot_slip_tolerance;
    a.security = knot_security(session.scene, session.final_state, pull);
    // Without a bite there is nothing to load the loop against: not measured (absent, not 0).
    if (a.security->bite_found) {
      trace.knot_slip = a.security->slip;
      trace.knot_untied_under_load = a.security->untied || a.security->broke;
    }
  }
  a.metrics = assess::compute_metrics(trace, options, expert);
  a.score = assess::score_attempt(exercise.rubric, a.metrics, trace.knot_type);
  // A torn suture says where and how: the physics' own record ("suture broken at t, link k,
  // tension T") first among the reasons, stored with the attempt's score breakdown.
  for (const assess::Event& e : trace.events) {
    if (e.kind != assess::EventKind::thread_breakage || e.detail.empty()) continue;
    a.score.reasons.insert(a.score.reasons.begin(), e.detail);
    break;
  }
  std::tie(a.status, a.status_reason) = attempt_status(session);
  if (a.status != db::AttemptStatus::kComplete) {
    // Cut short by the trainee: what was done is kept and measured, but it is no attempt at the
    // whole exercise, so it never passes (and it counts as not passed in the pass history).
    // Stopped by the simulator: measured as well, but neither the score nor the pass is the
    // trainee's (pass_history leaves the attempt out).
    a.score.score = 0;
    a.score.passed = false;
    a.score.zeroed = true;
    a.score.complete = false;
    a.score.reasons.insert(a.score.reasons.begin(), a.status == db::AttemptStatus::kInvalid
                                                        ? "invalid: " + a.status_reason + "; not counted for or against proficiency"
                                                        : session.ended_early + ": the attempt is incomplete");
  }
  return a;
}

nlohmann::json assessment_json(const Assessment& a, const SessionResult& session, const curriculum::Exercise& exercise) {
  nlohmann::json metrics = nlohmann::json::object();
  for (const auto& m : a.metrics.metrics()) {
    metrics[m.name] = {{"value", std::isfinite(m.value) ? nlohmann::json(m.value) : nlohmann::json(nullptr)}, {"unit", m.unit}};
  }
  const nlohmann::json throws = nlohmann::json::parse(topology::throws_json(session.knot.throws));
  nlohmann::json knot = {{"type", to_string(session.knot.final.type)}, {"throws", throws}, {"summary", session.knot.summary}};
  if (a.security) {
    const SecurityResult& sec = *a.security;
    knot["security"] = {{"slip_mm", sec.slip * 1e3},
                        {"untied", sec.untied},
                        {"type_after", to_string(sec.type_after)},
                        {"completed", sec.completed},
                        {"held", sec.held},
                        {"broke", sec.broke},
                        {"peak_force_N", sec.peak_force},
                        {"failure_force_N", sec.failure_force >= 0 ? nlohmann::json(sec.failure_force) : nlohmann::json(nullptr)},
                        {"cpu_seconds", sec.cpu_seconds}};
  }
  if (session.guided) {
    // The guidance the attempt ran with (issue 31), beside the metrics the rubric reads: the level,
    // the time the cue was on, its mean force and how far the hands strayed from the reference.
    const auto& g = session.guidance;
    const double guided_ticks = static_cast<double>(g[0].guided_ticks + g[1].guided_ticks);
    const double ticks = static_cast<double>(g[0].ticks + g[1].ticks);
    const auto add = [&](const char* name, double value, const char* unit) { metrics[name] = {{"value", value}, {"unit", unit}}; };
    add("guidance.level", session.guidance_level, "");
    add("guidance.time", static_cast<double>(std::max(g[0].guided_ticks, g[1].guided_ticks)) * session.tick, "s");
    add("guidance.force_mean", guided_ticks > 0 ? (g[0].force_sum_N + g[1].force_sum_N) / guided_ticks : 0.0, "N");
    add("guidance.deviation_mean", ticks > 0 ? 1e3 * (g[0].deviation_sum_m + g[1].deviation_sum_m) / ticks : 0.0, "mm");
    add("guidance.deviation_max", 1e3 * std::max(g[0].deviation_max_m, g[1].deviation_max_m), "mm");
  }
  return {{"exercise", exercise.id},
          {"scene", session.scene.name},
          {"knot", knot},
          {"metrics", metrics},
          {"score", nlohmann::json::parse(assess::to_json_text(a.score, -1))}};
}

namespace {

// An exercise id as part of a file name: letters, digits, '.', '_' and '-' kept, anything else
// (a '/', a space, a quote) as '_', so an id can never leave the recordings folder or fail to open
// (issue 28.12). The id itself is stored unchanged with the attempt.
std::string file_name_part(std::string_view id) {
  std::string out;
  for (const char c : id) {
    const bool safe = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    out += safe ? c : '_';
  }
  if (out.empty() || out.front() == '.') out.insert(out.begin(), '_');
  return out;
}

// pass_history, leaving out one attempt (0: none).
std::map<std::string, std::vector<bool>> pass_history_without(db::Database& database, db::Id trainee_id,
                                                              const curriculum::Curriculum& curriculum, db::Id left_out) {
  std::map<std::string, std::vector<bool>> history;
  db::AttemptFilter filter;
  filter.trainee_id = trainee_id;
  for (const db::Attempt& attempt : database.list_attempts(filter)) {
    if (attempt.id == left_out) continue;
    if (db::guidance_level(attempt.record.metrics) > 0) continue;  // guided: not towards proficiency
    if (attempt.record.status == db::AttemptStatus::kInvalid) continue;  // the simulator's fault, not the trainee's
    if (curriculum.find(attempt.record.exercise_id)) history[attempt.record.exercise_id].push_back(attempt.effective_passed());
  }
  return history;
}

// One exercise's attempts with the guidance level each ran at, oldest first (for the fading rule).
std::vector<curriculum::GuidedAttempt> guided_history(db::Database& database, db::Id trainee_id, const std::string& exercise_id) {
  std::vector<curriculum::GuidedAttempt> history;
  db::AttemptFilter filter;
  filter.trainee_id = trainee_id;
  for (const db::Attempt& attempt : database.list_attempts(filter)) {
    if (attempt.record.exercise_id != exercise_id || attempt.record.status == db::AttemptStatus::kInvalid) continue;
    history.push_back({db::guidance_level(attempt.record.metrics), attempt.effective_passed()});
  }
  return history;
}
}  // namespace

GuidanceChoice parse_guidance_choice(const std::string& text, const std::string& field) {
  if (text == "off") return GuidanceChoice::off;
  if (text == "stage") return GuidanceChoice::stage;
  if (text == "full") return GuidanceChoice::full;
  throw InputError("command line", field, "'" + text + "' is not a guidance choice (allowed: off, stage, full)");
}

std::map<std::string, std::vector<bool>> pass_history(db::Database& database, db::Id trainee_id,
                                                      const curriculum::Curriculum& curriculum) {
  return pass_history_without(database, trainee_id, curriculum, 0);
}

db::Curriculum register_curriculum(db::Database& database, const curriculum::Curriculum& c) {
  return database.register_curriculum({c.id, std::to_string(c.schema_version), c.content_hash, c.file});
}

namespace {
db::ProgressStatus to_db(curriculum::ExerciseStatus s) {
  switch (s) {
    case curriculum::ExerciseStatus::locked: return db::ProgressStatus::kLocked;
    case curriculum::ExerciseStatus::open: return db::ProgressStatus::kOpen;
    case curriculum::ExerciseStatus::proficient: return db::ProgressStatus::kProficient;
  }
  return db::ProgressStatus::kLocked;
}

db::ProgressRecord progress_record(db::Id trainee, const curriculum::ExerciseState& s, const std::vector<bool>& history) {
  db::ProgressRecord p;
  p.trainee_id = trainee;
  p.exercise_id = s.exercise_id;
  p.status = to_db(s.status);
  p.consecutive_passes = s.progress.current_run;
  p.total_passes = static_cast<int>(std::count(history.begin(), history.end(), true));
  p.attempts = static_cast<int>(history.size());
  if (s.progress.proficient) p.attempts_to_proficiency = s.progress.attempts_to_proficiency;
  return p;
}
// When an attempt starts: now, or when the trainee's latest attempt ended if that is later. A
// session run faster than real time (the virtual trainee, an unpaced script) ends, by its
// simulated length, after the wall clock has moved on less; without this a short attempt made
// after a long one was stored as ending first, and every list ordered by end time (pass history,
// proficiency, learning curves) had the two the wrong way round. One person makes one attempt
// after another, so the attempts of a trainee follow one another in time.
std::chrono::system_clock::time_point attempt_start(db::Database& database, db::Id trainee_id) {
  auto start = std::chrono::system_clock::now();
  db::AttemptFilter filter;
  filter.trainee_id = trainee_id;
  for (const db::Attempt& attempt : database.list_attempts(filter)) {
    start = std::max(start, attempt.record.ended_at);
  }
  return start;
}
}  // namespace

std::string recording_checksum(const std::string& recording_path) {
  return content_hash(read_input_file(recording_path, "recording", hw::kMaxRecordingBytes));
}

std::string recording_key_path(const std::string& db_target) {
  if (const char* key = std::getenv("LAPKNOT_KEY"); key && *key) return key;
  if (!db::is_postgres_target(db_target)) return db_target + ".key";
  // A central database has no "beside": the key is the machine user's, where XDG keeps data.
  std::filesystem::path data;
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg && *xdg == '/') {
    data = xdg;
  } else if (const char* home = std::getenv("HOME"); home && *home) {
    data = std::filesystem::path(home) / ".local" / "share";
  } else {
    throw InputError("environment", "HOME", "is not set, so there is no ~/.local/share/lapknot/recording.key; set LAPKNOT_KEY "
                                            "to the recording key's path");
  }
  return (data / "lapknot" / "recording.key").string();
}

namespace {
std::span<const unsigned char> byte_span(const std::string& bytes) {
  return {reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()};
}

// true: signed with `key` and unchanged; false: unsigned; else the InputError that says why not.
bool verify_signature_bytes(const std::string& bytes, const std::string& recording_path, const hw::RecordingKey& key) {
  const hw::SignatureCheck check = hw::check_recording_signature(byte_span(bytes), key, recording_path);
  if (check == hw::SignatureCheck::kValid) return true;
  if (check == hw::SignatureCheck::kUnsigned) return false;
  throw InputError(recording_path, "signature", hw::signature_problem(check, key, byte_span(bytes)));
}
}  // namespace

bool verify_recording_signature(const std::string& recording_path, const std::string& key_path) {
  const std::string bytes = read_input_file(recording_path, "recording", hw::kMaxRecordingBytes);
  // An unsigned recording needs no key (and a machine that never signed has none).
  if (!hw::has_signature_record(byte_span(bytes))) {
    hw::parse_recording(byte_span(bytes), recording_path);  // a damaged one is named as such
    return false;
  }
  hw::RecordingKey key;
  try {
    key = hw::load_recording_key(key_path);
  } catch (const InputError& e) {
    throw InputError(recording_path, "signature",
                     "is signed, and the key to check it cannot be used: " + std::string(e.what()) +
                         "; give the --db the recording was made with (its key is DB.key) or set LAPKNOT_KEY");
  }
  return verify_signature_bytes(bytes, recording_path, key);
}

std::vector<db::ProgressRecord> progress_rows(db::Database& database, const curriculum::Curriculum& curriculum,
                                              db::Id trainee_id) {
  auto history = pass_history(database, trainee_id, curriculum);
  std::vector<db::ProgressRecord> rows;
  for (const auto& s : curriculum::evaluate_curriculum(curriculum, history)) {
    rows.push_back(progress_record(trainee_id, s, history[s.exercise_id]));
  }
  return rows;
}

void refresh_progress(db::Database& database, const curriculum::Curriculum& curriculum, db::Id trainee_id) {
  database.set_progress(progress_rows(database, curriculum, trainee_id));
}

namespace {

// Claims the recording's file name by creating it: two trains of one trainee in the same
// millisecond (two simulators on one central database) were given one name and wrote one file,
// interleaved, which the signature then refused. The second gets NAME-1.lkrec, and so on.
std::string claim_recording_path(const std::string& wanted) {
  const std::filesystem::path path(wanted);
  for (int k = 0; k < 1000; ++k) {
    std::filesystem::path candidate = path;
    if (k > 0) {
      std::string stem = path.stem().string();
      stem += '-';
      stem += std::to_string(k);
      candidate.replace_filename(stem + path.extension().string());
    }
    if (std::FILE* f = std::fopen(candidate.c_str(), "wx")) {
      std::fclose(f);
      return candidate.string();
    }
    if (errno != EEXIST) break;  // the writer reports the real error
  }
  return wanted;
}

// The exercise an attempt is at: the one asked for (it must be open for the trainee), else the
// trainee's next open one.
const curriculum::Exercise& chosen_exercise(db::Database& database, const curriculum::Curriculum& curriculum,
                                            const db::Trainee& trainee, const std::string& exercise_id) {
  const auto history = pass_history(database, trainee.id, curriculum);
  const auto before = curriculum::evaluate_curriculum(curriculum, history);
  const curriculum::ExerciseState* target = nullptr;
  if (exercise_id.empty()) {
    target = curriculum::next_open_exercise(before);
    if (!target) throw InputError("curriculum " + curriculum.id, "", "no open exercise left for trainee " + trainee.display_name);
  } else {
    for (const auto& s : before) target = s.exercise_id == exercise_id ? &s : target;
    if (!target) throw InputError("command line", "--exercise", "no exercise '" + exercise_id + "' in " + curriculum.file);
    if (target->status == curriculum::ExerciseStatus::locked) {
      throw InputError("command line", "--exercise", "'" + exercise_id + "' is still locked for this trainee");
    }
  }
  return *curriculum.find(target->exercise_id);
}

// trainee-ID-EXERCISE-MILLISECONDS.lkrec in the recordings folder (before it is claimed).
std::string wanted_recording_path(const std::filesystem::path& recordings_dir, db::Id trainee_id, const std::string& exercise_id,
                                  std::chrono::system_clock::time_point started) {
  const auto stamp = std::chrono::duration_cast<std::chrono::milliseconds>(started.time_since_epoch()).count();
  return (recordings_dir / ("trainee-" + std::to_string(trainee_id) + "-" + file_name_part(exercise_id) + "-" +
                            std::to_string(stamp) + ".lkrec")).string();
}

// The session as the options ask for it, before a virtual trainee or guidance is added.
SessionSpec attempt_spec(const curriculum::Exercise& exercise, const TrainOptions& options, const std::string& recording_path) {
  SessionSpec spec;
  spec.scene_path = exercise.scene_path.string();
  spec.devices = options.devices;
  spec.record_path = recording_path;
  spec.recording_key = options.recording_key;
  spec.paced = options.paced;
  if (options.max_duration > 0) spec.max_duration = options.max_duration;
  spec.stop_signal = options.stop_signal;
  if (options.end_on_goal) spec.goal = exercise_goal(exercise);
  spec.on_tick = options.on_tick;
  spec.on_substep = options.on_substep;
  return spec;
}

// Who moves the instruments: the devices of the options, or the virtual trainee's policy (attached
// to the spec, so it must outlive the session), and the names the attempt stores for them.
struct Drivers {
  std::unique_ptr<TyingPolicy> policy;
  std::array<std::string, 2> device_names;
};

Drivers attach_drivers(SessionSpec& spec, const curriculum::Exercise& exercise, const TrainOptions& options) {
  Drivers drivers{nullptr, options.devices};
  if (!options.virtual_trainee) return drivers;
  const VirtualTrainee& v = *options.virtual_trainee;
  const std::string plan_text = v.plan.empty() ? plan_for_knot(exercise.required_knot, exercise.id) : v.plan;
  const engine::Scene scene = engine::load_scene(spec.scene_path);
  drivers.policy = std::make_unique<TyingPolicy>(scene, parse_throw_plan(plan_text), v.skill, v.seed);
  attach_policy(spec, *drivers.policy);
  spec.max_duration = std::min(spec.max_duration, exercise.rubric.cutoff_s > 0 ? exercise.rubric.cutoff_s : spec.max_duration);
  const std::string name = "policy:" + plan_text + ":" + v.skill.name + ":" + std::to_string(v.seed);
  drivers.device_names = {name, name};
  return drivers;
}

// The guidance the attempt runs with: the exercise's fading stage for this trainee (or the fullest
// under `full`), along the exercise's reference or the planned path; the level goes to `result`.
void add_guidance(SessionSpec& spec, TrainResult& result, db::Database& database, db::Id trainee_id,
                  const curriculum::Exercise& exercise, const TrainOptions& options) {
  if (exercise.guidance && options.guidance != GuidanceChoice::off) {
    const curriculum::GuidancePlan& plan = *exercise.guidance;
    result.guidance_stage = curriculum::guidance_progress(plan, guided_history(database, trainee_id, exercise.id));
    spec.guidance.reference = {plan.device_spec(0), plan.device_spec(1)};
    if (plan.planned || options.guidance_reference == "planned") {
      // The virtual trainee's path for the exercise's knot, both hands (training/tying.hpp).
      const std::string planned = std::string(kPlannedReference) + plan_for_knot(exercise.required_knot, exercise.id);
      spec.guidance.reference = {planned, planned};
    }
    spec.guidance.gains = plan.gains;
    spec.guidance.gains.level = options.guidance == GuidanceChoice::full ? 1.0 : result.guidance_stage->level;
    // The stage's cue amplitudes; `full` (an instructor's override) takes the first, fullest stage's.
    spec.guidance.cues = plan.stages.empty() ? plan.cues
                         : options.guidance == GuidanceChoice::full ? plan.stages.front().cues
                                                                    : plan.stages[result.guidance_stage->stage].cues;
    result.guidance_level = spec.guidance.gains.level;
  } else if (!exercise.guidance && options.guidance == GuidanceChoice::full) {
    throw InputError("command line", "--guidance", "exercise '" + exercise.id + "' declares no guidance (allowed for it: off, stage)");
  }
  if (!options.guidance_reference.empty() && !exercise.guidance) {
    throw InputError("command line", "--guidance-reference",
                     "exercise '" + exercise.id + "' declares no guidance (its stages and gains): nothing to guide along the planned path");
  }
}

SessionResult run_recorded_session(const SessionSpec& spec) {
  try {
    return run_session(spec);
  } catch (...) {
    std::error_code ec;  // a session refused before it wrote anything leaves no empty file behind
    if (std::filesystem::file_size(spec.record_path, ec) == 0 && !ec) std::filesystem::remove(spec.record_path, ec);
    throw;
  }
}

// The checksum of the recording as written. The bytes whose checksum is stored are the ones whose
// signature is checked: what the attempt row names is what this installation signed. A recording
// that failed mid-session (an invalid attempt) has no end record and so no signature.
std::string checked_recording_checksum(const std::string& recording_path, const hw::RecordingKey* key, const SessionResult& session) {
  const std::string bytes = read_input_file(recording_path, "recording", hw::kMaxRecordingBytes);
  if (key && session.stats.recording_failures == 0 && !verify_signature_bytes(bytes, recording_path, *key)) {
    throw InputError(recording_path, "signature", "the recording just written is unsigned; the attempt is not stored");
  }
  return content_hash(bytes);
}

// The attempt's row: who, what, when, with which devices and recording, and its assessment.
db::AttemptRecord attempt_record(const TrainResult& result, const SessionResult& session, const SessionSpec& spec,
                                 const Drivers& drivers, db::Id trainee_id, const curriculum::Curriculum& curriculum,
                                 const curriculum::Exercise& exercise, std::chrono::system_clock::time_point started,
                                 const TrainOptions& options) {
  db::AttemptRecord record;
  record.trainee_id = trainee_id;
  record.exercise_id = exercise.id;
  record.curriculum_hash = curriculum.content_hash;
  record.started_at = std::chrono::time_point_cast<db::TimePoint::duration>(started);
  record.ended_at = std::chrono::time_point_cast<db::TimePoint::duration>(started + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                                                                       std::chrono::duration<double>(session.stats.ticks * spec.loop.tick)));
  record.device_left = drivers.device_names[0];
  record.device_right = drivers.device_names[1];
  record.recording_path = result.recording_path;
  record.recording_checksum = checked_recording_checksum(result.recording_path, options.recording_key, session);
  const nlohmann::json summary = assessment_json(result.assessment, session, exercise);
  record.metrics = summary["metrics"];  // a metric not measured is null, and stored so (not as 0)
  record.score = result.assessment.score.score;
  record.passed = result.assessment.score.passed;
  record.rubric_version = std::to_string(exercise.rubric.version);
  record.score_breakdown = summary["score"];
  record.knot_type = session.knot.final.type;
  record.throw_sequence = summary["knot"]["throws"];
  record.status = result.assessment.status;
  record.status_reason = result.assessment.status_reason;
  return record;
}

// Stores the attempt with the progress it makes. Progress after this attempt, from the attempts as
// stored when it is committed: other sessions of this trainee (other processes) may have stored
// theirs since the exercise was chosen. The unlocked exercises and the exercise's status go to `result`.
db::Id store_attempt(db::Database& database, const db::AttemptRecord& record, const curriculum::Curriculum& curriculum,
                     TrainResult& result) {
  const db::Id trainee_id = record.trainee_id;
  const std::string& exercise_id = record.exercise_id;
  const auto progress_from_stored = [&](db::Database& stored, db::Id attempt_id) {
    auto with = pass_history(stored, trainee_id, curriculum);
    const auto without = curriculum::evaluate_curriculum(curriculum, pass_history_without(stored, trainee_id, curriculum, attempt_id));
    const auto after = curriculum::evaluate_curriculum(curriculum, with);
    result.unlocked = curriculum::newly_unlocked(without, after);
    std::vector<db::ProgressRecord> progress;
    for (const auto& s : after) {
      const bool touched = s.exercise_id == exercise_id ||
                           std::find(result.unlocked.begin(), result.unlocked.end(), s.exercise_id) != result.unlocked.end();
      if (!touched) continue;
      progress.push_back(progress_record(trainee_id, s, with[s.exercise_id]));
      if (s.exercise_id == exercise_id) result.status = s.status;
    }
    return progress;
  };
  return database.insert_attempt_with_progress(record, progress_from_stored);
}

}  // namespace

TrainResult train(db::Database& database, const curriculum::Curriculum& curriculum, const db::Trainee& trainee,
                  const TrainOptions& options) {
  register_curriculum(database, curriculum);
  const curriculum::Exercise& exercise = chosen_exercise(database, curriculum, trainee, options.exercise_id);
  TrainResult result;
  result.exercise_id = exercise.id;
  std::filesystem::create_directories(options.recordings_dir);
  const auto started = attempt_start(database, trainee.id);
  result.recording_path = wanted_recording_path(options.recordings_dir, trainee.id, exercise.id, started);
  SessionSpec spec = attempt_spec(exercise, options, result.recording_path);
  const Drivers drivers = attach_drivers(spec, exercise, options);
  add_guidance(spec, result, database, trainee.id, exercise, options);
  result.recording_path = claim_recording_path(result.recording_path);
  spec.record_path = result.recording_path;
  SessionResult session = run_recorded_session(spec);
  result.ended_early = session.ended_early;
  if (!session.ended_early.empty() && options.discard_if_ended_early) {
    std::filesystem::remove(result.recording_path);
    result.discarded = true;
    result.recording_path.clear();
    result.session = std::move(session);
    return result;
  }
  result.assessment = assess_session(session, exercise, options.expert);
  result.knot_type = session.knot.final.type;
  const db::AttemptRecord record = attempt_record(result, session, spec, drivers, trainee.id, curriculum, exercise, started, options);
  result.attempt_id = store_attempt(database, record, curriculum, result);
  result.session = std::move(session);
  return result;
}

}  // namespace lapknot::training
