// load_relay_config (teleop-netem relay mode): the experiment with the netem words as overrides, and
// the refusals that exit 2 before anything starts. run_relay itself is covered end to end by
// tests/integration/netem_test.cpp (three processes over DDS).
#include "teleop/emulator/relay.hpp"

#include <gtest/gtest.h>

#include <string>

#include "teleop/core/error.hpp"

using namespace teleop;

namespace {
const std::string kNoNetwork = std::string(TELEOP_SOURCE_DIR) + "/examples/scara_pid.yaml";
const std::string kWithNetwork = std::string(TELEOP_SOURCE_DIR) + "/examples/scara_pid_1s.yaml";

std::string relay_error(const emulator::RelayRequest& req) {
  try {
    (void)emulator::load_relay_config(req);
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(LoadRelayConfig, TheWordsOverrideTheConfigsNetwork) {
  const auto cfg = emulator::load_relay_config({kNoNetwork, {}, "delay 20ms", "loss 5%"});
  EXPECT_TRUE(cfg.network.enabled);
  EXPECT_EQ(cfg.network.m2s_text, "delay 20ms");
  EXPECT_EQ(cfg.network.s2m_text, "loss 5%");
  EXPECT_TRUE(emulator::load_relay_config({kWithNetwork, {}, "", ""}).network.enabled);
}

TEST(LoadRelayConfig, RefusesNoConfigLinkModeAndNothingToEmulate) {
  EXPECT_EQ(relay_error({"", {}, "delay 1ms", ""}),
            "--config is required in relay mode (or give --link MASTER_IF,SLAVE_IF for link mode)");
  EXPECT_EQ(relay_error({kNoNetwork, {}, "", ""}),
            kNoNetwork + ": no `network:` section and no --netem-m2s/--netem-s2m: nothing to emulate");
  EXPECT_EQ(relay_error({kWithNetwork, {"network.mode=link"}, "", ""}),
            kWithNetwork + ": network.mode is link: run teleop-netem --link MASTER_IF,SLAVE_IF on the host in the middle");
}
