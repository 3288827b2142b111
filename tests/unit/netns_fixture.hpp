#pragma once
// For tests that need network interfaces: moves the test process into a network namespace of its
// own (ctest runs every test in a process of its own, so nothing else is affected) and makes veth
// pairs there with iproute2. Skips — and says why — only when the kernel refuses the namespace
// (not root, no CAP_SYS_ADMIN, or no netns support).
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

namespace teleop::test_support {

/// Returns "" when the process is now in a fresh network namespace, else the reason it is not.
inline std::string enter_private_netns() {
  if (::unshare(CLONE_NEWNET) != 0) return std::string("unshare(CLONE_NEWNET) refused: ") + std::strerror(errno);
  // IPv6 autoconfiguration would put router solicitations on every interface brought up.
  std::ofstream("/proc/sys/net/ipv6/conf/default/disable_ipv6") << "1\n";
  std::ofstream("/proc/sys/net/ipv6/conf/all/disable_ipv6") << "1\n";
  return "";
}

/// `ip link add A type veth peer name B` and both up; false (with the command) on failure.
inline ::testing::AssertionResult make_veth(const std::string& a, const std::string& b) {
  const std::string cmd = "ip link add " + a + " type veth peer name " + b + " && ip link set " + a +
                          " up && ip link set " + b + " up";
  if (std::system(cmd.c_str()) != 0) return ::testing::AssertionFailure() << "failed: " << cmd;
  return ::testing::AssertionSuccess();
}

}  // namespace teleop::test_support

#define TELEOP_REQUIRE_PRIVATE_NETNS()                                                     \
  do {                                                                                     \
    const std::string why_ = ::teleop::test_support::enter_private_netns();                     \
    if (!why_.empty()) GTEST_SKIP() << "needs a network namespace of its own: " << why_;   \
  } while (0)
