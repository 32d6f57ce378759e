// Users, their cohorts and the audit log (schema version 5) and login sessions (version 8), for
// `lapknot serve`. The database
// stores what the server decided: it never sees a password (only libsodium's Argon2id string) and
// grants nothing itself; the server checks a user's role against what they ask for (web/).
#include <algorithm>
#include <chrono>

#include "lapknot/common/error.hpp"
#include "lapknot/common/utf8.hpp"
#include "lapknot/db/database.hpp"
#include "rows.hpp"

namespace lapknot::db {

namespace {

constexpr const char* kRoleValues = "trainee, instructor, director, admin";
constexpr const char* kUserColumns = "id, name, password_hash, role, trainee_id, instructor_id, created_at";

AuditAction parse_audit_action(const std::string& text, const std::string& source) {
  for (auto action : {AuditAction::kLogin, AuditAction::kLoginRefused, AuditAction::kLogout, AuditAction::kReview,
                      AuditAction::kRescore, AuditAction::kUserAdd}) {
    if (text == to_string(action)) return action;
  }
  throw InputError(source, "audit_log.action",
                   "has '" + text + "'; allowed: login, login_refused, logout, review, rescore, user_add");
}

std::vector<std::string> read_cohorts(Connection& connection, Id user_id) {
  auto row = connection.prepare("SELECT cohort FROM user_cohorts WHERE user_id = ?1 ORDER BY cohort");
  row.bind(1, user_id);
  std::vector<std::string> cohorts;
  while (row.step()) cohorts.push_back(row.column_text(0));
  return cohorts;
}

std::vector<User> read_users(Connection& connection, Statement& row) {
  std::vector<User> users;
  while (row.step()) {
    User user;
    user.id = row.column_int(0);
    user.name = row.column_text(1);
    user.password_hash = row.column_text(2);
    user.role = parse_role(row.column_text(3), connection.path(), "users.role");
    user.trainee_id = row.column_optional_int(4);
    user.instructor_id = row.column_optional_int(5);
    user.created_at = parse_timestamp(row.column_text(6), connection.path(), "users.created_at");
    users.push_back(std::move(user));
  }
  for (auto& user : users) user.cohorts = read_cohorts(connection, user.id);
  return users;
}

void validate_user(const UserDef& def) {
  if (def.name.empty()) throw InputError("user", "name", "must not be empty");
  require_utf8("user", "name", def.name);
  if (std::any_of(def.name.begin(), def.name.end(), [](unsigned char c) { return c < 0x20 || c == 0x7f; })) {
    throw InputError("user", "name", "must not hold control characters");
  }
  if (def.password_hash.rfind("$argon2id$", 0) != 0) {
    throw InputError("user", "password_hash", "must be an Argon2id hash string ($argon2id$...), never a password");
  }
  const bool trainee = def.role == Role::kTrainee;
  const bool instructor = def.role == Role::kInstructor;
  if (trainee != def.trainee_id.has_value()) {
    throw InputError("user", "trainee", trainee ? "a trainee user needs the trainee it is"
                                                : std::string("only a trainee user is linked to a trainee, not a ") +
                                                      to_string(def.role));
  }
  if (instructor != def.instructor_id.has_value()) {
    throw InputError("user", "instructor", instructor ? "an instructor user needs the instructor it is"
                                                      : std::string("only an instructor user is linked to an instructor, not a ") +
                                                            to_string(def.role));
  }
  if (!instructor && !def.cohorts.empty()) {
    throw InputError("user", "cohort", std::string("only an instructor has cohorts; a ") + to_string(def.role) +
                                           (def.role == Role::kTrainee ? " belongs to their trainee's cohort"
                                                                       : " sees every cohort"));
  }
  for (const auto& cohort : def.cohorts) {
    if (cohort.empty()) throw InputError("user", "cohort", "must not be empty");
    require_utf8("user", "cohort", cohort);
  }
}

}  // namespace

const char* to_string(Role role) {
  switch (role) {
    case Role::kTrainee: return "trainee";
    case Role::kInstructor: return "instructor";
    case Role::kDirector: return "director";
    case Role::kAdmin: return "admin";
  }
  return "?";
}

Role parse_role(const std::string& text, const std::string& source, const std::string& field) {
  for (auto role : {Role::kTrainee, Role::kInstructor, Role::kDirector, Role::kAdmin}) {
    if (text == to_string(role)) return role;
  }
  throw InputError(source, field, "is '" + text + "'; allowed: " + kRoleValues);
}

const char* to_string(AuditAction action) {
  switch (action) {
    case AuditAction::kLogin: return "login";
    case AuditAction::kLoginRefused: return "login_refused";
    case AuditAction::kLogout: return "logout";
    case AuditAction::kReview: return "review";
    case AuditAction::kRescore: return "rescore";
    case AuditAction::kUserAdd: return "user_add";
  }
  return "?";
}

User Database::add_user(const UserDef& def) {
  validate_user(def);
  const Id id = run_write_transaction(*connection_, [&] {
    if (find_user_by_name(def.name)) throw InputError(path(), "users.name", "a user '" + def.name + "' exists already");
    if (def.trainee_id && !find_trainee(*def.trainee_id)) {
      throw InputError(path(), "trainee", "no trainee " + std::to_string(*def.trainee_id));
    }
    if (def.instructor_id && !find_instructor(*def.instructor_id)) {
      throw InputError(path(), "instructor", "no instructor " + std::to_string(*def.instructor_id));
    }
    auto insert = connection_->prepare(
        "INSERT INTO users (name, password_hash, role, trainee_id, instructor_id, created_at) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING id");
    insert.bind(1, def.name).bind(2, def.password_hash).bind(3, to_string(def.role));
    insert.bind(4, def.trainee_id).bind(5, def.instructor_id).bind(6, format_timestamp(std::chrono::system_clock::now()));
    const Id user_id = rows::returned_id(insert);
    auto cohort = connection_->prepare("INSERT INTO user_cohorts (user_id, cohort) VALUES (?1, ?2) ON CONFLICT DO NOTHING");
    for (const auto& name : def.cohorts) {
      cohort.reset();
      cohort.bind(1, user_id).bind(2, name).run();
    }
    write_audit({user_id, AuditAction::kUserAdd, std::nullopt, std::string("role ") + to_string(def.role)});
    return user_id;
  });
  auto user = find_user(id);
  if (!user) throw DatabaseError(path(), "user " + std::to_string(id) + " vanished after insert");
  return *user;
}

std::optional<User> Database::find_user(Id id) {
  auto row = connection_->prepare(std::string("SELECT ") + kUserColumns + " FROM users WHERE id = ?1");
  row.bind(1, id);
  auto users = read_users(*connection_, row);
  if (users.empty()) return std::nullopt;
  return users.front();
}

std::optional<User> Database::find_user_by_name(const std::string& name) {
  auto row = connection_->prepare(std::string("SELECT ") + kUserColumns + " FROM users WHERE name = ?1");
  row.bind(1, name);
  auto users = read_users(*connection_, row);
  if (users.empty()) return std::nullopt;
  return users.front();
}

std::vector<User> Database::list_users() {
  auto row = connection_->prepare(std::string("SELECT ") + kUserColumns + " FROM users ORDER BY name");
  return read_users(*connection_, row);
}

void Database::add_audit(const AuditEvent& event) {
  run_write_transaction(*connection_, [&] { write_audit(event); });
}

void Database::write_audit(const AuditEvent& event) {
  require_utf8("audit", "detail", event.detail);
  auto insert = connection_->prepare(
      "INSERT INTO audit_log (at, user_id, action, attempt_id, detail) VALUES (?1, ?2, ?3, ?4, ?5)");
  insert.bind(1, format_timestamp(std::chrono::system_clock::now()))
      .bind(2, event.user_id)
      .bind(3, to_string(event.action))
      .bind(4, event.attempt_id)
      .bind(5, event.detail)
      .run();
}

std::vector<AuditEntry> Database::list_audit(std::optional<Id> attempt_id, int limit) {
  auto row = connection_->prepare(
      "SELECT l.id, l.at, l.user_id, COALESCE(u.name, ''), l.action, l.attempt_id, l.detail "
      "FROM audit_log l LEFT JOIN users u ON u.id = l.user_id "
      "WHERE CAST(?1 AS BIGINT) IS NULL OR l.attempt_id = ?1 ORDER BY l.id DESC LIMIT ?2");
  row.bind(1, attempt_id).bind(2, limit);
  std::vector<AuditEntry> entries;
  while (row.step()) {
    AuditEntry entry;
    entry.id = row.column_int(0);
    entry.at = parse_timestamp(row.column_text(1), path(), "audit_log.at");
    entry.user_id = row.column_optional_int(2);
    entry.user_name = row.column_text(3);
    entry.action = parse_audit_action(row.column_text(4), path());
    entry.attempt_id = row.column_optional_int(5);
    entry.detail = row.column_text(6);
    entries.push_back(std::move(entry));
  }
  return entries;
}

// ---- login sessions ----------------------------------------------------------------------------

namespace {

void validate_session(const LoginSession& session) {
  const auto& hash = session.token_hash;
  if (hash.size() != 64 || !std::all_of(hash.begin(), hash.end(), [](char c) {
        return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
      })) {
    throw InputError("session", "token_hash", "must be 64 lowercase hex digits (a SHA-256 of the token), never the token");
  }
  if (session.csrf.empty()) throw InputError("session", "csrf", "must not be empty");
  require_utf8("session", "csrf", session.csrf);
  if (session.expires_at <= session.created_at) {
    throw InputError("session", "expires_at", "must be after created_at (" + format_timestamp(session.created_at) + ")");
  }
}

}  // namespace

void Database::open_session(const LoginSession& session) {
  validate_session(session);
  run_write_transaction(*connection_, [&] {
    if (!find_user(session.user_id)) throw InputError(path(), "sessions.user_id", "no user " + std::to_string(session.user_id));
    auto expired = connection_->prepare("DELETE FROM sessions WHERE expires_at <= ?1");
    expired.bind(1, format_timestamp(session.created_at)).run();
    auto insert = connection_->prepare(
        "INSERT INTO sessions (token_hash, user_id, csrf, created_at, last_seen_at, expires_at) "
        "VALUES (?1, ?2, ?3, ?4, ?4, ?5)");
    insert.bind(1, session.token_hash)
        .bind(2, session.user_id)
        .bind(3, session.csrf)
        .bind(4, format_timestamp(session.created_at))
        .bind(5, format_timestamp(session.expires_at))
        .run();
  });
}

std::optional<LoginSession> Database::find_session(const std::string& token_hash, TimePoint now) {
  auto row = connection_->prepare(
      "SELECT token_hash, user_id, csrf, created_at, last_seen_at, expires_at FROM sessions "
      "WHERE token_hash = ?1 AND expires_at > ?2");
  row.bind(1, token_hash).bind(2, format_timestamp(now));
  if (!row.step()) return std::nullopt;
  LoginSession session;
  session.token_hash = row.column_text(0);
  session.user_id = row.column_int(1);
  session.csrf = row.column_text(2);
  session.created_at = parse_timestamp(row.column_text(3), path(), "sessions.created_at");
  session.last_seen_at = parse_timestamp(row.column_text(4), path(), "sessions.last_seen_at");
  session.expires_at = parse_timestamp(row.column_text(5), path(), "sessions.expires_at");
  return session;
}

void Database::touch_session(const std::string& token_hash, TimePoint now) {
  run_write_transaction(*connection_, [&] {
    auto update = connection_->prepare("UPDATE sessions SET last_seen_at = ?2 WHERE token_hash = ?1");
    update.bind(1, token_hash).bind(2, format_timestamp(now)).run();
  });
}

bool Database::close_session(const std::string& token_hash) {
  return run_write_transaction(*connection_, [&] {
    auto removed = connection_->prepare("DELETE FROM sessions WHERE token_hash = ?1 RETURNING user_id");
    removed.bind(1, token_hash);
    bool any = false;
    while (removed.step()) any = true;
    return any;
  });
}

int Database::delete_expired_sessions(TimePoint now) {
  return run_write_transaction(*connection_, [&] {
    auto removed = connection_->prepare("DELETE FROM sessions WHERE expires_at <= ?1 RETURNING token_hash");
    removed.bind(1, format_timestamp(now));
    int count = 0;
    while (removed.step()) ++count;
    return count;
  });
}

}  // namespace lapknot::db
