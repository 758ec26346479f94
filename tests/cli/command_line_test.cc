// End-to-end tests of the `hotfire` program's command line (clients/cli/command_line.h): each
// command's own --help and -h, --version everywhere, usage errors exiting 2 with one line naming
// the flag and a suggestion, --format json equal to the text table, and `config check`.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "support/command_result.h"
#include "support/scratch_dir_test.h"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

const std::string kCli = HOTFIRE_CLI_PATH;
const std::string kSource = HOTFIRE_SOURCE_DIR;
const std::string kRecording = kSource + "/tests/data/reference_run/recording.csv";
const std::string kLabels = kSource + "/tests/data/reference_run/labels.csv";
const std::string kConfig = kSource + "/configs/reference_run.json";

using Result = hotfire::testing::CommandResult;
using hotfire::testing::ReadFile;

int LineCount(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

// Whitespace-separated words of each non-empty line.
std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::istringstream words(line);
    std::string joined, w;
    while (words >> w) joined += (joined.empty() ? "" : " ") + w;
    if (!joined.empty()) lines.push_back(joined);
  }
  return lines;
}

class CommandLineTest : public hotfire::testing::ScratchDirTest {
 protected:
  CommandLineTest() : ScratchDirTest("hotfire_command_line_") {}

  Result Run(const std::string& args) const { return Shell(kCli + " " + args); }
  // `text` (a JSON document) read by Debian's Python, which runs `program` on it as `d`.
  Result Python(const std::string& text, const std::string& program) {
    const fs::path input = dir_ / "document.json";
    std::ofstream(input) << text;
    const fs::path script = dir_ / "read.py";
    std::ofstream(script) << "import json, sys\nd = json.load(open(sys.argv[1]))\n" << program << "\n";
    return hotfire::testing::RunShell("/usr/bin/python3 " + script.string() + " " + input.string(),
                                      dir_ / "py_stdout.txt", dir_ / "py_stderr.txt");
  }

};

TEST_F(CommandLineTest, HelpAndDashHExitZeroWithOnlyTheCommandsFlags) {
  for (const char* flag : {"--help", "-h"}) {
    const Result r = Run(std::string("detect ") + flag);
    EXPECT_EQ(r.exit_code, 0) << flag << r.err;
    EXPECT_THAT(r.out, HasSubstr("--recording")) << flag;
    EXPECT_THAT(r.out, HasSubstr("--outputs")) << flag;
    EXPECT_THAT(r.out, HasSubstr("--format")) << flag;
    EXPECT_THAT(r.out, Not(HasSubstr("--duration_s"))) << "simulate's flag in detect's help";
    EXPECT_THAT(r.out, Not(HasSubstr("--server"))) << "a client flag in detect's help";
    EXPECT_THAT(r.out, Not(HasSubstr(".cc"))) << "source paths in the help";
    EXPECT_THAT(r.out, Not(HasSubstr(kSource))) << "the build machine's paths in the help";
    EXPECT_EQ(r.err, "") << flag;
  }
  const Result replay = Run("replay -h");
  EXPECT_EQ(replay.exit_code, 0);
  EXPECT_THAT(replay.out, HasSubstr("--server"));  // the shared connection flags
  EXPECT_THAT(replay.out, HasSubstr("--token_file"));
  EXPECT_THAT(replay.out, HasSubstr("--speed"));
  EXPECT_THAT(replay.out, Not(HasSubstr("--instance")));  // sessions and watch only
  const Result list = Run("sessions list --help");
  EXPECT_EQ(list.exit_code, 0);
  EXPECT_THAT(list.out, HasSubstr("--archived"));
  EXPECT_THAT(list.out, HasSubstr("--instance"));
  EXPECT_THAT(list.out, Not(HasSubstr("--reason")));  // close's
  const Result sessions = Run("sessions --help");
  EXPECT_EQ(sessions.exit_code, 0);
  for (const char* verb : {"list", "get", "close", "export"}) EXPECT_THAT(sessions.out, HasSubstr(verb));
}

TEST_F(CommandLineTest, TheToolsHelpListsEveryCommand) {
  for (const char* how : {"--help", "-h", "help"}) {
    const Result r = Run(how);
    EXPECT_EQ(r.exit_code, 0) << how;
    for (const char* command : {"simulate", "detect", "evaluate", "tune", "config", "replay", "sessions", "watch",
                                "tenants"}) {
      EXPECT_THAT(r.out, HasSubstr("  " + std::string(command) + " ")) << how;
    }
  }
  const Result help_detect = Run("help detect");  // `hotfire help X` is `hotfire X --help`
  EXPECT_EQ(help_detect.exit_code, 0);
  EXPECT_THAT(help_detect.out, HasSubstr("--recording"));
  const Result none = Run("");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_THAT(none.err, HasSubstr("usage: hotfire <command>"));
}

TEST_F(CommandLineTest, VersionOnTheToolAndOnEveryCommand) {
  const Result tool = Run("--version");
  ASSERT_EQ(tool.exit_code, 0) << tool.err;
  ASSERT_THAT(tool.out, StartsWith("hotfire 0."));  // "hotfire 0.1.0 (git ..., <build type>, GNU ...)"
  EXPECT_THAT(tool.out, HasSubstr("(git "));
  EXPECT_EQ(LineCount(tool.out), 1);
  for (const char* command : {"simulate", "detect", "evaluate", "tune", "config", "replay", "sessions", "watch",
                              "tenants", "sessions list", "config check"}) {
    const Result r = Run(std::string(command) + " --version");
    EXPECT_EQ(r.exit_code, 0) << command << ": " << r.err;
    EXPECT_EQ(r.out, tool.out) << command;
  }
}

TEST_F(CommandLineTest, AnUnknownFlagExitsTwoNamingItAndSuggestingTheNearest) {
  Result r = Run("detect --recodring " + kRecording + " --config " + kConfig + " --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfire detect: unknown flag --recodring (did you mean --recording?)"));
  EXPECT_EQ(LineCount(r.err), 1) << r.err;
  EXPECT_EQ(r.out, "");
  // The old prefixed names (split here so that a grep for them finds only real callers) point at
  // the new ones.
  r = Run("evaluate --eval" "_format=json --recording " + kRecording);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown flag --eval" "_format (did you mean --format?)"));
  r = Run("simulate --sim" "_duration_s 5 --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown flag --sim" "_duration_s (did you mean --duration_s?)"));
  // Another command's flag is unknown here.
  r = Run("detect --speed 2 --recording " + kRecording + " --config " + kConfig + " --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown flag --speed"));
  EXPECT_FALSE(fs::exists(dir_ / "outputs.csv"));
  // A verb's flag in front of the verb.
  r = Run("sessions --archived list");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--archived goes after 'list'"));
}

TEST_F(CommandLineTest, BadValuesMissingFlagsAndStrayArgumentsExitTwoNamingTheFlag) {
  Result r = Run("simulate --duration_s ten --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfire simulate: --duration_s: cannot read 'ten' as a number"));
  r = Run("simulate --seed -3 --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--seed"));
  r = Run("detect --format xml --recording " + kRecording + " --config " + kConfig + " --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--format: xml not in {text,json}"));
  r = Run("detect --config " + kConfig + " --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfire detect: --recording is required"));
  r = Run("detect stray --recording " + kRecording + " --config " + kConfig + " --out_dir " + dir_.string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unexpected argument 'stray'"));
  r = Run("tune --config " + kConfig + " --recording " + kRecording + " --out " + (dir_ / "t.json").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--target_false_alarms_per_hour is required"));
  r = Run("sessions lst");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown verb 'lst' (did you mean 'list'?)"));
  r = Run("sessions");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("a verb is required: list, get, close, export"));
  for (const Result& each : {r}) EXPECT_EQ(LineCount(each.err), 1) << each.err;
}

TEST_F(CommandLineTest, AnUnknownCommandExitsTwoWithASuggestion) {
  Result r = Run("detcet --recording x");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("hotfire: unknown command 'detcet' (did you mean 'detect'?)"));
  EXPECT_EQ(LineCount(r.err), 1) << r.err;
  r = Run("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown command 'frobnicate'"));
  EXPECT_THAT(r.err, Not(HasSubstr("did you mean")));
}

TEST_F(CommandLineTest, BothFlagFormsAndTheLastOfARepeatedFlag) {
  // --flag=value and --flag value; a repeated flag: the last wins (a wrapper can override).
  const Result a = Run("simulate --quiet --duration_s=2 --seed 3 --out_dir " + (dir_ / "a").string());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const Result b = Run("simulate --quiet --duration_s 9 --duration_s 2 --seed=3 --out_dir=" + (dir_ / "b").string());
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const std::string recording = ReadFile(dir_ / "a" / "recording.csv");
  EXPECT_EQ(LineCount(recording), 1 + 2000);  // header + 2 s at 1 kHz
  EXPECT_EQ(ReadFile(dir_ / "b" / "recording.csv"), recording);
}

TEST_F(CommandLineTest, DetectJsonIsOneDocumentWithTheTablesValues) {
  const Result text = Run("detect --quiet --recording " + kRecording + " --config " + kConfig + " --out_dir " +
                          (dir_ / "text").string());
  ASSERT_EQ(text.exit_code, 0) << text.err;
  const Result json = Run("detect --quiet --format json --recording " + kRecording + " --config " + kConfig +
                          " --out_dir " + (dir_ / "json").string());
  ASSERT_EQ(json.exit_code, 0) << json.err;
  const Result read = Python(json.out,
                             "for x in d['detectors']: print(x['detector'], x['episodes'], x['flagged_samples'], "
                             "x['invalid_inputs'])\nprint('total', d['episodes'])");
  ASSERT_EQ(read.exit_code, 0) << read.err << json.out;
  // The table's rows (header and the "wrote" line aside) are the JSON's detectors, in order.
  std::vector<std::string> table = Lines(text.out);
  ASSERT_GE(table.size(), 3u) << text.out;
  EXPECT_EQ(table.front(), "detector episodes flagged_samples invalid_inputs");
  table.erase(table.begin());
  table.pop_back();
  std::vector<std::string> from_json = Lines(read.out);
  ASSERT_EQ(from_json.size(), table.size() + 1) << read.out;
  EXPECT_EQ(from_json.back(), "total " + std::to_string(LineCount(ReadFile(dir_ / "json" / "episodes.csv")) - 1));
  from_json.pop_back();
  EXPECT_EQ(from_json, table);
  EXPECT_EQ(ReadFile(dir_ / "json" / "episodes.csv"), ReadFile(dir_ / "text" / "episodes.csv"));
}

// tune --format json prints the report's JSON, the very bytes of REPORT.json, and its chosen values
// are the ones of the per-detector lines on stderr (the text report).
TEST_F(CommandLineTest, TuneJsonIsTheReportsJsonWithTheTextLinesValues) {
  ASSERT_EQ(Run("simulate --quiet --fault none --out_dir " + (dir_ / "ff").string()).exit_code, 0);
  const Result r = Run("tune --config " + kConfig + " --recording " + (dir_ / "ff" / "recording.csv").string() +
                       " --target_false_alarms_per_hour 1 --out " + (dir_ / "tuned.json").string() + " --report " +
                       (dir_ / "report.md").string() + " --format json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, ReadFile(dir_ / "report.json"));
  const Result read = Python(r.out,
                             "for x in d['detectors']:\n"
                             "  if x['tuned']: print(x['name'], 't_det', '%g' % x['chosen']['t_det'], 'lambda', "
                             "'%.4g' % x['chosen']['lambda'])");
  ASSERT_EQ(read.exit_code, 0) << read.err;
  // From stderr: "rls_c            t_det 1 theta 2000 alpha 0.995 lambda 22.09 floor ...".
  std::string from_text;
  for (const std::string& line : Lines(r.err)) {
    std::istringstream words(line);
    std::string name, key, t_det, skip, lambda;
    if (!(words >> name >> key) || key != "t_det") continue;
    words >> t_det >> skip >> skip >> skip >> skip >> skip >> lambda;
    from_text += name + " t_det " + t_det + " lambda " + lambda + "\n";
  }
  EXPECT_FALSE(from_text.empty()) << r.err;
  EXPECT_EQ(read.out, from_text);
}

TEST_F(CommandLineTest, ProgressIsNeverWrittenIntoAFile) {
  // stderr is a file here, not a terminal: no progress lines and no carriage returns.
  const Result detect = Run("detect --recording " + kRecording + " --config " + kConfig + " --out_dir " +
                            (dir_ / "d").string());
  ASSERT_EQ(detect.exit_code, 0) << detect.err;
  EXPECT_EQ(detect.err.find('\r'), std::string::npos) << detect.err;
  EXPECT_THAT(detect.err, Not(HasSubstr("%")));
  const Result simulate = Run("simulate --duration_s 5 --out_dir " + (dir_ / "s").string());
  ASSERT_EQ(simulate.exit_code, 0) << simulate.err;
  EXPECT_EQ(simulate.err, "");
}

TEST_F(CommandLineTest, ConfigCheckSaysOkPerGoodFile) {
  const std::string paper = kSource + "/configs/paper";
  std::vector<std::string> files = {kConfig};
  for (const auto& entry : fs::directory_iterator(paper)) {
    if (entry.path().extension() == ".json") files.push_back(entry.path().string());
  }
  std::string args = "config check";
  for (const std::string& f : files) args += " " + f;
  const Result r = Run(args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string expected;
  for (const std::string& f : files) expected += f + ": OK\n";
  EXPECT_EQ(r.out, expected);
  EXPECT_EQ(r.err, "");
}

TEST_F(CommandLineTest, ConfigCheckNamesTheFileAndFieldOfEveryBadOne) {
  const std::string good = ReadFile(kConfig);
  // A value out of range (the formats library's check), an unknown field, JSON that does not
  // parse, and a missing file; with the good one among them, the good one is still OK.
  std::string theta = good;
  const size_t at = theta.find("\"theta\": {\"samples\": 500}");
  ASSERT_NE(at, std::string::npos);
  theta.replace(at, std::string("\"theta\": {\"samples\": 500}").size(), "\"theta\": {\"samples\": -5}");
  const std::string bad_theta = Write("bad_theta.json", theta);
  std::string unknown = good;
  unknown.insert(unknown.find('{') + 1, "\"detecters\": [],");
  const std::string bad_field = Write("bad_field.json", unknown);
  const std::string broken = Write("broken.json", good.substr(0, good.size() / 2));
  const std::string missing = (dir_ / "missing.json").string();
  const Result r = Run("config check " + bad_theta + " " + kConfig + " " + bad_field + " " + broken + " " + missing);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, kConfig + ": OK\n");
  EXPECT_THAT(r.err, HasSubstr(bad_theta + ": "));
  EXPECT_THAT(r.err, HasSubstr("theta"));
  EXPECT_THAT(r.err, HasSubstr(bad_field + ": "));
  EXPECT_THAT(r.err, HasSubstr("detecters"));
  EXPECT_THAT(r.err, HasSubstr(broken + ": "));
  EXPECT_THAT(r.err, HasSubstr(missing));
  EXPECT_THAT(r.err, HasSubstr("4 of 5 files bad"));
}

TEST_F(CommandLineTest, ConfigCheckTakesATemplateOnlyWhenAskedTo) {
  const std::string water = kSource + "/configs/water_circuit.json";
  const Result strict = Run("config check " + water);
  EXPECT_EQ(strict.exit_code, 1);
  EXPECT_THAT(strict.err, HasSubstr(water + ": "));
  EXPECT_THAT(strict.err, HasSubstr("auto"));
  const Result allowed = Run("config check --allow_auto " + water);
  EXPECT_EQ(allowed.exit_code, 0) << allowed.err;
  EXPECT_THAT(allowed.out, StartsWith(water + ": OK (a template: "));
  const Result none = Run("config check");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_THAT(none.err, HasSubstr("no FILE given"));
}

// Every command that writes into --out_dir creates it, or says which folder it could not create
// and why (CreateOutputDirectory): here the folder would be inside a regular file.
TEST_F(CommandLineTest, AnOutDirThatCannotBeCreatedIsNamedWithTheReason) {
  const std::string file = Write("a_file", "not a folder\n");
  const std::string inside = file + "/out";
  const Result detect = Run("detect --recording " + kRecording + " --config " + kConfig + " --out_dir " + inside);
  EXPECT_EQ(detect.exit_code, 1);
  EXPECT_EQ(detect.err, "hotfire detect: cannot create --out_dir '" + inside + "': Not a directory\n");
  const Result simulate = Run("simulate --quiet --duration_s 1 --out_dir " + inside);
  EXPECT_EQ(simulate.exit_code, 1);
  EXPECT_EQ(simulate.err, "hotfire simulate: cannot create --out_dir '" + inside + "': Not a directory\n");
  // A folder that already exists is fine, and missing parents are made.
  const Result nested = Run("simulate --quiet --duration_s 1 --out_dir " + (dir_ / "a" / "b").string());
  EXPECT_EQ(nested.exit_code, 0) << nested.err;
  EXPECT_TRUE(fs::exists(dir_ / "a" / "b" / "recording.csv"));
}

}  // namespace
