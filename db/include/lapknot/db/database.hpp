#pragma once
// The lapknot progress database: trainees, instructors, curricula, attempts, reviews, rescores and
// per-exercise progress in one SQLite file, or in a PostgreSQL database that many simulators share
// (open() takes either; connection.hpp says what differs).
//
// Design. The database stores what other layers computed and derives nothing it cannot explain:
// the caller (curriculum/assess) scores an attempt and computes the new progress status; the database
// writes the attempt and its progress rows in ONE transaction, so a crash (kill -9) leaves an attempt
// either absent or complete. A computed score is never overwritten: rescoring adds a row keyed by
// (attempt, rubric version) and an instructor override lives in the review; the "effective score"
// is derived (latest override, else latest rescore, else the recorded score). Scores are on the
// MISTELS-style 0-100 scale. Timestamps are ISO 8601 UTC text ("2026-12-12T07:30:17.123Z") so the
// file stays readable with the sqlite3 shell. Metrics, score breakdowns and throw sequences are JSON
// text taken verbatim from the caller (checked with json_valid). Opening migrates older schema
// versions after a backup copy and refuses newer ones (schema.hpp).
//
// Concurrency. Every write is one transaction that no concurrent writer can split: SQLite lets one
// writer in at a time (BEGIN IMMEDIATE, waiting up to busy_timeout_ms); PostgreSQL runs writers at
// once under SERIALIZABLE and aborts one whose reads another changed, and the write is then run
// again from the start (run_write_transaction), so that the progress computed inside it always
// counts every attempt committed before it.
#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "lapknot/common/knot_type.hpp"
#include "lapknot/db/connection.hpp"

namespace lapknot::db {

using TimePoint = std::chrono::system_clock::time_point;
using Id = std::int64_t;

enum class ProgressStatus { kLocked, kOpen, kProficient };
const char* to_string(ProgressStatus status);
// Throws InputError(source, field, ...) naming the allowed values.
ProgressStatus parse_progress_status(const std::string& text, const std::string& source, const std::string& field);

// How an attempt ended (schema version 7). complete: it ran to its own end (and is scored as it
// is); incomplete: the trainee ended it early (a key, a signal, a duration cut short), counted as
// not passed; invalid: a simulator fault stopped it (the physics fault limit, a recording that
// could not be written), counted neither for nor against proficiency (no pass, no fail, no reset
// of consecutive passes).
enum class AttemptStatus { kComplete, kIncomplete, kInvalid };
const char* to_string(AttemptStatus status);
// Throws InputError(source, field, ...) naming the allowed values.
AttemptStatus parse_attempt_status(const std::string& text, const std::string& source, const std::string& field);
inline constexpr const char* kAttemptStatusValues = "complete, incomplete, invalid";

struct TraineeDef {
  std::string display_name;
  std::string cohort;
  std::optional<std::string> external_id;  // e.g. a hospital staff number; unique when present
};

struct Trainee {
  Id id = 0;
  std::optional<std::string> external_id;
  std::string display_name;
  std::string cohort;
  TimePoint created_at{};
};

struct Instructor {
  Id id = 0;
  std::string name;
  TimePoint created_at{};
};

struct CurriculumDef {
  std::string name;
  std::string version;
  std::string content_hash;  // hash of the curriculum file's bytes, computed by the caller
  std::string path;
};

struct Curriculum {
  Id id = 0;
  std::string name;
  std::string version;
  std::string content_hash;
  std::string path;
  TimePoint loaded_at{};
};

// One finished, scored attempt as the caller hands it over. The recording file at recording_path
// was written (and fsynced) by the recorder before this row exists, and is never deleted by us.
// A stored metric ({"value": number or null, "unit": text} in AttemptRecord::metrics): its value,
// NaN when it was not measured (null) or is not stored at all; and how reports show the value,
// "not measured" for null (never 0: an attempt stored before 21 December 2026 holds 0 for what was
// not measured, and is shown as stored).
double metric_value(const nlohmann::json& metrics, const std::string& name);
std::string metric_value_text(const nlohmann::json& metric, int decimals = 3);
inline constexpr const char* kNotMeasuredText = "not measured";

struct AttemptRecord {
  Id trainee_id = 0;
  std::string exercise_id;
  std::string curriculum_hash;  // must name a registered curriculum
  TimePoint started_at{};
  TimePoint ended_at{};
  std::string device_left;   // e.g. "xitact:serial-1234" or "scripted:expert"
  std::string device_right;
  std::string recording_path;
  std::string recording_checksum;
  // name -> {"value": number or null, "unit": text}; null: not measured (metric_value gives NaN).
  nlohmann::json metrics = nlohmann::json::object();
  double score = 0.0;  // 0-100
  bool passed = false;
  std::string rubric_version;
  nlohmann::json score_breakdown = nlohmann::json::object();
  KnotType knot_type = KnotType::kUnknot;  // the final knot; stored as its spelling (common/knot_type.hpp)
  nlohmann::json throw_sequence = nlohmann::json::array();
  AttemptStatus status = AttemptStatus::kComplete;
  std::string status_reason;  // why incomplete or invalid, e.g. "ended by the trainee (SIGINT) at 3.214 s"; "" if complete
};

// A later score of a stored attempt under another rubric version (lapknot rescore).
struct ScoreVersion {
  std::string rubric_version;
  double score = 0.0;
  bool passed = false;
  nlohmann::json score_breakdown = nlohmann::json::object();
  TimePoint scored_at{};
};

struct Attempt {
  Id id = 0;
  AttemptRecord record;                // as recorded: the original score stays here forever
  std::vector<ScoreVersion> rescores;  // oldest first
  std::optional<double> override_score;     // from the latest review carrying an override
  std::optional<Id> override_instructor_id;
  std::optional<Id> reviewing_instructor_id;  // latest review's instructor, if any review exists

  // The score a human should see: override, else the latest rescore, else the recorded score.
  double effective_score() const;
  bool effective_passed() const;  // latest rescore's pass, else the recorded pass
  const std::string& effective_rubric_version() const;
};

constexpr int kOsatsItems = 7;  // OSATS global rating scale: 7 items, each 1-5 (domain.md 5)
// The items in the order reviews store them (osats_1 .. osats_7).
inline constexpr std::array<const char*, kOsatsItems> kOsatsItemNames = {
    "respect for tissue",    "time and motion",        "instrument handling",     "knowledge of instruments",
    "use of assistants",     "flow of operation",      "knowledge of procedure"};

struct ReviewDef {
  Id attempt_id = 0;
  Id instructor_id = 0;
  std::optional<std::array<int, kOsatsItems>> osats;  // all seven items or none
  std::string comment;
  std::optional<double> override_score;  // 0-100; never replaces the computed score
  std::string override_reason;           // why the override (only with one); empty: none given
};

struct Review {
  Id id = 0;
  Id attempt_id = 0;
  Id instructor_id = 0;
  std::string instructor_name;
  std::optional<std::array<int, kOsatsItems>> osats;
  std::string comment;
  std::optional<double> override_score;
  std::optional<TimePoint> override_at;
  std::string override_reason;  // empty: none given (always so before schema version 5)
  TimePoint created_at{};
  int osats_total() const;  // 7-35, or 0 without OSATS
};

struct ProgressRecord {
  Id trainee_id = 0;
  std::string exercise_id;
  ProgressStatus status = ProgressStatus::kLocked;
  int consecutive_passes = 0;
  int total_passes = 0;
  int attempts = 0;
  // Filled by the database: the attempts count when the status first became proficient.
  std::optional<int> attempts_to_proficiency;
  TimePoint updated_at{};
};

// ---- the people who log in to `lapknot serve` (schema version 5) ----
// trainee: their own attempts; instructor: the attempts of their cohorts, which they review;
// director: every cohort's reports; admin: all of that and the audit log.
enum class Role { kTrainee, kInstructor, kDirector, kAdmin };
const char* to_string(Role role);
// Throws InputError(source, field, ...) naming the allowed values.
Role parse_role(const std::string& text, const std::string& source, const std::string& field);

struct UserDef {
  std::string name;           // the login name, unique
  std::string password_hash;  // libsodium's Argon2id string ("$argon2id$..."), never the password
  Role role = Role::kTrainee;
  std::optional<Id> trainee_id;     // required for (only for) a trainee
  std::optional<Id> instructor_id;  // required for (only for) an instructor: the name on their reviews
  std::vector<std::string> cohorts;  // an instructor's cohorts (only for an instructor)
};

struct User {
  Id id = 0;
  std::string name;
  std::string password_hash;
  Role role = Role::kTrainee;
  std::optional<Id> trainee_id;
  std::optional<Id> instructor_id;
  std::vector<std::string> cohorts;  // sorted
  TimePoint created_at{};
};

enum class AuditAction { kLogin, kLoginRefused, kLogout, kReview, kRescore, kUserAdd };  // kRescore: schema 6
const char* to_string(AuditAction action);

struct AuditEvent {
  std::optional<Id> user_id;     // absent: a refused login under a name that is no user
  AuditAction action = AuditAction::kLogin;
  std::optional<Id> attempt_id;  // the attempt changed, if any
  std::string detail;            // what changed, for a person to read
};

// Who makes a change, for its audit entry: a user logged in to `lapknot serve`, or nobody logged in
// (the command line) and how they are known instead, e.g. "command line (account root)".
struct AuditActor {
  std::optional<Id> user_id;
  std::string description;  // starts the entry's detail; may be empty
};

struct AuditEntry {
  Id id = 0;
  TimePoint at{};
  std::optional<Id> user_id;
  std::string user_name;  // empty without a user
  AuditAction action = AuditAction::kLogin;
  std::optional<Id> attempt_id;
  std::string detail;
};

// A login session of `lapknot serve` (schema version 8). The database holds a hash of the
// session's token, never the token (the cookie is the only copy), and the session's CSRF token.
// A session lasts until expires_at (fixed when it opens) or until its user logs out.
struct LoginSession {
  std::string token_hash;  // 64 lowercase hex digits: SHA-256 of the cookie's token
  Id user_id = 0;
  std::string csrf;
  TimePoint created_at{};
  TimePoint last_seen_at{};  // the latest request made with it (to the minute: see touch_session)
  TimePoint expires_at{};
};

struct AttemptFilter {
  std::optional<Id> trainee_id;
  std::optional<std::string> cohort;
  std::optional<std::string> exercise_id;
};

struct OpenOptions {
  bool create_if_missing = true;  // ignored when read_only
  bool quick_check = true;        // writers: PRAGMA quick_check on open, refusing a damaged file (O(size))
  int busy_timeout_ms = 5000;     // SQLite: how long a writer waits for another to finish
  // Never creates, migrates or writes the file (an older schema is migrated in a copy in memory);
  // an empty file is refused. Writes through such a Database fail.
  bool read_only = false;
};

class Database {
 public:
  // Opens (creating if allowed), checks the file (quick_check for writers, every table and column
  // of its schema version, every stored value against its rule), migrates older schemas after a
  // backup to PATH.v<N>.bak, refuses newer ones; bad files give lapknot::InputError naming the file.
  // A PostgreSQL target (is_postgres_target: postgresql://USER@HOST[:PORT]/DBNAME or "host=...
  // dbname=...") opens that server's database in the role's current schema instead: the database
  // must exist; "creating" makes lapknot's tables in an empty one, and its tables and columns are
  // checked the same way (PostgreSQL enforces the value rules itself, always).
  static Database open(const std::string& path, const OpenOptions& options = {});

  Database(Database&&) noexcept = default;
  Database& operator=(Database&&) = delete;

  const std::string& path() const { return connection_->path(); }
  Backend backend() const { return connection_->backend(); }
  int schema_version();

  // Runs body inside one read transaction, so that everything it reads comes from one consistent
  // state of the database however many writers commit meanwhile (a report, an export). Inside
  // another read_snapshot it simply runs body in the outer one.
  void read_snapshot(const std::function<void()>& body);

  // ---- trainees and instructors ----
  Trainee add_trainee(const TraineeDef& def);
  std::optional<Trainee> find_trainee(Id id);
  std::optional<Trainee> find_trainee_by_external_id(const std::string& external_id);
  std::vector<Trainee> list_trainees(const std::optional<std::string>& cohort = std::nullopt);
  Instructor add_instructor(const std::string& name);
  std::optional<Instructor> find_instructor(Id id);
  std::optional<Instructor> find_instructor_by_name(const std::string& name);
  Instructor find_or_add_instructor(const std::string& name);

  // ---- curricula ----
  // Idempotent on content_hash: registering the same bytes twice returns the first row.
  Curriculum register_curriculum(const CurriculumDef& def);
  std::optional<Curriculum> find_curriculum(const std::string& content_hash);

  // ---- attempts ----
  // Writes the attempt and the given progress rows (usually the exercise's own row plus any the
  // curriculum unlocked) in one transaction. Returns the attempt id.
  Id insert_attempt(const AttemptRecord& attempt, const std::vector<ProgressRecord>& progress_updates);
  // The same, with the progress rows computed inside the write transaction (no other writer can
  // come in between) by `progress_from_stored`, which reads the attempts as stored, including the
  // new one (its id is passed). Rows computed before the transaction would count without the
  // attempts other processes stored meanwhile. The callback may read through `database` but must
  // not write (no set_progress: transactions do not nest), and may be called more than once (a
  // PostgreSQL write that collided with another is run again): the last call's rows are stored.
  using ProgressFromStored = std::function<std::vector<ProgressRecord>(Database& database, Id new_attempt_id)>;
  Id insert_attempt_with_progress(const AttemptRecord& attempt, const ProgressFromStored& progress_from_stored);
  std::optional<Attempt> get_attempt(Id id);
  // Ordered by trainee, then exercise, then end time.
  std::vector<Attempt> list_attempts(const AttemptFilter& filter = {});
  // Stores a score under another rubric version; the same (attempt, version) twice is refused
  // (InputError naming attempt_scores.rubric_version: also when a concurrent rescore stored it
  // first). Its rescore audit entry (by `actor`; the rubric versions, scores and passes before and
  // after) is written in the same transaction, and so are the progress rows `progress` computes
  // from the attempts as stored with the new score (given the attempt's id; as for
  // insert_attempt_with_progress, it may read but not write, and may run more than once).
  void add_rescore(Id attempt_id, const ScoreVersion& score, const AuditActor& actor = {},
                   const ProgressFromStored& progress = {});

  // ---- reviews ----
  // With `audit`, its entry (attempt_id set to the review's) is written in the review's transaction.
  Review add_review(const ReviewDef& def, const std::optional<AuditEvent>& audit = std::nullopt);
  std::vector<Review> reviews_for_attempt(Id attempt_id);

  // ---- progress ----
  std::optional<ProgressRecord> get_progress(Id trainee_id, const std::string& exercise_id);
  std::vector<ProgressRecord> list_progress(Id trainee_id);
  void set_progress(const std::vector<ProgressRecord>& records);

  // ---- users and the audit log (accounts.cpp) ----
  // Adds the user and a user_add audit entry in one transaction. Refuses (InputError naming the
  // field) a duplicate or empty name, a hash that is not Argon2id's, a trainee or instructor that
  // does not exist, and links or cohorts the role does not take.
  User add_user(const UserDef& def);
  std::optional<User> find_user(Id id);
  std::optional<User> find_user_by_name(const std::string& name);
  std::vector<User> list_users();
  void add_audit(const AuditEvent& event);
  // Newest first; only the attempt's entries when attempt_id is given.
  std::vector<AuditEntry> list_audit(std::optional<Id> attempt_id = std::nullopt, int limit = 200);

  // ---- login sessions (accounts.cpp, schema version 8) ----
  // Stores a new session and, in the same transaction, deletes every session expired by its
  // created_at (so that expired rows do not pile up). Refuses (InputError naming the field) a
  // token_hash that is not 64 lowercase hex digits, an empty csrf, an expiry not after creation
  // and a user that does not exist.
  void open_session(const LoginSession& session);
  // The session, unless there is none under token_hash or it expired by `now`.
  std::optional<LoginSession> find_session(const std::string& token_hash, TimePoint now);
  // Sets last_seen_at to `now` (one short write; callers throttle it).
  void touch_session(const std::string& token_hash, TimePoint now);
  // Deletes the session (a logout); false when there was none.
  bool close_session(const std::string& token_hash);
  // Deletes every session expired by `now`; returns how many.
  int delete_expired_sessions(TimePoint now);

  // ---- recordings ----
  // A database shared by several machines keeps a copy of each recording, so that rescore and
  // review work on a machine other than the one that recorded (a SQLite file keeps them beside it
  // instead, and stores none). Content-addressed by the attempt's recording_checksum, which the
  // caller computed from the bytes: the same bytes are stored once. Returns false when bytes under
  // this checksum were there already (compared by length only, which catches a collision of the
  // 64-bit checksum between recordings of different lengths: an InputError). One write
  // transaction, in parts of kRecordingPartBytes.
  static constexpr std::size_t kRecordingPartBytes = 8u << 20;
  bool store_recording(const std::string& checksum, std::string_view bytes);
  bool has_recording(const std::string& checksum);
  // The stored bytes, part by part in order, to `sink`; false when none are stored under checksum.
  // Throws InputError naming the checksum when the parts do not add up to the stored size.
  bool load_recording(const std::string& checksum, const std::function<void(std::string_view)>& sink);

  // Escape hatch for tests and reports that need one more read query.
  Connection& connection() { return *connection_; }

 private:
  explicit Database(std::unique_ptr<Connection> connection) : connection_(std::move(connection)) {}
  static Database open_sqlite(const std::string& path, const OpenOptions& options);
  static Database open_postgres(const std::string& target, const OpenOptions& options);
  // Parts of the public writes, for use inside a transaction that is already open.
  void write_progress(const ProgressRecord& record);
  void write_audit(const AuditEvent& event);
  Instructor insert_instructor(const std::string& name);
  std::unique_ptr<Connection> connection_;
  int snapshot_depth_ = 0;
};

// ISO 8601 UTC text with milliseconds, e.g. "2026-12-12T07:30:17.123Z", and back. parse throws
// InputError(source, field, ...) on anything else.
std::string format_timestamp(TimePoint time);
TimePoint parse_timestamp(const std::string& text, const std::string& source, const std::string& field);

}  // namespace lapknot::db
