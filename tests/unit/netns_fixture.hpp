#pragma once
// For tests that need network interfaces: moves the test process into a network namespace of its
// own (ctest runs every test in a process of its own, so nothing else is affected) and makes veth
// pairs there with iproute2. Missing root, `ip` or netns support: the policy of capability.hpp
// (fails under CI=true, skips with the reason elsewhere).
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>

#include "capability.hpp"

namespace teleop::test_support {

/// Returns "" when the process is now in a fresh network namespace, else the reason it is not.
inline std::string enter_private_netns() {
  if (auto r = need_root("a private network namespace (unshare(CLONE_NEWNET)) with veth pairs"); !r.empty()) return r;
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

/// `ip` first (checked before the namespace: a missing tool is not the kernel's refusal), then the
/// namespace of its own.
#define TELEOP_REQUIRE_PRIVATE_NETNS()                                                     \
  do {                                                                                     \
    TELEOP_REQUIRE_CAPABILITY(::teleop::test_support::need_tool("ip", "iproute2"));       \
    TELEOP_REQUIRE_CAPABILITY(::teleop::test_support::enter_private_netns());             \
  } while (0)
