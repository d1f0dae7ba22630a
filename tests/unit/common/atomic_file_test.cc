// AtomicFile and friends: whole content or nothing at the destination, existing outputs refused
// without force (also when they appear during the write), no temporary file left behind.
#include "stamo/common/atomic_file.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "stamo/common/fault.h"

namespace fs = std::filesystem;
using namespace stamo;

namespace {

fs::path scratch() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(STAMO_BINARY_DIR) / "test-scratch" / "atomic_file_test" /
                     (std::string(info->test_suite_name()) + "." + info->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Names in `d` other than `keep`.
std::vector<std::string> others(const fs::path& d, const std::string& keep = "") {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(d))
    if (e.path().filename() != keep) out.push_back(e.path().filename().string());
  return out;
}

AtomicWriteOptions forced() {
  AtomicWriteOptions o;
  o.force = true;
  return o;
}

}  // namespace

TEST(AtomicFile, WritesTheWholeContentAndLeavesNoTemporaryFile) {
  const fs::path d = scratch();
  write_file_atomic(d / "sub" / "out.json", "{\"a\": 1}\n");
  EXPECT_EQ(slurp(d / "sub" / "out.json"), "{\"a\": 1}\n");
  EXPECT_TRUE(others(d / "sub", "out.json").empty());
}

TEST(AtomicFile, RefusesAnExistingOutputNamingItAndTheFlag) {
  const fs::path d = scratch();
  write_file_atomic(d / "out.txt", "old");
  try {
    write_file_atomic(d / "out.txt", "new");
    FAIL() << "replaced without force";
  } catch (const OutputExistsError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find((d / "out.txt").string()), std::string::npos) << msg;
    EXPECT_NE(msg.find("--force"), std::string::npos) << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  EXPECT_EQ(slurp(d / "out.txt"), "old");
  EXPECT_TRUE(others(d, "out.txt").empty());
  AtomicWriteOptions o;
  o.force_flag = "--overwrite";
  try {
    write_file_atomic(d / "out.txt", "new", o);
    FAIL() << "replaced without force";
  } catch (const std::invalid_argument& e) {  // a usage error for the CLI
    EXPECT_NE(std::string(e.what()).find("--overwrite"), std::string::npos) << e.what();
  }
}

TEST(AtomicFile, ForceReplacesTheOutput) {
  const fs::path d = scratch();
  write_file_atomic(d / "out.txt", "old");
  write_file_atomic(d / "out.txt", "new content", forced());
  EXPECT_EQ(slurp(d / "out.txt"), "new content");
  EXPECT_TRUE(others(d, "out.txt").empty());
}

TEST(AtomicFile, AnOutputThatAppearsDuringTheWriteIsNotReplaced) {
  const fs::path d = scratch();
  AtomicFile f(d / "out.txt");
  f.write("mine");
  std::ofstream(d / "out.txt") << "someone else's";  // created after the check, before the rename
  EXPECT_THROW(f.commit(), OutputExistsError);
  EXPECT_EQ(slurp(d / "out.txt"), "someone else's");
  EXPECT_TRUE(others(d, "out.txt").empty()) << "temporary file left";
}

TEST(AtomicFile, AnUncommittedFileLeavesNothing) {
  const fs::path d = scratch();
  {
    AtomicFile f(d / "out.bin");
    f.write("partial");
    EXPECT_TRUE(fs::exists(f.temp_path()));
  }
  EXPECT_TRUE(others(d).empty());
  EXPECT_THROW(write_file_atomic_with(d / "x.bin", [](const fs::path&) { throw std::runtime_error("writer failed"); }),
               std::runtime_error);
  EXPECT_TRUE(others(d).empty());
}

TEST(AtomicFile, TemporaryNameIsUniqueHiddenInTheSameFolderAndKeepsTheExtension) {
  const fs::path d = scratch();
  AtomicFile a(d / "pic.png"), b(d / "pic.png");
  EXPECT_NE(a.temp_path(), b.temp_path());
  EXPECT_EQ(a.temp_path().parent_path(), d);
  EXPECT_EQ(a.temp_path().extension(), ".png");
  EXPECT_EQ(a.temp_path().filename().string().front(), '.');
  EXPECT_TRUE(is_atomic_temp_name(a.temp_path().filename().string()));
  EXPECT_FALSE(is_atomic_temp_name("pic.png"));
  EXPECT_FALSE(is_atomic_temp_name(".hidden.tmp"));
}

TEST(AtomicFile, WriterByPathWorksOnTheTemporaryFile) {
  const fs::path d = scratch();
  write_file_atomic_with(d / "m.pt", [](const fs::path& tmp) {
    EXPECT_EQ(tmp.extension(), ".pt");
    std::ofstream(tmp, std::ios::binary | std::ios::trunc) << "weights";
  });
  EXPECT_EQ(slurp(d / "m.pt"), "weights");
}

TEST(CheckOutput, RefusesFilesFoldersAndDanglingLinksUnlessForced) {
  const fs::path d = scratch();
  EXPECT_NO_THROW(check_output(d / "free", false));
  std::ofstream(d / "f") << "x";
  fs::create_directory(d / "dir");
  fs::create_symlink(d / "nowhere", d / "link");
  for (const char* n : {"f", "dir", "link"}) {
    EXPECT_THROW(check_output(d / n, false), OutputExistsError) << n;
    EXPECT_NO_THROW(check_output(d / n, true)) << n;
  }
}

TEST(RenameNoReplace, RenamesOnlyOntoAFreeName) {
  const fs::path d = scratch();
  std::ofstream(d / "a") << "a";
  std::ofstream(d / "b") << "b";
  EXPECT_FALSE(rename_no_replace(d / "a", d / "b"));
  EXPECT_EQ(slurp(d / "b"), "b");
  EXPECT_TRUE(rename_no_replace(d / "a", d / "c"));
  EXPECT_EQ(slurp(d / "c"), "a");
  EXPECT_FALSE(fs::exists(d / "a"));
}

TEST(ReadFileCapped, RefusesALargerFileBeforeReadingIt) {
  const fs::path d = scratch();
  std::ofstream(d / "big") << std::string(1000, 'x');
  EXPECT_EQ(read_file_capped(d / "big", 1000).size(), 1000u);
  try {
    (void)read_file_capped(d / "big", 999, "manifest");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("1000 bytes"), std::string::npos) << msg;
    EXPECT_NE(msg.find("999"), std::string::npos) << msg;
    EXPECT_NE(msg.find("manifest"), std::string::npos) << msg;
  }
  EXPECT_THROW((void)read_file_capped(d, 10), std::runtime_error) << "a folder is not a file";
}

TEST(FaultPointDeathTest, AbortsOnlyAtTheNamedPoint) {
  ::testing::FLAGS_gtest_death_test_style = "threadsafe";
  ::unsetenv(kFaultEnvVar);
  fault_point("x.y");  // no variable: nothing happens
  EXPECT_DEATH(
      {
        ::setenv(kFaultEnvVar, "a.b,x.y", 1);
        fault_point("x.y");
      },
      "fault injected at x.y");
  EXPECT_DEATH(
      {
        ::setenv(kFaultEnvVar, "x.y#3", 1);
        fault_point("x.y");
        fault_point("x.y");
        fprintf(stderr, "passed two\n");
        fault_point("x.y");
      },
      "passed two\n.*fault injected at x.y");
  ::setenv(kFaultEnvVar, "a.b,x.yz", 1);
  fault_point("x.y");  // not in the list
  ::unsetenv(kFaultEnvVar);
}

TEST(AtomicWriteOptions, ValidateRefusesAnEmptyOrOverlongForceFlag) {
  EXPECT_NO_THROW(AtomicWriteOptions{}.validate());
  AtomicWriteOptions o;
  o.force_flag = "";
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_THROW(AtomicFile("x.txt", o), std::invalid_argument);
  o.force_flag = std::string(65, 'f');
  EXPECT_THROW(o.validate(), std::invalid_argument);
}
