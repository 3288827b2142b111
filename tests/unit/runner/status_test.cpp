// StatusLine on hand-made logs: node states, faults counted on entry into safe, sequence gaps
// (slave saw seq 1..10 but 4 and 5 never: 2 of 10 = 20 %), RTT p50, plain lines when not a TTY.
#include "teleop/runner/status.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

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

}  // namespace
}  // namespace teleop::runner
