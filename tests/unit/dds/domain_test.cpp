#include "teleop/dds/domain.hpp"

#include <gtest/gtest.h>

#include <set>

#include "teleop/core/error.hpp"

namespace teleop::dds {
namespace {

TEST(Domain, AutoIdStaysInRangeAndIsDeterministic) {
  std::set<std::uint32_t> seen;
  for (std::uint64_t s = 0; s < 5000; ++s) {
    const std::uint32_t d = auto_domain_id(s);
    ASSERT_GE(d, kAutoDomainMin);
    ASSERT_LE(d, kAutoDomainMax);
    seen.insert(d);
  }
  EXPECT_EQ(auto_domain_id(42), auto_domain_id(42));
  EXPECT_EQ(auto_domain_id(~0ULL), auto_domain_id(~0ULL));
  // Sequential session ids must spread (not all runs of a sweep on one domain).
  EXPECT_GT(seen.size(), 200u);
  EXPECT_NE(auto_domain_id(1), auto_domain_id(2));
}

TEST(Domain, ExplicitIdsAreValidated) {
  EXPECT_EQ(validate_domain_id(0), 0u);
  EXPECT_EQ(validate_domain_id(232), 232u);
  try {
    (void)validate_domain_id(233);
    FAIL() << "expected ParamError";
  } catch (const core::ParamError& e) {
    EXPECT_EQ(e.key(), "dds.domain_id");
    EXPECT_NE(std::string(e.what()).find("233"), std::string::npos);
  }
  EXPECT_THROW((void)validate_domain_id(-1), core::ParamError);
}

}  // namespace
}  // namespace teleop::dds
