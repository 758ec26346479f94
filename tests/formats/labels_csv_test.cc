#include "hotfire/formats/labels_csv.h"

#include <cstdlib>
#include <filesystem>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "hotfire/formats/text_file.h"

namespace hotfire::formats {
namespace {

namespace fs = std::filesystem;

class LabelsCsvFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "/labels_csv_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

void ExpectParseError(const std::string& text, const std::string& message) {
  absl::StatusOr<Labels> labels = ParseLabelsCsv(text, "l.csv");
  ASSERT_FALSE(labels.ok());
  EXPECT_EQ(labels.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(labels.status().message()), message);
}

TEST_F(LabelsCsvFileTest, WritesHeaderAndOneLinePerInterval) {
  const Labels labels = {{35'000'000'000, 49'000'000'000, LabelKind::kFault, "leak"},
                         {56'000'000'000, 60'000'000'000, LabelKind::kCommandedTransient, "stop"},
                         {-5, -5, LabelKind::kFault, ""}};
  const std::string path = dir_ / "labels.csv";
  ASSERT_TRUE(WriteLabelsCsv(labels, path).ok());
  EXPECT_EQ(*ReadTextFile(path),
            "start_ns,end_ns,kind,name\n"
            "35000000000,49000000000,fault,leak\n"
            "56000000000,60000000000,commanded_transient,stop\n"
            "-5,-5,fault,\n");
  absl::StatusOr<Labels> back = ReadLabelsCsv(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 3u);
  for (size_t i = 0; i < labels.size(); ++i) {
    EXPECT_EQ((*back)[i].start_ns, labels[i].start_ns);
    EXPECT_EQ((*back)[i].end_ns, labels[i].end_ns);
    EXPECT_EQ((*back)[i].kind, labels[i].kind);
    EXPECT_EQ((*back)[i].name, labels[i].name);
  }
}

TEST(LabelsCsvTest, ParsesCrlfAndNamesWithSpaces) {
  absl::StatusOr<Labels> labels =
      ParseLabelsCsv("start_ns,end_ns,kind,name\r\n1,2,fault,small leak\r\n\r\n3,3,commanded_transient,start-up", "l.csv");
  ASSERT_TRUE(labels.ok()) << labels.status();
  ASSERT_EQ(labels->size(), 2u);
  EXPECT_EQ((*labels)[0].name, "small leak");
  EXPECT_EQ((*labels)[1].kind, LabelKind::kCommandedTransient);
  EXPECT_EQ((*labels)[1].start_ns, 3);
}

TEST(LabelsCsvTest, ReportsEachErrorWithFileLineAndField) {
  ExpectParseError("", "l.csv:1:1: empty file: expected the header 'start_ns,end_ns,kind,name'");
  ExpectParseError("start_ns,stop_ns,kind,name\n",
                   "l.csv:1:2: expected column 'end_ns', got 'stop_ns' (the header is "
                   "'start_ns,end_ns,kind,name')");
  ExpectParseError("start_ns,end_ns,kind\n",
                   "l.csv:1:4: header ends early, expected 'start_ns,end_ns,kind,name'");
  ExpectParseError("start_ns,end_ns,kind,name,extra\n",
                   "l.csv:1:5: unexpected column 'extra' (the header is 'start_ns,end_ns,kind,name')");
  ExpectParseError("start_ns,end_ns,kind,name\n1,2,fault\n",
                   "l.csv:2:4: expected 4 fields as in the header, got 3");
  ExpectParseError("start_ns,end_ns,kind,name\n1,2,fault,a\n1.5,2,fault,b\n",
                   "l.csv:3:1: start_ns '1.5' is not an integer number of nanoseconds");
  ExpectParseError("start_ns,end_ns,kind,name\n1,,fault,a\n",
                   "l.csv:2:2: end_ns '' is not an integer number of nanoseconds");
  ExpectParseError("start_ns,end_ns,kind,name\n10,5,fault,a\n",
                   "l.csv:2:2: end_ns 5 is before start_ns 10");
  ExpectParseError("start_ns,end_ns,kind,name\n1,2,leak,a\n",
                   "l.csv:2:3: kind 'leak' is not fault, commanded_transient or nuisance");
}

TEST_F(LabelsCsvFileTest, WritesAndReadsBackANuisanceInterval) {
  const std::string path = dir_ / "labels.csv";
  ASSERT_TRUE(WriteLabelsCsv({{7'000'000'000, 8'000'000'000, LabelKind::kNuisance, "noise burst"}}, path).ok());
  EXPECT_EQ(*ReadTextFile(path), "start_ns,end_ns,kind,name\n7000000000,8000000000,nuisance,noise burst\n");
  absl::StatusOr<Labels> back = ReadLabelsCsv(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), 1u);
  EXPECT_EQ((*back)[0].kind, LabelKind::kNuisance);
  EXPECT_EQ((*back)[0].start_ns, 7'000'000'000);
  EXPECT_EQ((*back)[0].end_ns, 8'000'000'000);
  EXPECT_EQ((*back)[0].name, "noise burst");
}

TEST_F(LabelsCsvFileTest, RefusesLabelsThatWouldNotReadBack) {
  const std::string path = dir_ / "labels.csv";
  absl::Status status = WriteLabelsCsv({{5, 4, LabelKind::kFault, "x"}}, path);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()), "labels[0]: end_ns 4 is before start_ns 5");
  status = WriteLabelsCsv({{1, 2, LabelKind::kFault, "ok"}, {1, 2, LabelKind::kFault, "a,b"}}, path);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(status.message()),
            "labels[1].name: 'a,b' cannot be a labels cell (holds ',', a control character or edge spaces)");
  for (const std::string name : {" lead", "trail\t", "cr\rinside", "new\nline", "esc\x1b[2J"}) {
    status = WriteLabelsCsv({{1, 2, LabelKind::kFault, name}}, path);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << name;
  }
  EXPECT_FALSE(fs::exists(path));
}

// Found by fuzz/labels_csv_fuzzer (corpus/labels_csv/crash_cr_inside_name): a carriage return
// that does not end its line was read into the name, which WriteLabelsCsv then refused. It is an
// error naming the line and the name's field now.
TEST(LabelsCsvTest, RefusesANameHoldingAControlCharacter) {
  ExpectParseError("start_ns,end_ns,kind,name\r\n0,10,fault, leak \r\x1a\r\n",
                   "l.csv:2:4: name 'leak \\x0D\\x1A' holds a control character (byte 0x0D at offset 5); a "
                   "label name is one line of printable text");
  ExpectParseError("start_ns,end_ns,kind,name\n1,2,fault,ok\n3,4,nuisance,a\x7f\n",
                   "l.csv:3:4: name 'a\\x7F' holds a control character (byte 0x7F at offset 1); a label name is "
                   "one line of printable text");
}

// What reads is written back to a text that reads the same, ';' and inner tabs included (the
// labels format's only separator is ','): the round trip labels_csv_fuzzer checks on every input.
TEST_F(LabelsCsvFileTest, NamesThatReadAreWrittenBackAsTheyAre) {
  const std::string text = "start_ns,end_ns,kind,name\n-5,-5,fault,leak; valve 3\n0,9,nuisance,a\tb\n";
  absl::StatusOr<Labels> labels = ParseLabelsCsv(text, "l.csv");
  ASSERT_TRUE(labels.ok()) << labels.status();
  ASSERT_EQ(labels->size(), 2u);
  EXPECT_EQ((*labels)[0].name, "leak; valve 3");
  EXPECT_EQ((*labels)[1].name, "a\tb");
  EXPECT_EQ(*FormatLabelsCsv(*labels), text);
  const std::string path = dir_ / "labels.csv";
  ASSERT_TRUE(WriteLabelsCsv(*labels, path).ok());
  EXPECT_EQ(*ReadTextFile(path), text);
}

TEST_F(LabelsCsvFileTest, MissingFileIsNotFound) {
  absl::StatusOr<Labels> labels = ReadLabelsCsv((dir_ / "none.csv").string());
  EXPECT_EQ(labels.status().code(), absl::StatusCode::kNotFound);
}

TEST_F(LabelsCsvFileTest, WriteIntoMissingDirectoryLeavesNothing) {
  absl::Status status = WriteLabelsCsv({}, (dir_ / "missing" / "labels.csv").string());
  EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(fs::is_empty(dir_));
}

}  // namespace
}  // namespace hotfire::formats
