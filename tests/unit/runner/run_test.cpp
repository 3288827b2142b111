// apply_run_flags (`teleop run`'s flags as config overrides after --set) and its --view checks.
// The runs themselves are covered by tests/integration (virtual_test.cpp, reference_test.cpp, ...).
#include "teleop/runner/run.hpp"

#include <gtest/gtest.h>

#include <string>

#include "teleop/core/error.hpp"

using namespace teleop;

TEST(ApplyRunFlags, AppendsDurationNetemWordsAndAFreshSessionAfterTheSets) {
  runner::RunRequest req;
  req.overrides = {"a.b=1"};
  runner::RunFlags f;
  f.duration_s = 2.5;
  f.netem_m2s = "delay 20ms";
  runner::apply_run_flags(req, f);
  ASSERT_GE(req.overrides.size(), 4u);
  EXPECT_EQ(req.overrides.front(), "a.b=1");
  EXPECT_EQ(req.overrides[1], "experiment.duration_s=" + std::to_string(2.5));
  const std::string& session = req.overrides.back();
  ASSERT_EQ(session.rfind("experiment.session_id=", 0), 0u) << session;
  const std::string id = session.substr(session.find('=') + 1);
  EXPECT_NE(id, "0");
  EXPECT_EQ(id.find_first_not_of("0123456789"), std::string::npos) << id;
  EXPECT_EQ(req.view_port, -1);  // no --view: no view, and no faster log flush
  for (const auto& o : req.overrides) EXPECT_NE(o, "log.flush_ms=20");

  runner::RunRequest again;
  runner::apply_run_flags(again, {});
  EXPECT_EQ(again.overrides.size(), 1u);  // the session only
  EXPECT_NE(again.overrides.back(), session);
}

TEST(ApplyRunFlags, ViewDefaultsTo8080AndIsRefusedOutOfRangeOrVirtual) {
  runner::RunFlags f;
  f.view = true;
  runner::RunRequest req;
  runner::apply_run_flags(req, f);
  EXPECT_EQ(req.view_port, 8080);
  EXPECT_EQ(req.overrides.back(), "log.flush_ms=20");

  runner::RunRequest high;
  high.view_port = 70000;
  EXPECT_THROW(runner::apply_run_flags(high, f), core::ConfigError);
  runner::RunRequest virt;
  virt.is_virtual = true;
  EXPECT_THROW(runner::apply_run_flags(virt, f), core::ConfigError);
}
