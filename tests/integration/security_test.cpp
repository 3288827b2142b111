// DDS Security end to end: credentials made by deploy/security/make-credentials.sh, a secured
// master-slave run (`teleop run ... --set dds.security.dir=DIR`), and participants outside it
// - one without credentials, one whose permissions name another topic - receiving nothing from
// the secured nodes while a permitted one (the netem identity) does.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>

#include "harness.hpp"
#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/endpoint.hpp"
#include "teleop/dds/security.hpp"

using harness::bin;
using harness::src;
using testing::HasSubstr;
using namespace std::chrono_literals;
namespace tdds = teleop::dds;

namespace {

// Host stalls of 20-100 ms happen on the shared test machine; the watchdog (staleness and the DDS
// deadline/lease, 50/20/50 ms by default) would correctly fault such a run. Safety tests own those;
// a fault that still happens is judged by harness::live_run_ok (reported if a stall explains it).
const std::vector<std::string> kLenient = {"--set", "master.stale_timeout_ms=500", "--set", "slave.stale_timeout_ms=500",
                                           "--set", "dds.deadline_ms=500",          "--set", "dds.lease_ms=500"};

class Security : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new harness::TempDir;
    const std::string script = src("deploy/security/make-credentials.sh");
    const auto a = harness::run({"/bin/bash", script, cred()}, 60);
    const auto b = harness::run({"/bin/bash", script, "--topics", "other_topic", cred(), "visitor"}, 60);
    made_ = a.exit_code == 0 && b.exit_code == 0;
    made_output_ = a.output + b.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string cred() { return dir_->str("cred"); }

  static inline harness::TempDir* dir_ = nullptr;
  static inline bool made_ = false;
  static inline std::string made_output_;
};

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

/// Samples of teleop_state the master writes (partition teleop/<session>/m2s) that a participant
/// with `xml` receives within `window`. -1: the participant could not even create its topic or
/// reader (its own access control refused it) - it receives nothing either.
int received_from_master(std::uint32_t domain, const std::string& xml, std::uint64_t session,
                         std::chrono::milliseconds window) {
  try {
    tdds::Participant pp(domain, xml);
    tdds::Topic<teleop_msg_State> topic(pp, "teleop_state");
    // Best effort as the nodes' udp profile; deadline and lease long enough to match any writer.
    const tdds::QosProfile qos = tdds::make_qos_profile("udp", 1e6, 1e6);
    tdds::Reader<teleop_msg_State> rd(pp, topic, qos, "teleop/" + std::to_string(session) + "/m2s");
    int n = 0;
    const auto end = std::chrono::steady_clock::now() + window;
    teleop_msg_State st{};
    while (std::chrono::steady_clock::now() < end) {
      if (!rd.wait(50ms)) continue;
      while (rd.take_latest(st)) {
        if (st.hdr.session_id == session) ++n;
      }
    }
    return n;
  } catch (const std::runtime_error&) {
    return -1;
  }
}

std::string secured_xml(const std::string& dir, const std::string& identity) {
  tdds::NetConfig n = tdds::parse_net_profile("localhost");
  n.security = tdds::security_from_dir(dir, identity);
  return tdds::cyclone_config_xml(n);
}

// The tests too are in the anonymous namespace: their fixture is (a unity build batches test files,
// and a class outside it may not derive from one inside).

TEST_F(Security, CredentialsScriptMakesEveryIdentity) {
  ASSERT_TRUE(made_) << made_output_;
  for (const char* id : {"master", "slave", "netem", "visitor"}) {
    for (const char* f : {"cert.pem", "key.pem", "permissions.p7s"}) {
      EXPECT_TRUE(std::filesystem::exists(cred() + "/" + id + "/" + f)) << id << "/" << f;
    }
  }
  // The grant's subject is the certificate's, without the spaces openssl prints by default.
  EXPECT_THAT(harness::slurp(cred() + "/master/permissions.xml"), HasSubstr("<subject_name>CN=master,O=teleop</subject_name>"));
  EXPECT_THAT(harness::slurp(cred() + "/visitor/permissions.xml"), HasSubstr("<topic>other_topic</topic>"));
  EXPECT_THAT(harness::slurp(cred() + "/master/permissions.xml"), HasSubstr("<partition>teleop/*</partition>"));
}

TEST_F(Security, SecuredMasterSlaveRunWorks) {
  ASSERT_TRUE(made_) << made_output_;
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const auto r = harness::run(with({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--duration",
                                    "5", "--set", "dds.security.dir=" + cred()},
                                   kLenient),
                              120);
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::Required));
  const auto m = harness::read_json(out + "/metrics.json");
  EXPECT_GT(m["cycles"]["master"].get<int>(), 4500);
  EXPECT_GT(m["cycles"]["slave"].get<int>(), 4000);
  ASSERT_TRUE(m["rtt_ms"]["p50"].is_number()) << m.dump(2);
  EXPECT_LT(m["rtt_ms"]["p50"].get<double>(), 5.0) << "secured localhost RTT should still be a few ms at most";
  EXPECT_TRUE(m["stable"].get<bool>()) << m.dump(2);
  // The resolved config names the credentials by absolute path.
  const YAML::Node c = YAML::LoadFile(out + "/config.yaml");
  EXPECT_EQ(c["dds"]["security"]["dir"].as<std::string>(), std::filesystem::absolute(cred()).lexically_normal().string());
}

TEST_F(Security, SecuredRunThroughTheEmulator) {
  ASSERT_TRUE(made_) << made_output_;
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  // The relay authenticates as "netem" (identity auto = the role) and relays between partitions.
  const auto r = harness::run(with({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out, "--duration",
                                    "5", "--set", "dds.security.dir=" + cred(), "--netem-m2s", "delay 5ms",
                                    "--netem-s2m", "delay 5ms"},
                                   kLenient),
                              120);
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::NotJudged));
  const auto m = harness::read_json(out + "/metrics.json");
  ASSERT_TRUE(m["one_way_ms"]["m2s"]["p50"].is_number()) << m.dump(2);
  EXPECT_GT(m["one_way_ms"]["m2s"]["p50"].get<double>(), 4.5) << "samples did not go through the 5 ms emulator";
  EXPECT_GT(m["cycles"]["slave"].get<int>(), 4000);
}

TEST_F(Security, OutsidersReceiveNothingFromSecuredNodes) {
  ASSERT_TRUE(made_) << made_output_;
  harness::TempDir tmp;
  const auto out = tmp.str("run");
  // A domain of its own (DDS Security allows 0..230); the session id is read back from the
  // resolved config once the run has written it.
  const std::uint32_t domain = 1 + static_cast<std::uint32_t>(getpid()) % 200;
  const pid_t run = harness::start(with({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", out,
                                         "--duration", "25", "--set", "dds.security.dir=" + cred(), "--set",
                                         "dds.domain_id=" + std::to_string(domain)},
                                        kLenient),
                                   tmp.str("run.log"));
  ASSERT_GT(run, 0);
  struct Reap {  // the run is ended by PID whatever happens below
    pid_t pid;
    ~Reap() {
      if (pid > 0) (void)harness::wait_for(pid, 60);
    }
  } reap{run};
  // The session id, once the run has written its resolved config (atomically; bounded by 20 s).
  std::uint64_t session = 0;
  harness::wait_until(
      [&] {
        try {
          if (std::filesystem::exists(out + "/config.yaml")) {
            session = YAML::LoadFile(out + "/config.yaml")["experiment"]["session_id"].as<std::uint64_t>();
          }
        } catch (const YAML::Exception&) {
          // a reader racing the rename: try again
        }
        return session != 0;
      },
      20);
  ASSERT_NE(session, 0u) << "the run wrote no config.yaml: " << harness::slurp(tmp.str("run.log"));

  // The master is running its loop (its CSV has rows; bounded by 30 s), so it is writing samples.
  ASSERT_TRUE(harness::wait_until([&] { return harness::csv_has_rows(out + "/master.csv", 1); }, 30))
      << harness::slurp(tmp.str("run.log"));
  // Control: a permitted identity (netem may subscribe to teleop_state on teleop/*) does receive,
  // so silence below means refusal, not a run that is not up yet. The window covers its own
  // discovery and the security handshake.
  const int permitted = received_from_master(domain, secured_xml(cred(), "netem"), session, 12s);
  EXPECT_GT(permitted, 100) << "a permitted participant received almost nothing; run log:\n"
                            << harness::slurp(tmp.str("run.log"));

  // No credentials at all: the secured nodes do not authenticate it and it learns nothing.
  const int plain = received_from_master(domain, tdds::localhost_config_xml(), session, 3s);
  EXPECT_EQ(plain, 0) << "an unauthenticated participant received samples of a secured run";

  // Credentials from the same CA, but permissions for another topic only.
  const int visitor = received_from_master(domain, secured_xml(cred(), "visitor"), session, 3s);
  EXPECT_LE(visitor, 0) << "a participant without permission for teleop_state received samples";

  // The run was up all along and went through its whole duration, with no fault but those host
  // stalls explain (timing is the safety tests' subject).
  reap.pid = -1;
  harness::Result r;
  r.exit_code = harness::wait_for(run, 90);
  r.output = harness::slurp(tmp.str("run.log"));
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::NotJudged));
  const auto m = harness::read_json(out + "/metrics.json");
  EXPECT_GT(m["cycles"]["master"].get<int>(), 22500) << m.dump(2);
  EXPECT_GT(m["cycles"]["slave"].get<int>(), 22500) << m.dump(2);
}

TEST_F(Security, MissingCredentialsExitTwoNamingTheKeyAndFile) {
  ASSERT_TRUE(made_) << made_output_;
  harness::TempDir tmp;
  auto r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("a"), "--set",
                         "dds.security.dir=" + tmp.str("nowhere")},
                        30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("dds.security.dir"));
  // A directory with the master's identity only: the slave's certificate is named.
  const std::string partial = tmp.str("partial");
  std::filesystem::create_directories(partial);
  for (const char* f : {"ca.pem", "governance.p7s"}) std::filesystem::copy_file(cred() + "/" + f, partial + "/" + f);
  std::filesystem::copy(cred() + "/master", partial + "/master");
  r = harness::run({bin("teleop"), "run", src("examples/scara_pid.yaml"), "--out", tmp.str("b"), "--set",
                    "dds.security.dir=" + partial},
                   30);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("dds.security.dir"));
  EXPECT_THAT(r.output, HasSubstr("slave/cert.pem"));
  EXPECT_FALSE(std::filesystem::exists(tmp.str("b"))) << "no output directory for a run that never started";
}

}  // namespace
