// A temporary folder that belongs to one running test.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace stamo {

/// The folders test_temp_dir made in this process; removed when the process ends (each test that
/// ctest runs is its own process), so that none outlives its test however the test ends.
struct TestTempDirs {
  std::vector<std::filesystem::path> dirs;
  ~TestTempDirs() {
    std::error_code ec;
    for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
  }
  static TestTempDirs& instance() {
    static TestTempDirs made;
    return made;
  }
};

/// A fresh, empty folder in the system temp folder owned by the running test alone: its name holds
/// the test suite, the test name, `tag` and the process id, so tests run at once (`ctest -j` runs
/// each test in its own process; two checkouts may test at the same time) never share a folder.
/// A folder of that name left by an earlier run is replaced. Removed at the latest when the process
/// ends; the caller may remove it sooner.
inline std::filesystem::path test_temp_dir(const std::string& tag = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = "stamo_test_";
  name += info ? std::string(info->test_suite_name()) + "." + info->name() : std::string("no_test");
  if (!tag.empty()) name += "_" + tag;
  name += "_" + std::to_string(::getpid());
  for (char& c : name)
    if (c == '/' || c == '\\' || c == ' ') c = '_';  // parameterised names hold '/'
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  TestTempDirs::instance().dirs.push_back(dir);
  return dir;
}

}  // namespace stamo
