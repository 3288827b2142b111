#pragma once
// Shared by the dds tests: a private domain per test (pid + test name) on the localhost profile,
// so parallel ctest runs and other users' DDS traffic never meet ours, and no packet leaves lo.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <functional>
#include <string>
#include <vector>

#include "teleop/dds/config_xml.hpp"
#include "teleop/dds/domain.hpp"
#include "teleop/dds/qos.hpp"

extern char** environ;

namespace teleop::dds::test {

inline std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return info ? std::string(info->test_suite_name()) + "." + info->name() : std::string("none");
}

inline std::uint32_t private_domain() {
  const std::uint64_t h = std::hash<std::string>{}(test_name());
  return auto_domain_id(h ^ (static_cast<std::uint64_t>(::getpid()) << 20));
}

/// A partition name unique to this test and process (second layer of isolation).
inline std::string private_partition(const std::string& suffix) {
  return "t" + std::to_string(::getpid()) + "_" + std::to_string(std::hash<std::string>{}(test_name()) % 100000) +
         "_" + suffix;
}

/// A writer in another process (see config_xml_test.cpp, which holds the hook that runs it).
inline constexpr const char* kPeerEnv = "TELEOP_DDS_PEER";
inline constexpr std::uint64_t kPeerSession = 0x5eed;
inline QosProfile peer_qos() { return make_qos_profile("udp", 20.0, 50.0); }

/// Starts the peer writing on (domain, partition); killed (SIGKILL) and reaped by PID at the end
/// of scope unless kill_now() did it already.
struct Peer {
  pid_t pid = -1;
  Peer(std::uint32_t domain, const std::string& partition) {
    const std::string env = std::string(kPeerEnv) + "=" + std::to_string(domain) + ":" + partition;
    std::vector<char*> envp;
    for (char** e = environ; *e; ++e) envp.push_back(*e);
    envp.push_back(const_cast<char*>(env.c_str()));
    envp.push_back(nullptr);
    char exe[] = "/proc/self/exe";
    char* argv[] = {exe, nullptr};
    if (posix_spawn(&pid, exe, nullptr, nullptr, argv, envp.data()) != 0) pid = -1;
  }
  void kill_now() {
    if (pid <= 0) return;
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    pid = -1;
  }
  ~Peer() { kill_now(); }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;
};

}  // namespace teleop::dds::test
