// FileSessionStore and RecoverSessions against a real directory: what a new session writes,
// what a crash leaves (a torn tail, a corrupt file) and what the next start makes of it.
#include "hotfire/server/file_session_store.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/journal/record_codec.h"
#include "hotfire/server/proto_time.h"
#include "hotfire/server/session_recovery.h"
#include "hotfire/server/session_registry.h"
#include "support/command_result.h"
#include "support/passthrough_run.h"

namespace hotfire::server {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const absl::Time kT0 = absl::FromUnixSeconds(1'700'000'000);
constexpr char kId[] = "s-0000abcd-0123456789abcdef";

// One channel r, one passthrough detector with a fixed delta of 1: the CUSUM of Eq. 7 on r.
v1::CreateSessionRequest Request(const std::string& run_id) { return hotfire::testing::PassthroughRunRequest(run_id); }

v1::SessionLogRecord CreateRecord(const std::string& id) {
  v1::SessionLogRecord record;
  *record.mutable_time() = TimestampFromTime(kT0);
  record.mutable_create()->set_session_id(id);
  record.mutable_create()->set_tenant("acme");
  *record.mutable_create()->mutable_request() = Request("run-1");
  return record;
}

// Samples [first, first + n) of r = 0 then 5 from sample 100 on (a step that alarms).
v1::SampleBatch Batch(int64_t first, int64_t n) {
  v1::SampleBatch batch;
  batch.set_first_sequence(first);
  v1::Column* column = batch.add_columns();
  column->set_channel("r");
  for (int64_t i = first; i < first + n; ++i) {
    batch.add_t_ns(1'000'000 * (i + 1));
    column->add_values(i >= 100 ? 5.0 : 0.0);
  }
  return batch;
}

class FileSessionStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           absl::StrCat("hotfire_store_", ::getpid(), "_",
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<FileSessionStore> MustOpen() {
    absl::StatusOr<std::unique_ptr<FileSessionStore>> store =
        FileSessionStore::Create(dir_.string(), journal::FsyncPolicy{});
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? *std::move(store) : nullptr;
  }
  fs::path LogOf(const std::string& id) const { return dir_ / "sessions" / (id + ".log"); }

  fs::path dir_;
};

TEST_F(FileSessionStoreTest, RecordsComeBackInOrderAndAppendingGoesOnAfterThem) {
  {
    std::unique_ptr<FileSessionStore> store = MustOpen();
    ASSERT_NE(store, nullptr);
    absl::StatusOr<std::unique_ptr<SessionJournal>> journal = store->Open(kId, CreateRecord(kId));
    ASSERT_TRUE(journal.ok()) << journal.status();
    v1::SessionLogRecord record;
    *record.mutable_batch() = Batch(0, 10);
    ASSERT_TRUE((*journal)->Append(record).ok());
    EXPECT_EQ(store->stats().records_appended, 2);
  }
  std::unique_ptr<FileSessionStore> store = MustOpen();
  ASSERT_EQ(store->LogPaths().size(), 1u);
  absl::StatusOr<FileSessionStore::RecoveredLog> read = store->Read(store->LogPaths()[0]);
  ASSERT_TRUE(read.ok()) << read.status();
  FileSessionStore::RecoveredLog& log = *read;
  EXPECT_EQ(log.session_id, kId);
  ASSERT_EQ(log.records.size(), 2u);
  EXPECT_EQ(log.records[0].create().request().run_id(), "run-1");
  EXPECT_EQ(log.records[1].batch().t_ns_size(), 10);
  EXPECT_TRUE(log.tail_problem.empty());
  EXPECT_EQ(log.cut_bytes, 0);
  v1::SessionLogRecord more;
  *more.mutable_batch() = Batch(10, 5);
  ASSERT_TRUE(log.journal->Append(more).ok());
  log.journal.reset();
  store.reset();
  store = MustOpen();
  read = store->Read(LogOf(kId).string());
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->records.size(), 3u);
}

// --fsync batch is a group commit: an append returns once written, and the store's syncer
// reports, from its own thread, how many records of each log are on disk (2 and 12 sessions).
class GroupCommitTest : public FileSessionStoreTest, public ::testing::WithParamInterface<int> {};

TEST_P(GroupCommitTest, TheSyncerReportsEveryAppendedRecordOfEveryLogDurable) {
  const int sessions = GetParam();
  std::unique_ptr<FileSessionStore> store = MustOpen();  // batch, the default policy
  std::vector<std::string> ids;
  std::vector<std::unique_ptr<SessionJournal>> journals;
  for (int j = 0; j < sessions; ++j) {
    ids.push_back(absl::StrFormat("s-0000abcd-%016x", j + 1));
    absl::StatusOr<std::unique_ptr<SessionJournal>> journal = store->Open(ids.back(), CreateRecord(ids.back()));
    ASSERT_TRUE(journal.ok()) << journal.status();
    ASSERT_TRUE((*journal)->group_commit());
    EXPECT_EQ((*journal)->appended(), 1u);
    journals.push_back(*std::move(journal));
  }
  absl::Mutex mu;
  std::vector<uint64_t> durable(sessions, 0);
  for (int j = 0; j < sessions; ++j) {
    journals[j]->SetSyncedCallback([&, j](uint64_t through, const absl::Status& status) {
      EXPECT_TRUE(status.ok()) << status;
      absl::MutexLock lock(&mu);
      durable[j] = std::max(durable[j], through);
    });
  }
  int64_t framed_bytes = 0;  // what the rounds must have written into the commit log
  for (int64_t first = 0; first < 200; first += 10) {
    for (auto& journal : journals) {
      v1::SessionLogRecord record;
      *record.mutable_batch() = Batch(first, 10);
      framed_bytes += journal::kFrameHeaderBytes + static_cast<int64_t>(record.ByteSizeLong());
      ASSERT_TRUE(journal->Append(record).ok());
      journal->RequestSync();
    }
  }
  {
    absl::MutexLock lock(&mu);
    const auto all = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
      return std::all_of(durable.begin(), durable.end(), [](uint64_t d) { return d == 21; });
    };
    EXPECT_TRUE(mu.AwaitWithTimeout(absl::Condition(&all), absl::Seconds(30)))
        << "durable through " << absl::StrJoin(durable, ", ") << " of 21 records";
  }
  const FileSessionStore::Stats stats = store->stats();
  EXPECT_GT(stats.group_syncs, 0);
  // Every appended frame went through the commit log once (the create is synced by Open itself),
  // and the rounds were timed.
  EXPECT_EQ(stats.commit_bytes, framed_bytes);
  EXPECT_GE(stats.commits, 1);
  EXPECT_LE(stats.commits, 20 * sessions);
  EXPECT_GT(stats.commit_seconds, 0);
  EXPECT_EQ(*journals[0]->SyncNow(), 21u);
  journals.clear();
  store.reset();
  store = MustOpen();
  for (const std::string& id : ids) {
    absl::StatusOr<FileSessionStore::RecoveredLog> read = store->Read(LogOf(id).string());
    ASSERT_TRUE(read.ok()) << read.status();
    EXPECT_EQ(read->records.size(), 21u);
  }
}

INSTANTIATE_TEST_SUITE_P(Sessions, GroupCommitTest, ::testing::Values(2, 12));

// What a power loss after the syncer's report leaves: the commit log, synced, and session logs
// whose appends since their create (never synced themselves) are gone from the page cache. The
// next start writes them back from the commit log: every record reported durable is there.
TEST_F(FileSessionStoreTest, RecordsReportedDurableSurviveLosingTheSessionLogsUnsyncedBytes) {
  constexpr int kSessions = 3;
  std::unique_ptr<FileSessionStore> store = MustOpen();
  std::vector<std::string> ids;
  std::vector<std::unique_ptr<SessionJournal>> journals;
  std::vector<uintmax_t> created_bytes;
  absl::Mutex mu;
  std::vector<uint64_t> durable(kSessions, 0);
  for (int j = 0; j < kSessions; ++j) {
    ids.push_back(absl::StrFormat("s-0000abcd-%016x", j + 1));
    absl::StatusOr<std::unique_ptr<SessionJournal>> journal = store->Open(ids.back(), CreateRecord(ids.back()));
    ASSERT_TRUE(journal.ok()) << journal.status();
    created_bytes.push_back(fs::file_size(LogOf(ids.back())));  // synced by Open
    (*journal)->SetSyncedCallback([&, j](uint64_t through, const absl::Status& status) {
      EXPECT_TRUE(status.ok()) << status;
      absl::MutexLock lock(&mu);
      durable[j] = std::max(durable[j], through);
    });
    journals.push_back(*std::move(journal));
  }
  for (int64_t first = 0; first < 300; first += 30) {
    for (auto& journal : journals) {
      v1::SessionLogRecord record;
      *record.mutable_batch() = Batch(first, 30);
      ASSERT_TRUE(journal->Append(record).ok());
      journal->RequestSync();
    }
  }
  {
    absl::MutexLock lock(&mu);
    const auto all = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) {
      return std::all_of(durable.begin(), durable.end(), [](uint64_t d) { return d == 11; });
    };
    ASSERT_TRUE(mu.AwaitWithTimeout(absl::Condition(&all), absl::Seconds(30)));
  }
  const FileSessionStore::Stats stats = store->stats();
  EXPECT_GT(stats.commits, 0);
  EXPECT_LE(stats.commits, 10 * kSessions) << "rounds cover several logs, never one commit per append";
  // The device as the power loss leaves it, copied aside while this life still runs.
  const fs::path after = dir_ / "after_power_loss";
  fs::create_directories(after / "sessions");
  fs::copy(dir_ / "commit", after / "commit", fs::copy_options::recursive);
  for (int j = 0; j < kSessions; ++j) {
    const fs::path log = after / "sessions" / LogOf(ids[j]).filename();
    fs::copy_file(LogOf(ids[j]), log);
    fs::resize_file(log, created_bytes[j]);
  }
  journals.clear();
  store.reset();
  absl::StatusOr<std::unique_ptr<FileSessionStore>> next =
      FileSessionStore::Create(after.string(), journal::FsyncPolicy{});
  ASSERT_TRUE(next.ok()) << next.status();
  EXPECT_EQ((*next)->redo().skipped, 0);
  EXPECT_GE((*next)->redo().entries, kSessions);
  EXPECT_GE((*next)->redo().segments, 1);
  // The redone segments are gone; this life's first segment is empty (its header only).
  std::vector<fs::path> segments;
  for (const auto& entry : fs::directory_iterator(after / "commit")) segments.push_back(entry.path());
  ASSERT_EQ(segments.size(), 1u);
  EXPECT_EQ(fs::file_size(segments[0]), 8u);
  for (int j = 0; j < kSessions; ++j) {
    absl::StatusOr<FileSessionStore::RecoveredLog> read = (*next)->Read((after / "sessions" / LogOf(ids[j]).filename()).string());
    ASSERT_TRUE(read.ok()) << read.status();
    EXPECT_EQ(read->tail_problem, "");
    ASSERT_EQ(read->records.size(), 11u);
    for (int k = 1; k < 11; ++k) EXPECT_EQ(read->records[k].batch().first_sequence(), 30 * (k - 1));
  }
}

TEST_F(FileSessionStoreTest, ATornTailIsCutAtTheLastGoodRecordAndCounted) {
  {
    std::unique_ptr<FileSessionStore> store = MustOpen();
    absl::StatusOr<std::unique_ptr<SessionJournal>> journal = store->Open(kId, CreateRecord(kId));
    ASSERT_TRUE(journal.ok()) << journal.status();
  }
  const uintmax_t good = fs::file_size(LogOf(kId));
  {
    std::ofstream out(LogOf(kId), std::ios::binary | std::ios::app);
    out << std::string("\x30\x00\x00\x00\x01\x02", 6);  // a frame header promising 48 bytes, then nothing
  }
  std::unique_ptr<FileSessionStore> store = MustOpen();
  absl::StatusOr<FileSessionStore::RecoveredLog> read = store->Read(LogOf(kId).string());
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->records.size(), 1u);
  EXPECT_EQ(read->cut_bytes, 6);
  EXPECT_THAT(read->tail_problem, HasSubstr("record 1 at byte"));
  EXPECT_EQ(store->stats().tails_cut, 1);
  EXPECT_EQ(fs::file_size(LogOf(kId)), good);  // cut on disk, ready to append
}

TEST_F(FileSessionStoreTest, AnUnreadableLogIsMovedAsideAndReportedNeverDeleted) {
  fs::create_directories(dir_ / "sessions");
  std::ofstream(LogOf(kId), std::ios::binary) << "not a session log";
  std::unique_ptr<FileSessionStore> store = MustOpen();
  RegistryOptions options;
  options.store = store.get();
  SessionRegistry registry(options, {});
  const RecoveryReport report = RecoverSessions(*store, registry, {}, kT0);
  EXPECT_TRUE(report.sessions.empty());
  ASSERT_EQ(report.unreadable.size(), 1u);
  EXPECT_THAT(report.unreadable[0], HasSubstr(LogOf(kId).string()));
  EXPECT_THAT(report.unreadable[0], HasSubstr("not a Hotfire session log"));
  EXPECT_FALSE(fs::exists(LogOf(kId)));
  EXPECT_TRUE(fs::exists(LogOf(kId).string() + ".unreadable"));
}

TEST_F(FileSessionStoreTest, ASecondStoreOnTheSameDirectoryIsRefused) {
  std::unique_ptr<FileSessionStore> store = MustOpen();
  absl::StatusOr<std::unique_ptr<FileSessionStore>> second = FileSessionStore::Create(dir_.string(), {});
  ASSERT_FALSE(second.ok());
  EXPECT_THAT(second.status().message(), HasSubstr("locked by another hotfired"));
}

TEST_F(FileSessionStoreTest, TheRegistryStoresNewSessionsAndAfterACrashRecoversThemUnderTheirIds) {
  std::string id;
  int64_t next_sequence = 0;
  std::string events_before;
  {
    std::unique_ptr<FileSessionStore> store = MustOpen();
    RegistryOptions options;
    options.store = store.get();
    SessionRegistry registry(options, {});
    absl::StatusOr<SessionRegistry::CreateResult> created = registry.Create("acme", {}, Request("run-1"), kT0);
    ASSERT_TRUE(created.ok()) << created.status();
    std::shared_ptr<Session> session = created->session;
    id = session->session_id();
    ASSERT_TRUE(fs::exists(LogOf(id)));
    class Sink : public StreamSink {
      void Send(v1::StreamResponse) override {}
      void End(absl::Status) override {}
    } sink;
    v1::Attach attach;
    attach.set_session_id(id);
    absl::StatusOr<uint64_t> attachment = session->Attach(attach, &sink, Caller{}, kT0);
    ASSERT_TRUE(attachment.ok()) << attachment.status();
    for (int64_t first = 0; first < 300; first += 60) {
      ASSERT_TRUE(session->ProcessBatch(*attachment, Batch(first, 60), kT0 + absl::Seconds(first)).ok());
    }
    next_sequence = session->Snapshot().next_sequence();
    ASSERT_GT(session->Summary().alarms_size(), 0);
    session->Detach(*attachment);
    v1::RunSummary summary = session->Summary();
    summary.mutable_session()->mutable_counts()->clear_attaches();  // of that life only
    events_before = summary.SerializeAsString();
    // The process dies here: no close, the registry and the store simply go.
  }
  std::unique_ptr<FileSessionStore> store = MustOpen();
  RegistryOptions options;
  options.store = store.get();
  SessionRegistry registry(options, {});
  const RecoveryReport report = RecoverSessions(*store, registry, {}, kT0 + absl::Hours(1));
  ASSERT_EQ(report.sessions.size(), 1u);
  EXPECT_TRUE(report.sessions[0].status.ok()) << report.sessions[0].status;
  EXPECT_EQ(report.sessions[0].samples_processed, 300);
  absl::StatusOr<std::shared_ptr<Session>> found = registry.Find("acme", id);
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ((*found)->Snapshot().next_sequence(), next_sequence);
  EXPECT_EQ((*found)->Summary().SerializeAsString(), events_before);
  // The same run_id is the same session (idempotent create), not a second one.
  absl::StatusOr<SessionRegistry::CreateResult> again = registry.Create("acme", {}, Request("run-1"), kT0);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(again->created);
  EXPECT_EQ(again->session->session_id(), id);
  // Closed and past its retention, it is forgotten, and so is its log.
  ASSERT_TRUE(registry.Close("acme", id, "done", kT0 + absl::Hours(1)).ok());
  registry.Sweep(kT0 + absl::Hours(1) + options.closed_retention + absl::Seconds(1));
  EXPECT_FALSE(fs::exists(LogOf(id)));
}

TEST_F(FileSessionStoreTest, ManySessionsRecoveredInParallelKeepTheirCreationOrder) {
  std::vector<std::string> ids;
  {
    std::unique_ptr<FileSessionStore> store = MustOpen();
    RegistryOptions options;
    options.store = store.get();
    SessionRegistry registry(options, {});
    for (int i = 0; i < 7; ++i) {  // created a second apart, so the order is by time
      absl::StatusOr<SessionRegistry::CreateResult> created =
          registry.Create("acme", {}, Request(absl::StrCat("run-", i)), kT0 + absl::Seconds(i));
      ASSERT_TRUE(created.ok()) << created.status();
      ids.push_back(created->session->session_id());
    }
  }
  std::unique_ptr<FileSessionStore> store = MustOpen();
  RegistryOptions options;
  options.store = store.get();
  SessionRegistry registry(options, {});
  const RecoveryReport report = RecoverSessions(*store, registry, {}, kT0, /*threads=*/3);
  EXPECT_EQ(report.threads, 3);
  ASSERT_EQ(report.sessions.size(), 7u);
  v1::ListSessionsRequest request;
  absl::StatusOr<v1::ListSessionsResponse> list = registry.List("acme", request);
  ASSERT_TRUE(list.ok()) << list.status();
  ASSERT_EQ(list->sessions_size(), 7);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(list->sessions(i).session_id(), ids[6 - i]) << i;  // newest first
}

// A log damaged at a random place, as a crash mid-write or a bad sector would leave it: cut
// short at a random byte, or with one byte flipped. Recovery must keep exactly the records
// before the damage (never more: nothing invented; never fewer: nothing good dropped), never
// crash, and the run, resumed by re-sending what was cut, must end with the same alarm episodes
// as a run that was never damaged. A damaged create record leaves no session, and the file is
// kept.
TEST_F(FileSessionStoreTest, ALogCutOrFlippedAtRandomKeepsExactlyTheRecordsBeforeTheDamage) {
  class Sink : public StreamSink {
    void Send(v1::StreamResponse) override {}
    void End(absl::Status) override {}
  } sink;
  constexpr int64_t kBatch = 30, kSamples = 300;
  const auto stream = [&](Session& session, int64_t from, const absl::Time at) {
    v1::Attach attach;
    attach.set_session_id(session.session_id());
    absl::StatusOr<uint64_t> attachment = session.Attach(attach, &sink, Caller{}, at);
    EXPECT_TRUE(attachment.ok()) << attachment.status();
    for (int64_t first = from; first < kSamples; first += kBatch) {
      EXPECT_TRUE(session.ProcessBatch(*attachment, Batch(first, kBatch), at + absl::Seconds(first)).ok());
    }
    session.Detach(*attachment);
  };
  const auto episodes = [](const v1::RunSummary& summary) {
    std::vector<std::string> out;
    for (const v1::AlarmEvent& e : summary.alarms()) {
      out.push_back(absl::StrCat(e.id(), " ", v1::AlarmEvent::Kind_Name(e.kind()), " ", e.detector(), " ",
                                 e.direction(), " ", e.start_ns(), " ", e.end_ns()));
    }
    return out;
  };

  // The undamaged run, and its log with the end of every record noted.
  std::string id, pristine;
  std::vector<uintmax_t> record_ends;  // [0]: the create record; [k]: batch k
  std::vector<std::string> reference;
  {
    std::unique_ptr<FileSessionStore> store = MustOpen();
    RegistryOptions options;
    options.store = store.get();
    SessionRegistry registry(options, {});
    absl::StatusOr<SessionRegistry::CreateResult> created = registry.Create("acme", {}, Request("run-1"), kT0);
    ASSERT_TRUE(created.ok()) << created.status();
    Session& session = *created->session;
    id = session.session_id();
    record_ends.push_back(fs::file_size(LogOf(id)));
    v1::Attach attach;
    attach.set_session_id(id);
    absl::StatusOr<uint64_t> attachment = session.Attach(attach, &sink, Caller{}, kT0);
    ASSERT_TRUE(attachment.ok());
    for (int64_t first = 0; first < kSamples; first += kBatch) {
      ASSERT_TRUE(session.ProcessBatch(*attachment, Batch(first, kBatch), kT0 + absl::Seconds(first)).ok());
      record_ends.push_back(fs::file_size(LogOf(id)));
    }
    session.Detach(*attachment);
    pristine = hotfire::testing::ReadFile(LogOf(id));
    reference = episodes(session.Close(v1::SESSION_STATE_CLOSED, "done", kT0 + absl::Hours(1)));
  }
  ASSERT_EQ(pristine.size(), record_ends.back());
  ASSERT_FALSE(reference.empty()) << "the step at sample 100 alarms";

  std::mt19937_64 random(13);
  for (int trial = 0; trial < 60; ++trial) {
    const bool flip = trial % 2 == 1;
    const uintmax_t at = std::uniform_int_distribution<uintmax_t>(0, pristine.size() - 1)(random);
    SCOPED_TRACE(absl::StrCat(flip ? "byte flipped at " : "cut at ", at));
    std::string damaged = pristine;
    if (flip) {
      damaged[at] = static_cast<char>(damaged[at] ^ (1 + random() % 255));
    } else {
      damaged.resize(at);
    }
    // The records wholly before the damage are the ones that must come back.
    size_t intact = 0;
    while (intact < record_ends.size() && record_ends[intact] <= at) ++intact;
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "sessions");
    {
      std::ofstream out(LogOf(id), std::ios::binary);
      out << damaged;
    }
    std::unique_ptr<FileSessionStore> store = MustOpen();
    RegistryOptions options;
    options.store = store.get();
    SessionRegistry registry(options, {});
    const RecoveryReport report = RecoverSessions(*store, registry, {}, kT0 + absl::Hours(1));
    absl::StatusOr<std::shared_ptr<Session>> found = registry.Find("acme", id);
    if (intact == 0) {  // the create record itself is damaged: no session, the file kept
      EXPECT_FALSE(found.ok());
      EXPECT_TRUE(fs::exists(LogOf(id)) || fs::exists(fs::path(LogOf(id).string() + ".unreadable")));
      continue;
    }
    ASSERT_TRUE(found.ok()) << found.status();
    const int64_t kept = static_cast<int64_t>(intact - 1) * kBatch;
    ASSERT_EQ((*found)->Snapshot().next_sequence(), kept) << "records after the damage came back, or good ones went";
    ASSERT_EQ(report.sessions.size(), 1u);
    EXPECT_EQ(report.sessions[0].cut_bytes, static_cast<int64_t>(damaged.size() - record_ends[intact - 1]));
    // The client re-sends what was cut, then closes: the run ends as the undamaged one did.
    stream(**found, kept, kT0 + absl::Hours(1));
    EXPECT_EQ(episodes((*found)->Close(v1::SESSION_STATE_CLOSED, "done", kT0 + absl::Hours(2))), reference);
  }
}

}  // namespace
}  // namespace hotfire::server
