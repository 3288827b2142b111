#include "teleop/dds/participant.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>

#include "dds_test_util.hpp"
#include "teleop/core/error.hpp"
#include "teleop/dds/config_xml.hpp"

namespace teleop::dds {
namespace {

TEST(Participant, CreatesOnAPrivateDomainWithTheLocalhostConfig) {
  const std::uint32_t d = test::private_domain();
  Participant pp(d, localhost_config_xml());
  EXPECT_GT(pp.handle(), 0);
  EXPECT_EQ(pp.domain_id(), d);
  dds_domainid_t got = 0;
  ASSERT_EQ(dds_get_domainid(pp.handle(), &got), DDS_RETCODE_OK);
  EXPECT_EQ(got, d);
}

TEST(Participant, SameDomainSameConfigShares) {
  const std::uint32_t d = test::private_domain();
  const std::string xml = localhost_config_xml();
  Participant a(d, xml);
  {
    Participant b(d, xml);
    EXPECT_NE(a.handle(), b.handle());
  }
  // b's end must not take the shared domain (and so a) with it.
  dds_domainid_t got = 0;
  EXPECT_EQ(dds_get_domainid(a.handle(), &got), DDS_RETCODE_OK);
  Participant c(d, xml);  // and the domain can still be joined
  EXPECT_GT(c.handle(), 0);
}

TEST(Participant, SameDomainDifferentConfigIsAnError) {
  const std::uint32_t d = test::private_domain();
  Participant a(d, localhost_config_xml());
  NetConfig other = parse_net_profile("localhost");
  other.max_auto_participant_index = 5;
  EXPECT_THROW(Participant(d, cyclone_config_xml(other)), std::runtime_error);
}

TEST(Participant, DomainIsReleasedWithItsLastParticipant) {
  const std::uint32_t d = test::private_domain();
  { Participant a(d, localhost_config_xml()); }
  NetConfig other = parse_net_profile("localhost");
  other.max_auto_participant_index = 5;
  Participant b(d, cyclone_config_xml(other));  // a new config is fine once the old domain is gone
  EXPECT_GT(b.handle(), 0);
}

TEST(Participant, RejectsADomainIdOutOfRange) {
  try {
    Participant pp(233, localhost_config_xml());
    FAIL() << "expected ParamError";
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "dds.domain_id");
  }
}

TEST(Participant, ConfigCycloneRejectsThrowsWithItsReason) {
  const std::uint32_t d = test::private_domain();
  try {
    Participant pp(d, "<CycloneDDS><Domain id=\"any\"><General><NoSuchOption>1</NoSuchOption></General>"
                      "</Domain></CycloneDDS>");
    FAIL() << "expected runtime_error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("dds_create_domain"));
  }
}

TEST(Participant, MovesOwnership) {
  Participant a(test::private_domain(), localhost_config_xml());
  const dds_entity_t h = a.handle();
  Participant b(std::move(a));
  EXPECT_EQ(b.handle(), h);
  EXPECT_EQ(a.handle(), 0);  // NOLINT(bugprone-use-after-move): moved-from is empty by contract
}

TEST(Entity, DeletesOnDestruction) {
  Participant pp(test::private_domain(), localhost_config_xml());
  dds_entity_t raw = 0;
  {
    Entity ws(dds_create_waitset(pp.handle()));
    raw = ws.get();
    ASSERT_GT(raw, 0);
  }
  dds_entity_t parent = dds_get_parent(raw);
  EXPECT_LT(parent, 0);  // gone
}

TEST(CheckEntity, ThrowsWithTheRetcodeText) {
  try {
    (void)check_entity(DDS_RETCODE_BAD_PARAMETER, "dds_thing");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("dds_thing: "));
    EXPECT_THAT(e.what(), ::testing::HasSubstr(dds_strretcode(DDS_RETCODE_BAD_PARAMETER)));
  }
  EXPECT_EQ(check_entity(5, "ok"), 5);
}

}  // namespace
}  // namespace teleop::dds
