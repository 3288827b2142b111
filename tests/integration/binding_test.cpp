// Nodes listen only on the configured interface. A network namespace of the test's own with lo
// and a veth end at 192.0.2.1 (TEST-NET-1; the other end, 192.0.2.2, is in a second namespace
// of the test's own, so nothing leaves this machine) runs `teleop run` on the localhost profile.
// Every UDP socket of the nodes must be bound to 127.x or to the device lo (Cyclone 0.10 binds its
// receive sockets to 0.0.0.0; the dds module restricts them with SO_BINDTODEVICE), and a datagram
// sent from the peer namespace to 192.0.2.1 on each node port must be refused (ICMP port
// unreachable), while a control socket bound to 0.0.0.0 in the same namespace does receive one.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "harness.hpp"

using harness::bin;
using harness::src;
using namespace std::chrono_literals;

namespace {

std::string ip_tool() { return teleop::test_support::find_on_path("ip"); }

/// Two namespaces joined by a veth pair; deleted (with the pair) by the destructor, so a failed
/// assertion still cleans up.
struct Testbed {
  std::string ip, node_ns, peer_ns, veth_node, veth_peer;
  std::vector<std::string> made;  // namespaces to delete
  bool veth_in_host = false;
  std::string error;              // why it could not be built

  Testbed() : ip(ip_tool()) {
    const std::string id = std::to_string(getpid() % 1000000);
    node_ns = "tlbind" + id + "n";
    peer_ns = "tlbind" + id + "p";
    veth_node = "tlb" + id + "n";  // <= 15 characters
    veth_peer = "tlb" + id + "p";
    if (ip.empty()) {
      error = "no ip tool (iproute2) on PATH";
      return;
    }
    if (!step({"netns", "add", node_ns})) return;
    made.push_back(node_ns);
    if (!step({"netns", "add", peer_ns})) return;
    made.push_back(peer_ns);
    if (!step({"link", "add", veth_node, "type", "veth", "peer", "name", veth_peer})) return;
    veth_in_host = true;
    if (!step({"link", "set", veth_node, "netns", node_ns}) || !step({"link", "set", veth_peer, "netns", peer_ns})) return;
    veth_in_host = false;
    (void)(step({"-n", node_ns, "addr", "add", "192.0.2.1/24", "dev", veth_node}) &&
           step({"-n", node_ns, "link", "set", veth_node, "up"}) && step({"-n", node_ns, "link", "set", "lo", "up"}) &&
           step({"-n", peer_ns, "addr", "add", "192.0.2.2/24", "dev", veth_peer}) &&
           step({"-n", peer_ns, "link", "set", veth_peer, "up"}) && step({"-n", peer_ns, "link", "set", "lo", "up"}));
  }
  ~Testbed() {
    if (veth_in_host) (void)harness::run({ip, "link", "del", veth_node}, 10);
    for (const auto& ns : made) (void)harness::run({ip, "netns", "del", ns}, 10);
  }
  bool ok() const { return error.empty(); }

  bool step(std::vector<std::string> args) {
    args.insert(args.begin(), ip);
    const auto r = harness::run(args, 10);
    if (r.exit_code != 0) {
      std::string cmd;
      for (const auto& a : args) cmd += a + " ";
      error = cmd + "-> " + std::to_string(r.exit_code) + ": " + r.output;
    }
    return r.exit_code == 0;
  }
};

/// Enters namespace `ns` (this process: call only in a forked child).
bool enter(const std::string& ns) {
  const int fd = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = setns(fd, CLONE_NEWNET) == 0;
  close(fd);
  return ok;
}

enum class Probe { Refused, Delivered, Error };

/// From namespace `from`: one datagram to 192.0.2.1:port on a connected socket. Refused = an
/// ICMP port unreachable came back (no socket takes it); Delivered = silence for 1.5 s.
Probe probe_from(const std::string& from, int port) {
  const pid_t pid = fork();
  if (pid < 0) return Probe::Error;
  if (pid == 0) {
    if (!enter(from)) _exit(2);
    const int s = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "192.0.2.1", &to.sin_addr);
    if (s < 0 || connect(s, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) _exit(2);
    const char msg[] = "teleop-binding-probe";
    if (send(s, msg, sizeof msg, 0) < 0) _exit(errno == ECONNREFUSED ? 0 : 2);
    pollfd p{s, POLLIN, 0};
    if (poll(&p, 1, 1500) <= 0) _exit(1);  // silence: it went somewhere
    char buf[64];
    const ssize_t n = recv(s, buf, sizeof buf, MSG_DONTWAIT);
    _exit(n < 0 && errno == ECONNREFUSED ? 0 : 1);
  }
  int st = 0;
  waitpid(pid, &st, 0);
  if (!WIFEXITED(st)) return Probe::Error;
  return WEXITSTATUS(st) == 0 ? Probe::Refused : WEXITSTATUS(st) == 1 ? Probe::Delivered : Probe::Error;
}

struct Sock {
  std::string local;    // "127.0.0.1:50015", "0.0.0.0%lo:12412", ...
  std::string process;  // "teleop-master"
};

/// UDP sockets in namespace `ns` with their owning process (ss -uanp).
std::vector<Sock> udp_sockets(const Testbed& tb) {
  const auto r = harness::run({tb.ip, "netns", "exec", tb.node_ns, "ss", "-uanpH"}, 10);
  std::vector<Sock> out;
  std::istringstream in(r.output);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::vector<std::string> tok;
    for (std::string t; ls >> t;) tok.push_back(t);
    if (tok.size() < 6) continue;
    Sock s;
    s.local = tok[3];
    const auto q = tok[5].find("((\"");
    if (q != std::string::npos) s.process = tok[5].substr(q + 3, tok[5].find('"', q + 3) - q - 3);
    out.push_back(s);
  }
  return out;
}

int port_of(const std::string& local) { return std::stoi(local.substr(local.rfind(':') + 1)); }

}  // namespace

TEST(Binding, NodesListenOnlyOnTheConfiguredInterface) {
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_named_netns());
  TELEOP_REQUIRE_CAPABILITY(teleop::test_support::need_tool("ss", "iproute2"));
  Testbed tb;
  ASSERT_TRUE(tb.ok()) << tb.error;

  // Control: a socket bound to 0.0.0.0 in the node's namespace is reached from the peer, so a
  // refusal below means "nothing listens there", not a probe that never arrives.
  {
    int pipefd[2];
    ASSERT_EQ(pipe(pipefd), 0);
    const pid_t ctl = fork();
    ASSERT_GE(ctl, 0);
    if (ctl == 0) {
      close(pipefd[0]);
      if (!enter(tb.node_ns)) _exit(2);
      const int s = socket(AF_INET, SOCK_DGRAM, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      socklen_t len = sizeof a;
      if (bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
          getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
        _exit(2);
      }
      const int port = ntohs(a.sin_port);
      if (write(pipefd[1], &port, sizeof port) != sizeof port) _exit(2);
      pollfd p{s, POLLIN, 0};
      _exit(poll(&p, 1, 5000) == 1 ? 0 : 1);
    }
    close(pipefd[1]);
    int port = 0;
    const bool got_port = read(pipefd[0], &port, sizeof port) == sizeof port;
    close(pipefd[0]);
    const Probe p = got_port ? probe_from(tb.peer_ns, port) : Probe::Error;
    int st = 0;
    waitpid(ctl, &st, 0);
    ASSERT_TRUE(got_port) << "control socket not set up";
    EXPECT_EQ(p, Probe::Delivered) << "the probe does not reach a wildcard socket in the node's namespace";
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "the control socket received nothing";
  }

  harness::TempDir tmp;
  const auto out = tmp.str("run");
  const pid_t run = harness::start({tb.ip, "netns", "exec", tb.node_ns, bin("teleop"), "run", src("examples/scara_pid.yaml"),
                                    "--out", out, "--duration", "10", "--set", "dds.profile=localhost", "--set",
                                    "master.stale_timeout_ms=500", "--set", "slave.stale_timeout_ms=500", "--set",
                                    "dds.deadline_ms=500", "--set", "dds.lease_ms=500"},
                                   tmp.str("run.log"));
  ASSERT_GT(run, 0);
  struct Reap {
    pid_t pid;
    ~Reap() {
      if (pid > 0) (void)harness::wait_for(pid, 60);
    }
  } reap{run};

  // Both nodes running their loops (their CSV logs have rows: each made its participant, with all
  // of its sockets, before its first cycle), bounded by 30 s; then their sockets.
  const bool running = harness::wait_until(
      [&] { return harness::csv_has_rows(out + "/master.csv", 1) && harness::csv_has_rows(out + "/slave.csv", 1); }, 30);
  ASSERT_TRUE(running) << "the nodes did not start within 30 s; run log:\n" << harness::slurp(tmp.str("run.log"));
  const std::vector<Sock> socks = udp_sockets(tb);

  std::set<std::string> procs;
  std::vector<int> lo_ports;
  for (const auto& k : socks) {
    if (k.process.rfind("teleop", 0) != 0) continue;
    procs.insert(k.process);
    const bool loopback_addr = k.local.rfind("127.", 0) == 0;
    const bool on_lo = k.local.find("%lo:") != std::string::npos;
    EXPECT_TRUE(loopback_addr || on_lo) << k.process << " listens on " << k.local << " (not 127.x, not bound to lo)";
    EXPECT_EQ(k.local.find("192.0.2.1"), std::string::npos) << k.process << " bound to the other interface";
    if (on_lo) lo_ports.push_back(port_of(k.local));
  }
  EXPECT_TRUE(procs.count("teleop-master") && procs.count("teleop-slave"))
      << "node sockets not found; run log:\n" << harness::slurp(tmp.str("run.log"));
  EXPECT_FALSE(lo_ports.empty());

  // From the peer namespace nothing is received on the nodes' ports (the kernel's ICMP rate
  // limit allows a burst of about six: probe at most four, spaced).
  for (std::size_t i = 0; i < lo_ports.size() && i < 4; ++i) {
    EXPECT_EQ(probe_from(tb.peer_ns, lo_ports[i]), Probe::Refused) << "port " << lo_ports[i] << " takes datagrams from "
                                                                   << tb.veth_node;
    std::this_thread::sleep_for(300ms);
  }

  // The run works inside the namespace: it goes through its whole duration, with no fault but
  // those host stalls explain (harness::live_run_ok; timing is the safety tests' subject).
  reap.pid = -1;
  harness::Result r;
  r.exit_code = harness::wait_for(run, 90);
  r.output = harness::slurp(tmp.str("run.log"));
  ASSERT_TRUE(harness::live_run_ok(r, out, harness::Stability::NotJudged));
  const auto m = harness::read_json(out + "/metrics.json");
  EXPECT_GT(m["cycles"]["master"].get<int>(), 9000) << m.dump(2);
  EXPECT_GT(m["cycles"]["slave"].get<int>(), 9000) << m.dump(2);
}
