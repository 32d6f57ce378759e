#pragma once
// Thin RAII layer over the SQLite C API: a Connection owns a sqlite3*, a Statement owns a
// sqlite3_stmt*, a Transaction is BEGIN IMMEDIATE ... COMMIT with ROLLBACK on scope exit unless
// committed. Only prepared statements with bound parameters exist here, so no SQL is ever built
// from user text. Errors from SQLite become SqliteError carrying the file and the SQLite message;
// content problems found by callers are lapknot::InputError.
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

struct sqlite3;
struct sqlite3_stmt;

namespace lapknot::db {

// A failure reported by SQLite itself (I/O, constraint, busy): names the database file and the
// statement, and keeps the extended result code for callers that react to it.
class SqliteError : public std::runtime_error {
 public:
  SqliteError(const std::string& path, const std::string& what, int code);
  int code() const { return code_; }
  // What the user can do about it when the cause is the file or its surroundings (busy, read-only,
  // disk full, damaged, cannot open); empty for errors that indicate a bug in lapknot.
  std::string remedy() const;

 private:
  int code_;
};

class Connection;

class Statement {
 public:
  Statement(Connection& connection, std::string_view sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;

  // Parameters are 1-based, as in SQLite. Each bind returns *this so calls chain.
  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view text);
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Statement& bind(int index, const std::string& text) { return bind(index, std::string_view(text)); }
  Statement& bind_null(int index);
  template <typename T>
  Statement& bind(int index, const std::optional<T>& value) {
    return value ? bind(index, *value) : bind_null(index);
  }

  // Advances to the next row: true while a row is available, false when done.
  bool step();
  // Runs a statement that returns no rows (throws if it does).
  void run();
  void reset();

  bool is_null(int column) const;
  // SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB or SQLITE_NULL: what is stored, before conversion.
  int column_type(int column) const;
  std::int64_t column_int(int column) const;
  double column_double(int column) const;
  std::string column_text(int column) const;
  std::optional<std::int64_t> column_optional_int(int column) const;
  std::optional<double> column_optional_double(int column) const;
  std::optional<std::string> column_optional_text(int column) const;

 private:
  void check_bind(int rc, int index);
  Connection* connection_;
  sqlite3_stmt* statement_ = nullptr;
};

class Connection {
 public:
  // kReadOnly never writes the file (SQLite may still make the -wal and -shm files a reader of a
  // WAL database needs).
  enum class Mode { kReadWriteCreate, kReadWrite, kReadOnly };
  Connection(const std::string& path, Mode mode);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  // Runs one or more statements without parameters (schema, pragmas). Never pass user text.
  void execute_script(const char* sql);
  Statement prepare(std::string_view sql) { return Statement(*this, sql); }
  std::int64_t last_insert_id() const;
  int changes() const;

  // Copies the whole database, consistently, to another file with the online backup API.
  void backup_to(const std::string& destination_path);
  // The same copy into a new in-memory database, which reports this connection's path in errors:
  // a reader can migrate the copy of an older file without touching the file.
  std::unique_ptr<Connection> copy_to_memory() const;

  const std::string& path() const { return path_; }
  bool read_only() const { return mode_ == Mode::kReadOnly; }
  sqlite3* handle() const { return db_; }
  // The current SQLite error message, for composing SqliteError.
  [[noreturn]] void fail(const std::string& context, int rc) const;

 private:
  std::string path_;
  Mode mode_;
  sqlite3* db_ = nullptr;
};

// BEGIN IMMEDIATE takes the write lock up front, so a writer never fails half-way on a lock
// upgrade; the destructor rolls back unless commit() ran (exceptions included).
class Transaction {
 public:
  explicit Transaction(Connection& connection);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Connection& connection_;
  bool open_ = true;
};

}  // namespace lapknot::db
