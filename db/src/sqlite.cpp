// RAII wrappers over the SQLite C API (see sqlite.hpp).
#include "lapknot/db/sqlite.hpp"

#include <sqlite3.h>

#include <cassert>
#include <utility>

namespace lapknot::db {

SqliteError::SqliteError(const std::string& path, const std::string& what, int code)
    : std::runtime_error(path + ": " + what), code_(code) {}

std::string SqliteError::remedy() const {
  switch (code_ & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED: return "another lapknot is writing to this database; try again in a moment";
    case SQLITE_READONLY:
    case SQLITE_PERM:
    case SQLITE_CANTOPEN: return "check that the file and its folder exist and are writable";
    case SQLITE_FULL: return "the disk is full; free some space and try again";
    case SQLITE_IOERR: return "the disk reported an I/O error; check the file system";
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB: return "the file is damaged; restore it from a copy (migrations leave PATH.v<N>.bak)";
    default: return {};
  }
}

// ---- Connection ------------------------------------------------------------------------------

Connection::Connection(const std::string& path, Mode mode) : path_(path), mode_(mode) {
  int flags = (mode == Mode::kReadOnly ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE) | SQLITE_OPEN_NOMUTEX;
  if (mode == Mode::kReadWriteCreate) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqliteError(path, "cannot open database: " + message, rc);
  }
  sqlite3_extended_result_codes(db_, 1);
}

Connection::~Connection() {
  // Every Statement is finalized before its Connection dies (they borrow it), so close succeeds.
  sqlite3_close(db_);
}

void Connection::fail(const std::string& context, int rc) const {
  throw SqliteError(path_, context + ": " + sqlite3_errmsg(db_), rc);
}

void Connection::execute_script(const char* sql) {
  char* message = nullptr;
  const int rc = sqlite3_exec(db_, sql, nullptr, nullptr, &message);
  if (rc != SQLITE_OK) {
    std::string text = message ? message : sqlite3_errstr(rc);
    sqlite3_free(message);
    throw SqliteError(path_, text, rc);
  }
}

std::int64_t Connection::last_insert_id() const { return sqlite3_last_insert_rowid(db_); }

int Connection::changes() const { return sqlite3_changes(db_); }

namespace {

void copy_database(sqlite3* source, const std::string& source_path, Connection& destination) {
  sqlite3_backup* backup = sqlite3_backup_init(destination.handle(), "main", source, "main");
  if (!backup) destination.fail("cannot start backup of " + source_path, sqlite3_errcode(destination.handle()));
  // -1 copies every page in one step; our databases are small and we hold no other lock here.
  int rc = sqlite3_backup_step(backup, -1);
  const int finish_rc = sqlite3_backup_finish(backup);
  if (rc == SQLITE_DONE) rc = finish_rc;
  if (rc != SQLITE_OK) destination.fail("backup of " + source_path + " failed", rc);
}

}  // namespace

void Connection::backup_to(const std::string& destination_path) {
  Connection destination(destination_path, Mode::kReadWriteCreate);
  copy_database(db_, path_, destination);
}

std::unique_ptr<Connection> Connection::copy_to_memory() const {
  auto memory = std::make_unique<Connection>(":memory:", Mode::kReadWriteCreate);
  copy_database(db_, path_, *memory);
  memory->path_ = path_;
  return memory;
}

// ---- Statement -------------------------------------------------------------------------------

Statement::Statement(Connection& connection, std::string_view sql) : connection_(&connection) {
  const int rc = sqlite3_prepare_v2(connection.handle(), sql.data(), static_cast<int>(sql.size()), &statement_,
                                    nullptr);
  if (rc != SQLITE_OK) connection.fail("cannot prepare \"" + std::string(sql) + "\"", rc);
}

Statement::~Statement() { sqlite3_finalize(statement_); }

Statement::Statement(Statement&& other) noexcept
    : connection_(other.connection_), statement_(std::exchange(other.statement_, nullptr)) {}

void Statement::check_bind(int rc, int index) {
  if (rc != SQLITE_OK) connection_->fail("cannot bind parameter " + std::to_string(index), rc);
}

Statement& Statement::bind(int index, std::int64_t value) {
  check_bind(sqlite3_bind_int64(statement_, index, value), index);
  return *this;
}

Statement& Statement::bind(int index, double value) {
  check_bind(sqlite3_bind_double(statement_, index, value), index);
  return *this;
}

Statement& Statement::bind(int index, std::string_view text) {
  check_bind(sqlite3_bind_text(statement_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT),
             index);
  return *this;
}

Statement& Statement::bind_null(int index) {
  check_bind(sqlite3_bind_null(statement_, index), index);
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(statement_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  connection_->fail(std::string("statement \"") + sqlite3_sql(statement_) + "\" failed", rc);
}

void Statement::run() {
  if (step()) connection_->fail(std::string("statement \"") + sqlite3_sql(statement_) + "\" returned rows", SQLITE_MISUSE);
}

void Statement::reset() {
  sqlite3_reset(statement_);
  sqlite3_clear_bindings(statement_);
}

bool Statement::is_null(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }

int Statement::column_type(int column) const { return sqlite3_column_type(statement_, column); }

std::int64_t Statement::column_int(int column) const { return sqlite3_column_int64(statement_, column); }

double Statement::column_double(int column) const { return sqlite3_column_double(statement_, column); }

std::string Statement::column_text(int column) const {
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(statement_, column));
  if (!text) return {};
  return std::string(text, static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)));
}

std::optional<std::int64_t> Statement::column_optional_int(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_int(column);
}

std::optional<double> Statement::column_optional_double(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_double(column);
}

std::optional<std::string> Statement::column_optional_text(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_text(column);
}

// ---- Transaction -----------------------------------------------------------------------------

Transaction::Transaction(Connection& connection) : connection_(connection) {
  connection_.execute_script("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  if (open_) {
    // Cannot throw from a destructor; a failed ROLLBACK leaves SQLite to roll back on close.
    sqlite3_exec(connection_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
  }
}

void Transaction::commit() {
  assert(open_);
  connection_.execute_script("COMMIT");
  open_ = false;
}

}  // namespace lapknot::db
