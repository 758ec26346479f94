#include "hotfire/archive/run_archive.h"

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "google/protobuf/timestamp.pb.h"

namespace hotfire::archive {
namespace {

// The schema's migrations, in order: step i takes PRAGMA user_version from i to i + 1, in one
// transaction. Append new steps (ALTER TABLE, new tables, backfills); never edit a released
// one, since databases in the field have already run it. docs/archive.md documents the schema.
struct Migration {
  int version;      // user_version after this step
  const char* sql;  // constant SQL only: no user data
};
constexpr Migration kMigrations[] = {
    {1, R"sql(
CREATE TABLE runs (
  tenant              TEXT    NOT NULL,
  session_id          TEXT    NOT NULL,
  run_id              TEXT    NOT NULL,
  bench               TEXT    NOT NULL,
  operator            TEXT    NOT NULL,
  state               TEXT    NOT NULL,  -- 'CLOSED', 'EXPIRED', 'ABANDONED'
  create_time_ns      INTEGER NOT NULL,  -- wall clock, ns since the Unix epoch (UTC)
  close_time_ns       INTEGER,           -- NULL: the run has no close time
  config_sha256       TEXT    NOT NULL,
  build_version       TEXT    NOT NULL,
  close_reason        TEXT    NOT NULL,
  samples_processed   INTEGER NOT NULL,
  samples_rejected    INTEGER NOT NULL,
  alarms_raised       INTEGER NOT NULL,
  alarms_acknowledged INTEGER NOT NULL,
  first_t_ns          INTEGER NOT NULL,  -- sample clock
  last_t_ns           INTEGER NOT NULL,
  session             BLOB    NOT NULL,  -- serialised hotfire.v1.Session (List)
  export              BLOB    NOT NULL,  -- serialised hotfire.v1.RunExport (Get), as stored
  PRIMARY KEY (tenant, session_id)
);
CREATE INDEX runs_by_create_time ON runs (tenant, create_time_ns);
CREATE INDEX runs_by_bench ON runs (tenant, bench);
CREATE INDEX runs_by_retention ON runs (COALESCE(close_time_ns, create_time_ns));
CREATE TABLE alarm_events (
  tenant           TEXT    NOT NULL,
  session_id       TEXT    NOT NULL,
  event_id         INTEGER NOT NULL,  -- AlarmEvent.id: per run, from 1
  kind             TEXT    NOT NULL,  -- 'RAISED', 'CLEARED', 'ACKNOWLEDGED'
  detector         INTEGER NOT NULL,
  detector_name    TEXT    NOT NULL,
  direction        TEXT    NOT NULL,  -- 'S1', 'S2', 'UNSPECIFIED'
  flag             TEXT    NOT NULL,
  start_ns         INTEGER NOT NULL,  -- sample clock
  end_ns           INTEGER NOT NULL,
  decided_ns       INTEGER NOT NULL,
  episode_event_id INTEGER NOT NULL,  -- CLEARED, ACKNOWLEDGED: the RAISED event's id; else 0
  time_ns          INTEGER,           -- wall clock when produced; NULL if unset
  acknowledged_by  TEXT    NOT NULL,  -- ACKNOWLEDGED; '' otherwise
  note             TEXT    NOT NULL,
  PRIMARY KEY (tenant, session_id, event_id),
  FOREIGN KEY (tenant, session_id) REFERENCES runs (tenant, session_id) ON DELETE CASCADE
);
)sql"},
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == RunArchive::kSchemaVersion,
              "one migration step per schema version");

constexpr absl::string_view kPageTokenPrefix = "archive-v1:";

absl::StatusCode CodeFor(int rc) {
  switch (rc & 0xff) {  // the primary code of an extended one
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return absl::StatusCode::kDataLoss;
    case SQLITE_FULL:
      return absl::StatusCode::kResourceExhausted;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return absl::StatusCode::kUnavailable;
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return absl::StatusCode::kPermissionDenied;
    default:
      return absl::StatusCode::kInternal;
  }
}

// "<path>: <what>: <SQLite's message>", with a code that says what the caller can do.
absl::Status SqliteError(sqlite3* db, const std::string& path, absl::string_view what, int rc) {
  const char* message = db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  return absl::Status(CodeFor(rc), absl::StrCat(path, ": ", what, ": ", message));
}

// Runs constant SQL (pragmas, transactions, migrations). Never with user data: that goes
// through Statement's bound parameters.
absl::Status Exec(sqlite3* db, const std::string& path, const char* sql, absl::string_view what) {
  int rc = sqlite3_exec(db, sql, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) return SqliteError(db, path, what, rc);
  return absl::OkStatus();
}

// A prepared statement with bound parameters (1-based, as in SQLite). Bind errors are kept
// and reported by the next Step.
class Statement {
 public:
  static absl::StatusOr<Statement> Prepare(sqlite3* db, const std::string& path, absl::string_view sql,
                                           absl::string_view what) {
    sqlite3_stmt* stmt = nullptr;
    int rc = sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
    if (rc != SQLITE_OK) {
      sqlite3_finalize(stmt);
      return SqliteError(db, path, what, rc);
    }
    return Statement(db, path, stmt, what);
  }
  Statement(Statement&& other) noexcept
      : db_(other.db_), path_(other.path_), stmt_(std::exchange(other.stmt_, nullptr)),
        what_(other.what_), bind_rc_(other.bind_rc_), last_rc_(other.last_rc_) {}
  Statement& operator=(Statement&&) = delete;
  ~Statement() { sqlite3_finalize(stmt_); }

  void Bind(int index, int64_t value) { Check(sqlite3_bind_int64(stmt_, index, value)); }
  void BindNull(int index) { Check(sqlite3_bind_null(stmt_, index)); }
  void BindText(int index, absl::string_view text) {
    Check(sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  void BindBlob(int index, absl::string_view bytes) {
    Check(sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT));
  }

  // True: a row is ready to read; false: the statement is done.
  absl::StatusOr<bool> Step() {
    if (bind_rc_ != SQLITE_OK) return SqliteError(db_, *path_, what_, bind_rc_);
    last_rc_ = sqlite3_step(stmt_);
    if (last_rc_ == SQLITE_ROW) return true;
    if (last_rc_ == SQLITE_DONE) return false;
    return SqliteError(db_, *path_, what_, last_rc_);
  }
  // Steps a statement that returns no rows.
  absl::Status Run() { return Step().status(); }
  // For the next execution with new bindings.
  void Reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  int last_rc() const { return last_rc_; }

  int64_t Int(int column) const { return sqlite3_column_int64(stmt_, column); }
  std::string Bytes(int column) const {
    const void* data = sqlite3_column_blob(stmt_, column);  // before _bytes, as SQLite asks
    int size = sqlite3_column_bytes(stmt_, column);
    return data == nullptr ? std::string() : std::string(static_cast<const char*>(data), size);
  }
  std::string Text(int column) const {
    const unsigned char* text = sqlite3_column_text(stmt_, column);
    int size = sqlite3_column_bytes(stmt_, column);
    return text == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(text), size);
  }

 private:
  Statement(sqlite3* db, const std::string& path, sqlite3_stmt* stmt, absl::string_view what)
      : db_(db), path_(&path), stmt_(stmt), what_(what) {}
  void Check(int rc) {
    if (rc != SQLITE_OK && bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  }

  sqlite3* db_;
  const std::string* path_;
  sqlite3_stmt* stmt_;
  absl::string_view what_;  // a literal: what the statement is for, in errors
  int bind_rc_ = SQLITE_OK;
  int last_rc_ = SQLITE_OK;
};

// BEGIN IMMEDIATE (take the write lock now, so a later statement cannot fail with BUSY halfway)
// ... COMMIT; rolled back if destroyed before Commit.
class Transaction {
 public:
  Transaction(sqlite3* db, const std::string& path) : db_(db), path_(path) {}
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction() {
    if (open_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  absl::Status Begin() {
    absl::Status status = Exec(db_, path_, "BEGIN IMMEDIATE", "starting a transaction");
    open_ = status.ok();
    return status;
  }
  absl::Status Commit() {
    absl::Status status = Exec(db_, path_, "COMMIT", "committing");
    if (status.ok()) open_ = false;
    return status;
  }

 private:
  sqlite3* db_;
  const std::string& path_;
  bool open_ = false;
};

absl::StatusOr<int64_t> QueryInt(sqlite3* db, const std::string& path, const char* sql, absl::string_view what) {
  absl::StatusOr<Statement> stmt = Statement::Prepare(db, path, sql, what);
  if (!stmt.ok()) return stmt.status();
  absl::StatusOr<bool> row = stmt->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::InternalError(absl::StrCat(path, ": ", what, ": no result"));
  return stmt->Int(0);
}

// Bytes in pages that hold data (the free list's pages are reusable, and incremental vacuum
// gives them back to the file system). Inside a transaction this counts its own changes.
absl::StatusOr<int64_t> UsedBytes(sqlite3* db, const std::string& path) {
  absl::StatusOr<int64_t> pages = QueryInt(db, path, "PRAGMA page_count", "reading page_count");
  if (!pages.ok()) return pages.status();
  absl::StatusOr<int64_t> free = QueryInt(db, path, "PRAGMA freelist_count", "reading freelist_count");
  if (!free.ok()) return free.status();
  absl::StatusOr<int64_t> page_size = QueryInt(db, path, "PRAGMA page_size", "reading page_size");
  if (!page_size.ok()) return page_size.status();
  return (*pages - *free) * *page_size;
}

absl::Time ToTime(const google::protobuf::Timestamp& t) {
  return absl::FromUnixSeconds(t.seconds()) + absl::Nanoseconds(t.nanos());
}

// A wall-clock time as int64 ns since the epoch, or false if it does not fit (before 1677 or
// after 2262).
bool ToUnixNanos(const google::protobuf::Timestamp& t, int64_t* ns) {
  absl::Time time = ToTime(t);
  *ns = absl::ToUnixNanos(time);
  return absl::FromUnixNanos(*ns) == time;
}

// The enum value's name without its prefix ("SESSION_STATE_CLOSED" -> "CLOSED"), or the number
// for a value this build does not know (sent by a newer server).
std::string EnumText(const std::string& name, absl::string_view prefix, int value) {
  if (name.empty()) return absl::StrCat(value);
  return std::string(absl::StripPrefix(name, prefix));
}

std::string StateText(v1::SessionState state) {
  return EnumText(v1::SessionState_Name(state), "SESSION_STATE_", state);
}

std::string EncodePageToken(int64_t create_time_ns, const std::string& session_id) {
  return absl::WebSafeBase64Escape(absl::StrCat(kPageTokenPrefix, create_time_ns, ":", session_id));
}

// The position after which the next page starts: (create_time_ns, session_id) of the last run
// listed. False for a token List did not make.
bool DecodePageToken(const std::string& token, int64_t* create_time_ns, std::string* session_id) {
  std::string decoded;
  if (!absl::WebSafeBase64Unescape(token, &decoded)) return false;
  absl::string_view rest = decoded;
  if (!absl::ConsumePrefix(&rest, kPageTokenPrefix)) return false;
  size_t colon = rest.find(':');
  if (colon == absl::string_view::npos || !absl::SimpleAtoi(rest.substr(0, colon), create_time_ns)) return false;
  *session_id = std::string(rest.substr(colon + 1));
  return EncodePageToken(*create_time_ns, *session_id) == token;  // one spelling per position
}

struct SqliteCloser {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};

}  // namespace

absl::StatusOr<std::unique_ptr<RunArchive>> RunArchive::Open(const std::string& data_dir, ArchiveOptions options) {
  if (options.max_age <= absl::ZeroDuration()) {
    return absl::InvalidArgumentError(
        absl::StrCat("archive: max_age must be > 0, got ", absl::FormatDuration(options.max_age)));
  }
  if (options.max_bytes <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("archive: max_bytes must be > 0, got ", options.max_bytes));
  }
  std::error_code ec;
  std::filesystem::file_status dir_status = std::filesystem::status(data_dir, ec);
  if (!std::filesystem::exists(dir_status)) {
    return absl::NotFoundError(absl::StrCat("archive: data dir ", data_dir, ": does not exist"));
  }
  if (!std::filesystem::is_directory(dir_status)) {
    return absl::FailedPreconditionError(absl::StrCat("archive: data dir ", data_dir, ": is not a directory"));
  }
  std::string path = absl::EndsWith(data_dir, "/") ? absl::StrCat(data_dir, kFileName)
                                                   : absl::StrCat(data_dir, "/", kFileName);

  sqlite3* raw = nullptr;
  // NOMUTEX: RunArchive serialises every use of the connection itself.
  int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                           nullptr);
  std::unique_ptr<sqlite3, SqliteCloser> db(raw);
  if (rc != SQLITE_OK) return SqliteError(db.get(), path, "opening", rc);
  sqlite3_extended_result_codes(db.get(), 1);
  // A sqlite3 shell reading or backing up the file holds locks briefly; wait for them.
  sqlite3_busy_timeout(db.get(), 5000);

  // The first reads of the file: one that is not a database, or whose schema page is damaged,
  // fails here rather than at the first Store.
  if (absl::StatusOr<int64_t> tables = QueryInt(db.get(), path, "SELECT count(*) FROM sqlite_schema", "reading the schema");
      !tables.ok()) {
    return tables.status();
  }
  absl::StatusOr<int64_t> version = QueryInt(db.get(), path, "PRAGMA user_version", "reading the schema version");
  if (!version.ok()) return version.status();
  if (*version > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": schema version ", *version,
                                                      " is newer than this build's ", kSchemaVersion,
                                                      "; open it with a newer hotfired"));
  }
  if (*version < 0) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": schema version ", *version, " is not one of Hotfire's"));
  }
  if (*version == 0) {
    // Only takes effect before the first table exists: a new file.
    if (absl::Status s = Exec(db.get(), path, "PRAGMA auto_vacuum = INCREMENTAL", "enabling auto_vacuum"); !s.ok()) {
      return s;
    }
  }
  {
    absl::StatusOr<Statement> wal = Statement::Prepare(db.get(), path, "PRAGMA journal_mode = WAL", "enabling WAL");
    if (!wal.ok()) return wal.status();
    absl::StatusOr<bool> row = wal->Step();
    if (!row.ok()) return row.status();
    if (!*row || wal->Text(0) != "wal") {
      return absl::FailedPreconditionError(
          absl::StrCat(path, ": the file system does not support WAL mode (journal_mode is ",
                       *row ? wal->Text(0) : std::string("unknown"), ")"));
    }
  }
  if (absl::Status s = Exec(db.get(), path, "PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON", "setting pragmas");
      !s.ok()) {
    return s;
  }
  for (const Migration& migration : kMigrations) {
    Transaction txn(db.get(), path);
    if (absl::Status s = txn.Begin(); !s.ok()) return s;
    // Read again under the write lock: another process may have migrated meanwhile.
    absl::StatusOr<int64_t> now = QueryInt(db.get(), path, "PRAGMA user_version", "reading the schema version");
    if (!now.ok()) return now.status();
    if (*now >= migration.version) continue;
    std::string what = absl::StrCat("migrating to schema version ", migration.version);
    if (absl::Status s = Exec(db.get(), path, migration.sql, what); !s.ok()) return s;
    // The version is this build's constant, not user data.
    std::string set_version = absl::StrCat("PRAGMA user_version = ", migration.version);
    if (absl::Status s = Exec(db.get(), path, set_version.c_str(), what); !s.ok()) return s;
    if (absl::Status s = txn.Commit(); !s.ok()) return s;
  }
  return std::unique_ptr<RunArchive>(new RunArchive(std::move(path), db.release(), options));
}

RunArchive::~RunArchive() { sqlite3_close_v2(db_); }

absl::Status RunArchive::Store(const v1::RunExport& run) {
  const v1::RunSummary& summary = run.summary();
  const v1::Session& session = summary.session();
  if (session.tenant().empty()) return absl::InvalidArgumentError("run.summary.session.tenant: empty");
  if (session.session_id().empty()) return absl::InvalidArgumentError("run.summary.session.session_id: empty");
  std::string where = absl::StrCat(" (session ", session.session_id(), ")");
  if (session.state() != v1::SESSION_STATE_CLOSED && session.state() != v1::SESSION_STATE_EXPIRED &&
      session.state() != v1::SESSION_STATE_ABANDONED) {
    return absl::InvalidArgumentError(absl::StrCat("run.summary.session.state: ", StateText(session.state()),
                                                   ", want CLOSED, EXPIRED or ABANDONED", where));
  }
  int64_t create_ns = 0;
  if (!session.has_create_time() || !ToUnixNanos(session.create_time(), &create_ns)) {
    return absl::InvalidArgumentError(
        absl::StrCat("run.summary.session.create_time: ", session.has_create_time() ? "out of range" : "unset", where));
  }
  int64_t close_ns = 0;
  if (session.has_close_time() && !ToUnixNanos(session.close_time(), &close_ns)) {
    return absl::InvalidArgumentError(absl::StrCat("run.summary.session.close_time: out of range", where));
  }
  std::string export_bytes;
  std::string session_bytes;
  if (!run.SerializeToString(&export_bytes) || !session.SerializeToString(&session_bytes)) {
    return absl::InternalError(absl::StrCat("archive: cannot serialise the run", where));
  }

  absl::MutexLock lock(&mu_);
  Transaction txn(db_, path_);
  if (absl::Status s = txn.Begin(); !s.ok()) return s;
  absl::StatusOr<Statement> insert_run = Statement::Prepare(db_, path_, R"sql(
INSERT INTO runs (tenant, session_id, run_id, bench, operator, state, create_time_ns, close_time_ns,
                  config_sha256, build_version, close_reason, samples_processed, samples_rejected,
                  alarms_raised, alarms_acknowledged, first_t_ns, last_t_ns, session, export)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19)
ON CONFLICT (tenant, session_id) DO NOTHING)sql",
                                                            "storing a run");
  if (!insert_run.ok()) return insert_run.status();
  insert_run->BindText(1, session.tenant());
  insert_run->BindText(2, session.session_id());
  insert_run->BindText(3, session.run_id());
  insert_run->BindText(4, session.record().bench());
  insert_run->BindText(5, session.record().operator_name());
  insert_run->BindText(6, StateText(session.state()));
  insert_run->Bind(7, create_ns);
  if (session.has_close_time()) {
    insert_run->Bind(8, close_ns);
  } else {
    insert_run->BindNull(8);
  }
  insert_run->BindText(9, session.config_sha256());
  insert_run->BindText(10, run.build_version());
  insert_run->BindText(11, summary.close_reason());
  insert_run->Bind(12, session.counts().samples_processed());
  insert_run->Bind(13, session.counts().samples_rejected());
  insert_run->Bind(14, session.counts().alarms_raised());
  insert_run->Bind(15, session.counts().alarms_acknowledged());
  insert_run->Bind(16, summary.first_t_ns());
  insert_run->Bind(17, summary.last_t_ns());
  insert_run->BindBlob(18, session_bytes);
  insert_run->BindBlob(19, export_bytes);
  if (absl::Status s = insert_run->Run(); !s.ok()) return s;
  if (sqlite3_changes(db_) == 0) return absl::OkStatus();  // stored before: keep the first copy

  absl::StatusOr<Statement> insert_event = Statement::Prepare(db_, path_, R"sql(
INSERT INTO alarm_events (tenant, session_id, event_id, kind, detector, detector_name, direction, flag,
                          start_ns, end_ns, decided_ns, episode_event_id, time_ns, acknowledged_by, note)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15))sql",
                                                              "storing an alarm event");
  if (!insert_event.ok()) return insert_event.status();
  for (int i = 0; i < summary.alarms_size(); ++i) {
    const v1::AlarmEvent& event = summary.alarms(i);
    std::string at = absl::StrCat("run.summary.alarms[", i, "]");
    // SQLite's INTEGER is signed 64-bit; ids are counted from 1 and never get near 2^63.
    if (event.id() > static_cast<uint64_t>(INT64_MAX) || event.episode_event_id() > static_cast<uint64_t>(INT64_MAX)) {
      return absl::InvalidArgumentError(absl::StrCat(at, ": event id out of range", where));
    }
    int64_t time_ns = 0;
    if (event.has_time() && !ToUnixNanos(event.time(), &time_ns)) {
      return absl::InvalidArgumentError(absl::StrCat(at, ".time: out of range", where));
    }
    insert_event->Reset();
    insert_event->BindText(1, session.tenant());
    insert_event->BindText(2, session.session_id());
    insert_event->Bind(3, static_cast<int64_t>(event.id()));
    insert_event->BindText(4, EnumText(v1::AlarmEvent::Kind_Name(event.kind()), "KIND_", event.kind()));
    insert_event->Bind(5, event.detector());
    insert_event->BindText(6, event.detector_name());
    insert_event->BindText(7, EnumText(v1::AlarmEvent::Direction_Name(event.direction()), "DIRECTION_",
                                       event.direction()));
    insert_event->BindText(8, event.flag());
    insert_event->Bind(9, event.start_ns());
    insert_event->Bind(10, event.end_ns());
    insert_event->Bind(11, event.decided_ns());
    insert_event->Bind(12, static_cast<int64_t>(event.episode_event_id()));
    if (event.has_time()) {
      insert_event->Bind(13, time_ns);
    } else {
      insert_event->BindNull(13);
    }
    insert_event->BindText(14, event.acknowledged_by());
    insert_event->BindText(15, event.note());
    if (absl::Status s = insert_event->Run(); !s.ok()) {
      if (insert_event->last_rc() == SQLITE_CONSTRAINT_PRIMARYKEY) {
        return absl::InvalidArgumentError(absl::StrCat(at, ": event id ", event.id(), " appears twice", where));
      }
      return s;
    }
  }
  return txn.Commit();
}

absl::StatusOr<v1::RunExport> RunArchive::Get(const std::string& tenant, const std::string& session_id) const {
  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> select = Statement::Prepare(
      db_, path_, "SELECT export FROM runs WHERE tenant = ?1 AND session_id = ?2", "reading a run");
  if (!select.ok()) return select.status();
  select->BindText(1, tenant);
  select->BindText(2, session_id);
  absl::StatusOr<bool> row = select->Step();
  if (!row.ok()) return row.status();
  if (!*row) return absl::NotFoundError(absl::StrCat("session ", session_id, " not found"));
  v1::RunExport run;
  if (!run.ParseFromString(select->Bytes(0))) {
    return absl::DataLossError(absl::StrCat(path_, ": the stored export of session ", session_id, " does not parse"));
  }
  return run;
}

absl::StatusOr<RunArchive::Page> RunArchive::List(const std::string& tenant, const ListFilter& filter,
                                                  int32_t page_size, const std::string& page_token) const {
  if (page_size < 0) return absl::InvalidArgumentError(absl::StrCat("page_size: must be >= 0, got ", page_size));
  if (page_size == 0) page_size = kDefaultPageSize;
  if (page_size > kMaxPageSize) page_size = kMaxPageSize;
  int64_t after_ns = 0;
  std::string after_id;
  if (!page_token.empty() && !DecodePageToken(page_token, &after_ns, &after_id)) {
    return absl::InvalidArgumentError("page_token: not a token from List");
  }

  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> select = Statement::Prepare(db_, path_, R"sql(
SELECT session, create_time_ns, session_id FROM runs
WHERE tenant = ?1 AND create_time_ns >= ?2 AND create_time_ns < ?3
  AND (?4 = '' OR bench = ?4) AND (?5 = '' OR state = ?5)
  AND (?6 = 0 OR create_time_ns < ?7 OR (create_time_ns = ?7 AND session_id < ?8))
ORDER BY create_time_ns DESC, session_id DESC
LIMIT ?9)sql",
                                                        "listing runs");
  if (!select.ok()) return select.status();
  select->BindText(1, tenant);
  select->Bind(2, absl::ToUnixNanos(filter.from));  // saturates: InfinitePast is INT64_MIN
  select->Bind(3, absl::ToUnixNanos(filter.to));
  select->BindText(4, filter.bench);
  select->BindText(5, filter.state == v1::SESSION_STATE_UNSPECIFIED ? std::string() : StateText(filter.state));
  select->Bind(6, page_token.empty() ? 0 : 1);
  select->Bind(7, after_ns);
  select->BindText(8, after_id);
  select->Bind(9, int64_t{page_size} + 1);  // one more than asked: is there a next page?
  Page page;
  int64_t last_ns = 0;
  std::string last_id;
  while (true) {
    absl::StatusOr<bool> row = select->Step();
    if (!row.ok()) return row.status();
    if (!*row) break;
    if (static_cast<int32_t>(page.sessions.size()) == page_size) {
      page.next_page_token = EncodePageToken(last_ns, last_id);
      break;
    }
    last_ns = select->Int(1);
    last_id = select->Text(2);
    if (!page.sessions.emplace_back().ParseFromString(select->Bytes(0))) {
      return absl::DataLossError(absl::StrCat(path_, ": the stored session ", last_id, " does not parse"));
    }
  }
  return page;
}

absl::StatusOr<int64_t> RunArchive::EnforceRetention(absl::Time now) {
  absl::MutexLock lock(&mu_);
  int64_t deleted = 0;
  {
    Transaction txn(db_, path_);
    if (absl::Status s = txn.Begin(); !s.ok()) return s;
    absl::StatusOr<Statement> by_age = Statement::Prepare(
        db_, path_, "DELETE FROM runs WHERE COALESCE(close_time_ns, create_time_ns) < ?1", "deleting old runs");
    if (!by_age.ok()) return by_age.status();
    by_age->Bind(1, absl::ToUnixNanos(now - options_.max_age));
    if (absl::Status s = by_age->Run(); !s.ok()) return s;
    deleted += sqlite3_changes(db_);  // runs only: cascaded events are not counted

    absl::StatusOr<Statement> oldest = Statement::Prepare(db_, path_, R"sql(
DELETE FROM runs WHERE rowid = (
  SELECT rowid FROM runs
  ORDER BY COALESCE(close_time_ns, create_time_ns), create_time_ns, tenant, session_id LIMIT 1))sql",
                                                          "deleting the oldest run");
    if (!oldest.ok()) return oldest.status();
    while (true) {
      absl::StatusOr<int64_t> used = UsedBytes(db_, path_);
      if (!used.ok()) return used.status();
      if (*used <= options_.max_bytes) break;
      oldest->Reset();
      if (absl::Status s = oldest->Run(); !s.ok()) return s;
      if (sqlite3_changes(db_) == 0) break;  // no run left: the schema alone is over the limit
      ++deleted;
    }
    if (absl::Status s = txn.Commit(); !s.ok()) return s;
  }
  if (deleted > 0) {
    // Give the freed pages back to the file system (auto_vacuum = INCREMENTAL).
    if (absl::Status s = Exec(db_, path_, "PRAGMA incremental_vacuum", "vacuuming"); !s.ok()) return s;
  }
  return deleted;
}

int64_t RunArchive::run_count() const {
  absl::MutexLock lock(&mu_);
  absl::StatusOr<int64_t> count = QueryInt(db_, path_, "SELECT count(*) FROM runs", "counting runs");
  return count.ok() ? *count : -1;
}

}  // namespace hotfire::archive
