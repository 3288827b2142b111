#include "teleop/core/file.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "teleop/core/error.hpp"
#include "temp_dir.hpp"

namespace core = teleop::core;
namespace fs = std::filesystem;
using teleop::test_support::TempDir;

namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int files_in(const fs::path& dir) { return static_cast<int>(std::distance(fs::directory_iterator(dir), fs::directory_iterator())); }

}  // namespace

TEST(WriteFileAtomic, WritesTheTextReadableByOthersAndLeavesNoTemporary) {
  TempDir d("file");
  const std::string p = d.str("metrics.json");
  core::write_file_atomic(p, "{}\n");
  core::write_file_atomic(p, "{\"a\": 1}\n");  // replaces
  EXPECT_EQ(read_all(p), "{\"a\": 1}\n");
  struct stat st{};
  ASSERT_EQ(::stat(p.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u) << "results are read by other users of the lab machine";
  EXPECT_EQ(files_in(d.path), 1) << "no temporary file left beside it";
}

// Two processes given one --out write config.yaml at the same moment (a by-hand master and slave
// on one machine; CI run of 6938b96 failed on this with a shared PATH.tmp: "cannot rename").
TEST(WriteFileAtomic, TwoProcessesWritingOnePathNeverFailAndLeaveOneWholeText) {
  TempDir d("file");
  const std::string p = d.str("config.yaml");
  const std::string a(4096, 'a'), b(8192, 'b');
  constexpr int kWrites = 300;
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    int rc = 0;
    for (int i = 0; i < kWrites; ++i) {
      try {
        core::write_file_atomic(p, b);
      } catch (const core::ConfigError&) {
        rc = 1;
      }
    }
    ::_exit(rc);
  }
  int failures = 0;
  for (int i = 0; i < kWrites; ++i) {
    try {
      core::write_file_atomic(p, a);
    } catch (const core::ConfigError& e) {
      if (failures++ == 0) ADD_FAILURE() << e.what();
    }
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "the other writer failed";
  EXPECT_EQ(failures, 0);
  const std::string got = read_all(p);
  EXPECT_TRUE(got == a || got == b) << "a mixed or partial file of " << got.size() << " bytes";
  EXPECT_EQ(files_in(d.path), 1) << "no temporary file left beside it";
}

TEST(WriteFileAtomic, AMissingDirectoryIsAnErrorNamingTheFile) {
  TempDir d("file");
  const std::string p = d.str("no/such/dir/metrics.json");
  try {
    core::write_file_atomic(p, "x");
    FAIL() << "expected ConfigError";
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), testing::HasSubstr(p));
    EXPECT_THAT(e.what(), testing::HasSubstr("No such file or directory"));
  }
}
