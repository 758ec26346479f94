#include "hotfire/archive/run_archive.h"

#include <sqlite3.h>
#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "hotfire/v1/session_service.pb.h"

namespace hotfire::archive {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;

// 2024-03-01 10:00:00 UTC, as Unix seconds (date -u -d 2024-03-01T10:00:00Z +%s).
constexpr int64_t kMarch1At10 = 1709287200;
constexpr int64_t kHour = 3600;
constexpr int64_t kDay = 24 * kHour;
constexpr int64_t kNsPerS = 1'000'000'000;

// The two queries of docs/archive.md, run here as written there (with bound values for ?N).
constexpr char kAcknowledgementsOfARun[] = R"sql(
SELECT event_id, episode_event_id, acknowledged_by, time_ns, note
FROM alarm_events
WHERE tenant = ?1 AND session_id = ?2 AND kind = 'ACKNOWLEDGED'
ORDER BY event_id)sql";
constexpr char kUnacknowledgedRaisedOfABench[] = R"sql(
SELECT r.session_id, e.event_id, e.detector_name, e.flag
FROM alarm_events e JOIN runs r USING (tenant, session_id)
WHERE r.tenant = ?1 AND r.bench = ?2 AND r.create_time_ns >= ?3 AND r.create_time_ns < ?4
  AND e.kind = 'RAISED'
  AND NOT EXISTS (SELECT 1 FROM alarm_events a
                  WHERE a.tenant = e.tenant AND a.session_id = e.session_id
                    AND a.kind = 'ACKNOWLEDGED' AND a.episode_event_id = e.event_id)
ORDER BY r.create_time_ns, e.event_id)sql";

void SetTime(google::protobuf::Timestamp* t, int64_t unix_s) {
  t->set_seconds(unix_s);
  t->set_nanos(0);
}

v1::AlarmEvent Event(uint64_t id, v1::AlarmEvent::Kind kind, uint64_t episode, int64_t start_ns, int64_t end_ns,
                     int64_t wall_s) {
  v1::AlarmEvent event;
  event.set_id(id);
  event.set_kind(kind);
  event.set_detector(0);
  event.set_detector_name("leak");
  event.set_direction(v1::AlarmEvent::DIRECTION_S2);
  event.set_flag("p_out_below_model");
  event.set_start_ns(start_ns);
  event.set_end_ns(end_ns);
  event.set_decided_ns(end_ns);
  event.set_episode_event_id(episode);
  SetTime(event.mutable_time(), wall_s);
  return event;
}

// A closed run. close_s 0: no close time (an abandoned run).
v1::RunExport ClosedRun(const std::string& tenant, const std::string& session_id, const std::string& bench,
                  v1::SessionState state, int64_t create_s, int64_t close_s) {
  v1::RunExport run;
  v1::RunSummary* summary = run.mutable_summary();
  v1::Session* session = summary->mutable_session();
  session->set_session_id(session_id);
  session->set_run_id(absl::StrCat("run-", tenant, "-", session_id));
  session->set_tenant(tenant);
  session->set_state(state);
  session->mutable_record()->set_bench(bench);
  session->mutable_record()->set_operator_name("m.curie");
  session->set_config_sha256("9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08");
  SetTime(session->mutable_create_time(), create_s);
  if (close_s != 0) SetTime(session->mutable_close_time(), close_s);
  session->mutable_counts()->set_samples_processed(12000);
  summary->set_first_t_ns(0);
  summary->set_last_t_ns(int64_t{11999} * 1'000'000);
  summary->set_close_reason("test complete");
  run.set_build_version("0.1.0+gabc1234");
  run.set_effective_config_sha256(session->config_sha256());
  return run;
}

// acme: s-1 (10:00, mascotte, CLOSED, an episode raised, acknowledged and cleared), s-2 (11:00,
// p5, EXPIRED), s-3 (12:00, mascotte, ABANDONED, an episode raised and never acknowledged).
// zenith: s-1 (10:30, mascotte, CLOSED): the same session id under another tenant.
std::vector<v1::RunExport> FourRuns() {
  v1::RunExport acme1 = ClosedRun("acme", "s-1", "mascotte", v1::SESSION_STATE_CLOSED, kMarch1At10, kMarch1At10 + 600);
  *acme1.mutable_summary()->add_alarms() = Event(1, v1::AlarmEvent::KIND_RAISED, 0, 4'000'000, 4'000'000, kMarch1At10 + 4);
  v1::AlarmEvent ack = Event(2, v1::AlarmEvent::KIND_ACKNOWLEDGED, 1, 4'000'000, 4'000'000, kMarch1At10 + 30);
  ack.set_acknowledged_by("j.doe");
  ack.set_note("valve cycled, expected");
  *acme1.mutable_summary()->add_alarms() = ack;
  *acme1.mutable_summary()->add_alarms() = Event(3, v1::AlarmEvent::KIND_CLEARED, 1, 4'000'000, 9'000'000, kMarch1At10 + 9);
  acme1.mutable_summary()->mutable_session()->mutable_counts()->set_alarms_raised(1);
  acme1.mutable_summary()->mutable_session()->mutable_counts()->set_alarms_acknowledged(1);
  v1::Acknowledge* control = acme1.add_controls()->mutable_acknowledge();
  control->set_event_id(1);
  control->set_by("j.doe");
  control->set_note("valve cycled, expected");

  v1::RunExport acme2 = ClosedRun("acme", "s-2", "p5", v1::SESSION_STATE_EXPIRED, kMarch1At10 + kHour, kMarch1At10 + 2 * kHour);
  v1::RunExport acme3 = ClosedRun("acme", "s-3", "mascotte", v1::SESSION_STATE_ABANDONED, kMarch1At10 + 2 * kHour, 0);
  *acme3.mutable_summary()->add_alarms() = Event(1, v1::AlarmEvent::KIND_RAISED, 0, 7'000'000, 7'000'000, kMarch1At10 + 2 * kHour + 7);
  v1::RunExport zenith1 = ClosedRun("zenith", "s-1", "mascotte", v1::SESSION_STATE_CLOSED, kMarch1At10 + kHour / 2,
                              kMarch1At10 + kHour / 2 + 600);
  return {acme1, acme2, acme3, zenith1};
}

std::vector<std::string> Ids(const RunArchive::Page& page) {
  std::vector<std::string> ids;
  for (const v1::Session& session : page.sessions) ids.push_back(session.session_id());
  return ids;
}

RunArchive::ListFilter Filter(absl::Time from, absl::Time to, const std::string& bench = "",
                              v1::SessionState state = v1::SESSION_STATE_UNSPECIFIED) {
  RunArchive::ListFilter filter;
  filter.from = from;
  filter.to = to;
  filter.bench = bench;
  filter.state = state;
  return filter;
}
const absl::Time kAnyTime[] = {absl::InfinitePast(), absl::InfiniteFuture()};

ArchiveOptions Options(absl::Duration max_age, int64_t max_bytes) {
  ArchiveOptions options;
  options.max_age = max_age;
  options.max_bytes = max_bytes;
  return options;
}
const ArchiveOptions kDefaults;

bool Equal(const v1::RunExport& a, const v1::RunExport& b) {
  return google::protobuf::util::MessageDifferencer::Equals(a, b);
}

// A second connection to the database, the way a person with the sqlite3 shell would look.
class Sql {
 public:
  explicit Sql(const std::string& path) {
    EXPECT_EQ(sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr), SQLITE_OK);
  }
  ~Sql() { sqlite3_close_v2(db_); }
  void Exec(const std::string& sql) {
    char* error = nullptr;
    EXPECT_EQ(sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK) << (error ? error : "");
    sqlite3_free(error);
  }
  // Every row as text columns joined by '|', as the shell prints them; NULL prints as "NULL".
  // Parameters ?1, ?2, ... are bound in order, as text unless they parse as whole numbers.
  std::vector<std::string> Rows(const std::string& sql, const std::vector<std::string>& text_params = {},
                                const std::vector<int64_t>& int_params = {}) {
    sqlite3_stmt* stmt = nullptr;
    std::vector<std::string> rows;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr) != SQLITE_OK) {
      ADD_FAILURE() << sqlite3_errmsg(db_);
      return rows;
    }
    int index = 1;
    for (const std::string& p : text_params) sqlite3_bind_text(stmt, index++, p.c_str(), -1, SQLITE_TRANSIENT);
    for (int64_t p : int_params) sqlite3_bind_int64(stmt, index++, p);
    while (sqlite3_step(stmt) == SQLITE_ROW) {
      std::string row;
      for (int c = 0; c < sqlite3_column_count(stmt); ++c) {
        if (c > 0) row += "|";
        const unsigned char* text = sqlite3_column_text(stmt, c);
        row += text == nullptr ? "NULL" : reinterpret_cast<const char*>(text);
      }
      rows.push_back(row);
    }
    sqlite3_finalize(stmt);
    return rows;
  }

 private:
  sqlite3* db_ = nullptr;
};

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
}

class RunArchiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/archive_run_archive_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    path_ = dir_ + "/archive.sqlite3";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::unique_ptr<RunArchive> OpenOrDie(ArchiveOptions options = {}) {
    absl::StatusOr<std::unique_ptr<RunArchive>> archive = RunArchive::Open(dir_, options);
    EXPECT_TRUE(archive.ok()) << archive.status();
    return archive.ok() ? std::move(*archive) : nullptr;
  }
  std::unique_ptr<RunArchive> OpenWithFourRuns(ArchiveOptions options = {}) {
    std::unique_ptr<RunArchive> archive = OpenOrDie(options);
    if (archive == nullptr) return nullptr;
    for (const v1::RunExport& run : FourRuns()) EXPECT_TRUE(archive->Store(run).ok());
    return archive;
  }

  std::string dir_;
  std::string path_;
};

// --- Open and migrations ----------------------------------------------------------------------

TEST_F(RunArchiveTest, OpenCreatesTheFileAtTheCurrentSchemaVersionInWalMode) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  EXPECT_EQ(archive->path(), path_);
  EXPECT_TRUE(std::filesystem::exists(path_));
  EXPECT_EQ(archive->run_count(), 0);
  Sql sql(path_);
  EXPECT_THAT(sql.Rows("PRAGMA user_version"), ElementsAre("1"));
  EXPECT_THAT(sql.Rows("PRAGMA journal_mode"), ElementsAre("wal"));
  EXPECT_THAT(sql.Rows("PRAGMA auto_vacuum"), ElementsAre("2"));  // INCREMENTAL
  EXPECT_THAT(sql.Rows("SELECT name FROM sqlite_schema WHERE type = 'table' ORDER BY name"),
              ElementsAre("alarm_events", "runs"));
  EXPECT_THAT(sql.Rows("SELECT name FROM sqlite_schema WHERE type = 'index' AND sql IS NOT NULL ORDER BY name"),
              ElementsAre("runs_by_bench", "runs_by_create_time", "runs_by_retention"));
}

TEST_F(RunArchiveTest, MigratesAnEmptyVersionZeroFile) {
  WriteFile(path_, "");  // what sqlite3 leaves after `sqlite3 archive.sqlite3 ""`: version 0
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  EXPECT_TRUE(archive->Store(FourRuns()[0]).ok());
  EXPECT_THAT(Sql(path_).Rows("PRAGMA user_version"), ElementsAre("1"));
}

TEST_F(RunArchiveTest, RefusesADatabaseNewerThanThisBuild) {
  Sql(path_).Exec("PRAGMA user_version = 999");
  absl::StatusOr<std::unique_ptr<RunArchive>> archive = RunArchive::Open(dir_, {});
  EXPECT_EQ(archive.status(),
            absl::FailedPreconditionError(path_ + ": schema version 999 is newer than this build's 1; "
                                                  "open it with a newer hotfired"));
  EXPECT_THAT(Sql(path_).Rows("PRAGMA user_version"), ElementsAre("999"));  // left as it was
}

TEST_F(RunArchiveTest, AFileOfGarbageIsDataLossNamingThePath) {
  WriteFile(path_, std::string(8192, '\x5a'));
  absl::StatusOr<std::unique_ptr<RunArchive>> archive = RunArchive::Open(dir_, {});
  EXPECT_EQ(archive.status(), absl::DataLossError(path_ + ": reading the schema: file is not a database"));
}

TEST_F(RunArchiveTest, ADamagedSchemaPageIsDataLossNamingThePath) {
  OpenWithFourRuns().reset();  // closing checkpoints everything into the main file
  ASSERT_FALSE(std::filesystem::exists(path_ + "-wal"));
  // Keep the 100-byte header (a valid SQLite file), overwrite the rest of page 1: the schema.
  std::fstream file(path_, std::ios::binary | std::ios::in | std::ios::out);
  file.seekp(100);
  std::string garbage(3996, '\xa5');
  file.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  file.close();
  absl::StatusOr<std::unique_ptr<RunArchive>> archive = RunArchive::Open(dir_, {});
  EXPECT_EQ(archive.status().code(), absl::StatusCode::kDataLoss) << archive.status();
  EXPECT_THAT(archive.status().message(), HasSubstr(path_ + ": reading the schema: "));
}

TEST_F(RunArchiveTest, OpenNamesAMissingDataDirAndBadOptions) {
  EXPECT_EQ(RunArchive::Open(dir_ + "/nope", {}).status(),
            absl::NotFoundError("archive: data dir " + dir_ + "/nope: does not exist"));
  WriteFile(dir_ + "/file", "x");
  EXPECT_EQ(RunArchive::Open(dir_ + "/file", {}).status(),
            absl::FailedPreconditionError("archive: data dir " + dir_ + "/file: is not a directory"));
  EXPECT_EQ(RunArchive::Open(dir_, Options(absl::ZeroDuration(), kDefaults.max_bytes)).status(),
            absl::InvalidArgumentError("archive: max_age must be > 0, got 0"));
  EXPECT_EQ(RunArchive::Open(dir_, Options(kDefaults.max_age, -1)).status(),
            absl::InvalidArgumentError("archive: max_bytes must be > 0, got -1"));
}

// --- Store and Get ------------------------------------------------------------------------------

TEST_F(RunArchiveTest, GetReturnsEachStoredRunAsStored) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns();
  ASSERT_NE(archive, nullptr);
  EXPECT_EQ(archive->run_count(), 4);
  for (const v1::RunExport& run : FourRuns()) {
    const v1::Session& session = run.summary().session();
    absl::StatusOr<v1::RunExport> got = archive->Get(session.tenant(), session.session_id());
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_TRUE(Equal(*got, run)) << session.tenant() << "/" << session.session_id();
    EXPECT_EQ(got->SerializeAsString(), run.SerializeAsString());
  }
}

TEST_F(RunArchiveTest, AnotherTenantsRunReadsExactlyLikeAMissingOne) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns();
  ASSERT_NE(archive, nullptr);
  EXPECT_EQ(archive->Get("zenith", "s-2").status(), absl::NotFoundError("session s-2 not found"));  // acme's
  EXPECT_EQ(archive->Get("zenith", "s-9").status(), absl::NotFoundError("session s-9 not found"));  // nobody's
  EXPECT_EQ(archive->Get("nobody", "s-1").status(), absl::NotFoundError("session s-1 not found"));
  // The shared session id resolves per tenant.
  EXPECT_EQ(archive->Get("acme", "s-1")->summary().session().record().bench(), "mascotte");
  EXPECT_EQ(archive->Get("zenith", "s-1")->summary().session().create_time().seconds(), kMarch1At10 + kHour / 2);
}

TEST_F(RunArchiveTest, StoringTheSameRunAgainChangesNothing) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  v1::RunExport first = FourRuns()[0];
  ASSERT_TRUE(archive->Store(first).ok());
  EXPECT_TRUE(archive->Store(first).ok());
  v1::RunExport changed = first;
  changed.mutable_summary()->set_close_reason("something else");
  changed.mutable_summary()->mutable_alarms()->Clear();
  EXPECT_TRUE(archive->Store(changed).ok());
  EXPECT_EQ(archive->run_count(), 1);
  EXPECT_TRUE(Equal(*archive->Get("acme", "s-1"), first));
  EXPECT_THAT(Sql(path_).Rows("SELECT count(*) FROM alarm_events"), ElementsAre("3"));
}

TEST_F(RunArchiveTest, StoreRefusesRunsThatAreNotClosedOrHaveNoKey) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  v1::RunExport open = FourRuns()[0];
  open.mutable_summary()->mutable_session()->set_state(v1::SESSION_STATE_OPEN);
  EXPECT_EQ(archive->Store(open),
            absl::InvalidArgumentError(
                "run.summary.session.state: OPEN, want CLOSED, EXPIRED or ABANDONED (session s-1)"));
  v1::RunExport no_tenant = FourRuns()[0];
  no_tenant.mutable_summary()->mutable_session()->clear_tenant();
  EXPECT_EQ(archive->Store(no_tenant), absl::InvalidArgumentError("run.summary.session.tenant: empty"));
  v1::RunExport no_id = FourRuns()[0];
  no_id.mutable_summary()->mutable_session()->clear_session_id();
  EXPECT_EQ(archive->Store(no_id), absl::InvalidArgumentError("run.summary.session.session_id: empty"));
  v1::RunExport no_create = FourRuns()[0];
  no_create.mutable_summary()->mutable_session()->clear_create_time();
  EXPECT_EQ(archive->Store(no_create),
            absl::InvalidArgumentError("run.summary.session.create_time: unset (session s-1)"));
  EXPECT_EQ(archive->run_count(), 0);
}

TEST_F(RunArchiveTest, AnEventIdTwiceStoresNothingOfTheRun) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  v1::RunExport run = FourRuns()[0];
  run.mutable_summary()->mutable_alarms(2)->set_id(2);
  EXPECT_EQ(archive->Store(run),
            absl::InvalidArgumentError("run.summary.alarms[2]: event id 2 appears twice (session s-1)"));
  EXPECT_EQ(archive->run_count(), 0);
  EXPECT_THAT(Sql(path_).Rows("SELECT count(*) FROM alarm_events"), ElementsAre("0"));
}

// --- The alarm record in plain SQL ------------------------------------------------------------

TEST_F(RunArchiveTest, AlarmEventsTableHoldsRaisedAndAcknowledgedEventsWithWhoAndNote) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns();
  ASSERT_NE(archive, nullptr);
  Sql sql(path_);
  EXPECT_THAT(sql.Rows("SELECT event_id, kind, detector_name, direction, flag, start_ns, end_ns, episode_event_id, "
                       "time_ns, acknowledged_by, note FROM alarm_events "
                       "WHERE tenant = 'acme' AND session_id = 's-1' ORDER BY event_id"),
              ElementsAre("1|RAISED|leak|S2|p_out_below_model|4000000|4000000|0|1709287204000000000||",
                          "2|ACKNOWLEDGED|leak|S2|p_out_below_model|4000000|4000000|1|1709287230000000000|j.doe|"
                          "valve cycled, expected",
                          "3|CLEARED|leak|S2|p_out_below_model|4000000|9000000|1|1709287209000000000||"));
  EXPECT_THAT(sql.Rows(kAcknowledgementsOfARun, {"acme", "s-1"}),
              ElementsAre("2|1|j.doe|1709287230000000000|valve cycled, expected"));
  // mascotte's runs of acme on March 1 from 10:00 to 13:00: s-1's episode was acknowledged,
  // s-3's was not; zenith's run is another tenant's, s-2 another bench's.
  EXPECT_THAT(sql.Rows(kUnacknowledgedRaisedOfABench, {"acme", "mascotte"},
                       {kMarch1At10 * kNsPerS, (kMarch1At10 + 3 * kHour) * kNsPerS}),
              ElementsAre("s-3|1|leak|p_out_below_model"));
  EXPECT_THAT(sql.Rows("SELECT session_id, state, bench, operator, create_time_ns, close_time_ns, samples_processed, "
                       "alarms_raised, build_version FROM runs WHERE tenant = 'acme' ORDER BY session_id"),
              ElementsAre("s-1|CLOSED|mascotte|m.curie|1709287200000000000|1709287800000000000|12000|1|0.1.0+gabc1234",
                          "s-2|EXPIRED|p5|m.curie|1709290800000000000|1709294400000000000|12000|0|0.1.0+gabc1234",
                          "s-3|ABANDONED|mascotte|m.curie|1709294400000000000|NULL|12000|0|0.1.0+gabc1234"));
}

// --- List -----------------------------------------------------------------------------------

TEST_F(RunArchiveTest, ListPagesOneAtATimeNewestFirst) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns();
  ASSERT_NE(archive, nullptr);
  absl::StatusOr<RunArchive::Page> page = archive->List("acme", {}, 1, "");
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_THAT(Ids(*page), ElementsAre("s-3"));
  EXPECT_EQ(page->sessions[0].state(), v1::SESSION_STATE_ABANDONED);
  ASSERT_THAT(page->next_page_token, Not(IsEmpty()));
  page = archive->List("acme", {}, 1, page->next_page_token);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_THAT(Ids(*page), ElementsAre("s-2"));
  ASSERT_THAT(page->next_page_token, Not(IsEmpty()));
  page = archive->List("acme", {}, 1, page->next_page_token);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_THAT(Ids(*page), ElementsAre("s-1"));
  EXPECT_EQ(page->sessions[0].tenant(), "acme");
  EXPECT_THAT(page->next_page_token, IsEmpty());

  EXPECT_THAT(Ids(*archive->List("zenith", {}, 0, "")), ElementsAre("s-1"));
  EXPECT_THAT(Ids(*archive->List("nobody", {}, 0, "")), IsEmpty());
}

TEST_F(RunArchiveTest, ListBreaksTiesOnCreateTimeBySessionIdDescending) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  for (const char* id : {"b", "a", "c"}) {
    ASSERT_TRUE(archive->Store(ClosedRun("acme", id, "p5", v1::SESSION_STATE_CLOSED, kMarch1At10, kMarch1At10 + 1)).ok());
  }
  absl::StatusOr<RunArchive::Page> page = archive->List("acme", {}, 2, "");
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_THAT(Ids(*page), ElementsAre("c", "b"));
  page = archive->List("acme", {}, 2, page->next_page_token);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_THAT(Ids(*page), ElementsAre("a"));
  EXPECT_THAT(page->next_page_token, IsEmpty());
}

TEST_F(RunArchiveTest, ListFiltersByCreateTimeRangeBenchAndState) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns();
  ASSERT_NE(archive, nullptr);
  auto ids = [&](const RunArchive::ListFilter& filter) { return Ids(*archive->List("acme", filter, 0, "")); };
  // [10:30, 12:00): from is inclusive, to exclusive.
  EXPECT_THAT(ids(Filter(absl::FromUnixSeconds(kMarch1At10 + kHour / 2), absl::FromUnixSeconds(kMarch1At10 + 2 * kHour))),
              ElementsAre("s-2"));
  EXPECT_THAT(ids(Filter(absl::FromUnixSeconds(kMarch1At10 + kHour), absl::InfiniteFuture())), ElementsAre("s-3", "s-2"));
  EXPECT_THAT(ids(Filter(absl::InfinitePast(), absl::FromUnixSeconds(kMarch1At10 + kHour))), ElementsAre("s-1"));
  EXPECT_THAT(ids(Filter(kAnyTime[0], kAnyTime[1], "mascotte")), ElementsAre("s-3", "s-1"));
  EXPECT_THAT(ids(Filter(kAnyTime[0], kAnyTime[1], "p8")), IsEmpty());
  EXPECT_THAT(ids(Filter(kAnyTime[0], kAnyTime[1], "", v1::SESSION_STATE_EXPIRED)), ElementsAre("s-2"));
  EXPECT_THAT(ids(Filter(kAnyTime[0], kAnyTime[1], "mascotte", v1::SESSION_STATE_CLOSED)), ElementsAre("s-1"));
  EXPECT_THAT(ids(Filter(kAnyTime[0], kAnyTime[1], "", v1::SESSION_STATE_OPEN)), IsEmpty());
}

TEST_F(RunArchiveTest, ListClampsPageSizeAndRefusesBadTokens) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  for (int i = 0; i < 501; ++i) {
    ASSERT_TRUE(archive->Store(ClosedRun("acme", absl::StrCat("s-", 1000 + i), "p5", v1::SESSION_STATE_CLOSED,
                                   kMarch1At10 + i, kMarch1At10 + i + 1)).ok());
  }
  EXPECT_EQ(archive->List("acme", {}, 0, "")->sessions.size(), 50u);
  absl::StatusOr<RunArchive::Page> clamped = archive->List("acme", {}, 100000, "");
  ASSERT_TRUE(clamped.ok());
  EXPECT_EQ(clamped->sessions.size(), 500u);
  EXPECT_EQ(clamped->sessions.front().session_id(), "s-1500");
  EXPECT_THAT(Ids(*archive->List("acme", {}, 100000, clamped->next_page_token)), ElementsAre("s-1000"));
  EXPECT_EQ(archive->List("acme", {}, -1, "").status(), absl::InvalidArgumentError("page_size: must be >= 0, got -1"));
  for (const std::string& token : {std::string("garbage!"), std::string("YWJj"), clamped->next_page_token + "x"}) {
    EXPECT_EQ(archive->List("acme", {}, 1, token).status(), absl::InvalidArgumentError("page_token: not a token from List"))
        << token;
  }
}

// --- Retention --------------------------------------------------------------------------------

TEST_F(RunArchiveTest, RetentionByAgeDeletesRunsClosedBeforeTheCutoffWithTheirEvents) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns(Options(absl::Hours(24 * 30), kDefaults.max_bytes));
  ASSERT_NE(archive, nullptr);
  // Cut-off: March 1 11:00. acme s-1 (closed 10:10) and zenith s-1 (closed 10:40) go; s-2 (closed
  // 12:00) and s-3 (no close time, created 12:00) stay.
  absl::Time now = absl::FromUnixSeconds(kMarch1At10 + 30 * kDay + kHour);
  EXPECT_EQ(*archive->EnforceRetention(now), 2);
  EXPECT_EQ(archive->run_count(), 2);
  EXPECT_EQ(archive->Get("acme", "s-1").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(archive->Get("zenith", "s-1").status().code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(archive->Get("acme", "s-2").ok());
  EXPECT_TRUE(archive->Get("acme", "s-3").ok());
  EXPECT_THAT(Sql(path_).Rows("SELECT session_id, event_id FROM alarm_events ORDER BY tenant, session_id, event_id"),
              ElementsAre("s-3|1"));
  EXPECT_EQ(*archive->EnforceRetention(now), 0);  // nothing more is due
}

TEST_F(RunArchiveTest, RetentionBySizeDeletesTheOldestRunsFirst) {
  constexpr int64_t kPayload = 200'000;  // bytes of description per run
  {
    std::unique_ptr<RunArchive> archive = OpenOrDie();
    ASSERT_NE(archive, nullptr);
    for (int i = 0; i < 3; ++i) {  // a (oldest), b, c
      v1::RunExport run = ClosedRun("acme", std::string(1, static_cast<char>('a' + i)), "p5", v1::SESSION_STATE_CLOSED,
                              kMarch1At10 + i * kHour, kMarch1At10 + i * kHour + 600);
      run.mutable_summary()->mutable_session()->mutable_record()->set_description(std::string(kPayload, 'x'));
      ASSERT_TRUE(archive->Store(run).ok());
    }
  }
  // Each run holds its description twice (the session and the export): about 400 kB; three are
  // about 1.2 MB. Under 1 MB, two (about 800 kB and a few pages of schema) fit.
  constexpr int64_t kMaxBytes = 1'000'000;
  std::unique_ptr<RunArchive> archive = OpenOrDie(Options(kDefaults.max_age, kMaxBytes));
  ASSERT_NE(archive, nullptr);
  absl::Time now = absl::FromUnixSeconds(kMarch1At10 + kDay);
  EXPECT_EQ(*archive->EnforceRetention(now), 1);
  EXPECT_THAT(Ids(*archive->List("acme", {}, 0, "")), ElementsAre("c", "b"));
  Sql sql(path_);
  std::vector<std::string> pages = sql.Rows("SELECT (SELECT page_count FROM pragma_page_count()) - "
                                            "(SELECT freelist_count FROM pragma_freelist_count())");
  std::vector<std::string> page_size = sql.Rows("PRAGMA page_size");
  ASSERT_EQ(pages.size(), 1u);
  EXPECT_LE(std::stoll(pages[0]) * std::stoll(page_size[0]), kMaxBytes);
  EXPECT_THAT(sql.Rows("PRAGMA freelist_count"), ElementsAre("0"));  // given back to the file system

  archive.reset();
  archive = OpenOrDie(Options(kDefaults.max_age, 1));  // less than the schema: every run goes
  ASSERT_NE(archive, nullptr);
  EXPECT_EQ(*archive->EnforceRetention(now), 2);
  EXPECT_EQ(archive->run_count(), 0);
}

// --- Durability and threads -------------------------------------------------------------------

TEST_F(RunArchiveTest, ReopeningFindsTheRunsStoredBefore) {
  OpenWithFourRuns().reset();
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  EXPECT_EQ(archive->run_count(), 4);
  EXPECT_TRUE(Equal(*archive->Get("acme", "s-1"), FourRuns()[0]));
  EXPECT_THAT(Ids(*archive->List("acme", {}, 0, "")), ElementsAre("s-3", "s-2", "s-1"));
}

// What `sqlite3 archive.sqlite3 ".backup copy.sqlite3"` does (the online backup API), while the
// archive is open and holds runs only in its WAL: the copy is a whole database on its own.
TEST_F(RunArchiveTest, AnOnlineBackupWhileOpenIsACompleteArchive) {
  std::unique_ptr<RunArchive> archive = OpenWithFourRuns();
  ASSERT_NE(archive, nullptr);
  ASSERT_GT(std::filesystem::file_size(path_ + "-wal"), 0u);  // the runs are in the WAL, not yet checkpointed
  std::string copy_dir = dir_ + "/copy";
  ASSERT_TRUE(std::filesystem::create_directory(copy_dir));
  {
    sqlite3* source = nullptr;
    sqlite3* target = nullptr;
    ASSERT_EQ(sqlite3_open_v2(path_.c_str(), &source, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    ASSERT_EQ(sqlite3_open_v2((copy_dir + "/archive.sqlite3").c_str(), &target,
                              SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr),
              SQLITE_OK);
    sqlite3_backup* backup = sqlite3_backup_init(target, "main", source, "main");
    ASSERT_NE(backup, nullptr);
    EXPECT_EQ(sqlite3_backup_step(backup, -1), SQLITE_DONE);
    EXPECT_EQ(sqlite3_backup_finish(backup), SQLITE_OK);
    sqlite3_close_v2(target);
    sqlite3_close_v2(source);
  }
  EXPECT_TRUE(archive->Store(ClosedRun("acme", "s-4", "p5", v1::SESSION_STATE_CLOSED, kMarch1At10 + 3 * kHour,
                                       kMarch1At10 + 4 * kHour)).ok());  // still writable
  absl::StatusOr<std::unique_ptr<RunArchive>> copy = RunArchive::Open(copy_dir, {});
  ASSERT_TRUE(copy.ok()) << copy.status();
  EXPECT_EQ((*copy)->run_count(), 4);
  EXPECT_TRUE(Equal(*(*copy)->Get("acme", "s-1"), FourRuns()[0]));
  EXPECT_EQ(archive->run_count(), 5);
}

TEST_F(RunArchiveTest, StoresAndListsFromSeveralThreadsAtOnce) {
  std::unique_ptr<RunArchive> archive = OpenOrDie();
  ASSERT_NE(archive, nullptr);
  constexpr int kThreads = 4;
  constexpr int kRunsEach = 25;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kRunsEach; ++i) {
        EXPECT_TRUE(archive->Store(ClosedRun("acme", absl::StrCat("t", t, "-", i), "p5", v1::SESSION_STATE_CLOSED,
                                       kMarch1At10 + t * kRunsEach + i, kMarch1At10 + kHour)).ok());
        EXPECT_TRUE(archive->List("acme", {}, 10, "").ok());
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(archive->run_count(), kThreads * kRunsEach);
}

}  // namespace
}  // namespace hotfire::archive
