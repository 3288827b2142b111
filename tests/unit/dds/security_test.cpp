#include "teleop/dds/security.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "temp_dir.hpp"
#include <stdlib.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "dds_test_util.hpp"
#include "teleop/core/error.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/endpoint.hpp"

namespace teleop::dds {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using namespace std::chrono_literals;

struct TempDir : teleop::test_support::TempDir {
  TempDir() : teleop::test_support::TempDir("sec-unit") {}
};

void touch(const fs::path& p) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << "x";
}

/// Runs deploy/security/make-credentials.sh ARGS; true on exit 0.
bool make_credentials(const std::string& args) {
  const std::string cmd = "/bin/bash " + std::string(TELEOP_SOURCE_DIR) + "/deploy/security/make-credentials.sh " +
                          args + " > /dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

TEST(Security, FilesFromTheScriptsLayoutAbsolute) {
  TempDir t;
  for (const char* f : {"ca.pem", "governance.p7s", "master/cert.pem", "master/key.pem", "master/permissions.p7s"}) {
    touch(t.path / f);
  }
  const SecurityConfig s = security_from_dir(t.path.string(), "master");
  EXPECT_TRUE(s.enabled());
  EXPECT_EQ(s.identity_ca, (t.path / "ca.pem").string());
  EXPECT_EQ(s.permissions_ca, s.identity_ca);
  EXPECT_EQ(s.governance, (t.path / "governance.p7s").string());
  EXPECT_EQ(s.identity_certificate, (t.path / "master/cert.pem").string());
  EXPECT_EQ(s.private_key, (t.path / "master/key.pem").string());
  EXPECT_EQ(s.permissions, (t.path / "master/permissions.p7s").string());
  EXPECT_FALSE(SecurityConfig{}.enabled());
}

TEST(Security, MissingFilesNameTheKeyAndTheFile) {
  TempDir t;
  EXPECT_THAT([&] { (void)security_from_dir((t.path / "nope").string(), "master"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("dds.security.dir")));
  touch(t.path / "ca.pem");
  touch(t.path / "governance.p7s");
  touch(t.path / "master/cert.pem");
  touch(t.path / "master/key.pem");
  EXPECT_THAT([&] { (void)security_from_dir(t.path.string(), "master"); },
              ::testing::ThrowsMessage<core::ConfigError>(
                  ::testing::AllOf(HasSubstr("dds.security.dir"), HasSubstr("master/permissions.p7s"))));
  EXPECT_THAT([&] { (void)security_from_dir(t.path.string(), "slave"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("slave/cert.pem")));
  EXPECT_THAT([&] { (void)security_from_dir(t.path.string(), "../master"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("identity")));
}

TEST(Security, PluginsAreFoundNextToLibddsc) {
  const std::string dir = find_security_plugin_dir();
  ASSERT_FALSE(dir.empty()) << "libdds_security_*.so not found (Debian package libddsc0debian)";
  for (const char* p : {"auth", "ac", "crypto"}) {
    EXPECT_TRUE(fs::is_regular_file(fs::path(dir) / ("libdds_security_" + std::string(p) + ".so"))) << p;
  }
}

// The script's credentials are accepted by Cyclone's plugins; permissions that do not allow a
// topic or a partition make its creation fail locally. (Secured runs between processes, and
// outsiders receiving nothing: tests/integration/security_test.cpp.)
class SecuredParticipant : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    ok_ = make_credentials(dir_->path.string() + " master slave") &&
          make_credentials("--topics other_topic " + dir_->path.string() + " visitor");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string xml_for(const std::string& id) {
    NetConfig n = parse_net_profile("localhost");
    n.security = security_from_dir(dir_->path.string(), id);
    return cyclone_config_xml(n);
  }
  static inline TempDir* dir_ = nullptr;
  static inline bool ok_ = false;
};

TEST_F(SecuredParticipant, CycloneAcceptsTheScriptsCredentials) {
  ASSERT_TRUE(ok_) << "make-credentials.sh failed (openssl?)";
  Participant pp(test::private_domain(), xml_for("master"));
  EXPECT_GT(pp.handle(), 0);
  Topic<teleop_msg_State> topic(pp, "teleop_state");
  Writer<teleop_msg_State> w(pp, topic, test::peer_qos(), "teleop/unit/m2s");
  EXPECT_GT(w.handle(), 0);
}

TEST_F(SecuredParticipant, TopicOutsideThePermissionsIsRefused) {
  ASSERT_TRUE(ok_);
  Participant pp(test::private_domain(), xml_for("visitor"));
  EXPECT_THROW(Topic<teleop_msg_State>(pp, "teleop_state"), std::runtime_error);
  Participant pp2(test::private_domain() % 230 + 1, xml_for("master"));
  Topic<teleop_msg_State> topic(pp2, "teleop_state");
  EXPECT_THROW(Writer<teleop_msg_State>(pp2, topic, test::peer_qos(), "elsewhere/m2s"), std::runtime_error)
      << "partition outside teleop/*";
}

TEST_F(SecuredParticipant, BrokenCredentialsFailTheParticipant) {
  ASSERT_TRUE(ok_);
  NetConfig n = parse_net_profile("localhost");
  n.security = security_from_dir(dir_->path.string(), "master");
  n.security.permissions = (dir_->path / "slave/permissions.p7s").string();  // another subject
  EXPECT_THROW(Participant(test::private_domain(), cyclone_config_xml(n)), std::runtime_error);
}

}  // namespace
}  // namespace teleop::dds
