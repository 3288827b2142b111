// StatusLine on hand-made logs: node states, faults counted on entry into safe, sequence gaps
// (slave saw seq 1..10 but 4 and 5 never: 2 of 10 = 20 %), RTT p50, plain lines when not a TTY.
#include "teleop/runner/status.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>

#include "temp_dir.hpp"

namespace teleop::runner {
namespace {

using testing::HasSubstr;

TEST(StatusLine, StatesFaultsGapsRtt) {
  teleop::test_support::TempDir d("status");
  {
    std::ofstream m(d.str("master.csv"));
    m << "t_s,state,rtt_ms,r_seq\n";
    for (int i = 0; i < 10; ++i) m << i * 1e-3 << "," << (i < 8 ? 2 : 4) << "," << (i % 2 ? 1.0 : 3.0) << "," << i + 1 << "\n";
    std::ofstream s(d.str("slave.csv"));
    s << "t_s,state,rtt_ms,r_seq\n";
    for (int q : {1, 2, 3, 6, 7, 8, 9, 10}) s << q * 1e-3 << ",2,nan," << q << "\n";
  }
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* out = open_memstream(&buf, &len);
  StatusLine st(d.str(), 10.0, /*tty=*/false, out, 0.0);
  st.update(1.0);
  std::fclose(out);
  const std::string printed(buf, len);
  free(buf);
  EXPECT_THAT(printed, HasSubstr("[status] t "));
  EXPECT_THAT(printed, HasSubstr("master safe"));
  EXPECT_THAT(printed, HasSubstr("slave engaged"));
  EXPECT_THAT(printed, HasSubstr("seq gaps m2s 20.0% s2m 0.0%"));
  EXPECT_THAT(printed, HasSubstr("rtt p50 2 ms"));  // median of five 1s and five 3s
  EXPECT_THAT(printed, HasSubstr("faults 1"));
  EXPECT_EQ(st.master().faults, 1u);
}

std::string capture(bool tty, double period_s, const std::function<void(SweepStatus&)>& fn) {
  char* buf = nullptr;
  std::size_t len = 0;
  std::FILE* out = open_memstream(&buf, &len);
  {
    SweepStatus st(10, 2, 8, tty, out, period_s);
    fn(st);
    st.finish();
  }
  std::fclose(out);
  std::string printed(buf, len);
  free(buf);
  return printed;
}

// The sweep's line: 2 done before + 2 now of 10, 2 running, 1 failed, 20 s for 2 points -> 6 left
// take 60 s. Plain lines only every period; a TTY rewrites one line and ends it with a newline.
TEST(SweepStatus, CountsAndEta) {
  const std::string plain = capture(false, 10.0, [](SweepStatus& st) {
    st.update(20.0, {2, 2, 1});
    st.update(25.0, {3, 2, 1});  // within the period: nothing
    st.update(31.0, {3, 2, 1});
  });
  EXPECT_THAT(plain, HasSubstr("[sweep] [4/10]  40%  running 2  failed 1  elapsed 00:20  ETA 01:00\n"));
  EXPECT_THAT(plain, HasSubstr("[sweep] [5/10]  50%  running 2  failed 1  elapsed 00:31"));
  EXPECT_EQ(std::count(plain.begin(), plain.end(), '\n'), 2);
  const std::string tty = capture(true, 10.0, [](SweepStatus& st) {
    st.update(0.0, {0, 2, 0});
    st.update(0.3, {0, 2, 0});
  });
  EXPECT_THAT(tty, HasSubstr("\r\033[K[2/10]  20%  running 2  failed 0  elapsed 00:00  ETA --:--"));
  EXPECT_EQ(std::count(tty.begin(), tty.end(), '\r'), 2);
  EXPECT_EQ(tty.back(), '\n');
  const std::string done = capture(false, 10.0, [](SweepStatus& st) { st.update(5.0, {8, 0, 0}, true); });
  EXPECT_THAT(done, HasSubstr("[10/10] 100%  running 0  failed 0  elapsed 00:05  ETA 00:00"));
}

}  // namespace
}  // namespace teleop::runner
