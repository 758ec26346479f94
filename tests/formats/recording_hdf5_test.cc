#include "hotfire/formats/recording_hdf5.h"

#include <hdf5.h>
#include <stdlib.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// An HDF5 file the test writes with the C API, closed (and so complete on disk) by Close() or
// when it goes out of scope.
class H5Writer {
 public:
  // `track_order`: the root group keeps creation order, as h5py's track_order=True does.
  H5Writer(const std::string& path, bool track_order = false) {
    hid_t create = H5Pcreate(H5P_FILE_CREATE);
    if (track_order) H5Pset_link_creation_order(create, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
    file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, create, H5P_DEFAULT);
    H5Pclose(create);
    EXPECT_GE(file_, 0) << path;
  }
  ~H5Writer() { Close(); }
  void Close() {
    if (file_ >= 0) H5Fclose(file_);
    file_ = -1;
  }
  hid_t file() const { return file_; }

  void Group(const std::string& path, bool track_order = false) {
    hid_t create = H5Pcreate(H5P_GROUP_CREATE);
    if (track_order) H5Pset_link_creation_order(create, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
    hid_t group = H5Gcreate2(file_, path.c_str(), H5P_DEFAULT, create, H5P_DEFAULT);
    H5Pclose(create);
    EXPECT_GE(group, 0) << path;
    H5Gclose(group);
  }

  // A dataset of `dims` stored as `file_type`, written from `data` of `memory_type`.
  template <typename T>
  void Dataset(const std::string& path, hid_t file_type, hid_t memory_type, const std::vector<T>& data,
               std::vector<hsize_t> dims = {}) {
    if (dims.empty()) dims = {static_cast<hsize_t>(data.size())};
    hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
    hid_t dataset = H5Dcreate2(file_, path.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(dataset, 0) << path;
    if (!data.empty()) {
      ASSERT_GE(H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), 0);
    }
    H5Dclose(dataset);
    H5Sclose(space);
  }
  void Int64s(const std::string& path, const std::vector<int64_t>& data) {
    Dataset(path, H5T_STD_I64LE, H5T_NATIVE_INT64, data);
  }
  void Doubles(const std::string& path, const std::vector<double>& data) {
    Dataset(path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, data);
  }

 private:
  hid_t file_ = -1;
};

// One row of the tables the tests write: a time and three channels of different types.
struct Row {
  int64_t time_ns;
  double p_in;
  int32_t valve;
  float t_out;
};

// `rows` as a 1-D compound dataset (what h5py writes for a numpy structured array), stored
// with big-endian and narrower field types so that HDF5 converts every field.
void WriteTable(H5Writer& writer, const std::string& path, const std::vector<Row>& rows) {
  hid_t memory = H5Tcreate(H5T_COMPOUND, sizeof(Row));
  H5Tinsert(memory, "time_ns", HOFFSET(Row, time_ns), H5T_NATIVE_INT64);
  H5Tinsert(memory, "p_in", HOFFSET(Row, p_in), H5T_NATIVE_DOUBLE);
  H5Tinsert(memory, "valve", HOFFSET(Row, valve), H5T_NATIVE_INT32);
  H5Tinsert(memory, "t_out", HOFFSET(Row, t_out), H5T_NATIVE_FLOAT);
  hid_t stored = H5Tcreate(H5T_COMPOUND, 8 + 8 + 2 + 4);
  H5Tinsert(stored, "time_ns", 0, H5T_STD_I64BE);
  H5Tinsert(stored, "p_in", 8, H5T_IEEE_F64BE);
  H5Tinsert(stored, "valve", 16, H5T_STD_I16LE);
  H5Tinsert(stored, "t_out", 18, H5T_IEEE_F32LE);
  writer.Dataset(path, stored, memory, rows);
  H5Tclose(stored);
  H5Tclose(memory);
}

class RecordingHdf5Test : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/recording_hdf5_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    path_ = (dir_ / "run.h5").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<RecordingReader> Open(const std::string& path) {
    absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenHdf5Recording(path);
    EXPECT_TRUE(reader.ok()) << reader.status();
    return reader.ok() ? std::move(*reader) : nullptr;
  }
  absl::Status OpenError(const std::string& path) {
    absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenHdf5Recording(path);
    EXPECT_FALSE(reader.ok());
    return reader.ok() ? absl::OkStatus() : reader.status();
  }

  fs::path dir_;
  std::string path_;
};

// Reads the whole recording `max_rows` at a time into one block.
SampleBlock ReadAll(RecordingReader& reader, int64_t max_rows) {
  SampleBlock all;
  all.columns.resize(reader.channel_names().size());
  SampleBlock block;
  while (true) {
    absl::StatusOr<int64_t> n = reader.Read(max_rows, &block);
    EXPECT_TRUE(n.ok()) << n.status();
    if (!n.ok() || *n == 0) break;
    EXPECT_LE(*n, max_rows);
    EXPECT_EQ(block.size(), *n);
    all.time_ns.insert(all.time_ns.end(), block.time_ns.begin(), block.time_ns.end());
    for (size_t c = 0; c < block.columns.size(); ++c) {
      EXPECT_EQ(static_cast<int64_t>(block.columns[c].size()), *n);
      all.columns[c].insert(all.columns[c].end(), block.columns[c].begin(), block.columns[c].end());
    }
  }
  return all;
}

TEST_F(RecordingHdf5Test, GroupLayoutConvertsEveryNumericTypeToDouble) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {0, 1000, 2500});
    w.Doubles("/p_in", {1.5, 2.25, -3.0});
    w.Dataset<int16_t>("/q", H5T_STD_I16BE, H5T_NATIVE_INT16, {7, -8, 9});
    w.Dataset<float>("/t_in", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {0.5f, 0.25f, 1.75f});
    w.Dataset<uint8_t>("/valve", H5T_STD_U8LE, H5T_NATIVE_UINT8, {0, 255, 1});
    w.Group("/metadata");  // subgroups are not channels
  }
  std::unique_ptr<RecordingReader> reader = Open(path_);
  ASSERT_NE(reader, nullptr);
  // No creation order tracked: by name.
  EXPECT_THAT(reader->channel_names(), ElementsAre("p_in", "q", "t_in", "valve"));
  EXPECT_EQ(reader->source_name(), path_);
  const SampleBlock all = ReadAll(*reader, 100);
  EXPECT_THAT(all.time_ns, ElementsAre(0, 1000, 2500));
  EXPECT_THAT(all.columns[0], ElementsAre(1.5, 2.25, -3.0));
  EXPECT_THAT(all.columns[1], ElementsAre(7.0, -8.0, 9.0));
  EXPECT_THAT(all.columns[2], ElementsAre(0.5, 0.25, 1.75));
  EXPECT_THAT(all.columns[3], ElementsAre(0.0, 255.0, 1.0));
  EXPECT_TRUE(reader->TakeWarnings().empty());
}

TEST_F(RecordingHdf5Test, GroupThatTracksCreationOrderKeepsIt) {
  {
    H5Writer w(path_, /*track_order=*/true);
    w.Int64s("/time_ns", {10, 20});
    w.Doubles("/z_last_by_name", {1, 2});
    w.Doubles("/a_first_by_name", {3, 4});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_);
  ASSERT_NE(reader, nullptr);
  EXPECT_THAT(reader->channel_names(), ElementsAre("z_last_by_name", "a_first_by_name"));
  const SampleBlock all = ReadAll(*reader, 2);
  EXPECT_THAT(all.columns[0], ElementsAre(1.0, 2.0));
  EXPECT_THAT(all.columns[1], ElementsAre(3.0, 4.0));
}

TEST_F(RecordingHdf5Test, TimeSecondsRoundToNearestNanosecond) {
  {
    H5Writer w(path_);
    w.Group("/f64");
    w.Doubles("/f64/time_s", {-0.5, 0.0, 0.001, 1.5, 2.0000000004});
    w.Doubles("/f64/p", {1, 2, 3, 4, 5});
    w.Group("/f32");
    w.Dataset<float>("/f32/time_s", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {0.5f, 0.75f});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/f64");
  ASSERT_NE(reader, nullptr);
  // 0.001 * 1e9 is 1000000.0000000001 in doubles, 2.0000000004 s is 2000000000.4 ns: both round.
  EXPECT_THAT(ReadAll(*reader, 2).time_ns, ElementsAre(-500000000, 0, 1000000, 1500000000, 2000000000));
  reader = Open(path_ + ":/f32");
  ASSERT_NE(reader, nullptr);
  EXPECT_TRUE(reader->channel_names().empty());
  EXPECT_THAT(ReadAll(*reader, 5).time_ns, ElementsAre(500000000, 750000000));
}

TEST_F(RecordingHdf5Test, TimeNsOfAnyIntegerType) {
  {
    H5Writer w(path_);
    w.Group("/u32");
    w.Dataset<uint32_t>("/u32/time_ns", H5T_STD_U32BE, H5T_NATIVE_UINT32, {1, 4000000000u});
    w.Group("/i8");
    w.Dataset<int8_t>("/i8/time_ns", H5T_STD_I8LE, H5T_NATIVE_INT8, {-128, 127});
    w.Group("/u64");
    w.Dataset<uint64_t>("/u64/time_ns", H5T_STD_U64LE, H5T_NATIVE_UINT64, {0, 9223372036854775807u});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/u32");
  ASSERT_NE(reader, nullptr);
  EXPECT_THAT(ReadAll(*reader, 9).time_ns, ElementsAre(1, 4000000000));
  reader = Open(path_ + ":/i8");
  ASSERT_NE(reader, nullptr);
  EXPECT_THAT(ReadAll(*reader, 9).time_ns, ElementsAre(-128, 127));
  reader = Open(path_ + ":/u64");
  ASSERT_NE(reader, nullptr);
  EXPECT_THAT(ReadAll(*reader, 9).time_ns, ElementsAre(0, std::numeric_limits<int64_t>::max()));
}

TEST_F(RecordingHdf5Test, TableLayoutReadsFieldsAsChannelsInFieldOrder) {
  {
    H5Writer w(path_);
    w.Group("/acq");
    WriteTable(w, "/acq/table", {{0, 1.25, -3, 0.5f}, {1000, 2.5, 7, 0.125f}, {3000, -1e300, 32767, -2.0f}});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/acq/table");
  ASSERT_NE(reader, nullptr);
  EXPECT_THAT(reader->channel_names(), ElementsAre("p_in", "valve", "t_out"));
  const SampleBlock all = ReadAll(*reader, 2);
  EXPECT_THAT(all.time_ns, ElementsAre(0, 1000, 3000));
  EXPECT_THAT(all.columns[0], ElementsAre(1.25, 2.5, -1e300));
  EXPECT_THAT(all.columns[1], ElementsAre(-3.0, 7.0, 32767.0));
  EXPECT_THAT(all.columns[2], ElementsAre(0.5, 0.125, -2.0));
}

TEST_F(RecordingHdf5Test, TableWithTimeSeconds) {
  struct SecondsRow {
    double p;
    double time_s;
  };
  {
    H5Writer w(path_);
    hid_t type = H5Tcreate(H5T_COMPOUND, sizeof(SecondsRow));
    H5Tinsert(type, "p", HOFFSET(SecondsRow, p), H5T_NATIVE_DOUBLE);
    H5Tinsert(type, "time_s", HOFFSET(SecondsRow, time_s), H5T_NATIVE_DOUBLE);
    w.Dataset<SecondsRow>("/t", type, type, {{4.0, 0.25}, {5.0, 0.5}});
    H5Tclose(type);
  }
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/t");
  ASSERT_NE(reader, nullptr);
  EXPECT_THAT(reader->channel_names(), ElementsAre("p"));
  const SampleBlock all = ReadAll(*reader, 10);
  EXPECT_THAT(all.time_ns, ElementsAre(250000000, 500000000));
  EXPECT_THAT(all.columns[0], ElementsAre(4.0, 5.0));
}

TEST_F(RecordingHdf5Test, NestedGroupPathWithTrailingSlash) {
  {
    H5Writer w(path_);
    w.Group("/acq");
    w.Group("/acq/run1");
    w.Int64s("/acq/run1/time_ns", {5});
    w.Doubles("/acq/run1/p_in", {42});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/acq/run1/");
  ASSERT_NE(reader, nullptr);
  const SampleBlock all = ReadAll(*reader, 1);
  EXPECT_THAT(all.time_ns, ElementsAre(5));
  EXPECT_THAT(all.columns[0], ElementsAre(42.0));
}

TEST_F(RecordingHdf5Test, EmptyRecordingReadsNothing) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {});
    w.Doubles("/p", {});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_);
  ASSERT_NE(reader, nullptr);
  SampleBlock block;
  EXPECT_EQ(*reader->Read(10, &block), 0);
  EXPECT_EQ(block.size(), 0);
  EXPECT_EQ(block.columns.size(), 1u);
}

// Blocks of 1, 7 and all rows (and one past all) give the same samples, in both layouts, and a
// Read after the end returns 0.
class RecordingHdf5BlockTest : public RecordingHdf5Test, public ::testing::WithParamInterface<int64_t> {};

TEST_P(RecordingHdf5BlockTest, SameSamplesWhateverTheBlockSize) {
  constexpr int kRows = 20;
  std::vector<int64_t> time(kRows);
  std::vector<double> p(kRows);
  std::vector<int32_t> valve(kRows);
  std::vector<Row> rows(kRows);
  for (int i = 0; i < kRows; ++i) {
    time[i] = 1000 * i * i + 3;  // uneven steps
    p[i] = 0.5 * i - 4;
    valve[i] = i % 3;
    rows[i] = {time[i], p[i], valve[i], static_cast<float>(i) * 0.25f};
  }
  {
    H5Writer w(path_);
    w.Group("/g");
    w.Int64s("/g/time_ns", time);
    w.Doubles("/g/p", p);
    w.Dataset<int32_t>("/g/valve", H5T_STD_I32LE, H5T_NATIVE_INT32, valve);
    WriteTable(w, "/table", rows);
  }
  for (const std::string object : {":/g", ":/table"}) {
    SCOPED_TRACE(object);
    std::unique_ptr<RecordingReader> reader = Open(path_ + object);
    ASSERT_NE(reader, nullptr);
    const SampleBlock all = ReadAll(*reader, GetParam());
    ASSERT_EQ(all.size(), kRows);
    for (int i = 0; i < kRows; ++i) {
      EXPECT_EQ(all.time_ns[i], 1000 * i * i + 3) << i;
      EXPECT_EQ(all.columns[0][i], 0.5 * i - 4) << i;
      EXPECT_EQ(all.columns[1][i], i % 3) << i;
    }
    SampleBlock block;
    EXPECT_EQ(*reader->Read(GetParam(), &block), 0);
  }
}

INSTANTIATE_TEST_SUITE_P(BlockSizes, RecordingHdf5BlockTest, ::testing::Values(1, 7, 20, 21));

// --- errors -------------------------------------------------------------------------------------

void ExpectError(const absl::Status& status, absl::StatusCode code, const std::string& message) {
  EXPECT_EQ(status.code(), code) << status;
  EXPECT_EQ(std::string(status.message()), message);
}

TEST_F(RecordingHdf5Test, LengthsThatDifferNameBothDatasets) {
  {
    H5Writer w(path_);
    w.Group("/acq");
    w.Int64s("/acq/time_ns", {1, 2, 3});
    w.Doubles("/acq/p_in", {1, 2});
  }
  ExpectError(OpenError(path_ + ":/acq"), absl::StatusCode::kInvalidArgument,
              path_ + ":/acq/p_in: has 2 rows, /acq/time_ns has 3");
}

TEST_F(RecordingHdf5Test, MissingTimeListsWhatTheGroupHolds) {
  {
    H5Writer w(path_);
    w.Doubles("/p_in", {1});
    w.Doubles("/time", {1});
    w.Group("/meta");
  }
  ExpectError(OpenError(path_), absl::StatusCode::kInvalidArgument,
              path_ + ":/: no time dataset: expected time_ns (integer nanoseconds) or time_s (float seconds); "
                      "the group holds datasets p_in, time and subgroups (a table is read by pointing at it: "
                      "file.h5:/path/to/table)");
}

TEST_F(RecordingHdf5Test, BothTimesAreRefused) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {1});
    w.Doubles("/time_s", {1});
  }
  ExpectError(OpenError(path_), absl::StatusCode::kInvalidArgument,
              path_ + ":/: holds both time_ns and time_s; keep one time dataset");
}

TEST_F(RecordingHdf5Test, NonNumericChannelIsRefused) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {1});
    hid_t text = H5Tcopy(H5T_C_S1);
    H5Tset_size(text, 4);
    w.Dataset<char>("/operator", text, text, {'a', 'b', 'c', '\0'}, {1});
    H5Tclose(text);
  }
  ExpectError(OpenError(path_), absl::StatusCode::kInvalidArgument,
              path_ + ":/operator: is a string dataset; a channel must be integer or float");
}

TEST_F(RecordingHdf5Test, TwoDimensionalDatasetIsRefused) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {1, 2});
    w.Dataset<double>("/p", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {1, 2, 3, 4}, {2, 2});
  }
  ExpectError(OpenError(path_), absl::StatusCode::kInvalidArgument,
              path_ + ":/p: has 2 dimensions; a channel or table must be a 1-D dataset (one value per sample)");
}

TEST_F(RecordingHdf5Test, TimeOfTheWrongTypeIsRefused) {
  {
    H5Writer w(path_);
    w.Group("/a");
    w.Doubles("/a/time_ns", {1});
    w.Group("/b");
    w.Int64s("/b/time_s", {1});
  }
  ExpectError(OpenError(path_ + ":/a"), absl::StatusCode::kInvalidArgument,
              path_ + ":/a/time_ns: time_ns is a float type; it must be an integer number of nanoseconds "
                      "(a float time is time_s)");
  ExpectError(OpenError(path_ + ":/b"), absl::StatusCode::kInvalidArgument,
              path_ + ":/b/time_s: time_s is an integer type; it must be a float number of seconds "
                      "(an integer time is time_ns)");
}

TEST_F(RecordingHdf5Test, TimeNotIncreasingNamesTheRowWithinAndAcrossBlocks) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {0, 1000, 1000, 2000});
    w.Doubles("/p", {1, 2, 3, 4});
  }
  for (const int64_t max_rows : {2, 4}) {  // row 2 starts the second block, or is inside the first
    SCOPED_TRACE(max_rows);
    std::unique_ptr<RecordingReader> reader = Open(path_);
    ASSERT_NE(reader, nullptr);
    SampleBlock block;
    if (max_rows == 2) {
      ASSERT_EQ(*reader->Read(max_rows, &block), 2);
    }
    const std::string message =
        path_ + ":/time_ns[2]: time_ns 1000 is not after the previous sample's (1000 ns, row 1)";
    ExpectError(reader->Read(max_rows, &block).status(), absl::StatusCode::kInvalidArgument, message);
    EXPECT_EQ(block.size(), 0);
    // Done after an error: the same error again.
    ExpectError(reader->Read(max_rows, &block).status(), absl::StatusCode::kInvalidArgument, message);
  }
}

TEST_F(RecordingHdf5Test, TimeSecondsNotIncreasingAfterRoundingOrNotFinite) {
  {
    H5Writer w(path_);
    w.Group("/a");
    w.Doubles("/a/time_s", {1.0, 1.0000000001});
    w.Group("/b");
    w.Doubles("/b/time_s", {0.0, std::numeric_limits<double>::quiet_NaN()});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/a");
  ASSERT_NE(reader, nullptr);
  SampleBlock block;
  ExpectError(reader->Read(10, &block).status(), absl::StatusCode::kInvalidArgument,
              path_ + ":/a/time_s[1]: time_s 1.0000000001 (1000000000 ns) is not after the previous sample's "
                      "(1000000000 ns, row 0)");
  reader = Open(path_ + ":/b");
  ASSERT_NE(reader, nullptr);
  ExpectError(reader->Read(10, &block).status(), absl::StatusCode::kInvalidArgument,
              path_ + ":/b/time_s[1]: time_s nan is not a time (finite, within +-292 years of 0)");
}

TEST_F(RecordingHdf5Test, UnsignedTimePastInt64FailsTheReadInsteadOfClipping) {
  {
    H5Writer w(path_);
    w.Dataset<uint64_t>("/time_ns", H5T_STD_U64LE, H5T_NATIVE_UINT64, {1, 9223372036854775808u});
  }
  std::unique_ptr<RecordingReader> reader = Open(path_);
  ASSERT_NE(reader, nullptr);
  SampleBlock block;
  const absl::Status status = reader->Read(10, &block).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(status.message()), HasSubstr(path_ + ":/time_ns[0]: cannot read rows 0 to 1: "));
}

TEST_F(RecordingHdf5Test, TableErrorsNameTheField) {
  struct TextRow {
    int64_t time_ns;
    char note[4];
  };
  {
    H5Writer w(path_);
    hid_t text = H5Tcopy(H5T_C_S1);
    H5Tset_size(text, 4);
    hid_t type = H5Tcreate(H5T_COMPOUND, sizeof(TextRow));
    H5Tinsert(type, "time_ns", HOFFSET(TextRow, time_ns), H5T_NATIVE_INT64);
    H5Tinsert(type, "note", HOFFSET(TextRow, note), text);
    w.Dataset<TextRow>("/notes", type, type, {{1, "ab"}});
    hid_t no_time = H5Tcreate(H5T_COMPOUND, 16);
    H5Tinsert(no_time, "p", 0, H5T_NATIVE_DOUBLE);
    H5Tinsert(no_time, "t", 8, H5T_NATIVE_DOUBLE);
    w.Dataset<double>("/no_time", no_time, no_time, {1, 2}, {1});  // one row: p = 1, t = 2
    H5Tclose(no_time);
    H5Tclose(type);
    H5Tclose(text);
    w.Doubles("/plain", {1});
  }
  ExpectError(OpenError(path_ + ":/notes"), absl::StatusCode::kInvalidArgument,
              path_ + ":/notes: field 'note' is a string; a channel must be integer or float");
  ExpectError(OpenError(path_ + ":/no_time"), absl::StatusCode::kInvalidArgument,
              path_ + ":/no_time: no time field: expected time_ns (integer nanoseconds) or time_s (float "
                      "seconds); the table has fields p, t");
  ExpectError(OpenError(path_ + ":/plain"), absl::StatusCode::kInvalidArgument,
              path_ + ":/plain: is a dataset of a float type; a recording is a group of channel datasets or a "
                      "table (a dataset of a compound type)");
}

TEST_F(RecordingHdf5Test, MissingFileOrObjectIsNotFound) {
  ExpectError(OpenError((dir_ / "absent.h5").string()), absl::StatusCode::kNotFound,
              (dir_ / "absent.h5").string() + ": cannot open: No such file or directory");
  fs::create_directory(dir_ / "folder.h5");
  ExpectError(OpenError((dir_ / "folder.h5").string() + ":/acq"), absl::StatusCode::kNotFound,
              (dir_ / "folder.h5").string() + ": cannot open: not a regular file (reading /acq in it)");
  {
    H5Writer w(path_);
    w.Group("/acq");
    w.Group("/acq/run1");
  }
  ExpectError(OpenError(path_ + ":/acq/run2"), absl::StatusCode::kNotFound,
              path_ + ":/acq/run2: no such group or dataset; /acq holds run1");
  ExpectError(OpenError(path_ + ":/nothing/here"), absl::StatusCode::kNotFound,
              path_ + ":/nothing/here: no such group or dataset");
}

TEST_F(RecordingHdf5Test, NotHdf5OrDamagedFileIsRefusedWithoutHdf5PrintingItsStack) {
  const std::string text = (dir_ / "text.h5").string();
  std::ofstream(text) << "time_ns,p\n0,1\n";
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", std::vector<int64_t>(1000, 0));
  }
  fs::resize_file(path_, 1200);  // the superblock says the file is longer
  ::testing::internal::CaptureStderr();
  ExpectError(OpenError(text), absl::StatusCode::kInvalidArgument,
              text + ": not an HDF5 file (no HDF5 signature); CSV recordings end in .csv");
  const absl::Status damaged = OpenError(path_);
  const std::string stderr_text = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(stderr_text, "");
  EXPECT_EQ(damaged.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(damaged.message()), HasSubstr(path_ + ": cannot open as HDF5: truncated file"));
}

TEST_F(RecordingHdf5Test, WhatAFileControlsIsBounded) {
  {
    H5Writer w(path_);
    w.Group("/wide");
    w.Int64s("/wide/time_ns", {1});
    w.Doubles("/wide/c0", {1});
    // Hard links to one dataset make many channels cheaply.
    for (int c = 1; c <= kMaxHdf5Channels; ++c) {
      ASSERT_GE(H5Lcreate_hard(w.file(), "/wide/c0", w.file(), ("/wide/c" + std::to_string(c)).c_str(),
                               H5P_DEFAULT, H5P_DEFAULT), 0);
    }
    w.Group("/crowded");
    w.Int64s("/crowded/time_ns", {1});
    for (int m = 0; m < kMaxHdf5Members; ++m) {
      ASSERT_GE(H5Lcreate_hard(w.file(), "/crowded/time_ns", w.file(),
                               ("/crowded/m" + std::to_string(m)).c_str(), H5P_DEFAULT, H5P_DEFAULT), 0);
    }
    w.Group("/long");
    w.Int64s("/long/time_ns", {1});
    w.Doubles("/long/" + std::string(300, 'x'), {1});
  }
  ExpectError(OpenError(path_ + ":/wide"), absl::StatusCode::kInvalidArgument,
              path_ + ":/wide: 1025 channels, more than 1024");
  ExpectError(OpenError(path_ + ":/crowded"), absl::StatusCode::kInvalidArgument,
              path_ + ":/crowded: holds 4097 members, more than 4096; point at the group of the channels");
  // Links are iterated by name: "time_ns" is member 0, "xxx..." member 1.
  ExpectError(OpenError(path_ + ":/long"), absl::StatusCode::kInvalidArgument,
              path_ + ":/long: member 1's name is 300 bytes, longer than 255");
}

// OpenRecording, which every command reads through, sends a path with an object to HDF5 too.
TEST_F(RecordingHdf5Test, OpenRecordingReadsAnObjectInsideTheFile) {
  {
    H5Writer w(path_);
    w.Group("/acq");
    WriteTable(w, "/acq/table", {{0, 1.25, -3, 0.5f}, {1000, 2.5, 7, 0.125f}});
  }
  absl::StatusOr<std::unique_ptr<RecordingReader>> reader = OpenRecording(path_ + ":/acq/table");
  ASSERT_TRUE(reader.ok()) << reader.status();
  absl::StatusOr<Recording> whole = ReadWholeRecording(**reader, 10);
  ASSERT_TRUE(whole.ok()) << whole.status();
  EXPECT_THAT(whole->channel_names, ElementsAre("p_in", "valve", "t_out"));
  EXPECT_THAT(whole->time_ns, ElementsAre(0, 1000));
  EXPECT_THAT(whole->columns[1], ElementsAre(-3.0, 7.0));
}

TEST_F(RecordingHdf5Test, ControlCharacterInANameIsQuotedNotPrinted) {
  {
    H5Writer w(path_);
    w.Int64s("/time_ns", {1});
    w.Doubles("/p\nin", {1});
  }
  ExpectError(OpenError(path_), absl::StatusCode::kInvalidArgument,
              path_ + ":/: name 'p\\x0Ain' holds a control character");
}

TEST_F(RecordingHdf5Test, GroupOfOnlySubgroupsSaysSo) {
  {
    H5Writer w(path_);
    w.Group("/run1");
  }
  ExpectError(OpenError(path_), absl::StatusCode::kInvalidArgument,
              path_ + ":/: no time dataset: expected time_ns (integer nanoseconds) or time_s (float seconds); "
                      "the group holds no datasets, only subgroups (a table is read by pointing at it: "
                      "file.h5:/path/to/table)");
}

// An empty, extendible dataset of float64 chunked by `chunk_rows`: its chunks are the file's
// claim on memory, and nothing is written.
void ChunkedDoubles(H5Writer& w, const std::string& path, hsize_t chunk_rows) {
  const hsize_t dims[1] = {0};
  const hsize_t max_dims[1] = {H5S_UNLIMITED};
  hid_t space = H5Screate_simple(1, dims, max_dims);
  hid_t create = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(create, 1, &chunk_rows);
  hid_t dataset = H5Dcreate2(w.file(), path.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, create, H5P_DEFAULT);
  EXPECT_GE(dataset, 0) << path;
  H5Dclose(dataset);
  H5Pclose(create);
  H5Sclose(space);
}

TEST_F(RecordingHdf5Test, ChunksAndChunkCachesAreBounded) {
  constexpr hsize_t kRowsIn64MiB = (64 << 20) / 8;
  {
    H5Writer w(path_);
    w.Group("/huge");
    w.Int64s("/huge/time_ns", {});
    ChunkedDoubles(w, "/huge/p", kRowsIn64MiB + 1);
    w.Group("/many");
    w.Int64s("/many/time_ns", {});
    for (int c = 0; c < 17; ++c) ChunkedDoubles(w, "/many/c" + std::to_string(c), kRowsIn64MiB);  // 17 x 64 MiB
    w.Group("/fine");
    w.Int64s("/fine/time_ns", {});
    ChunkedDoubles(w, "/fine/p", kRowsIn64MiB);  // 64 MiB: the most a chunk may be
  }
  ExpectError(OpenError(path_ + ":/huge"), absl::StatusCode::kInvalidArgument,
              path_ + ":/huge/p: chunks of 8388609 rows (67108872 bytes), more than 64 MiB; re-export it with "
                      "smaller chunks (h5repack -l CHUNK=65536)");
  // By name, c0, c1, c10, ..., c16, c2, ...: the 17th is c9.
  ExpectError(OpenError(path_ + ":/many"), absl::StatusCode::kInvalidArgument,
              path_ + ":/many/c9: its chunks bring the chunk caches of this recording's datasets to 1140850688 "
                      "bytes, more than 1024 MiB; re-export it with smaller chunks");
  std::unique_ptr<RecordingReader> reader = Open(path_ + ":/fine");
  ASSERT_NE(reader, nullptr);
  SampleBlock block;
  EXPECT_EQ(*reader->Read(10, &block), 0);
}

TEST(Hdf5PathTest, SplitsFileAndObject) {
  const auto split = [](std::string_view path) {
    const Hdf5Location location = SplitHdf5Path(path);
    return location.file + "|" + location.object;
  };
  EXPECT_EQ(split("run.h5"), "run.h5|/");
  EXPECT_EQ(split("run.h5:/"), "run.h5|/");
  EXPECT_EQ(split("dir/run.h5:/acq/run1"), "dir/run.h5|/acq/run1");
  EXPECT_EQ(split("RUN.HDF5:/acq//"), "RUN.HDF5|/acq");
  EXPECT_EQ(split("a.h5:/b.hdf5:/c"), "a.h5|/b.hdf5:/c");  // the first marker cuts
  EXPECT_EQ(split("run.h5:acq"), "run.h5:acq|/");          // an object starts with '/'
  EXPECT_EQ(split("c:/data/run.csv"), "c:/data/run.csv|/");
  EXPECT_TRUE(IsHdf5Path("run.h5"));
  EXPECT_TRUE(IsHdf5Path("run.HDF5:/acq"));
  EXPECT_TRUE(IsHdf5Path("/data/x.h5:/acq/table"));
  EXPECT_FALSE(IsHdf5Path("run.csv"));
  EXPECT_FALSE(IsHdf5Path("run.h5.csv"));
  EXPECT_FALSE(IsHdf5Path("run.h5:acq"));
}

}  // namespace
}  // namespace hotfire::formats
