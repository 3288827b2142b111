#include "teleop/core/csv_logger.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "teleop/core/error.hpp"
#include "teleop/core/time.hpp"

namespace core = teleop::core;

namespace {

std::string temp_path(const std::string& name) {
  return testing::TempDir() + "csv_logger_test_" + std::to_string(getpid()) + "_" + name + ".csv";
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Splits a file into lines; `complete` is false if the file does not end with '\n'.
std::vector<std::string> lines_of(const std::string& text, bool* complete = nullptr) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t nl = text.find('\n', start);
    if (nl == std::string::npos) {
      out.push_back(text.substr(start));
      if (complete) *complete = false;
      return out;
    }
    out.push_back(text.substr(start, nl - start));
    start = nl + 1;
  }
  if (complete) *complete = true;
  return out;
}

// Parses one CSV line of doubles; false if any field is not a complete number.
bool parse_row(const std::string& line, std::vector<double>& out) {
  out.clear();
  const char* p = line.c_str();
  for (;;) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(p, &end);
    if (end == p) return false;
    out.push_back(v);
    if (*end == '\0') return true;
    if (*end != ',') return false;
    p = end + 1;
  }
}

bool same_double(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::memcmp(&a, &b, sizeof a) == 0;  // bit-exact, so -0.0 != 0.0
}

}  // namespace

TEST(CsvLogger, WritesHeaderAndEveryRowInOrderWithExactValues) {
  const auto path = temp_path("exact");
  const std::vector<double> specials{0.1,   1.0 / 3.0, -1e-300, 1e300, 5e-324, M_PI, -0.0, 42.0,
                                     1e16, 123456789.123456789, std::numeric_limits<double>::infinity(),
                                     -std::numeric_limits<double>::infinity(),
                                     std::numeric_limits<double>::quiet_NaN(),
                                     std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest()};
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < 1000; ++i) {
    rows.push_back({static_cast<double>(i), specials[static_cast<std::size_t>(i) % specials.size()],
                    std::sin(i * 0.001) * 1e-3});
  }
  {
    core::CsvLogger log(path, {"t_s", "x_m", "f_N"}, 4096, 20);
    for (const auto& r : rows) ASSERT_TRUE(log.log(r));
    log.close();
    EXPECT_EQ(log.written(), rows.size());
    EXPECT_EQ(log.dropped(), 0u);
    EXPECT_EQ(log.write_error(), 0);
  }
  bool complete = false;
  const auto lines = lines_of(slurp(path), &complete);
  EXPECT_TRUE(complete);
  ASSERT_EQ(lines.size(), rows.size() + 1);
  EXPECT_EQ(lines[0], "t_s,x_m,f_N");
  std::vector<double> parsed;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_TRUE(parse_row(lines[i + 1], parsed)) << lines[i + 1];
    ASSERT_EQ(parsed.size(), 3u);
    for (std::size_t c = 0; c < 3; ++c) {
      EXPECT_TRUE(same_double(parsed[c], rows[i][c])) << "row " << i << " col " << c << ": " << lines[i + 1];
    }
  }
  std::remove(path.c_str());
}

TEST(CsvLogger, WrongRowSizeIsADropNotACorruptLine) {
  const auto path = temp_path("width");
  core::CsvLogger log(path, {"a", "b", "c"});
  EXPECT_FALSE(log.log({1.0, 2.0}));
  EXPECT_FALSE(log.log({1.0, 2.0, 3.0, 4.0}));
  EXPECT_TRUE(log.log({1.0, 2.0, 3.0}));
  log.close();
  EXPECT_EQ(log.dropped(), 2u);
  EXPECT_EQ(log.written(), 1u);
  EXPECT_EQ(slurp(path), "a,b,c\n1,2,3\n");
  EXPECT_FALSE(log.log({1.0, 2.0, 3.0}));  // after close
  EXPECT_EQ(log.dropped(), 3u);
  log.close();  // idempotent
  std::remove(path.c_str());
}

TEST(CsvLogger, FullRingDropsAndCountsWithoutCorruption) {
  const auto path = temp_path("full");
  constexpr int kRows = 100;
  std::uint64_t refused = 0;
  core::CsvLogger log(path, {"i", "v"}, 4, 10000);  // writer wakes rarely: the ring fills
  for (int i = 0; i < kRows; ++i) {
    if (!log.log({static_cast<double>(i), -static_cast<double>(i)})) ++refused;
  }
  EXPECT_EQ(log.dropped(), refused);
  EXPECT_GT(refused, 0u);
  log.close();
  EXPECT_EQ(log.written() + log.dropped(), static_cast<std::uint64_t>(kRows));
  EXPECT_GE(log.written(), 4u);  // the first `capacity` rows always fit

  bool complete = false;
  const auto lines = lines_of(slurp(path), &complete);
  EXPECT_TRUE(complete);
  ASSERT_EQ(lines.size(), log.written() + 1);
  EXPECT_EQ(lines[0], "i,v");
  double prev = -1;
  std::vector<double> r;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    ASSERT_TRUE(parse_row(lines[k], r));
    ASSERT_EQ(r.size(), 2u);
    EXPECT_GT(r[0], prev);  // order kept; drops only leave gaps
    EXPECT_EQ(r[1], -r[0]);
    prev = r[0];
  }
  std::remove(path.c_str());
}

TEST(CsvLogger, RowsReachTheFileWithoutClose) {
  const auto path = temp_path("periodic");
  core::CsvLogger log(path, {"i"}, 1024, 10);
  for (int i = 0; i < 10; ++i) log.log({static_cast<double>(i)});
  // Bounded wait (generous, the machine is shared): the writer must flush on its own.
  std::size_t n = 0;
  for (int k = 0; k < 500 && n != 11; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    n = lines_of(slurp(path)).size();
  }
  EXPECT_EQ(n, 11u);
  EXPECT_EQ(log.written(), 10u);
  std::remove(path.c_str());
}

TEST(CsvLogger, DestructorDrainsEverything) {
  const auto path = temp_path("dtor");
  {
    core::CsvLogger log(path, {"i"}, 1 << 12, 100000);
    for (int i = 0; i < 3000; ++i) ASSERT_TRUE(log.log({static_cast<double>(i)}));
  }
  EXPECT_EQ(lines_of(slurp(path)).size(), 3001u);
  std::remove(path.c_str());
}

TEST(CsvLogger, OpenFailureNamesPathAndReason) {
  const std::string path = "/nonexistent-dir-for-teleop-test/x.csv";
  try {
    core::CsvLogger log(path, {"a"});
    FAIL();
  } catch (const core::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(std::strerror(ENOENT)), std::string::npos) << what;
  }
}

TEST(CsvLogger, BadParametersAreRejectedByKey) {
  const auto path = temp_path("params");
  auto key_of = [&](auto&& make) -> std::string {
    try {
      make();
    } catch (const core::ParamError& e) {
      return e.key();
    }
    return "";
  };
  EXPECT_EQ(key_of([&] { core::CsvLogger l(path, {}); }), "columns");
  EXPECT_EQ(key_of([&] { core::CsvLogger l(path, {"a,b"}); }), "columns");
  EXPECT_EQ(key_of([&] { core::CsvLogger l(path, {"a"}, 0); }), "capacity_rows");
  EXPECT_EQ(key_of([&] { core::CsvLogger l(path, {"a"}, 16, 0); }), "flush_ms");
  std::remove(path.c_str());
}

TEST(CsvLogger, SigkillLeavesOnlyCompleteRecentLines) {
  const auto path = temp_path("sigkill");
  constexpr int kFlushMs = 50;
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(ready[0]);
    core::CsvLogger log(path, {"t_s", "i", "x"}, 1 << 16, kFlushMs);
    for (std::uint64_t i = 0;; ++i) {
      const double t = core::ns_to_s(core::mono_ns());  // CLOCK_MONOTONIC: same clock as the parent
      log.log({t, static_cast<double>(i), std::sin(static_cast<double>(i)) * 1e-7});
      if (i == 10) {
        const char c = 1;
        if (write(ready[1], &c, 1) != 1) _exit(3);
      }
      const timespec ts{0, 100'000};  // ~10 kHz
      nanosleep(&ts, nullptr);
    }
  }
  ::close(ready[1]);
  char c = 0;
  ASSERT_EQ(read(ready[0], &c, 1), 1);
  ::close(ready[0]);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const double kill_t = core::ns_to_s(core::mono_ns());
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));

  bool complete = false;
  const auto lines = lines_of(slurp(path), &complete);
  EXPECT_TRUE(complete) << "file ends in the middle of a line";
  ASSERT_GE(lines.size(), 2u) << "nothing was flushed before the kill";
  EXPECT_EQ(lines[0], "t_s,i,x");
  std::vector<double> r;
  double prev_i = -1, last_t = 0;
  for (std::size_t k = 1; k < lines.size(); ++k) {
    ASSERT_TRUE(parse_row(lines[k], r)) << "line " << k << ": '" << lines[k] << "'";
    ASSERT_EQ(r.size(), 3u) << "line " << k;
    EXPECT_GT(r[1], prev_i);
    prev_i = r[1];
    last_t = r[0];
  }
  // At most ~flush_ms of rows is lost; 250 ms of margin for a busy machine.
  EXPECT_GE(last_t, kill_t - kFlushMs * 1e-3 - 0.25) << "last row too old: periodic flush not working";
  std::remove(path.c_str());
}
