#include "teleop/dds/qos.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "teleop/core/error.hpp"

namespace teleop::dds {
namespace {

using ::testing::HasSubstr;

TEST(Qos, NamedProfiles) {
  const QosProfile udp = parse_qos_profile("udp");
  EXPECT_EQ(udp.kind, QosKind::Udp);
  EXPECT_EQ(udp.depth, 1);
  EXPECT_GT(udp.deadline_ms, 0.0);
  EXPECT_GT(udp.lease_ms, 0.0);
  const QosProfile rel = parse_qos_profile("reliable");
  EXPECT_EQ(rel.kind, QosKind::Reliable);
  EXPECT_GE(rel.depth, 1);
  EXPECT_EQ(to_string(QosKind::Udp), "udp");
  EXPECT_EQ(to_string(QosKind::Reliable), "reliable");
}

TEST(Qos, UnknownNameListsTheAllowedOnes) {
  try {
    (void)parse_qos_profile("tcp");
    FAIL() << "expected ConfigError";
  } catch (const core::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("dds.qos"));
    EXPECT_THAT(e.what(), HasSubstr("'tcp'"));
    EXPECT_THAT(e.what(), HasSubstr("udp"));
    EXPECT_THAT(e.what(), HasSubstr("reliable"));
  }
  EXPECT_THROW((void)parse_qos_profile(""), core::ConfigError);
  EXPECT_THROW((void)parse_qos_profile("UDP"), core::ConfigError);  // names are exact
}

TEST(Qos, MakeSetsAndValidatesNumbers) {
  const QosProfile p = make_qos_profile("reliable", 5.0, 15.0, 32);
  EXPECT_EQ(p.depth, 32);
  EXPECT_DOUBLE_EQ(p.deadline_ms, 5.0);
  EXPECT_DOUBLE_EQ(p.lease_ms, 15.0);
  // udp keeps depth 1 whatever is asked: keep-last 1 is what makes it udp.
  EXPECT_EQ(make_qos_profile("udp", 5.0, 15.0, 32).depth, 1);
}

TEST(Qos, RejectsNonPositiveDeadlineLeaseDepthNamingTheKey) {
  auto key_of = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const core::ParamError& e) {
      return e.key();
    }
    return "no error";
  };
  EXPECT_EQ(key_of([] { (void)make_qos_profile("udp", 0.0, 50.0); }), "dds.deadline_ms");
  EXPECT_EQ(key_of([] { (void)make_qos_profile("udp", -1.0, 50.0); }), "dds.deadline_ms");
  EXPECT_EQ(key_of([] { (void)make_qos_profile("udp", 20.0, 0.0); }), "dds.lease_ms");
  EXPECT_EQ(key_of([] { (void)make_qos_profile("udp", 20.0, std::nan("")); }), "dds.lease_ms");
  EXPECT_EQ(key_of([] { (void)make_qos_profile("reliable", 20.0, 50.0, 0); }), "dds.depth");
  QosProfile bad = parse_qos_profile("udp");
  bad.deadline_ms = 0.0;
  EXPECT_THROW((void)make_endpoint_qos(bad), core::ParamError);
}

TEST(Qos, EndpointQosCarriesTheProfile) {
  const QosPtr q = make_endpoint_qos(make_qos_profile("reliable", 20.0, 50.0, 4));
  dds_reliability_kind_t rk{};
  dds_duration_t blocking = 0;
  ASSERT_TRUE(dds_qget_reliability(q.get(), &rk, &blocking));
  EXPECT_EQ(rk, DDS_RELIABILITY_RELIABLE);
  dds_history_kind_t hk{};
  int32_t depth = 0;
  ASSERT_TRUE(dds_qget_history(q.get(), &hk, &depth));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 4);
  dds_duration_t deadline = 0;
  ASSERT_TRUE(dds_qget_deadline(q.get(), &deadline));
  EXPECT_EQ(deadline, DDS_MSECS(20));
  dds_liveliness_kind_t lk{};
  dds_duration_t lease = 0;
  ASSERT_TRUE(dds_qget_liveliness(q.get(), &lk, &lease));
  EXPECT_EQ(lk, DDS_LIVELINESS_AUTOMATIC);
  EXPECT_EQ(lease, DDS_MSECS(50));
  dds_durability_kind_t dk{};
  ASSERT_TRUE(dds_qget_durability(q.get(), &dk));
  EXPECT_EQ(dk, DDS_DURABILITY_VOLATILE);

  const QosPtr u = make_endpoint_qos(parse_qos_profile("udp"));
  ASSERT_TRUE(dds_qget_reliability(u.get(), &rk, &blocking));
  EXPECT_EQ(rk, DDS_RELIABILITY_BEST_EFFORT);
  ASSERT_TRUE(dds_qget_history(u.get(), &hk, &depth));
  EXPECT_EQ(depth, 1);
  // The reader keeps more, so that a late cycle still counts what arrived; best effort stays.
  const QosPtr ur = make_reader_qos(parse_qos_profile("udp"));
  ASSERT_TRUE(dds_qget_history(ur.get(), &hk, &depth));
  EXPECT_EQ(hk, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, kUdpReaderDepth);
  ASSERT_TRUE(dds_qget_reliability(ur.get(), &rk, &blocking));
  EXPECT_EQ(rk, DDS_RELIABILITY_BEST_EFFORT);
  const QosPtr rr = make_reader_qos(make_qos_profile("reliable", 20.0, 50.0, 4));
  ASSERT_TRUE(dds_qget_history(rr.get(), &hk, &depth));
  EXPECT_EQ(depth, 4);
}

TEST(Qos, PartitionQosHoldsOneName) {
  const QosPtr q = make_partition_qos("m2s.tx");
  uint32_t n = 0;
  char** ps = nullptr;
  ASSERT_TRUE(dds_qget_partition(q.get(), &n, &ps));
  ASSERT_EQ(n, 1u);
  EXPECT_STREQ(ps[0], "m2s.tx");
  for (uint32_t i = 0; i < n; ++i) dds_free(ps[i]);
  dds_free(ps);
  const QosPtr none = make_partition_qos("");
  EXPECT_FALSE(dds_qget_partition(none.get(), &n, &ps));  // default partition: nothing set
}

}  // namespace
}  // namespace teleop::dds
