#include "teleop/core/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

using teleop::core::ConfigError;
using teleop::core::ConfigNode;
using testing::HasSubstr;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

YAML::Node yaml(const std::string& s) { return teleop::core::load_yaml_string(s, "test.yaml"); }

}  // namespace

TEST(Config, MissingFileNamesThePath) {
  EXPECT_THAT(error_of([] { teleop::core::load_yaml_file("/nonexistent/x.yaml"); }),
              HasSubstr("/nonexistent/x.yaml"));
}

TEST(Config, MalformedYamlGivesLineAndColumn) {
  EXPECT_THAT(error_of([] { yaml("a: [1, 2\nb: 3\n"); }), HasSubstr("line"));
}

TEST(Config, UnknownKeyNamesFullPathAndAllowed) {
  auto root = yaml("master: {rat_hz: 5}\n");
  ConfigNode top(root, "");
  auto m = top.child("master");
  m.get_double("rate_hz", 1000, 0, 1e5);
  const auto msg = error_of([&] { m.finish(); });
  EXPECT_THAT(msg, HasSubstr("master.rat_hz"));
  EXPECT_THAT(msg, HasSubstr("rate_hz"));
}

TEST(Config, WrongTypeNamesKeyAndValue) {
  auto root = yaml("rate_hz: fast\n");
  ConfigNode n(root, "master");
  const auto msg = error_of([&] { n.get_double("rate_hz", 1, 0, 10); });
  EXPECT_THAT(msg, HasSubstr("master.rate_hz"));
  EXPECT_THAT(msg, HasSubstr("fast"));
}

TEST(Config, NanAndInfRejected) {
  auto root = yaml("kp: .nan\nki: .inf\n");
  ConfigNode n(root, "gains");
  EXPECT_THAT(error_of([&] { n.get_double("kp", 1, -10, 10); }), HasSubstr("gains.kp"));
  EXPECT_THAT(error_of([&] { n.get_double("ki", 1, -10, 10); }), HasSubstr("gains.ki"));
}

TEST(Config, OutOfRangeShowsRange) {
  auto root = yaml("rate_hz: -5\n");
  ConfigNode n(root, "master");
  const auto msg = error_of([&] { n.get_double_gt("rate_hz", 1, 0, 1e5); });
  EXPECT_THAT(msg, HasSubstr("-5"));
  EXPECT_THAT(msg, HasSubstr("(0, 100000]"));
}

TEST(Config, EnumListsAllowedValues) {
  auto root = yaml("qos: tcp\n");
  ConfigNode n(root, "dds");
  const auto msg = error_of([&] { n.get_enum("qos", "udp", {"udp", "reliable"}); });
  EXPECT_THAT(msg, HasSubstr("tcp"));
  EXPECT_THAT(msg, HasSubstr("udp, reliable"));
}

TEST(Config, DefaultsApplyWhenAbsent) {
  auto root = yaml("{}\n");
  ConfigNode n(root, "x");
  EXPECT_EQ(n.get_double("a", 2.5, 0, 10), 2.5);
  EXPECT_EQ(n.get_int("b", 7, 0, 10), 7);
  EXPECT_TRUE(n.get_bool("c", true));
  EXPECT_NO_THROW(n.finish());
}

TEST(Config, ListsBroadcastAndBounds) {
  auto root = yaml("amp: [0.5, 0.3]\none: 2\nbad: [1, 2, 3, 4]\n");
  ConfigNode n(root, "op");
  EXPECT_EQ(n.get_doubles("amp", {}, -10, 10), (std::vector<double>{0.5, 0.3}));
  EXPECT_EQ(n.get_doubles("one", {}, -10, 10), (std::vector<double>{2.0}));
  EXPECT_THAT(error_of([&] { n.get_doubles("bad", {}, -10, 10); }), HasSubstr("op.bad"));
}

TEST(Config, OverrideKeepsTypesAndCreatesMaps) {
  auto root = yaml("master: {rate_hz: 1000}\n");
  teleop::core::apply_override(root, "master.rate_hz=500");
  teleop::core::apply_override(root, "network.m2s=delay 10ms 1ms");
  teleop::core::apply_override(root, "master.operator.amplitude_rad=[0.1, 0.2]");
  EXPECT_EQ(root["master"]["rate_hz"].as<double>(), 500);
  EXPECT_EQ(root["network"]["m2s"].as<std::string>(), "delay 10ms 1ms");
  EXPECT_EQ(root["master"]["operator"]["amplitude_rad"].size(), 2u);
}

TEST(Config, OverrideRejectsMalformed) {
  auto root = yaml("a: 1\n");
  EXPECT_THAT(error_of([&] { teleop::core::apply_override(root, "novalue"); }), HasSubstr("key=value"));
  EXPECT_THAT(error_of([&] { teleop::core::apply_override(root, "a.b=1"); }), HasSubstr("not a map"));
}

TEST(Config, LookupFindsNestedValues) {
  auto root = yaml("a: {b: {c: 3}}\n");
  ASSERT_TRUE(teleop::core::lookup(root, "a.b.c").has_value());
  EXPECT_EQ(teleop::core::lookup(root, "a.b.c")->as<int>(), 3);
  EXPECT_FALSE(teleop::core::lookup(root, "a.x").has_value());
}
