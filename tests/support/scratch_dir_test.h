// The fixture of a test that runs programs in a folder of its own: a fresh, empty folder under
// the system's temp directory, named after the fixture's prefix, the process id and the test (so
// tests run in parallel by ctest never share one), removed with everything in it after the test;
// and running a command there through the shell with its output captured. One place for what the
// end-to-end tests of the `hotfire` program each wrote in their own SetUp and TearDown.
#ifndef HOTFIRE_TESTS_SUPPORT_SCRATCH_DIR_TEST_H_
#define HOTFIRE_TESTS_SUPPORT_SCRATCH_DIR_TEST_H_

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "support/command_result.h"

namespace hotfire::testing {

class ScratchDirTest : public ::testing::Test {
 protected:
  // `prefix`: the folder's name starts with it ("hotfire_cli_").
  explicit ScratchDirTest(std::string prefix) : prefix_(std::move(prefix)) {}

  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Runs `command_line` through the shell, its stdout and stderr captured in the folder.
  CommandResult Shell(const std::string& command_line) const {
    return RunShell(command_line, dir_ / "stdout.txt", dir_ / "stderr.txt");
  }
  // Writes `text` to the file `name` in the folder; its path.
  std::string Write(const std::string& name, const std::string& text) const {
    const std::filesystem::path path = dir_ / name;
    std::ofstream(path) << text;
    return path.string();
  }

  std::filesystem::path dir_;

 private:
  std::string prefix_;
};

}  // namespace hotfire::testing

#endif  // HOTFIRE_TESTS_SUPPORT_SCRATCH_DIR_TEST_H_
