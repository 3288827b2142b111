#include "teleop/net/dist_table.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "teleop/core/error.hpp"
#include "test_util.hpp"

namespace teleop::net {
namespace {

using ::testing::HasSubstr;
using testing::write_file;

TEST(Tabledist, ZeroSigmaIsMu) { EXPECT_EQ(tabledist(1000, 0, 12345, nullptr), 1000); }

TEST(Tabledist, UniformMatchesKernelFormula) {
  // ((rnd % (2 sigma)) + mu) - sigma
  EXPECT_EQ(tabledist(1000, 100, 0, nullptr), 900);
  EXPECT_EQ(tabledist(1000, 100, 199, nullptr), 1099);
  EXPECT_EQ(tabledist(1000, 100, 200, nullptr), 900);
  EXPECT_EQ(tabledist(1000, 100, 0xFFFFFFFFU, nullptr), 1000 + static_cast<std::int64_t>(0xFFFFFFFFULL % 200) - 100);
}

TEST(Tabledist, TableScalesBySigmaWithKernelRounding) {
  DistTable t{"test", "test.dist", {8192, -8192, 4096, 0}};
  // t = +1.0: x = (10000 % 8192) * 8192 + 4096 -> 1808; + 1 * 8192 + mu
  EXPECT_EQ(tabledist(50'000, 10'000, 0, &t), 60'000);
  EXPECT_EQ(tabledist(50'000, 10'000, 1, &t), 40'000);  // truncation toward zero after -4096
  EXPECT_EQ(tabledist(50'000, 3, 2, &t), 50'002);       // 1.5 rounds half up to 2
  EXPECT_EQ(tabledist(50'000, 10'000, 3, &t), 50'000);
  EXPECT_EQ(tabledist(50'000, 10'000, 5, &t), 40'000);  // rnd % size
}

TEST(DistTable, ParsesTcFormat) {
  const auto d = parse_dist_table("# comment\n 1 -2 3\n\n0x10 -32768 32767\n", "x", "x.dist");
  EXPECT_EQ(d.table, (std::vector<std::int16_t>{1, -2, 3, 16, -32768, 32767}));
}

TEST(DistTable, MalformedLineNamesFileAndLine) {
  try {
    parse_dist_table("# c\n1 2\n3 x 4\n", "bad", "/tmp/bad.dist");
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/tmp/bad.dist:3"));
    EXPECT_THAT(e.what(), HasSubstr("x"));
  }
  EXPECT_THROW(parse_dist_table("40000\n", "bad", "b.dist"), core::ConfigError);
  EXPECT_THROW(parse_dist_table("# only comments\n", "bad", "b.dist"), core::ConfigError);
}

TEST(DistTable, LoadsShippedTables) {
  TELEOP_REQUIRE_CAPABILITY(testing::need_tc_tables());
  for (const char* name : {"normal", "pareto", "paretonormal"}) {
    const auto d = load_dist_table(name);
    EXPECT_EQ(d.table.size(), 4096U) << name;
    EXPECT_EQ(d.name, name);
  }
  EXPECT_EQ(load_dist_table("normal").table.front(), -32768);  // the table's first entry
}

TEST(DistTable, MissingTableIsAClearConfigError) {
  const test_support::TempDir scratch("net");
  const auto& dir = scratch.path;
  try {
    load_dist_table("normal", dir);
    FAIL() << "no throw";
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("normal.dist"));
    EXPECT_THAT(e.what(), HasSubstr(dir.string()));
    EXPECT_THAT(e.what(), HasSubstr("TELEOP_TC_DIST_DIR"));
  }
}

TEST(DistTable, EnvOverrideIsTheOnlyPlaceSearched) {
  const test_support::TempDir scratch("net");
  const auto& dir = scratch.path;
  write_file(dir / "normal.dist", "# mine\n100 200\n");
  ::setenv("TELEOP_TC_DIST_DIR", dir.c_str(), 1);
  const auto dirs = tc_dist_dirs();
  const auto d = load_dist_table("normal");
  const bool pareto_missing = [&] {
    try {
      load_dist_table("pareto");
    } catch (const core::ConfigError&) {
      return true;
    }
    return false;
  }();
  ::unsetenv("TELEOP_TC_DIST_DIR");
  ASSERT_EQ(dirs.size(), 1U);
  EXPECT_EQ(dirs[0], dir);
  EXPECT_EQ(d.table, (std::vector<std::int16_t>{100, 200}));
  EXPECT_TRUE(pareto_missing) << "an explicit override must not fall back to the system tables";
}

TEST(DistTable, DefaultSearchCoversBothLayouts) {
  ::unsetenv("TELEOP_TC_DIST_DIR");
  const auto dirs = tc_dist_dirs();
  auto has = [&](const char* p) { return std::find(dirs.begin(), dirs.end(), std::filesystem::path(p)) != dirs.end(); };
  EXPECT_TRUE(has("/usr/lib/tc"));
  if (std::filesystem::is_directory("/usr/lib/x86_64-linux-gnu/tc")) {
    EXPECT_TRUE(has("/usr/lib/x86_64-linux-gnu/tc"));
  }
}

}  // namespace
}  // namespace teleop::net
